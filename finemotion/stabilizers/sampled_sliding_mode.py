"""A sliding-mode constraint stabilizer designed for sampled control (beyond the paper)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import KW_ONLY, dataclass, field
from typing import Any, ClassVar

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.stabilizers.stabilizer import Stabilizer

__all__ = ["SampledSlidingModeStabilizer"]


@immutable
@dataclass(frozen=True)
class SampledSlidingModeStabilizer(Stabilizer):
    """Sliding mode for sampled control: a period-matched layer and a disturbance estimate.

    Theory: [the sampled-control stabilizer][the-sampled-control-stabilizer].

    Two changes to the paper's law (eq. 29) for a controller that runs every ``T``
    seconds behind a zero-order hold:

    1. **Boundary layer matched to the period.** Inside the layer the paper's law is a
       linear loop of bandwidth ``b / eps``; with ``b = 50``, ``eps = 0.01`` that is
       ``5000 1/s``, and held for ``T = 1 ms`` its discrete gain ``b T / eps = 5`` makes it
       chatter between the layer's edges. Here ``eps = b T / loop_gain`` so the discrete
       gain is ``loop_gain`` (0.5 by default), at any period.
    2. **One-step disturbance estimate.** The controller's model is wrong, so the true
       ``phi_dd`` is ``u_cs + d``. Under the hold,
       ``phi_dot[k] - phi_dot[k-1] = T (u[k-1] + d)``, so
       ``d_hat = (phi_dot[k] - phi_dot[k-1]) / T - u[k-1]`` (clipped to ``|d_hat| <= b``)
       and the law subtracts ``compensation * d_hat``. This removes the slowly varying
       model error that the softer layer would otherwise leave as a ``phi`` offset.

    3. **Delay compensation** (``delay_periods = d > 0``, beyond the paper). When the
       measurement arrives ``d`` periods late, the law sees ``phi[k-d]`` and
       ``phi_dot[k-d]``, and its discrete loop of gain ``loop_gain`` loses its margin (with
       ``d = 3`` a gain of 0.5 is unstable). The stabilizer knows the ``d`` commands it
       has sent since, so it predicts the present through the held double integrator
       ``phi_dd = u + d_hat`` (a Smith predictor), for ``j = d, ..., 1``::

           phi     <- phi + T phi_dot + T^2 / 2 (u[k-j] + c d_hat)
           phi_dot <- phi_dot + T (u[k-j] + c d_hat)

       and the disturbance estimate pairs the measured change with the command that
       caused it, ``d_hat = (phi_dot_m[k] - phi_dot_m[k-1]) / T - u[k-1-d]``.

    4. **A filtered estimate** (``disturbance_cutoff = f_d``, beyond the paper). The
       one-step estimate differentiates ``phi_dot``: the encoders' quantization becomes a
       noise of ``sqrt(2) sigma / T`` on ``d_hat``, which on a real arm's rate limit is too
       much. With a cutoff the law uses ``d_f[k] = d_f[k-1] + g (d_hat[k] - d_f[k-1])``,
       ``g = 1 - exp(-2 pi f_d T)``, kept in the state.

    The law, on the predicted ``phi`` and ``phi_dot`` (the measured ones when ``d = 0``)::

        S = phi_dot + nu phi
        u = -a phi_dot - b sat(S / eps) - c d_hat          (c: compensation)

    The state holds ``(phi_dot_m[k-1], u[k-1], ..., u[k-1-d])`` per component. Its rate is
    ``(new - old) / T``, so the simulation's one Euler step per period stores the new
    values exactly; under continuous control the same rate is a first-order memory of
    time constant ``T``.

    Args:
        a: damping on ``phi_dot``, >= 0 [1/s].
        b: switching gain, > 0 [m/s^2] (also the bound on ``d_hat``).
        nu: slope of the sliding surface, > 0 [1/s].
        period: the control period ``T`` [s].
        loop_gain: ``b T / eps``, in (0, 1].
        compensation: weight of the disturbance estimate, in [0, 1] (0: layer only).
        delay_periods: the measurement's delay the law predicts across, in whole periods.
        disturbance_cutoff: the disturbance estimate's low-pass cutoff ``f_d`` [Hz]
            (``None``: the one-step estimate).
    """

    kind = "sampled_sliding_mode"
    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {
        "a": ("non_negative", 10.0),
        "b": ("positive", 50.0),
        "nu": ("positive", 10.0),
        "loop_gain": ("loop_gain", 0.5),
        "period": ("duration", 1e-3),
        "delay_periods": ("delay_compensation", 0),
        "compensation": ("unit_interval", 1.0),
    }
    """Under sampled control ``period`` is the control period (a study file may not give it);
    ``delay_periods = "hardware"`` is the ``[hardware]`` delay."""

    a: float
    b: float
    nu: float
    period: float
    _: KW_ONLY
    loop_gain: float = 0.5
    compensation: float = 1.0
    delay_periods: int = 0
    disturbance_cutoff: float | None = None
    state_size: int = field(init=False, repr=False, compare=False)
    boundary_layer: float = field(init=False, repr=False, compare=False)
    _inverse_layer: float = field(init=False, repr=False, compare=False)
    _inverse_period: float = field(init=False, repr=False, compare=False)
    _filter_gain: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        a = check.positive(self.a, "a", allow_zero=True)
        b = check.positive(self.b, "b")
        nu = check.positive(self.nu, "nu")
        period = check.positive(self.period, "period")
        loop_gain = check.positive(self.loop_gain, "loop_gain")
        if loop_gain > 1.0:
            raise ConfigError(
                f"loop_gain must be in (0, 1] for a stable sampled loop, got {self.loop_gain}",
                name="loop_gain",
                value=self.loop_gain,
            )
        compensation = check.positive(self.compensation, "compensation", allow_zero=True)
        if compensation > 1.0:
            raise ConfigError(
                f"compensation must be in [0, 1], got {self.compensation}",
                name="compensation",
                value=self.compensation,
            )
        delay = self.delay_periods
        if not (isinstance(delay, int) and not isinstance(delay, bool) and delay >= 0):
            raise ConfigError(
                f"delay_periods must be a whole number >= 0, got {delay!r}",
                name="delay_periods",
                value=delay,
            )
        cutoff = self.disturbance_cutoff
        if cutoff is not None:
            cutoff = check.positive(cutoff, "disturbance_cutoff")
        layer = b * period / loop_gain
        derived = {
            "a": a,
            "b": b,
            "nu": nu,
            "period": period,
            "loop_gain": loop_gain,
            "compensation": compensation,
            "state_size": 2 + delay + (cutoff is not None),
            "disturbance_cutoff": cutoff,
            "_filter_gain": 0.0
            if cutoff is None
            else 1.0 - math.exp(-2.0 * math.pi * cutoff * period),
            "boundary_layer": layer,
            "_inverse_layer": 1.0 / layer,
            "_inverse_period": 1.0 / period,
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_study(cls, values: Any, period: float | None) -> SampledSlidingModeStabilizer:
        return cls(
            values["a"],
            values["b"],
            values["nu"],
            values["period"] if period is None else period,
            loop_gain=values["loop_gain"],
            compensation=values["compensation"],
            delay_periods=values["delay_periods"],
        )

    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        m, delay = phi.size, self.delay_periods
        filtered = self.disturbance_cutoff is not None
        if m == 1 and not delay and not filtered:
            return self._evaluate_one(float(phi[0]), float(phi_dot[0]), state)
        previous_rate = state[:m]
        # u[k-1-delay]: the command that drove the change between the last two measurements.
        cause = state[(1 + delay) * m : (2 + delay) * m]
        d_hat = (phi_dot - previous_rate) * self._inverse_period - cause
        d_hat = np.minimum(np.maximum(d_hat, -self.b), self.b)
        if filtered:
            last = state[(2 + delay) * m : (3 + delay) * m]
            d_hat = last + self._filter_gain * (d_hat - last)
        measured_rate = phi_dot
        if delay:
            phi, phi_dot = self.predict(phi, phi_dot, state[m:], self.compensation * d_hat)
        s = (phi_dot + self.nu * phi) * self._inverse_layer
        u = (
            -self.a * phi_dot
            - self.b * np.minimum(np.maximum(s, -1.0), 1.0)
            - self.compensation * d_hat
        )
        parts = [measured_rate, u]
        if delay:
            parts.append(state[m : (1 + delay) * m])
        if filtered:
            parts.append(d_hat)
        new = np.concatenate(parts)
        rate = (new - state) * self._inverse_period
        return u, rate

    def _evaluate_one(
        self, phi: float, phi_dot: float, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """`evaluate` for one constraint and no delay, in scalars (the same arithmetic,
        several times cheaper than calls on arrays of one)."""
        previous_rate, cause = float(state[0]), float(state[1])
        b, inverse_period = self.b, self._inverse_period
        d_hat = min(max((phi_dot - previous_rate) * inverse_period - cause, -b), b)
        s = (phi_dot + self.nu * phi) * self._inverse_layer
        u = -self.a * phi_dot - b * min(max(s, -1.0), 1.0) - self.compensation * d_hat
        rate = np.array([(phi_dot - previous_rate) * inverse_period, (u - cause) * inverse_period])
        return np.array([u]), rate

    def predict(
        self, phi: FloatArray, phi_dot: FloatArray, commands: FloatArray, d_hat: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``phi`` and ``phi_dot`` now, from a measurement ``delay_periods`` old.

        Args:
            phi: the delayed measurement's ``phi`` (m,).
            phi_dot: the delayed measurement's ``phi_dot`` (m,).
            commands: ``(u[k-1], ..., u[k-1-d])`` concatenated, newest first; the first
                ``d`` are the commands sent since the measurement was taken.
            d_hat: the acceleration the commands do not explain (m,).
        """
        m, period = phi.size, self.period
        phi, phi_dot = phi.copy(), phi_dot.copy()
        for j in range(self.delay_periods, 0, -1):
            acceleration = commands[(j - 1) * m : j * m] + d_hat
            phi += period * phi_dot + 0.5 * period * period * acceleration
            phi_dot += period * acceleration
        return phi, phi_dot

    def rate(self) -> float:
        """Its memory's rate ``1 / period`` (the layer's ``loop_gain / period`` is slower),
        plus ``a`` [1/s]."""
        return self.a + self._inverse_period

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.kind,
            "a": self.a,
            "b": self.b,
            "nu": self.nu,
            "period": self.period,
            "loop_gain": self.loop_gain,
            "compensation": self.compensation,
            "delay_periods": self.delay_periods,
            "disturbance_cutoff": self.disturbance_cutoff,
            "boundary_layer": self.boundary_layer,
        }

    def compiled(self) -> Any:
        if STEP is None:
            return None
        return STEP.SampledSlidingModeStabilizer(
            self.a,
            self.b,
            self.nu,
            self.period,
            self.boundary_layer,
            self.compensation,
            self.delay_periods,
            self._filter_gain,
        )
