"""The ideal plant: the true arm held on the growth surface, Theorem 1's setting."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.dynamics import constrained_multiplier
from finemotion.errors import ConfigError
from finemotion.plants.plant import NO_CONTACT, Plant, PlantAcceleration
from finemotion.robot import Robot

__all__ = ["ConstrainedPlant"]


class ConstrainedPlant(Plant):
    """``M qdd + n = tau + J_phi^T lambda`` with ``phi_dd = -(a+b) phi_dot - a b phi``.

    The holonomic constraint ``phi(q) = 0`` of eqs. (5)–(6) is enforced by Pinocchio's
    constrained forward dynamics with the true model; the Baumgarte term only removes
    numerical drift. ``lambda`` is reported, so its boundedness can be checked.

    Args:
        robot: the true arm.
        constraint: the growth surface (the plant keeps its own copy).
        baumgarte: ``(a, b)`` of the drift correction, > 0 [1/s].
    """

    def __init__(
        self, robot: Robot, constraint: Constraint, *, baumgarte: Sequence[float] = (20.0, 20.0)
    ) -> None:
        super().__init__(robot)
        if not isinstance(constraint, Constraint):
            raise ConfigError(
                f"constraint must be a finemotion.Constraint, got {constraint!r}", name="constraint"
            )
        if len(baumgarte) != 2:
            raise ConfigError(
                f"baumgarte must be a pair (a, b), got {baumgarte!r}", name="baumgarte"
            )
        a = check.positive(baumgarte[0], "baumgarte[0]")
        b = check.positive(baumgarte[1], "baumgarte[1]")
        self._baumgarte = (a, b)
        self._kd, self._kp = a + b, a * b
        self._constraint = Constraint(
            robot, constraint.surface, constraint.delta, partition=constraint.partition
        )
        self.multiplier_size = constraint.dim

    @property
    def constraint(self) -> Constraint:
        """The plant's copy of the constraint."""
        return self._constraint

    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> PlantAcceleration:
        phi, J, Jdot = self._constraint.evaluate_unchecked(q, v)
        drift = Jdot @ v + self._kd * (J @ v) + self._kp * phi
        lam = constrained_multiplier(
            self._model, self._data, q, v, tau - self._damping * v, J, drift
        )
        return PlantAcceleration(self._data.ddq.copy(), lam, NO_CONTACT)

    def describe(self) -> dict[str, Any]:
        return {"name": "ideal", "baumgarte": list(self._baumgarte)}
