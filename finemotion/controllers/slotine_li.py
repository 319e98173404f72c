"""Slotine and Li's adaptive controller: the free-motion baseline of the paper (§6)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.controllers._consistent import ConsistentProjection
from finemotion.controllers._robust import Robustness, robust_value
from finemotion.controllers.controller import (
    Command,
    Controller,
    compiled_adaptation,
    config_dict,
    diagonal_gain,
)
from finemotion.controllers.design import (
    GainDesign,
    _period_of,
    check_held_loop,
    design_period,
    fill_in,
)
from finemotion.dynamics import slotine_li_regressor
from finemotion.frontend import FrontEnd
from finemotion.robot import Robot
from finemotion.spec import ArmSpec
from finemotion.trajectory.joint import JointTrajectory

__all__ = ["SlotineLiConfig", "SlotineLiController"]

_EMPTY = np.zeros(0)


@dataclass(frozen=True, kw_only=True)
class SlotineLiConfig:
    """Gains of [`SlotineLiController`][finemotion.SlotineLiController] (diagonals).

    Attributes:
        Kd: (nv,) > 0. Gamma: (p,) >= 0. Lambda: (nv,) > 0 [1/s].
    """

    Kd: FloatArray
    Gamma: FloatArray
    Lambda: FloatArray

    def __post_init__(self) -> None:
        diagonal_gain(self.Kd, self.Kd.size, "Kd")
        diagonal_gain(self.Gamma, self.Gamma.size, "Gamma", allow_zero=True)
        diagonal_gain(self.Lambda, self.Lambda.size, "Lambda")


class SlotineLiController(Controller):
    """Slotine–Li: ``v_r = v_d - Lambda e``, ``tau = Y_r theta_hat - Kd s``.

    Theory: [the baselines][the-baselines].

    The adaptation is ``d/dt theta_hat = -Gamma Y_r^T s``, with ``e = q - q_d`` and
    ``s = v - v_r``. It tracks the same joint trajectory as the fine-motion controller
    and knows nothing of the surface. The state is ``theta_hat``.

    Args:
        model: the controller's belief; its parameters are ``theta_hat(0)``.
        trajectory: the desired joint trajectory.
        control_period: the sampling period the gains are for [s]; ``None``: continuous.
        Kd: scalar or (nv,), > 0. Gamma: scalar or (p,), >= 0. Lambda: scalar or (nv,), > 0.
        physically_consistent: use the estimate projected onto the physically consistent
            set, the state pulled back onto it within ``consistency_period`` [s] (default
            the control period, 1 ms when continuous). On by default.
        dead_zone: the adaptation's dead zone on ``s`` [rad/s], as for
            [`FineMotionController`][finemotion.FineMotionController] (0: off).
        leakage: its ``sigma``- or ``e``-modification gain (0: off).
        leakage_kind: ``'sigma'`` or ``'e'``.
        spec: the real arm's figures ([`ArmSpec`][finemotion.ArmSpec]): the gains are
            designed for it, the control period is its own, and the law runs behind the
            front end it needs ([`FrontEnd`][finemotion.FrontEnd]); ``None``: the ideal arm.
        front_end: the front end's options (``None``: as the spec needs); needs ``spec``.

    Gains left out are designed by [`design_gains`][finemotion.design_gains] (`design`,
    `designed`); explicit ``Kd`` or ``Lambda`` that make the held loop unstable at
    ``control_period`` raise an [`UnstableGainWarning`][finemotion.UnstableGainWarning].
    """

    def __init__(
        self,
        model: Robot,
        trajectory: JointTrajectory,
        *,
        control_period: float | None = None,
        Kd: ArrayLike | None = None,
        Gamma: ArrayLike | None = None,
        Lambda: ArrayLike | None = None,
        physically_consistent: bool = True,
        consistency_period: float | None = None,
        dead_zone: float = 0.0,
        leakage: float = 0.0,
        leakage_kind: str = "sigma",
        spec: ArmSpec | None = None,
        front_end: FrontEnd | None = None,
    ) -> None:
        control_period = _period_of(spec, control_period)
        super().__init__(model, trajectory, control_period)
        robust = Robustness(dead_zone, leakage, leakage_kind)
        self._robust = robust if robust.active else None
        nv, p = model.nv, model.num_parameters
        given = {"Kd": Kd, "Gamma": Gamma, "Lambda": Lambda}
        self.design: GainDesign | None
        self.designed: tuple[str, ...]
        gains, self.design, self.designed = fill_in(model, trajectory, control_period, given, spec)
        Kd, Gamma, Lambda = gains.values()
        self.config = SlotineLiConfig(
            Kd=diagonal_gain(Kd, nv, "Kd"),
            Gamma=diagonal_gain(Gamma, p, "Gamma", allow_zero=True),
            Lambda=diagonal_gain(Lambda, nv, "Lambda"),
        )
        self._theta0 = model.parameters
        self._p = p
        self._rates = {
            "Kd": self._damping_rate(self.config.Kd),
            "Lambda": float(self.config.Lambda.max()),
        }
        for name in ("Kd", "Lambda"):
            if name not in self.designed:
                check_held_loop(name, given[name], self._rates[name], control_period)
        period = design_period(control_period) if consistency_period is None else consistency_period
        self._consistent = (
            ConsistentProjection((p - nv) // 10, nv, check.positive(period, "consistency_period"))
            if physically_consistent
            else None
        )
        self._attach_front_end(
            spec, front_end, None if self.design is None else self.design.observer_bandwidth
        )

    def loop_rates(self) -> dict[str, float]:
        return dict(self._rates)

    @property
    def num_parameters(self) -> int:
        return self._p

    def compiled(self) -> Any:
        if STEP is None:
            return None
        c = self.config
        out = STEP.SlotineLiController()
        out.adaptation = compiled_adaptation(
            c.Kd, c.Gamma, self._theta0, self._consistent, self._robust
        )
        out.Lambda = c.Lambda
        return out

    def describe(self) -> dict[str, Any]:
        return config_dict(
            "slotine_li",
            self.config,
            physically_consistent=self._consistent is not None,
            control_period=self.control_period,
            designed=list(self.designed),
            dead_zone=robust_value(self._robust, "dead_zone"),
            leakage=robust_value(self._robust, "leakage"),
            leakage_kind=self._robust.leakage_kind if self._robust else "sigma",
            **self.front_end_description(),
        )

    def law_init(self) -> FloatArray:
        return self._theta0.copy()

    def theta_hat(self, z: FloatArray) -> FloatArray:
        theta = z[..., : self._p]  # a front end's state follows
        return theta if self._consistent is None else self._consistent.project(theta)

    def law(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray
    ) -> tuple[Command, FloatArray]:
        c = self.config
        q_d, v_d, a_d = self._desired(t)
        e = self._error(q, q_d)
        v_r = v_d - c.Lambda * e
        a_r = a_d - c.Lambda * (v - v_d)
        s = v - v_r
        Y = slotine_li_regressor(self._pin_model, self._pin_data, q, v, v_r, a_r)
        theta = z if self._consistent is None else self._consistent.project(z)
        command = Command(
            tau=Y @ theta - c.Kd * s,
            lambda_hat=_EMPTY,
            u_cs=_EMPTY,
            S=s,
            tracking_error=e,
            condition_number=float("nan"),
        )
        if self._robust is None:
            rate = -c.Gamma * (Y.T @ s)
        else:
            rate = -c.Gamma * (Y.T @ self._robust.signal(s))
            rate = rate + (c.Gamma > 0.0) * self._robust.leak(s, z, self._theta0)
        if self._consistent is not None:
            rate = rate + self._consistent.pull(z, theta)
        return command, rate
