"""Helpers shared by the tests (robots by name, random states)."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest

import finemotion as fm

REPO = Path(__file__).resolve().parents[1]
PAPER_URDF = REPO / "urdf" / "planar_2dof.urdf"
ROBOT_NAMES = ("paper_arm", "ur5", "panda")


FRICTION = ("z1", "xarm7")
"""Example arms whose URDF gives Coulomb friction, which loading warns is not modelled."""


def load(name: str) -> fm.Robot:
    """One of the test robots by name (the friction warning of the arms that have one is
    expected, and checked, here)."""
    if name == "paper_arm":
        return fm.Robot.from_urdf(PAPER_URDF, "tool")
    if name in FRICTION:
        with pytest.warns(fm.UnmodelledFrictionWarning, match=f"'{name}' gives joints Coulomb"):
            return fm.Robot.from_example(name)
    return fm.Robot.from_example(name)


def random_state(robot: fm.Robot, rng: np.random.Generator, scale: float = 2.0):
    """A configuration within the limits and random v, a, v_r, a_r."""
    q = robot.random_configuration(rng)
    v, a, v_r, a_r = (scale * rng.standard_normal(robot.nv) for _ in range(4))
    return q, v, a, v_r, a_r


def smallest_pseudo_inertia_eigenvalue(theta: np.ndarray, n_bodies: int) -> float:
    """The smallest eigenvalue over the bodies' 4x4 pseudo-inertias in ``theta``."""
    return min(
        np.linalg.eigvalsh(
            pin.PseudoInertia.FromDynamicParameters(theta[10 * j : 10 * j + 10]).toMatrix()
        ).min()
        for j in range(n_bodies)
    )


def line_constraint(robot: fm.Robot, delta: float = 0.01) -> tuple[fm.Constraint, np.ndarray]:
    """The tool on the line where two planes meet, ``delta`` from both (m = 2), and the tool's
    position at the reference posture, on that line."""
    x0 = robot.tool_position(robot.reference_configuration)
    line = fm.IntersectionSurface(
        fm.PlaneSurface(x0 - [0.0, 0.0, delta], [0.0, 0.0, 1.0]),
        fm.PlaneSurface(x0 - [0.0, delta, 0.0], [0.0, 1.0, 0.0]),
    )
    return fm.Constraint(robot, line, delta), x0


class Task(NamedTuple):
    """A robot, its task (the constraint on the growth surface) and the desired trajectory."""

    robot: fm.Robot
    constraint: fm.Constraint
    trajectory: fm.SampledJointTrajectory
    setup: fm.studies.Setup


def study(name: str = "paper_study", **changes) -> fm.studies.Study:
    """A shipped study with dotted-key changes (``"truth.mass_scale"`` as ``truth__mass_scale``).

    A duration shorter than the study's settle time brings the settle time to half the
    duration (a file whose settle time is past its duration is refused), unless the changes
    set it."""
    loaded = fm.studies.load_study(name)
    dotted = {key.replace("__", "."): value for key, value in changes.items()}
    duration = dotted.get("duration")
    if duration is not None and "settle_time" not in dotted and loaded.settle_time >= duration:
        dotted["settle_time"] = duration / 2
    return loaded.with_changes(dotted) if dotted else loaded


def setup_of(name: str = "paper_study", **changes) -> fm.studies.Setup:
    """The built objects of a shipped study's scenario (see :func:`study`)."""
    return fm.studies.build_setup(study(name, **changes).scenario)


def task_of(name: str = "paper_study", **changes) -> Task:
    """The nominal robot, task and trajectory of a shipped study's scenario."""
    built = setup_of(name, **changes)
    return Task(built.nominal, built.task, built.trajectory, built)


def controller_of(controller: str, name: str = "paper_study", **changes):
    """``(scenario, setup, controller)`` of one of a shipped study's controllers."""
    chosen = study(name, **changes)
    spec = chosen.controllers[controller]
    scenario = chosen.scenario.with_changes(spec["set"])
    setup = fm.studies.build_setup(scenario)
    return scenario, setup, fm.studies.build_controller(spec["controller"], scenario, setup)


def assert_bitwise_replay(replayed, original, err_msg: str = "") -> None:
    """The same computation run twice in this process, on this machine: equal to the bit.
    (The one place floats are compared exactly: across machines, or between the Python
    path and the compiled step, numbers are compared to the tolerances their numerics
    allow.)"""
    np.testing.assert_array_equal(replayed, original, err_msg=err_msg)
