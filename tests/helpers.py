"""Helpers shared by the tests (robots by name, random states)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

import finemotion as fm

REPO = Path(__file__).resolve().parents[1]
PAPER_URDF = REPO / "urdf" / "planar_2dof.urdf"
ROBOT_NAMES = ("paper_arm", "ur5", "panda")


def load(name: str) -> fm.Robot:
    """One of the test robots by name."""
    if name == "paper_arm":
        return fm.Robot.from_urdf(PAPER_URDF, "tool")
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
