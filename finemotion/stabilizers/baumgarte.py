"""Baumgarte's stabilization: a PD law on the constraint (paper eqs. 27–28)."""

from __future__ import annotations

from typing import Any

import numpy as np

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["BaumgarteStabilizer"]


class BaumgarteStabilizer(Stabilizer):
    """``u_cs = -(a + b) phi_dot - a b phi``, so ``phi_dd + (a+b) phi_dot + a b phi = 0`` (eq. 28).

    Theory: [the constraint stabilizers][the-constraint-stabilizers].

    Args:
        a: one closed-loop pole is ``-a``, > 0 [1/s].
        b: the other is ``-b``, > 0 [1/s].
    """

    def __init__(self, a: float, b: float) -> None:
        self.a = check.positive(a, "a")
        self.b = check.positive(b, "b")
        self._kd = self.a + self.b
        self._kp = self.a * self.b

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        if phi.size == 1:
            return np.array([-self._kd * float(phi_dot[0]) - self._kp * float(phi[0])]), state
        return -self._kd * phi_dot - self._kp * phi, state

    def rate(self) -> float:
        """The faster closed-loop pole's magnitude, ``max(a, b)`` [1/s]."""
        return max(self.a, self.b)

    def describe(self) -> dict[str, Any]:
        return {"name": "baumgarte", "a": self.a, "b": self.b}

    def __repr__(self) -> str:
        return f"BaumgarteStabilizer(a={self.a}, b={self.b})"
