"""Baumgarte's stabilization: a PD law on the constraint (paper eqs. 27–28)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["BaumgarteStabilizer"]


@immutable
@dataclass(frozen=True)
class BaumgarteStabilizer(Stabilizer):
    """``u_cs = -(a + b) phi_dot - a b phi``, so ``phi_dd + (a+b) phi_dot + a b phi = 0`` (eq. 28).

    Theory: [the constraint stabilizers][the-constraint-stabilizers].

    Args:
        a: one closed-loop pole is ``-a``, > 0 [1/s].
        b: the other is ``-b``, > 0 [1/s].
    """

    kind = "baumgarte"
    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {
        "a": ("positive", 10.0),
        "b": ("positive", 50.0),
    }

    a: float
    b: float
    _kd: float = field(init=False, repr=False, compare=False)
    _kp: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", check.positive(self.a, "a"))
        object.__setattr__(self, "b", check.positive(self.b, "b"))
        object.__setattr__(self, "_kd", self.a + self.b)
        object.__setattr__(self, "_kp", self.a * self.b)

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
        return {"name": self.kind, "a": self.a, "b": self.b}

    def compiled(self) -> Any:
        return None if STEP is None else STEP.BaumgarteStabilizer(self.a, self.b)
