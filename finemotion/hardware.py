"""What a real arm does between the controller and the rigid-body dynamics.

A [`Hardware`][finemotion.Hardware] sits inside [`simulate`][finemotion.simulate] under sampled
control. At each
control instant ``t_k = k T`` the controller sees a **measurement** instead of the true
state, and the torque it computes passes through the **actuators** before it reaches the
arm; the true arm may also have **joint friction** its model lacks. Every effect is
optional and off by default; with all of them off a run is, bit for bit, the run without a
``Hardware``. Each effect is a small object with its equation
([`Encoder`][finemotion.hardware.Encoder],
[`GaussianNoise`][finemotion.hardware.GaussianNoise],
[`DifferencedVelocity`][finemotion.hardware.DifferencedVelocity],
[`VelocityObserver`][finemotion.VelocityObserver] (with
[`ObservedVelocity`][finemotion.hardware.ObservedVelocity]),
[`Delay`][finemotion.hardware.Delay], [`RateLimit`][finemotion.hardware.RateLimit],
[`Saturation`][finemotion.hardware.Saturation], [`ActuatorLag`][finemotion.hardware.ActuatorLag],
[`JointFriction`][finemotion.hardware.JointFriction]); a
[`HardwareLoop`][finemotion.hardware.HardwareLoop] chains the ones a ``Hardware`` turns on,
in the order below.

Sensing, in this order, at each control instant:

- encoder quantization, ``q_e = Delta round(q / Delta)`` with ``Delta = 2 pi / counts``
  (revolute and continuous joints; a prismatic joint reads ``counts`` per metre);
- additive position noise, ``q_m = q_e + n``, ``n ~ N(0, sigma_q^2)``;
- the velocity the controller sees: ``'exact'`` (the true ``v``), ``'difference'``
  (``v_m[k] = (q_m[k] - q_m[k-1]) / T``), ``'filtered'`` (that difference through a
  first-order low-pass filter of cutoff ``f_c``:
  ``v_f[k] = v_f[k-1] + a (v_m[k] - v_f[k-1])``, ``a = 1 - exp(-2 pi f_c T)``) or
  ``'observer'`` (a [`VelocityObserver`][finemotion.VelocityObserver]: the controller's model
  predicts the
  motion under the command it sent, and the encoder corrects the prediction);
- a delay of ``d`` whole control periods: the controller at ``t_k`` sees the measurement
  of ``t_{k-d}`` (the first ``d`` instants see the first measurement).

Actuation, on the command ``tau_c[k]`` of each control instant:

- additive torque noise, ``tau_c + n``, ``n ~ N(0, sigma_tau^2)``;
- a torque-rate limit, ``|tau[k] - tau[k-1]| <= r T`` per joint;
- saturation at the limits, ``|tau| <= tau_max`` (the URDF's ``effort`` with
  ``torque_limits='urdf'``);
- a first-order actuator lag of time constant ``tau_a``: over each plant step ``h`` the
  applied torque moves towards the command by ``1 - exp(-h / tau_a)`` of the gap (exact for
  a command held over the step).

Joint friction on the true arm (the model the controller uses has none):
``tau_f = -(F_c + (F_s - F_c) exp(-(v / v_s)^2)) sign(v) - F_v v``, held over each plant
step. Its Coulomb and Stribeck part is a stick-slip torque: the torque that would stop each
joint within the step (its velocity after the step without friction, times its effective
inertia ``1 / (M^-1)_ii``, over ``h``), bounded by the friction level, so a joint at rest
under a torque below the level sticks instead of chattering about zero velocity.

The result keeps the measured positions and velocities, the applied torques, and counts
the control instants at which saturation or the rate limit changed the command.

A ``Hardware`` is the simulation's side of the loop: what the arm does. What the controller
does about it (its velocity estimate, its prediction across the delay, its command shaped to
the limits) is the controller's own front end, built from the arm's
[`ArmSpec`][finemotion.ArmSpec] and present on a real arm too
([`FrontEnd`][finemotion.FrontEnd]); ``velocity = 'observer'`` here is the older form of that
remedy, kept for the campaigns that measure it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from finemotion import _validation as check
from finemotion._frozen import immutable
from finemotion._joints import joint_kind
from finemotion._validation import FloatArray
from finemotion.dynamics import effective_inertia
from finemotion.errors import ConfigError
from finemotion.robot import Robot

__all__ = [
    "PRESETS",
    "VELOCITY_ESTIMATES",
    "ActuatorLag",
    "Delay",
    "DifferencedVelocity",
    "Encoder",
    "GaussianNoise",
    "Hardware",
    "HardwareLoop",
    "JointFriction",
    "ObservedVelocity",
    "RateLimit",
    "Saturation",
    "VelocityObserver",
    "hardware_preset",
]

VELOCITY_ESTIMATES = ("exact", "difference", "filtered", "observer")
"""What the controller sees as the joint velocity."""


@immutable
@dataclass(frozen=True, kw_only=True)
class Hardware:
    """A real arm's sensing, actuation and unmodelled friction; every effect off by default.

    It is frozen: a field never changes after it is built (assigning one raises an
    [`ImmutableError`][finemotion.ImmutableError]); build a new one with
    ``dataclasses.replace(hardware, delay_periods=2)``. Per-joint values given as lists or
    arrays are kept as tuples.

    Attributes:
        counts_per_revolution: encoder counts per revolution (``None``: exact positions).
        position_noise: standard deviation of the measured position's noise [rad].
        velocity: ``'exact'``, ``'difference'``, ``'filtered'`` or ``'observer'`` (see the
            module).
        velocity_cutoff: the filter's cutoff frequency, or the observer's bandwidth [Hz]
            (used by ``'filtered'`` and ``'observer'``).
        delay_periods: the measurement's delay, in whole control periods, >= 0.
        torque_noise: standard deviation of the applied torque's noise, a scalar or (nv,)
            [N m].
        torque_limits: ``None``, ``'urdf'`` (the effort limits), a scalar or (nv,) [N m].
        torque_rate_limit: ``None``, a scalar or (nv,) [N m/s].
        actuator_lag: the actuators' time constant [s] (0: none).
        coulomb_friction: ``F_c``, a scalar or (nv,) [N m].
        viscous_friction: ``F_v``, a scalar or (nv,) [N m s/rad].
        stribeck_friction: ``F_s``, the breakaway level, >= ``F_c`` (``None``: ``F_c``) [N m].
        stribeck_velocity: ``v_s`` [rad/s].
        seed: the noises' random seed.

    Examples:
        >>> import finemotion as fm
        >>> encoders_and_delay = fm.Hardware(counts_per_revolution=2**20, velocity="observer",
        ...                                  velocity_cutoff=100.0, delay_periods=1)
        >>> period, panda = fm.hardware.hardware_preset("panda")
        >>> period, panda.torque_rate_limit    # [s], [N m/s]
        (0.001, 1000.0)
    """

    counts_per_revolution: int | None = None
    position_noise: float = 0.0
    velocity: str = "exact"
    velocity_cutoff: float | None = None
    delay_periods: int = 0
    torque_noise: Any = 0.0
    torque_limits: Any = None
    torque_rate_limit: Any = None
    actuator_lag: float = 0.0
    coulomb_friction: Any = 0.0
    viscous_friction: Any = 0.0
    stribeck_friction: Any = None
    stribeck_velocity: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        # Per-joint values become tuples: a list given (or a preset's) cannot change the
        # object afterwards, and equal objects compare and hash equal.
        for name in _PER_JOINT:
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.ndim == 1:
                object.__setattr__(self, name, tuple(value.tolist()))
            elif isinstance(value, list | tuple):
                object.__setattr__(self, name, tuple(value))
        counts = self.counts_per_revolution
        if counts is not None and not (isinstance(counts, int) and counts > 0):
            raise ConfigError(
                f"counts_per_revolution must be a positive whole number, got {counts!r}",
                name="counts_per_revolution",
                value=counts,
            )
        if self.velocity not in VELOCITY_ESTIMATES:
            raise ConfigError(
                f"velocity must be one of {VELOCITY_ESTIMATES}, got {self.velocity!r}",
                name="velocity",
                value=self.velocity,
            )
        if self.velocity in ("filtered", "observer") and self.velocity_cutoff is None:
            raise ConfigError(
                f"velocity={self.velocity!r} needs velocity_cutoff, the "
                f"{'filter' if self.velocity == 'filtered' else 'observer'}'s bandwidth [Hz]",
                name="velocity_cutoff",
                value=self.velocity_cutoff,
            )
        if self.velocity_cutoff is not None:
            check.positive(self.velocity_cutoff, "velocity_cutoff")
        if not (isinstance(self.delay_periods, int) and self.delay_periods >= 0):
            raise ConfigError(
                f"delay_periods must be a whole number >= 0, got {self.delay_periods!r}",
                name="delay_periods",
                value=self.delay_periods,
            )
        check.positive(self.position_noise, "position_noise", allow_zero=True)
        check.positive(self.actuator_lag, "actuator_lag", allow_zero=True)
        check.positive(self.stribeck_velocity, "stribeck_velocity")
        if isinstance(self.torque_limits, str) and self.torque_limits != "urdf":
            raise ConfigError(
                f"torque_limits must be None, 'urdf', a number or one per joint, got "
                f"{self.torque_limits!r}",
                name="torque_limits",
                value=self.torque_limits,
            )

    def joint_levels(self, nv: int) -> dict[str, FloatArray | None]:
        """The per-joint levels on an arm of ``nv`` joints, each of shape (nv,): the fields of
        `_PER_JOINT` (``None`` when off; ``torque_limits = "urdf"`` is the arm's, ``None``
        here), ``stribeck_friction`` defaulting to ``coulomb_friction``.

        Raises:
            ConfigError: a level of another size, a negative one (a non-positive limit), or
                a Stribeck level below Coulomb's.
        """
        limits = self.torque_limits
        levels: dict[str, FloatArray | None] = {
            "torque_noise": _per_joint(self.torque_noise, nv, "torque_noise"),
            "torque_limits": None
            if limits is None or isinstance(limits, str)
            else _per_joint(limits, nv, "torque_limits", allow_zero=False),
            "torque_rate_limit": None
            if self.torque_rate_limit is None
            else _per_joint(self.torque_rate_limit, nv, "torque_rate_limit", allow_zero=False),
            "viscous_friction": _per_joint(self.viscous_friction, nv, "viscous_friction"),
        }
        coulomb = _per_joint(self.coulomb_friction, nv, "coulomb_friction")
        stribeck = (
            coulomb.copy()
            if self.stribeck_friction is None
            else _per_joint(self.stribeck_friction, nv, "stribeck_friction")
        )
        if np.any(stribeck < coulomb):
            raise ConfigError(
                "stribeck_friction (the breakaway level) must be >= coulomb_friction on every "
                f"joint, got {stribeck.tolist()} against {coulomb.tolist()}",
                name="stribeck_friction",
                value=self.stribeck_friction,
            )
        return levels | {"coulomb_friction": coulomb, "stribeck_friction": stribeck}

    @property
    def active(self) -> bool:
        """Whether any effect is on (a ``Hardware()`` with none is no hardware at all)."""
        return self != Hardware(seed=self.seed)

    def describe(self) -> dict[str, Any]:
        """The effects as plain values (for result files): per-joint values as lists."""
        return {f: (list(v) if isinstance(v, tuple) else v) for f, v in self.__dict__.items()}


_PER_JOINT = (
    "torque_noise",
    "torque_limits",
    "torque_rate_limit",
    "coulomb_friction",
    "viscous_friction",
    "stribeck_friction",
)
"""The fields of [`Hardware`][finemotion.Hardware] that take a scalar or one value per joint."""


def _per_joint(value: Any, nv: int, name: str, *, allow_zero: bool = True) -> FloatArray:
    a = np.full(nv, float(value)) if np.ndim(value) == 0 else np.asarray(value, dtype=float)
    a = check.vector(a, nv, name)
    bad = a < 0.0 if allow_zero else a <= 0.0
    if np.any(bad):
        raise ConfigError(
            f"{name} must be {'>= 0' if allow_zero else '> 0'} on every joint, got {a.tolist()}",
            name=name,
            value=value,
        )
    return a


# ---------------------------------------------------------------------- the effects
#
# One small object per effect; a HardwareLoop chains the ones a Hardware turns on.


class Encoder:
    """Encoder quantization: ``q_e = Delta round(q / Delta)``, ``Delta`` per joint [rad or m]."""

    def __init__(self, step: FloatArray) -> None:
        self.step = step

    def __call__(self, angles: FloatArray) -> FloatArray:
        return self.step * np.round(angles / self.step)


class GaussianNoise:
    """Additive noise: ``x + n``, ``n ~ N(0, sigma^2)`` per joint, from a shared generator."""

    def __init__(self, sigma: FloatArray, rng: np.random.Generator) -> None:
        self.sigma, self.rng = sigma, rng

    def __call__(self, x: FloatArray) -> FloatArray:
        return x + self.sigma * self.rng.standard_normal(x.size)


class DifferencedVelocity:
    """The differenced reading, ``v[k] = (q_m[k] - q_m[k-1]) / T`` (0 at the first reading),
    optionally through the first-order low-pass filter ``v_f[k] = v_f[k-1] + a (v[k] -
    v_f[k-1])``, ``a = 1 - exp(-2 pi f_c T)`` (``cutoff = f_c`` [Hz]; ``None``: no filter)."""

    def __init__(self, period: float, cutoff: float | None = None) -> None:
        self.period = period
        self.gain = None if cutoff is None else 1.0 - math.exp(-2.0 * math.pi * cutoff * period)
        self._previous: FloatArray | None = None
        self._filtered: FloatArray | None = None

    def __call__(self, angles: FloatArray) -> FloatArray:
        previous = angles if self._previous is None else self._previous
        self._previous = angles
        v = (angles - previous) / self.period
        if self.gain is None:
            return v
        self._filtered = (
            v if self._filtered is None else self._filtered + self.gain * (v - self._filtered)
        )
        return self._filtered.copy()


class Delay:
    """A delay of ``d`` whole control periods: ``y[k] = x[k - d]`` (the first ``d`` instants
    see the first value). It keeps every value pushed (`history`)."""

    def __init__(self, periods: int) -> None:
        self.periods = periods
        self.history: list[Any] = []

    def __call__(self, x: Any) -> Any:
        self.history.append(x)
        return self.history[max(0, len(self.history) - 1 - self.periods)]


class RateLimit:
    """A torque-rate limit, ``|tau[k] - tau[k-1]| <= r T`` per joint; counts the instants it
    changed the command (`events`)."""

    def __init__(self, rate: FloatArray, period: float) -> None:
        self.step = rate * period
        self.events = 0
        self._last: FloatArray | None = None

    def __call__(self, tau: FloatArray) -> FloatArray:
        if self._last is not None:
            limited = np.clip(tau, self._last - self.step, self._last + self.step)
            if np.any(limited != tau):
                self.events += 1
            tau = limited
        return tau

    def held(self, tau: FloatArray) -> None:
        """The torque the actuators aim at for this period (the next limit's reference)."""
        self._last = tau


class Saturation:
    """Saturation at the limits, ``|tau| <= tau_max`` per joint; counts the instants it
    clipped the command (`events`)."""

    def __init__(self, limits: FloatArray) -> None:
        self.limits = limits
        self.events = 0

    def __call__(self, tau: FloatArray) -> FloatArray:
        clipped = np.clip(tau, -self.limits, self.limits)
        if np.any(clipped != tau):
            self.events += 1
        return clipped


class ActuatorLag:
    """A first-order actuator of time constant ``tau_a``: over a plant step ``h`` the applied
    torque moves towards the target by ``1 - exp(-h / tau_a)`` of the gap (exact for a target
    held over the step; ``tau_a = 0``: no lag)."""

    def __init__(self, time_constant: float) -> None:
        self.time_constant = time_constant
        self.applied: FloatArray | None = None

    def __call__(self, target: FloatArray, h: float) -> FloatArray:
        if self.time_constant <= 0.0 or self.applied is None:
            self.applied = target.copy()
        else:
            gain = 1.0 - math.exp(-h / self.time_constant)
            self.applied = self.applied + gain * (target - self.applied)
        return self.applied


class JointFriction:
    """Friction on the true arm, held over a plant step ``h``::

        tau_f = -(F_c + (F_s - F_c) exp(-(v / v_s)^2)) sign(v) - F_v v

    Its Coulomb and Stribeck part is a stick-slip torque: the torque that would stop each
    joint within the step (its velocity after the step without friction, times its effective
    inertia ``1 / (M^-1)_ii``, over ``h``), bounded by the friction level, so that a joint at
    rest under a smaller torque sticks.
    """

    def __init__(
        self,
        coulomb: FloatArray,
        viscous: FloatArray,
        stribeck: FloatArray,
        stribeck_velocity: float,
    ) -> None:
        self.coulomb, self.viscous, self.stribeck = coulomb, viscous, stribeck
        self.stribeck_velocity = stribeck_velocity

    @property
    def dry(self) -> bool:
        """Whether it has a Coulomb (or Stribeck) part."""
        return bool(np.any(self.stribeck > 0.0))

    @property
    def active(self) -> bool:
        """Whether it has any part."""
        return bool(np.any(self.viscous > 0.0)) or self.dry

    def __call__(
        self, robot: Robot, q: FloatArray, v: FloatArray, a_free: FloatArray, h: float
    ) -> FloatArray:
        viscous = -self.viscous * v
        if not self.dry:
            return viscous
        level = self.coulomb + (self.stribeck - self.coulomb) * np.exp(
            -((v / self.stribeck_velocity) ** 2)
        )
        stopping = -effective_inertia(robot.mass_matrix(q)) * (v + h * a_free) / h
        return viscous + np.clip(stopping, -level, level)


class VelocityObserver:
    """A second-order velocity observer on the encoder, driven by the model's acceleration.

    Theory: [the velocity observer][the-velocity-observer].

    Between two control instants the observer predicts the motion under the acceleration
    ``a`` the controller's model gives for the command it sent (held over the period),
    then corrects with the encoder's reading ``y``::

        q^- = q_hat + T v_hat + T^2 / 2 a          v^- = v_hat + T a
        r = y - q^-
        q_hat = q^- + alpha r                      v_hat = v^- + (beta / T) r

    Where ``a`` is the true acceleration, the error ``(e_q, e_v)`` obeys
    ``e_q' = (1 - alpha)(e_q + T e_v)``, ``e_v' = e_v - (beta / T)(e_q + T e_v)``, whose
    characteristic polynomial ``z^2 - (2 - alpha - beta) z + (1 - alpha)`` has the double
    root ``p = exp(-2 pi f_o T)`` for ``alpha = 1 - p^2``, ``beta = (1 - p)^2``. Unlike the
    low-pass filter it has no lag on a motion its model predicts; what the model gets wrong
    (the payload, friction) leaves an error of about ``T delta_a / beta``.

    Args:
        period: the control period ``T`` [s].
        bandwidth: ``f_o`` [Hz], > 0.
    """

    def __init__(self, period: float, bandwidth: float) -> None:
        self.period = check.positive(period, "period")
        self.bandwidth = check.positive(bandwidth, "bandwidth")
        p = math.exp(-2.0 * math.pi * self.bandwidth * self.period)
        self.pole = p
        self.alpha = 1.0 - p * p
        self.beta = (1.0 - p) ** 2
        self.position: FloatArray = np.zeros(0)
        self.velocity: FloatArray = np.zeros(0)

    @property
    def started(self) -> bool:
        """Whether [`start`][finemotion.VelocityObserver.start] gave it a first reading."""
        return self.position.size > 0

    def start(self, y: FloatArray, velocity: FloatArray) -> None:
        """Start at the reading ``y`` with the velocity ``velocity``."""
        self.position, self.velocity = y.copy(), velocity.copy()

    def update(self, y: FloatArray, acceleration: FloatArray) -> FloatArray:
        """The velocity estimate after the reading ``y``; ``acceleration`` is the model's
        over the period just ended."""
        if not self.started:
            raise RuntimeError("VelocityObserver.update before start")
        T = self.period
        predicted_q = self.position + T * self.velocity + (0.5 * T * T) * acceleration
        predicted_v = self.velocity + T * acceleration
        r = y - predicted_q
        self.position = predicted_q + self.alpha * r
        self.velocity = predicted_v + (self.beta / T) * r
        return self.velocity


class ObservedVelocity:
    """A [`VelocityObserver`][finemotion.VelocityObserver] driven by the controller's model: the
    acceleration it
    predicts with is ``M̂⁻¹(q̂) (tau_sent − n̂(q̂, v̂))``, for the command the controller sent
    over the period just ended. The arm starts at rest."""

    def __init__(self, observer: VelocityObserver, model: Robot) -> None:
        self.observer, self.model = observer, model

    def __call__(self, angles: FloatArray, sent: FloatArray | None) -> FloatArray:
        observer, model = self.observer, self.model
        if not observer.started or sent is None:
            observer.start(angles, np.zeros_like(angles))
            return np.zeros_like(angles)
        q_hat = observer.position
        if model.nq != model.nv:
            q_hat = model.configuration_from_angles(q_hat)
        acceleration = model.forward_dynamics(q_hat, observer.velocity, sent)
        return observer.update(angles, acceleration).copy()


# ---------------------------------------------------------------------- the chain


@dataclass
class HardwareLoop:
    """One run's chain of effects, built from a [`Hardware`][finemotion.Hardware]: the sensing
    (encoder,
    position noise, velocity estimate, delay), the actuation (torque noise, rate limit,
    saturation, lag) and the friction; each an object of its own, ``None`` when off.

    Args:
        hardware: the effects.
        robot: the true arm (its joints, limits and inertia).
        period: the control period [s].
        model: the controller's model (the velocity observer's dynamics).
    """

    hardware: Hardware
    robot: Robot
    period: float
    model: Robot | None = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # A subclass that changes what the effects do, but not the compiled form, has none:
        # the compiled loop never runs effects it does not know.
        super().__init_subclass__(**kwargs)
        changes = any(name in cls.__dict__ for name in ("measure", "command", "apply", "friction"))
        if changes and "compiled" not in cls.__dict__:
            cls.compiled = _no_compiled_form  # type: ignore[method-assign,assignment]

    rng: np.random.Generator = field(init=False)
    encoder: Encoder | None = field(init=False)
    position_noise: GaussianNoise | None = field(init=False)
    velocity: DifferencedVelocity | ObservedVelocity | None = field(init=False)
    delay: Delay = field(init=False)
    torque_noise: GaussianNoise | None = field(init=False)
    rate_limit: RateLimit | None = field(init=False)
    saturation: Saturation | None = field(init=False)
    lag: ActuatorLag = field(init=False)
    joint_friction: JointFriction = field(init=False)

    def __post_init__(self) -> None:
        h, nv = self.hardware, self.robot.nv
        self.rng = np.random.default_rng(h.seed)
        self.encoder = None
        if h.counts_per_revolution is not None:
            self.encoder = Encoder(self._encoder_steps(h.counts_per_revolution))
        self.position_noise = (
            GaussianNoise(np.full(nv, h.position_noise), self.rng)
            if h.position_noise > 0.0
            else None
        )
        self.velocity = None  # 'exact'
        if h.velocity in ("difference", "filtered"):
            cutoff = h.velocity_cutoff if h.velocity == "filtered" else None
            self.velocity = DifferencedVelocity(self.period, cutoff)
        elif h.velocity == "observer":
            if self.model is None:
                raise ConfigError(
                    "velocity='observer' needs the controller's model (HardwareLoop model=)",
                    name="velocity",
                    value=h.velocity,
                )
            observer = VelocityObserver(self.period, float(h.velocity_cutoff or 0.0))
            self.velocity = ObservedVelocity(observer, self.model)
        self.delay = Delay(h.delay_periods)
        levels = h.joint_levels(nv)
        sigma = cast(FloatArray, levels["torque_noise"])
        self.torque_noise = GaussianNoise(sigma, self.rng) if np.any(sigma > 0.0) else None
        rate = levels["torque_rate_limit"]
        self.rate_limit = None if rate is None else RateLimit(rate, self.period)
        self.saturation = None
        if isinstance(h.torque_limits, str):
            self.saturation = Saturation(_per_joint(self.robot.torque_limits, nv, "torque_limits"))
        elif levels["torque_limits"] is not None:
            self.saturation = Saturation(levels["torque_limits"])
        self.lag = ActuatorLag(h.actuator_lag)
        coulomb = cast(FloatArray, levels["coulomb_friction"])
        stribeck = cast(FloatArray, levels["stribeck_friction"])
        viscous = cast(FloatArray, levels["viscous_friction"])
        self.joint_friction = JointFriction(coulomb, viscous, stribeck, h.stribeck_velocity)
        self._sent: FloatArray | None = None
        self._started = False

    def _encoder_steps(self, counts: int) -> FloatArray:
        """One quantization step per velocity coordinate; continuous joints read their angle."""
        model = self.robot.model
        step = np.zeros(self.robot.nv)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            per_unit = 1.0 if joint_kind(model, j) == "prismatic" else 2.0 * math.pi
            step[joint.idx_v : joint.idx_v + joint.nv] = per_unit / counts
        return step

    @property
    def limits(self) -> FloatArray | None:
        """The torque limits (``None``: no saturation)."""
        return None if self.saturation is None else self.saturation.limits

    @property
    def saturation_events(self) -> int:
        """The control instants at which saturation changed the command."""
        return 0 if self.saturation is None else self.saturation.events

    @property
    def rate_limit_events(self) -> int:
        """The control instants at which the rate limit changed the command."""
        return 0 if self.rate_limit is None else self.rate_limit.events

    # ------------------------------------------------------------------ the compiled form

    def compiled(self) -> Any:
        """The chain's compiled form (``finemotion._step.Hardware``: the levels it resolved),
        or ``None``: without the extension, on an arm with continuous joints (whose angles
        the encoder reads), or when one of its effects is not the shipped class."""
        from finemotion._extension import STEP

        if STEP is None or self.robot.nq != self.robot.nv or not self._shipped():
            return None
        none = np.zeros(0)
        out = STEP.Hardware()
        out.encoder_step = none if self.encoder is None else self.encoder.step
        out.position_noise = none if self.position_noise is None else self.position_noise.sigma
        out.torque_noise = none if self.torque_noise is None else self.torque_noise.sigma
        out.rate_step = none if self.rate_limit is None else self.rate_limit.step
        out.limits = none if self.saturation is None else self.saturation.limits
        out.period = self.period
        velocity = self.velocity
        if isinstance(velocity, DifferencedVelocity):
            out.velocity = "difference" if velocity.gain is None else "filtered"
            out.filter_gain = 0.0 if velocity.gain is None else velocity.gain
        elif isinstance(velocity, ObservedVelocity):
            out.velocity = "observer"
            out.observer_alpha = velocity.observer.alpha
            out.observer_beta = velocity.observer.beta
        out.delay_periods = self.delay.periods
        out.lag = self.lag.time_constant
        friction = self.joint_friction
        if friction.active:
            out.coulomb = friction.coulomb
            out.viscous = friction.viscous
            out.stribeck = friction.stribeck
            out.stribeck_velocity = friction.stribeck_velocity
        return out

    def _shipped(self) -> bool:
        """Whether every effect is the class this module ships (the compiled form's)."""
        parts: list[tuple[Any, tuple[type, ...]]] = [
            (self.encoder, (Encoder,)),
            (self.position_noise, (GaussianNoise,)),
            (self.torque_noise, (GaussianNoise,)),
            (self.rate_limit, (RateLimit,)),
            (self.saturation, (Saturation,)),
            (self.velocity, (DifferencedVelocity, ObservedVelocity)),
        ]
        if any(part is not None and type(part) not in kinds for part, kinds in parts):
            return False
        exact = [(self.delay, Delay), (self.lag, ActuatorLag), (self.joint_friction, JointFriction)]
        if any(type(part) is not kind for part, kind in exact):
            return False
        velocity = self.velocity
        return not isinstance(velocity, ObservedVelocity) or (
            type(velocity.observer) is VelocityObserver and velocity.model is self.model
        )

    def noises(self, instants: int) -> FloatArray:
        """The noises of ``instants`` control instants from the chain's generator, drawn as
        the Python loop draws them: one row per instant, the position's ``nv`` then the
        torque's ``nv`` (each only when on); shape (instants, 0) with no noise."""
        width = self.robot.nv * (
            (self.position_noise is not None) + (self.torque_noise is not None)
        )
        return self.rng.standard_normal((instants, width)) if width else np.zeros((instants, 0))

    # ------------------------------------------------------------------ sensing

    def measure(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """What the controller sees at this control instant, ``(q_m, v_m)``."""
        robot = self.robot
        angles = robot.angles(q) if robot.nq != robot.nv else q.copy()
        if self.encoder is not None:
            angles = self.encoder(angles)
        if self.position_noise is not None:
            angles = self.position_noise(angles)
        if self.velocity is None:
            v_m = v.copy()
        elif isinstance(self.velocity, ObservedVelocity):
            v_m = self.velocity(angles, self._sent)
        else:
            v_m = self.velocity(angles)
        q_m = robot.configuration_from_angles(angles) if robot.nq != robot.nv else angles
        return self.delay((q_m, v_m))

    @property
    def measured(self) -> list[tuple[FloatArray, FloatArray]]:
        """Every measurement taken, in order (before the delay)."""
        return self.delay.history

    # ------------------------------------------------------------------ actuation

    def command(self, tau: FloatArray) -> FloatArray:
        """The torque the actuators aim at for this period, from the controller's command."""
        out = tau.copy()
        if isinstance(self.velocity, ObservedVelocity):
            # What the controller knows it sent: clipped at the limits, without the noise.
            limits = self.limits
            self._sent = (tau if limits is None else np.clip(tau, -limits, limits)).copy()
        if self.torque_noise is not None:
            out = self.torque_noise(out)
        if self.rate_limit is not None:
            out = self.rate_limit(out)
        if self.saturation is not None:
            out = self.saturation(out)
        if self.rate_limit is not None:
            self.rate_limit.held(out)
        if self.lag.applied is None:
            self.lag.applied = out.copy()
        return out

    def apply(self, target: FloatArray, h: float) -> FloatArray:
        """The torque applied over the next plant step of length ``h``."""
        return self.lag(target, h)

    @property
    def applied(self) -> FloatArray | None:
        """The torque applied over the last plant step."""
        return self.lag.applied

    # ------------------------------------------------------------------ friction

    @property
    def has_friction(self) -> bool:
        """Whether the true arm has any friction its model lacks."""
        return self.joint_friction.active

    def friction(self, q: FloatArray, v: FloatArray, a_free: FloatArray, h: float) -> FloatArray:
        """The friction torque held over the next plant step
        ([`JointFriction`][finemotion.hardware.JointFriction]).

        Args:
            q: the true configuration.
            v: the true velocity.
            a_free: the acceleration under the applied torque without the friction.
            h: the step [s].
        """
        return self.joint_friction(self.robot, q, v, a_free, h)


def _no_compiled_form(loop: HardwareLoop) -> None:
    """The compiled form of a chain whose subclass changed the effects: none."""
    return None


PRESETS: dict[str, tuple[float, dict[str, Any]]] = {
    # Franka Panda, torque control through FCI at 1 kHz. Published: the rate, the torque and
    # torque-rate limits, libfranka's 100 Hz command filter (the lag). Assumed (no published
    # figure): the encoders, the delay, the velocity filter, the torque noise; the Coulomb
    # levels are Gaz et al.'s identification (2019), not Franka's. Sources: docs, "On real
    # hardware: the presets".
    "panda": (
        1e-3,
        {
            "counts_per_revolution": 2**20,
            "velocity": "filtered",
            "velocity_cutoff": 100.0,
            "delay_periods": 1,
            "torque_noise": 0.05,
            "torque_limits": [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0],
            "torque_rate_limit": 1000.0,
            "actuator_lag": 1.6e-3,
            "coulomb_friction": [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28],
        },
    ),
    # UR3e and UR10e: the UR5e's assumptions, with their published joint torques.
    "ur3e": (
        2e-3,
        {
            "counts_per_revolution": 2**20,
            "velocity": "filtered",
            "velocity_cutoff": 50.0,
            "delay_periods": 1,
            "torque_noise": [0.1, 0.1, 0.1, 0.05, 0.05, 0.05],
            "torque_limits": [56.0, 56.0, 28.0, 12.0, 12.0, 12.0],
            "torque_rate_limit": 1000.0,
            "coulomb_friction": [0.4, 0.4, 0.2, 0.1, 0.1, 0.1],
            "viscous_friction": [0.2, 0.2, 0.1, 0.05, 0.05, 0.05],
        },
    ),
    "ur10e": (
        2e-3,
        {
            "counts_per_revolution": 2**20,
            "velocity": "filtered",
            "velocity_cutoff": 50.0,
            "delay_periods": 1,
            "torque_noise": [0.6, 0.6, 0.3, 0.1, 0.1, 0.1],
            "torque_limits": [330.0, 330.0, 150.0, 56.0, 56.0, 56.0],
            "torque_rate_limit": 1000.0,
            "coulomb_friction": [2.0, 2.0, 1.0, 0.4, 0.4, 0.4],
            "viscous_friction": [1.0, 1.0, 0.5, 0.2, 0.2, 0.2],
        },
    ),
    # UR5e (e-Series) through direct_torque() at 500 Hz. Published: the rate and the torque
    # limits. Assumed: the torque-rate limit, the encoders, the delay, the velocity filter,
    # the torque noise, the friction left after UR's own compensation, no actuator lag.
    "ur5e": (
        2e-3,
        {
            "counts_per_revolution": 2**20,
            "velocity": "filtered",
            "velocity_cutoff": 50.0,
            "delay_periods": 1,
            "torque_noise": [0.3, 0.3, 0.3, 0.05, 0.05, 0.05],
            "torque_limits": [150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
            "torque_rate_limit": 1000.0,
            "coulomb_friction": [1.0, 1.0, 1.0, 0.3, 0.3, 0.3],
            "viscous_friction": [0.5, 0.5, 0.5, 0.1, 0.1, 0.1],
        },
    ),
}
"""Name -> (control period [s], [`Hardware`][finemotion.Hardware] fields) of real arms (docs: On
real
hardware, with every figure's source or the word "assumed")."""

# Franka Research 3: the Panda's successor, with the same published torque and torque-rate
# limits and FCI at 1 kHz; the rest as the Panda's (assumed).
PRESETS["fr3"] = (PRESETS["panda"][0], dict(PRESETS["panda"][1]))
for _name in ("ur3e", "ur5e", "ur10e"):  # the listed order: by vendor, then by size
    PRESETS[_name] = PRESETS.pop(_name)


def hardware_preset(name: str, **changes: Any) -> tuple[float, Hardware]:
    """A real arm's control period and [`Hardware`][finemotion.Hardware], with ``changes`` to its
    fields.

    Raises:
        ConfigError: an unknown preset (the presets listed).
    """
    if name not in PRESETS:
        raise ConfigError(
            f"unknown hardware preset {name!r}; presets: {', '.join(PRESETS)}",
            name="preset",
            value=name,
        )
    period, fields = PRESETS[name]
    return period, Hardware(**{**fields, **changes})
