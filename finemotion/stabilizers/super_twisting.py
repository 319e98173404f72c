"""The super-twisting stabilizer: second-order sliding mode on the constraint (beyond the
paper)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["DESIGN_PERIOD", "PERTURBATION_RATE", "SuperTwistingStabilizer"]

PERTURBATION_RATE = 500.0
"""The designed gains' bound ``L`` on how fast the perturbation of ``sigma`` changes
[m/s^3]: the sampled sliding mode's disturbance bound (50 m/s^2) changing at its designed
slope (10 1/s)."""

DESIGN_PERIOD = 1e-3
"""The period the gains are designed for under continuous control [s]."""


@immutable
@dataclass(frozen=True)
class SuperTwistingStabilizer(Stabilizer):
    """Super-twisting on ``sigma = phi_dot + nu phi``: a continuous law that needs no layer.

    Theory: [the super-twisting stabilizer][the-super-twisting-stabilizer].

    The paper's law (eq. 29) switches ``u`` on the sign of ``sigma``, and chatters; its
    boundary layer stops the chattering but leaves ``phi`` an offset as large as the
    model error over the layer's gain. Super-twisting (Levant's second-order sliding mode)
    switches the *derivative* of an integral term instead::

        sigma = phi_dot + nu phi
        u     = -k1 |sigma|^(1/2) sign(sigma) + w
        w_dot = -k2 sign(sigma)

    so ``u`` is continuous, and ``w`` converges to minus the perturbation: with the true
    ``phi_dd = u + d``, ``sigma`` and ``sigma_dot`` reach zero in finite time whenever
    ``|d/dt (d + nu phi_dot)| <= L`` and ``k1 = 1.5 sqrt(L)``, ``k2 = 1.1 L`` (Moreno and
    Osorio's gains). The state is ``w``, per component. Under sampled control the
    simulation's one Euler step per period makes ``w`` the discrete integral
    ``w[k+1] = w[k] - T k2 sign(sigma[k])``, the super-twisting algorithm as a digital
    controller runs it.

    Args:
        k1: the gain on ``|sigma|^(1/2)``, > 0 [m^(1/2) / s^(3/2)].
        k2: the integral term's switching rate, > 0 [m/s^3].
        nu: slope of the sliding surface, > 0 [1/s].
    """

    kind = "super_twisting"
    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {
        "k1": ("non_negative", 0.0),
        "k2": ("non_negative", 0.0),
        "nu": ("positive", 10.0),
    }
    """A gain ``k1`` or ``k2`` of 0 (the default) is designed from the control period
    ([`design`][finemotion.SuperTwistingStabilizer.design])."""
    state_size = 1

    k1: float
    k2: float
    nu: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "k1", check.positive(self.k1, "k1"))
        object.__setattr__(self, "k2", check.positive(self.k2, "k2"))
        object.__setattr__(self, "nu", check.positive(self.nu, "nu"))

    @classmethod
    def design(
        cls, control_period: float | None, *, perturbation_rate: float = PERTURBATION_RATE
    ) -> SuperTwistingStabilizer:
        """The designed gains at the control period (`DESIGN_PERIOD` when continuous).

        ``nu = min(10, 0.1 / T)`` [1/s], the slope of the designed sampled sliding mode, and
        Moreno and Osorio's ``k1 = 1.5 sqrt(L)``, ``k2 = 1.1 L`` for the perturbation rate
        ``L``, capped so that ``k1 T <= 0.1``: a held step of the square-root term overshoots
        ``sigma = 0`` only inside ``|sigma| < (k1 T / 2)^2``, so the discrete loop's band on
        ``sigma`` stays below ``2.5e-3`` m/s (``phi`` below ``2.5e-3 / nu`` m) at any period.

        Args:
            control_period: the control period ``T`` [s], or ``None`` for continuous control.
            perturbation_rate: the bound ``L`` on the perturbation's rate [m/s^3], > 0.
        """
        T = DESIGN_PERIOD if control_period is None else check.positive(control_period, "T")
        L = check.positive(perturbation_rate, "perturbation_rate")
        L = min(L, (0.1 / (1.5 * T)) ** 2)
        return cls(1.5 * math.sqrt(L), 1.1 * L, min(10.0, 0.1 / T))

    @classmethod
    def from_study(cls, values: Mapping[str, Any], period: float | None) -> Stabilizer:
        designed = cls.design(period)
        return cls(values["k1"] or designed.k1, values["k2"] or designed.k2, values["nu"])

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        sigma = phi_dot + self.nu * phi
        sign = np.sign(sigma)
        u = -self.k1 * np.sqrt(np.abs(sigma)) * sign + state
        return u, -self.k2 * sign

    def rate(self) -> float:
        """The sliding surface's slope ``nu`` [1/s] (the square root has no linear rate)."""
        return self.nu

    def describe(self) -> dict[str, Any]:
        return {"name": self.kind, "k1": self.k1, "k2": self.k2, "nu": self.nu}

    def compiled(self) -> Any:
        if STEP is None:
            return None
        return STEP.SuperTwistingStabilizer(self.k1, self.k2, self.nu)
