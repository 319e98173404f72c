"""Robust constraint stabilization by sliding modes (paper §5, eq. 29)."""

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

__all__ = ["SlidingModeStabilizer"]


@immutable
@dataclass(frozen=True)
class SlidingModeStabilizer(Stabilizer):
    """``S_cs = phi_dot + nu phi``, ``u_cs = -a phi_dot - b sat(S_cs / boundary_layer)``.

    Theory: [the constraint stabilizers][the-constraint-stabilizers].

    The paper's ``sgn`` is replaced by a saturation inside a boundary layer,
    which removes the chattering of the discontinuous law in continuous time.

    Args:
        a: damping on ``phi_dot``, >= 0 [1/s].
        b: switching gain, > 0 [m/s^2].
        nu: slope of the sliding surface, > 0 [1/s].
        boundary_layer: width of the saturation, > 0 [m/s].
    """

    kind = "sliding_mode"
    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {
        "a": ("non_negative", 10.0),
        "b": ("positive", 50.0),
        "nu": ("positive", 10.0),
        "boundary_layer": ("positive", 0.01),
    }

    a: float
    b: float
    nu: float
    boundary_layer: float
    _inverse_layer: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", check.positive(self.a, "a", allow_zero=True))
        object.__setattr__(self, "b", check.positive(self.b, "b"))
        object.__setattr__(self, "nu", check.positive(self.nu, "nu"))
        layer = check.positive(self.boundary_layer, "boundary_layer")
        object.__setattr__(self, "boundary_layer", layer)
        object.__setattr__(self, "_inverse_layer", 1.0 / layer)

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        if phi.size == 1:
            # One constraint: scalar arithmetic is several times cheaper than array calls.
            p, d = float(phi[0]), float(phi_dot[0])
            s1 = (d + self.nu * p) * self._inverse_layer
            saturated = -1.0 if s1 < -1.0 else (1.0 if s1 > 1.0 else s1)
            return np.array([-self.a * d - self.b * saturated]), state
        s = (phi_dot + self.nu * phi) * self._inverse_layer
        # sat(s) by two ufuncs (np.clip's dispatch costs more than the arithmetic).
        return -self.a * phi_dot - self.b * np.minimum(np.maximum(s, -1.0), 1.0), state

    def rate(self) -> float:
        """Inside the boundary layer the law is linear: ``a + b / boundary_layer`` on
        ``phi_dot`` [1/s]."""
        return self.a + self.b / self.boundary_layer

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.kind,
            "a": self.a,
            "b": self.b,
            "nu": self.nu,
            "boundary_layer": self.boundary_layer,
        }

    def compiled(self) -> Any:
        if STEP is None:
            return None
        return STEP.SlidingModeStabilizer(self.a, self.b, self.nu, self.boundary_layer)
