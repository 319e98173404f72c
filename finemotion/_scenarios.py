"""Small ready-made tasks for each benchmark robot (private; used by bench and tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from finemotion.constraint import Constraint
from finemotion.robot import Robot, paper_arm
from finemotion.surfaces import CylinderSurface, PlaneSurface, SphereSurface
from finemotion.trajectory import (
    SampledJointTrajectory,
    arc_on_sphere,
    helix_on_cylinder,
    plan_on_surface,
    slide_on_plane,
)

__all__ = ["Task", "task_for"]

UR5_POSTURE = np.array([0.0, -1.2, 1.6, -1.97, -1.57, 0.0])
PAPER_ELBOW = np.array([-0.88, 1.67])


@dataclass(frozen=True)
class Task:
    """A robot, a constraint on a growth surface and a desired trajectory on it."""

    robot: Robot
    constraint: Constraint
    trajectory: SampledJointTrajectory


def task_for(name: str, *, duration: float = 3.0) -> Task:
    """``paper_arm``: the mirror slide; ``ur5``: an arc over a dome; ``panda``: a helix."""
    if name == "paper_arm":
        robot = paper_arm()
        mirror = PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])
        constraint = Constraint(robot, mirror, 0.001)
        path = slide_on_plane(mirror, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5)
        guess = PAPER_ELBOW
    elif name == "ur5":
        robot = Robot.from_example("ur5")
        dome = SphereSurface([0.45, 0.1, 0.0], 0.25)
        constraint = Constraint(robot, dome, 0.005)
        path = arc_on_sphere(dome, 0.005, [-0.6, 0, 0.8], [0.6, 0, 0.8], speed=0.1, ramp_time=0.3)
        guess = UR5_POSTURE
    elif name == "panda":
        robot = Robot.from_example("panda")
        pillar = CylinderSurface([0.5, 0.0, 0.0], [0.0, 0.0, 1.0], 0.08)
        constraint = Constraint(robot, pillar, 0.01)
        path = helix_on_cylinder(
            pillar, 0.01, start_angle=np.pi, start_height=0.35, pitch=0.05, speed=0.1, ramp_time=0.3
        )
        guess = robot.reference_configuration
    else:
        raise KeyError(name)
    trajectory = plan_on_surface(constraint, path, duration=duration, q_guess=guess)
    return Task(robot=robot, constraint=constraint, trajectory=trajectory)
