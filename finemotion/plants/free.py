"""The free plant: the true arm, unconstrained, as a real arm is."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.plants.plant import NO_CONTACT, Plant, PlantAcceleration
from finemotion.robot import Robot

__all__ = ["ExternalForce", "FreePlant", "Push"]

_EMPTY = np.zeros(0)

ExternalForce = Callable[[float, FloatArray, FloatArray], FloatArray]
"""``f(t, x, xdot) -> force`` at the tool point, world frame, shape (3,) [N]."""


@immutable
@dataclass(frozen=True, eq=False)
class Push:
    """A constant force at the tool point between two times: an unmodelled push.

    A description: frozen once built (assigning to a field raises
    [`ImmutableError`][finemotion.errors.ImmutableError]).

    Args:
        force: the force in the world frame, shape (3,) [N].
        start: when it starts acting [s].
        end: when it stops (it acts for ``start <= t < end``) [s].
    """

    force: Any
    start: float
    end: float
    _zero: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        force = check.vector(self.force, 3, "force").copy()
        force.flags.writeable = False
        start = check.positive(self.start, "start", allow_zero=True)
        end = check.positive(self.end, "end", allow_zero=True)
        if not end > start:
            raise ConfigError(
                f"a push must end after it starts: start = {self.start} s, end = {self.end} s",
                name="end",
                value=self.end,
            )
        zero = np.zeros(3)
        zero.flags.writeable = False
        for name, value in (("force", force), ("start", start), ("end", end), ("_zero", zero)):
            object.__setattr__(self, name, value)

    def acts_at(self, t: float) -> bool:
        """Whether the push acts at time ``t`` [s]: ``start <= t < end``."""
        return self.start <= t < self.end

    def __call__(self, t: float, x: FloatArray, xdot: FloatArray) -> FloatArray:
        return self.force if self.acts_at(t) else self._zero

    def compiled(self, frame: int) -> Any:
        """The push's compiled form at the tool frame ``frame`` (``None``: no extension)."""
        return None if STEP is None else STEP.Push(self.force, self.start, self.end, frame)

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
    ) -> PlantAcceleration:
        applied = tau - self._damping * v if self._damped else tau
        push = self._push
        if self._force is not None and (push is None or push.acts_at(t)):
            applied = applied + self._external_torque(t, q, v)
        a = pin.aba(self._model, self._data, q, v, applied)
        return PlantAcceleration(a, _EMPTY, NO_CONTACT)

    def _external_torque(self, t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        x, J = self._kinematics.jacobian(q)
        force = np.asarray(self._force(t, x, J @ v), dtype=float)  # type: ignore[misc]
        if force.shape != (3,) or not np.isfinite(force).all():
            raise ConfigError(
                f"external_force must return a finite force of shape (3,), got {force!r}",
                name="external_force",
            )
        return J.T @ force

    def compiled(self) -> Any:
        """The plant's compiled form: its damping and its push (a force other than a
        [`Push`][finemotion.Push] has none); ``None`` when there is none."""
        if STEP is None:
            return None
        force = self._force
        if force is not None and type(force) is not Push:
            return None
        out = STEP.FreePlant()
        out.damping = np.array(self.robot.model.damping)
        if force is not None:
            out.push = force.compiled(self.robot.tool_kinematics().frame_id)
        return out

    def describe(self) -> dict[str, Any]:
        return {"name": "free", "external_force": self._force is not None}
