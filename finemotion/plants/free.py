"""The free plant: the true arm, unconstrained, as a real arm is."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.plants.plant import Plant
from finemotion.robot import Robot

__all__ = ["ExternalForce", "FreePlant", "Push"]

_EMPTY = np.zeros(0)

ExternalForce = Callable[[float, FloatArray, FloatArray], FloatArray]
"""``f(t, x, xdot) -> force`` at the tool point, world frame, shape (3,) [N]."""


class Push:
    """A constant force at the tool point between two times: an unmodelled push.

    Args:
        force: the force in the world frame, shape (3,) [N].
        start: when it starts acting [s].
        end: when it stops (it acts for ``start <= t < end``) [s].
    """

    def __init__(self, force: Any, start: float, end: float) -> None:
        self.force = check.vector(force, 3, "force").copy()
        self.start = check.positive(start, "start", allow_zero=True)
        self.end = check.positive(end, "end", allow_zero=True)
        if not self.end > self.start:
            raise ConfigError(
                f"a push must end after it starts: start = {start} s, end = {end} s",
                name="end",
                value=end,
            )
        self._zero = np.zeros(3)

    def acts_at(self, t: float) -> bool:
        """Whether the push acts at time ``t`` [s]: ``start <= t < end``."""
        return self.start <= t < self.end

    def __call__(self, t: float, x: FloatArray, xdot: FloatArray) -> FloatArray:
        return self.force if self.acts_at(t) else self._zero

    def __repr__(self) -> str:
        return f"Push(force={self.force.tolist()}, start={self.start}, end={self.end})"


class FreePlant(Plant):
    """``M qdd + C v + B0 v + g = tau + J_p^T f_ext``, with the true parameters.

    Nothing holds the tool on the growth surface but the controller; collisions with
    the real object can happen and are measured by the simulation.

    Args:
        robot: the true arm.
        external_force: an unmodelled force at the tool point, ``f(t, x, xdot)`` [N]
            (e.g. a 20 N push), or ``None``.
    """

    def __init__(self, robot: Robot, *, external_force: ExternalForce | None = None) -> None:
        super().__init__(robot)
        if external_force is not None and not callable(external_force):
            raise ConfigError(
                f"external_force must be callable f(t, x, xdot), got {external_force!r}",
                name="external_force",
            )
        self._force = external_force
        # A push is known to be zero outside its interval: no Jacobian there.
        self._push = external_force if isinstance(external_force, Push) else None
        self._kinematics = robot.tool_kinematics()
        self._damped = bool(np.any(self._damping != 0.0))

    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        applied = tau - self._damping * v if self._damped else tau
        push = self._push
        if self._force is not None and (push is None or push.acts_at(t)):
            applied = applied + self._external_torque(t, q, v)
        return pin.aba(self._model, self._data, q, v, applied), _EMPTY

    def _external_torque(self, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        x, J = self._kinematics.jacobian(q)
        force = np.asarray(self._force(t, x, J @ v), dtype=float)  # type: ignore[misc]
        if force.shape != (3,) or not np.isfinite(force).all():
            raise ConfigError(
                f"external_force must return a finite force of shape (3,), got {force!r}",
                name="external_force",
            )
        return J.T @ force

    def describe(self) -> dict[str, Any]:
        return {"name": "free", "external_force": self._force is not None}
