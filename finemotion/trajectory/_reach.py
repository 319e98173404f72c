"""A reachable point in front of an arm, for examples and tests on any arm (private)."""

from __future__ import annotations

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.robot import Robot

__all__ = ["point_in_front"]


def point_in_front(robot: Robot, fraction: float = 0.5) -> FloatArray:
    """A point ``fraction`` of the arm's reach in front of its base, shape (3,) [m].

    The reach is the radius of [`ToolKinematics.reach`][finemotion.ToolKinematics.reach], the sum
    of the joint-to-joint
    distances from the first joint's origin (an upper bound: a real arm reaches 75 to
    95 % of it). "In front" is the horizontal direction (perpendicular to gravity) from
    the first joint's origin to the tool point at the robot's reference posture, or the
    base's +x axis when the tool is straight above or below that origin. The point lies
    at the height of the first joint's origin, so a table through it (a
    [`PlaneSurface`][finemotion.PlaneSurface] with the upward normal) is a slide at ``fraction``
    of the reach.

    Args:
        robot: the arm.
        fraction: the point's horizontal distance from the first joint, as a part of
            the reach, in ``(0, 1]``.

    Raises:
        ConfigError: ``fraction`` outside ``(0, 1]``, or an arm whose reach is unbounded
            (a prismatic joint without limits).
    """
    if not 0.0 < fraction <= 1.0:
        raise ConfigError(
            f"fraction must be in (0, 1] (a part of the arm's reach), got {fraction!r}",
            name="fraction",
            value=fraction,
        )
    origin, reach = robot.tool_kinematics().reach()
    if not np.isfinite(reach):
        raise ConfigError(
            f"{robot.name}'s reach is unbounded (a joint translates without limit): "
            "choose the point yourself",
            name="robot",
            value=robot.name,
        )
    gravity = np.array(robot.model.gravity.linear)
    up = -gravity / np.linalg.norm(gravity) if np.any(gravity) else np.array([0.0, 0.0, 1.0])
    front = robot.tool_position(robot.reference_configuration) - origin
    front -= up * up.dot(front)
    if np.linalg.norm(front) < 1e-6:
        front = np.array([1.0, 0.0, 0.0]) - up * up[0]
    return origin + fraction * reach * front / np.linalg.norm(front)
