"""A PID law on the constraint, for comparison (paper §5: "PID-type")."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["PIDStabilizer"]


@immutable
@dataclass(frozen=True)
class PIDStabilizer(Stabilizer):
    """``u_cs = -kp phi - ki integral(phi) - kd phi_dot``; the integral is the state.

    Args:
        kp: [1/s^2], > 0. ki: [1/s^3], >= 0. kd: [1/s], >= 0.
    """

    kind = "pid"
    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {
        "kp": ("positive", 100.0),
        "ki": ("non_negative", 0.0),
        "kd": ("non_negative", 20.0),
    }
    state_size = 1

    kp: float
    ki: float
    kd: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", check.positive(self.kp, "kp"))
        object.__setattr__(self, "ki", check.positive(self.ki, "ki", allow_zero=True))
        object.__setattr__(self, "kd", check.positive(self.kd, "kd", allow_zero=True))

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        return -self.kp * phi - self.ki * state - self.kd * phi_dot, phi

    def rate(self) -> float:
        """``max(kd, sqrt(kp))`` [1/s]: the faster of its damping and stiffness rates."""
        return max(self.kd, self.kp**0.5)

    def describe(self) -> dict[str, Any]:
        return {"name": self.kind, "kp": self.kp, "ki": self.ki, "kd": self.kd}

    def compiled(self) -> Any:
        return None if STEP is None else STEP.PIDStabilizer(self.kp, self.ki, self.kd)
