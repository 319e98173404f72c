"""The controller's own side of sensing and actuation: what it does about a real arm.

Theory: [the front end][the-front-end].

A controller built with an [`ArmSpec`][finemotion.ArmSpec] wraps its law in a front end.
At each control instant ``k`` it receives what the arm reports, ``(q_m, v_m)``, ``d``
periods old, and sends a torque the arm will not clip:

1. **Velocity estimate** (``observer``): an extended-state observer on the encoder, driven
   by the controller's model. Its state is the position, the velocity and an unknown
   acceleration ``delta`` per joint (what the model gets wrong: a payload, friction); over
   each period it predicts with the model's acceleration under the torque it sent, plus
   ``delta``, and corrects with the reading::

       a = M_hat^-1 (tau_bar - n_hat) + delta_hat
       x^- = A x_hat + (T^2/2, T, 0) a,        A = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]]
       x_hat = x^- + L (y - q^-)

   with ``L`` placing the error's three poles at ``exp(-2 pi f_o T)``. Unlike a low-pass
   filter it has no lag on the motion its model predicts, and unlike a plain observer no
   bias from a constant model error. Off, the law uses ``v_m``.
2. **Prediction across the delay and the lag** (``predict``): from the estimate at the
   reading's time, ``d`` model steps forward under the torques sent since, each the
   average over its period of the command through the actuators' first-order lag
   ``tau_a`` (the controller knows what it sent, and the lag)::

       tau_bar[j] = u[j] + (x[j] - u[j]) (tau_a / T) (1 - exp(-T / tau_a))
       x[j + 1]   = u[j] + (x[j] - u[j]) exp(-T / tau_a)

   With the observer, **disturbance rejection** (``disturbance_rejection``) adds
   ``-M_hat(q) delta_hat`` to the law's torque: the arm then moves as the law's model says.
3. **Command shaping** (``shape``): the command is kept within ``margin`` times the torque
   limits and ``margin`` times the rate limit from the last command (before the first, from
   the model's gravity torque), so that the arm's own saturation and rate limiter act only
   on its torque noise; the law's ``kept_directions`` (the fine-motion law's constraint
   acceleration) are kept first (`shape_command`).
4. **Friction compensation** (``friction_compensation``): ``+ F_c tanh(v_hat / v_f) +
   F_v v_hat`` from the spec's identified friction.
5. **Anti-windup**: while shaping changes the command, the adaptation stops (its rate is
   zero), so that the estimate does not integrate an error the arm was never asked to
   remove.

The front end's state follows the law's in ``z``: the observer's ``(q_hat, v_hat,
delta_hat)`` at the last reading, a started flag, the lag's state, and the last ``d + 1``
commands and period-averaged torques. Its rate is ``(new - old) / T``, so the one Euler
step per period stores the new values; a run must be sampled at the spec's period.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError

if TYPE_CHECKING:
    from finemotion.robot import Robot
    from finemotion.spec import ArmSpec

__all__ = ["FrontEnd", "FrontEndLaw", "observer_gains", "observer_noise", "shape_command"]


def observer_gains(period: float, bandwidth: float) -> FloatArray:
    """The extended-state observer's correction ``L = (l_q, l_v, l_delta)``: the error's
    three poles at ``p = exp(-2 pi f_o T)`` (Ackermann's formula on ``(A, C A)``)."""
    T = check.positive(period, "period")
    p = math.exp(-2.0 * math.pi * check.positive(bandwidth, "bandwidth") * T)
    A = _transition(T)
    CA = A[0]
    observability = np.vstack([CA, CA @ A, CA @ A @ A])
    shifted = A - p * np.eye(3)
    return shifted @ shifted @ shifted @ np.linalg.solve(observability, np.array([0.0, 0.0, 1.0]))


def observer_noise(period: float, bandwidth: float) -> float:
    """The observer's velocity noise per unit of position noise, ``sigma_v / sigma_q``
    [1/s]: the steady covariance of ``e' = (I - L C) A e - L w`` (doubling iteration)."""
    L = observer_gains(period, bandwidth)
    F = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ _transition(period)
    P, power = np.outer(L, L), F
    for _ in range(60):  # P_2n = P_n + F^n P_n F^n^T: 2^60 steps
        P = P + power @ P @ power.T
        power = power @ power
    return math.sqrt(float(P[1, 1]))


def shape_command(
    tau: FloatArray, low: FloatArray, high: FloatArray, kept: FloatArray | None = None
) -> FloatArray:
    """The command in the box ``low <= tau_s <= high`` closest to ``tau`` that keeps
    ``A tau_s = A tau`` for one row ``A = kept`` (``None``: the box's clip).

    The fine-motion law keeps ``J_phi M_hat^-1``: the constraint's acceleration comes first,
    and what the box takes away comes out of the tracking. The closest point is
    ``clip(tau + mu A^T)`` with the scalar ``mu`` where ``A clip(tau + mu A^T) = A tau``
    (a non-decreasing function of ``mu``: bisection to rounding); where no ``mu`` reaches it,
    the box's nearest ``mu``.
    """
    clipped = np.minimum(np.maximum(tau, low), high)
    if kept is None or kept.shape[0] != 1:
        return clipped
    a = kept[0]
    target = float(a @ tau)
    if not np.any(a != 0.0):
        return clipped
    # Beyond mu = +-reach every bounded coordinate that A moves sits on its bound.
    bound = np.maximum(
        np.abs(np.where(np.isfinite(low), low, 0.0)), np.abs(np.where(np.isfinite(high), high, 0.0))
    )
    moved = np.abs(a) > 0.0
    reach = float(np.max((np.abs(tau) + bound)[moved] / np.abs(a[moved])))
    lo, hi = -reach, reach
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if float(a @ np.minimum(np.maximum(tau + mid * a, low), high)) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-15 * max(1.0, abs(mid)):
            break
    return np.minimum(np.maximum(tau + 0.5 * (lo + hi) * a, low), high)


def _transition(T: float) -> FloatArray:
    return np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])


@immutable
@dataclass(frozen=True, kw_only=True)
class FrontEnd:
    """Which remedies the front end runs; ``None`` leaves each to the spec (see the module).

    Attributes:
        observer: replace the reported velocity with the observer's (``None``: when the arm
            reports a difference or a filtered velocity, or the spec states limits).
        observer_bandwidth: ``f_o`` [Hz] (``None``: designed, ``design_gains``).
        predict: predict across the delay and the lag (``None``: when the spec has either).
        shape: shape the command to the limits (``None``: when the spec states limits).
        friction_compensation: compensate the spec's friction (``None``: when it states any).
        disturbance_rejection: subtract ``M_hat delta_hat``, the torque of the acceleration the
            model does not explain (``None``: with the observer, which estimates it).
        anti_windup: stop the adaptation while the command is shaped.
        margin: the share of the limits the shaped command may use, in (0, 1].
        friction_velocity: ``v_f``, the compensation's smoothing velocity [rad/s].
    """

    observer: bool | None = None
    observer_bandwidth: float | None = None
    predict: bool | None = None
    shape: bool | None = None
    friction_compensation: bool | None = None
    disturbance_rejection: bool | None = None
    anti_windup: bool = True
    margin: float = 0.9
    friction_velocity: float = 0.05

    def __post_init__(self) -> None:
        if self.observer_bandwidth is not None:
            check.positive(self.observer_bandwidth, "observer_bandwidth")
        margin = check.positive(self.margin, "margin")
        if margin > 1.0:
            raise ConfigError(
                f"margin must be in (0, 1], got {margin}", name="margin", value=margin
            )
        check.positive(self.friction_velocity, "friction_velocity")

    def resolve(
        self,
        spec: ArmSpec,
        model: Robot,
        bandwidth: float,
        kept: Callable[[FloatArray], FloatArray | None] | None = None,
    ) -> FrontEndLaw:
        """The front end this spec needs on ``model``, with ``bandwidth`` [Hz] the designed
        observer bandwidth (used unless `observer_bandwidth` is given); ``kept(q)`` gives
        the rows ``A`` whose ``A tau`` the shaping keeps (`shape_command`)."""
        nv = model.nv
        levels = spec.joint_levels(nv, model.torque_limits)
        limits, rate = levels["torque_limits"], levels["torque_rate_limit"]
        coulomb = levels["coulomb_friction"]
        viscous = levels["viscous_friction"]
        has_friction = bool(np.any(coulomb > 0.0) or np.any(viscous > 0.0))  # type: ignore[operator]
        reported = spec.velocity
        choices: dict[str, tuple[Any, str]] = {}

        def choose(name: str, given: Any, default: Any, why: str) -> Any:
            value = default if given is None else given
            choices[name] = (value, why if given is None else "set")
            return value

        limited = limits is not None or rate is not None
        observe = choose(
            "observer",
            self.observer,
            reported != "exact" or limited,
            f"the arm reports a {reported} velocity"
            if reported != "exact"
            else "the arm's limits: what the model gets wrong is rejected up front, not left "
            "to a feedback the limits slow down"
            if limited
            else "the arm reports its exact velocity",
        )
        f_o = choose(
            "observer_bandwidth",
            self.observer_bandwidth,
            bandwidth,
            "designed from the period, the encoders and the rate limit (design_gains)",
        )
        lags = spec.delay_periods > 0 or spec.actuator_lag > 0.0
        predict = choose(
            "predict",
            self.predict,
            lags,
            f"the state is {spec.delay_periods} period(s) late and the actuators lag "
            f"{spec.actuator_lag:g} s",
        )
        shape = choose(
            "shape",
            self.shape,
            limits is not None or rate is not None,
            "the spec states torque or torque-rate limits"
            if limits is not None or rate is not None
            else "the spec states no limits",
        )
        friction = choose(
            "friction_compensation",
            self.friction_compensation,
            has_friction,
            "the spec states an identified friction" if has_friction else "no friction stated",
        )
        reject = choose(
            "disturbance_rejection",
            self.disturbance_rejection,
            bool(observe),
            "the observer estimates the acceleration the model does not explain"
            if observe
            else "no observer, no estimate of it",
        )
        if reject and not observe:
            raise ConfigError(
                "disturbance_rejection needs the observer (observer=True): it rejects the "
                "observer's estimate",
                name="disturbance_rejection",
                value=reject,
            )
        choices["anti_windup"] = (self.anti_windup, "set" if not self.anti_windup else "default")
        return FrontEndLaw(
            model=model,
            period=spec.control_period,
            delay_periods=spec.delay_periods,
            actuator_lag=spec.actuator_lag,
            observe=bool(observe),
            bandwidth=float(f_o),
            predict=bool(predict),
            limits=None if not shape or limits is None else self.margin * limits,
            rate_step=None
            if not shape or rate is None
            else self.margin * rate * spec.control_period,
            coulomb=coulomb if friction else None,
            viscous=viscous if friction else None,
            friction_velocity=self.friction_velocity,
            anti_windup=self.anti_windup,
            choices=choices,
            kept=kept,
            reject=bool(reject),
        )


class FrontEndLaw:
    """A resolved front end on one model (see the module): its state and its step."""

    def __init__(
        self,
        *,
        model: Robot,
        period: float,
        delay_periods: int,
        actuator_lag: float,
        observe: bool,
        bandwidth: float,
        predict: bool,
        limits: FloatArray | None,
        rate_step: FloatArray | None,
        coulomb: FloatArray | None,
        viscous: FloatArray | None,
        friction_velocity: float,
        anti_windup: bool,
        choices: dict[str, tuple[Any, str]],
        kept: Callable[[FloatArray], FloatArray | None] | None = None,
        reject: bool = False,
    ) -> None:
        self.model = model
        self.kept = kept
        self.reject = reject
        self.period = period
        self.delay_periods = delay_periods
        self.actuator_lag = actuator_lag
        self.observe = observe
        self.bandwidth = bandwidth
        self.predict = predict
        self.limits = limits
        self.rate_step = rate_step
        self.coulomb = coulomb
        self.viscous = viscous
        self.friction_velocity = friction_velocity
        self.anti_windup = anti_windup
        self.choices = choices
        self.gains = observer_gains(period, bandwidth)
        T, lag = period, actuator_lag
        self._decay = 0.0 if lag <= 0.0 else math.exp(-T / lag)
        self._average = 0.0 if lag <= 0.0 else (lag / T) * (1.0 - self._decay)
        nv, d = model.nv, delay_periods
        self._nv = nv
        self._history = (d + 1) * nv
        self.state_size = 4 * nv + 1 + 2 * self._history
        self._angles = model.nq != model.nv
        # The model's own pin model (the controller writes its estimate there), own data.
        self._pin_model = model.model
        self._data = self._pin_model.createData()
        self._damping = np.array(self._pin_model.damping)
        self._period_damping = np.diag(period * self._damping)
        self._zero = np.zeros(nv)

    def _gravity(self, q: FloatArray) -> FloatArray:
        """The model's gravity torque at ``q`` [N m]."""
        return np.array(pin.computeGeneralizedGravity(self._pin_model, self._data, q))

    def _bounds(self, last: FloatArray | None) -> tuple[FloatArray, FloatArray]:
        """The box the command must stay in: the shaped limits, and the shaped rate from the
        last command (``None``: only the limits)."""
        low = np.full(self._nv, -np.inf)
        high = np.full(self._nv, np.inf)
        if self.limits is not None:
            low, high = -self.limits, self.limits.copy()
        if self.rate_step is not None and last is not None:
            low = np.maximum(low, last - self.rate_step)
            high = np.minimum(high, last + self.rate_step)
        return low, np.maximum(high, low)

    def compiled(self) -> Any:
        """Its compiled form (``finemotion._step.FrontEnd``, the real-time step's), or
        ``None`` without the extension or on an arm with continuous joints."""
        from finemotion._extension import STEP

        if STEP is None or self._angles:
            return None
        out = STEP.FrontEnd()
        out.observe = self.observe
        out.predict = self.predict
        out.reject = self.reject
        out.anti_windup = self.anti_windup
        out.delay_periods = self.delay_periods
        out.period = self.period
        out.decay = self._decay
        out.average = self._average
        out.friction_velocity = self.friction_velocity
        out.gains = self.gains
        none = np.zeros(0)
        out.limits = none if self.limits is None else self.limits
        out.rate_step = none if self.rate_step is None else self.rate_step
        friction = self.coulomb is not None and self.viscous is not None
        out.coulomb = self.coulomb if friction else none
        out.viscous = self.viscous if friction else none
        return out

    def describe(self) -> dict[str, Any]:
        """What the front end chose, and why: name -> ``{"value", "why"}``."""
        return {name: {"value": value, "why": why} for name, (value, why) in self.choices.items()}

    def initial_state(self) -> FloatArray:
        """Not started: the first reading starts the observer."""
        return np.zeros(self.state_size)

    def _acceleration(self, angles: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """The model's acceleration under ``tau`` over one period, its damping taken
        implicitly: ``(M + T B) a = tau - h(q, v) - B v`` (a stiff damping, ``T B / M`` well
        above 2 on light wrists, would make the explicit step diverge)."""
        q = self.model.configuration_from_angles(angles) if self._angles else angles
        model, data = self._pin_model, self._data
        M = pin.crba(model, data, q)
        h = pin.rnea(model, data, q, v, self._zero)
        return np.linalg.solve(M + self._period_damping, tau - h - self._damping * v)

    def step(
        self,
        law: Callable[[float, FloatArray, FloatArray, FloatArray], tuple[Any, FloatArray]],
        t: float,
        q_m: FloatArray,
        v_m: FloatArray,
        z: FloatArray,
        law_size: int,
        parameters: int,
    ) -> tuple[Any, FloatArray]:
        """One control step through the front end: ``law`` on the estimate of the present
        state, its command shaped; ``z`` is the law's state (``law_size``) then the front
        end's; the first ``parameters`` entries adapt."""
        nv, T, history = self._nv, self.period, self._history
        f = z[law_size:]
        started = f[3 * nv] > 0.5
        lag_state = f[3 * nv + 1 : 4 * nv + 1]
        sent = f[4 * nv + 1 : 4 * nv + 1 + history].reshape(-1, nv)  # u[k-1-j], newest first
        applied = f[4 * nv + 1 + history :].reshape(-1, nv)  # their period averages
        angles = self.model.angles(q_m) if self._angles else q_m
        q_hat: FloatArray
        v_hat: FloatArray
        delta: FloatArray
        if not started:
            q_hat, v_hat, delta = (
                angles.copy(),
                np.zeros(nv) if self.observe else v_m.copy(),
                np.zeros(nv),
            )
        elif self.observe:
            q_hat, v_hat, delta = f[:nv], f[nv : 2 * nv], f[2 * nv : 3 * nv]
            a = self._acceleration(q_hat, v_hat, applied[-1]) + delta
            predicted_q = q_hat + T * v_hat + (0.5 * T * T) * a
            predicted_v = v_hat + T * a
            residual = angles - predicted_q
            l_q, l_v, l_d = self.gains
            q_hat = predicted_q + l_q * residual
            v_hat = predicted_v + l_v * residual
            delta = delta + l_d * residual
        else:
            q_hat, v_hat, delta = angles, v_m, np.zeros(nv)
        position, velocity = angles, v_hat
        if self.predict and started:
            for j in range(self.delay_periods - 1, -1, -1):
                a = self._acceleration(position, velocity, applied[j]) + delta
                position = position + T * velocity + (0.5 * T * T) * a
                velocity = velocity + T * a
        q_now = self.model.configuration_from_angles(position) if self._angles else position
        command, z_dot = law(t, q_now, velocity, z[:law_size])
        tau = command.tau
        if self.reject and started:
            tau = tau - pin.crba(self._pin_model, self._data, q_now) @ delta
        if self.coulomb is not None and self.viscous is not None:
            tau = tau + self.coulomb * np.tanh(velocity / self.friction_velocity)
            tau = tau + self.viscous * velocity
        shaped = tau
        if self.rate_step is not None or self.limits is not None:
            # Before the first command the arm holds its own weight: the rate limit starts
            # from the model's gravity torque there.
            low, high = self._bounds(sent[0] if started else self._gravity(q_m))
            if np.any(tau < low) or np.any(tau > high):
                kept = None if self.kept is None else self.kept(q_now)
                shaped = shape_command(tau, low, high, kept)
        if self.anti_windup and parameters and not np.array_equal(shaped, tau):
            z_dot = z_dot.copy()
            z_dot[:parameters] = 0.0
        start = lag_state if started else shaped
        average = shaped + (start - shaped) * self._average
        lag_next = shaped + (start - shaped) * self._decay
        if started:
            sent_next = np.concatenate((shaped, sent[:-1].reshape(-1)))
            applied_next = np.concatenate((average, applied[:-1].reshape(-1)))
        else:
            sent_next = np.tile(shaped, self.delay_periods + 1)
            applied_next = np.tile(average, self.delay_periods + 1)
        new = np.concatenate((q_hat, v_hat, delta, [1.0], lag_next, sent_next, applied_next))
        rate = (new - f) * (1.0 / T)
        out = command._replace(tau=shaped)  # what was sent
        return out, np.concatenate((z_dot, rate))
