"""No stabilization: the controller's model obeys ``phi_dd = 0``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["NoStabilizer"]


@immutable
@dataclass(frozen=True)
class NoStabilizer(Stabilizer):
    """``u_cs = 0``: nothing pulls ``phi`` back; a model error makes it drift."""

    kind = "none"

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        return 0.0 * phi, state

    def describe(self) -> dict[str, Any]:
        return {"name": self.kind}

    def compiled(self) -> Any:
        return None if STEP is None else STEP.NoStabilizer()
