"""Computed torque with the controller's model: the other baseline of the paper (§6)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.controllers.controller import Command, Controller, config_dict, diagonal_gain
from finemotion.controllers.design import _period_of, check_held_loop, design_poles, loop_delay
from finemotion.errors import ConfigError
from finemotion.frontend import FrontEnd
from finemotion.robot import Robot
from finemotion.spec import ArmSpec
from finemotion.trajectory.joint import JointTrajectory

__all__ = ["ComputedTorqueConfig", "ComputedTorqueController", "gains_from_poles"]

_EMPTY = np.zeros(0)


def gains_from_poles(poles: Sequence[float]) -> tuple[float, float]:
    """``(Kp, Kv)`` placing the error dynamics ``e'' + Kv e' + Kp e = 0`` at two real poles.

    ``(s - p1)(s - p2) = s^2 - (p1 + p2) s + p1 p2``: poles (-240, -250) give
    ``Kp = 60000``, ``Kv = 490`` (the paper's choice).

    Raises:
        ConfigError: not two poles, or a pole that is not negative.
    """
    values = [float(check.real(p, "poles")) for p in poles]
    if len(values) != 2 or not all(p < 0.0 and np.isfinite(p) for p in values):
        raise ConfigError(
            f"poles must be two negative real numbers, got {list(poles)}", name="poles", value=poles
        )
    p1, p2 = values
    return p1 * p2, -(p1 + p2)


@dataclass(frozen=True, kw_only=True)
class ComputedTorqueConfig:
    """Gains of [`ComputedTorqueController`][finemotion.ComputedTorqueController] (diagonals). Kp:
    (nv,) > 0; Kv: (nv,) > 0."""

    Kp: FloatArray
    Kv: FloatArray

    def __post_init__(self) -> None:
        diagonal_gain(self.Kp, self.Kp.size, "Kp")
        diagonal_gain(self.Kv, self.Kv.size, "Kv")


class ComputedTorqueController(Controller):
    """``tau = M_hat (a_d - Kv e' - Kp e) + C_hat v + g_hat + B0_hat v`` (one RNEA of the model).

    Theory: [the baselines][the-baselines].

    ``e = q - q_d``; the model is the controller's belief, fixed. Knows nothing of the
    surface. Give ``Kp`` and ``Kv``, or ``poles``.

    Args:
        model: the controller's belief about the arm.
        trajectory: the desired joint trajectory.
        Kp: scalar or (nv,), > 0 [1/s^2].
        Kv: scalar or (nv,), > 0 [1/s].
        poles: two negative poles of the error dynamics instead of ``Kp``, ``Kv``.
        control_period: the sampling period the gains are for [s]; ``None``: continuous.
        spec: the real arm's figures ([`ArmSpec`][finemotion.ArmSpec]): the gains are
            designed for it, the control period is its own, and the law runs behind the
            front end it needs ([`FrontEnd`][finemotion.FrontEnd]); ``None``: the ideal arm.
        front_end: the front end's options (``None``: as the spec needs); needs ``spec``.

    With none of ``Kp``, ``Kv``, ``poles`` the poles are designed for the period:
    ``-0.24 / T`` and ``-0.25 / T`` (the paper's -240 and -250 at 1 kHz; 1 ms when
    continuous).
    """

    def __init__(
        self,
        model: Robot,
        trajectory: JointTrajectory,
        *,
        control_period: float | None = None,
        Kp: ArrayLike | None = None,
        Kv: ArrayLike | None = None,
        poles: Sequence[float] | None = None,
        spec: ArmSpec | None = None,
        front_end: FrontEnd | None = None,
    ) -> None:
        control_period = _period_of(spec, control_period)
        super().__init__(model, trajectory, control_period)
        self.designed: tuple[str, ...] = ()
        if poles is not None:
            if Kp is not None or Kv is not None:
                raise ConfigError("give either Kp and Kv, or poles, not both", name="poles")
            Kp, Kv = gains_from_poles(poles)
        elif Kp is None and Kv is None:
            poles = design_poles(
                control_period, None if spec is None else loop_delay(spec, spec.control_period)
            )
            Kp, Kv = gains_from_poles(poles)
            self.designed = ("poles",)
        if Kp is None or Kv is None:
            raise ConfigError("give Kp and Kv together, or poles, or neither", name="Kp")
        nv = model.nv
        self.config = ComputedTorqueConfig(
            Kp=diagonal_gain(Kp, nv, "Kp"), Kv=diagonal_gain(Kv, nv, "Kv")
        )
        self._poles = None if poles is None else [float(p) for p in poles]
        self._damping = np.array(self._pin_model.damping)
        # The error dynamics e'' + Kv e' + Kp e = 0: its faster pole.
        roots = np.roots([1.0, float(self.config.Kv.max()), float(self.config.Kp.max())])
        self._rates = {"poles": float(np.abs(roots).max())}
        if not self.designed:
            check_held_loop("Kv", Kv, self._rates["poles"], control_period)
        self._attach_front_end(spec, front_end, None)

    def loop_rates(self) -> dict[str, float]:
        return dict(self._rates)

    def compiled(self) -> Any:
        if STEP is None:
            return None
        out = STEP.ComputedTorqueController()
        out.Kp = self.config.Kp
        out.Kv = self.config.Kv
        out.damping = self._damping
        return out

    def describe(self) -> dict[str, Any]:
        return config_dict(
            "computed_torque",
            self.config,
            poles=self._poles,
            control_period=self.control_period,
            designed=list(self.designed),
            **self.front_end_description(),
        )

    def law_init(self) -> FloatArray:
        return np.zeros(0)

    def law(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray
    ) -> tuple[Command, FloatArray]:
        c = self.config
        q_d, v_d, a_d = self._desired(t)
        e = self._error(q, q_d)
        e_dot = v - v_d
        a = a_d - c.Kv * e_dot - c.Kp * e
        tau = pin.rnea(self._pin_model, self._pin_data, q, v, a) + self._damping * v
        command = Command(
            tau=tau,
            lambda_hat=_EMPTY,
            u_cs=_EMPTY,
            S=e_dot + (c.Kp / c.Kv) * e,
            tracking_error=e,
            condition_number=float("nan"),
        )
        return command, z
