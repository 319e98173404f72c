"""Gains designed from the controller's model, the trajectory and the control period.

Every controller and stabilizer of finemotion can be built with no gains: this module
chooses them so that the same rule holds on every arm. The rule is stated once here and
derived on the docs' Theory page.

**The sampled damping loop.** Between two samples the torque is held, so the damping
term ``-Kd S[k]`` acts on ``M S_dot = -Kd S[k] + ...`` for a whole period ``T``; near the
reference this is ``S[k+1] = (I - T M^-1 Kd) S[k]``. Its eigenvalues are ``1 - rho_i`` with
``rho_i = T mu_i`` and ``mu_i`` the (real, positive) eigenvalues of ``M^-1 Kd``. The loop is
stable when ``rho = T max mu < 2`` and free of sign-alternating ringing when ``rho < 1``.
A uniform ``Kd`` does not carry from one arm to another: with ``Kd = 10`` at 1 kHz, at each
arm's reference posture, ``rho`` is 0.632 on the UR5 and 13.2 to 73 on the z1, the UR10 and
the xArm 7, whose wrists are tens of times lighter (Theory:
[the held damping loop][the-held-damping-loop]). The design therefore takes ``Kd``
proportional to each joint's effective inertia,

    Kd = kappa D,   D_i = min over the postures of 1 / (M_hat(q)^-1)_ii,
    kappa = rho* / (T max over the postures of mu_max(M_hat(q)^-1 D)),

so that the largest loop gain along the trajectory is exactly ``rho*`` (`LOOP_GAIN`,
0.5: a factor 4 below the bound, so the true arm may be up to 4 times lighter than the
model before the loop rings out of control). ``1 / (M^-1)_ii`` is the inertia a torque at
joint ``i`` alone accelerates when the other joints are free. With it every diagonal entry
of ``M^-1 D`` is 1, so ``mu_max <= nv`` whatever the coupling; ``diag(M)`` instead lets
one strongly coupled pair of joints (``mu_max`` = 26.6 on the Panda's pillar task) crush
every gain.

**The other loops.** ``alpha`` (and Slotine–Li's ``Lambda``) closes a first-order loop on
the tracking error: ``alpha T`` = `TRACKING_GAIN` (0.01: 10 1/s at 1 kHz, the paper's
value). Computed torque's poles are ``-0.24 / T`` and ``-0.25 / T`` (the paper's -240 and
-250 at 1 kHz). The constraint stabilizer is the sampled sliding mode at the period (its
boundary layer is matched to ``T`` by construction), with ``a = nu = min(10, 0.1 / T)``
[1/s] and ``b = 50`` m/s^2.

**The adaptation.** Parameters of very different sizes (kilograms, 1e-4 kg m^2) adapt at
the same *relative* rate when ``Gamma = gamma diag(s)^2`` with ``s_i`` the size of
parameter ``i`` (`parameter_scales`). In the damped regime the damping loop is fast
and ``S = Kd^-1 Y_r dtheta``, so the parameter error obeys
``d/dt dtheta = -Gamma Y_r^T Kd^-1 Y_r dtheta``; ``gamma`` makes the fastest combination
converge at ``adaptation_rate`` [1/s] (`ADAPTATION_RATE`, 2 1/s) along the
trajectory, with ``Y_r`` evaluated on the desired motion.

Under continuous control there is no period: the design uses `CONTINUOUS_PERIOD`
(1 ms), so that a continuous run and a 1 kHz run use the same gains.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.dynamics import effective_inertia, slotine_li_regressor
from finemotion.errors import ConfigError, InfeasibleSpecWarning, UnstableGainWarning
from finemotion.frontend import observer_noise
from finemotion.robot import Robot
from finemotion.spec import ArmSpec
from finemotion.stabilizers.sampled_sliding_mode import SampledSlidingModeStabilizer
from finemotion.stabilizers.stabilizer import Stabilizer
from finemotion.trajectory.joint import JointTrajectory

__all__ = [
    "ADAPTATION_RATE",
    "CONTINUOUS_PERIOD",
    "HELD_LOOP_BOUND",
    "LOOP_GAIN",
    "RK4_BOUND",
    "TRACKING_GAIN",
    "GainDesign",
    "damping_loop_gain",
    "design_gains",
    "parameter_scales",
]

LOOP_GAIN = 0.5
"""``rho* = T max eig(M_hat^-1 Kd)``, the designed loop gain of the held damping term."""

HELD_LOOP_BOUND = 2.0
"""A first-order loop held over ``T`` with rate ``mu`` is stable when ``T mu`` < 2."""

RK4_BOUND = 2.785
"""RK4 is stable on a real decay ``-mu`` when ``dt mu`` is below 2.785 (its real-axis limit)."""

TRACKING_GAIN = 0.01
"""``alpha T``: 10 1/s at 1 kHz."""

ADAPTATION_RATE = 2.0
"""The designed convergence rate of the fastest parameter combination [1/s]."""

CONTINUOUS_PERIOD = 1e-3
"""The period the design uses under continuous control [s]."""

DELAY_MARGIN = 0.5
"""``mu tau_l``: the damping loop's rate times the loop's lag (a phase margin of about 60
degrees for ``mu e^(-s tau_l) / s``)."""

LAYER_MARGIN = 0.3
"""``(b / eps) tau_l``: the stabilizer's boundary layer rate times the loop's lag."""

OBSERVER_BANDWIDTH = 0.1
"""``f_o T``: the front end's observer bandwidth (20 Hz at 1 kHz), before the noise rule."""

NOISE_SHARE = 0.25
"""The share of the per-period torque-rate budget ``r T`` the damping's noise may take
(one standard deviation of its change, ``sqrt(2) Kd sigma_v``)."""

DISTURBANCE_SHARE = 0.5
"""The share of the per-period rate budget ``r T`` the stabilizer's disturbance estimate's
noise may take, once filtered."""

RATE_ERROR = 0.1
"""``E`` [rad]: the tracking error the damping handles within the rate limit
(``Kd alpha^2 E <= r``)."""

_POLE_GAINS = (0.24, 0.25)
_STABILIZER_RATE = 10.0
_STABILIZER_SWITCHING = 50.0
_DESIGN_SAMPLES = 41


@dataclass(frozen=True, kw_only=True)
class GainDesign:
    """The gains [`design_gains`][finemotion.design_gains] chose, and the numbers behind them.

    Theory: [gains designed from the model][gains-designed-from-the-model].

    Attributes:
        control_period: the control period asked for (``None``: continuous) [s].
        period: the ``T`` the rule used (``control_period`` or `CONTINUOUS_PERIOD`) [s].
        Kd: damping, shape (nv,) [N m s/rad].
        alpha: the fine-motion tracking gain (also Slotine–Li's ``Lambda``) [1/s].
        Gamma: adaptation gain, shape (p,).
        lambda_d: desired multiplier [N] (0: fine motion touches nothing).
        poles: computed torque's two poles [1/s].
        stabilizer: the constraint stabilizer.
        loop_gain: ``rho*``, the designed ``T max eig(M_hat^-1 Kd)``.
        adaptation_rate: the designed rate of the fastest parameter combination [1/s].
        scales: ``s``, each parameter's size (``Gamma = gamma s^2``).
        gamma: the common factor of ``Gamma`` [1/J].
        spec: the arm it was designed for (``None``: the ideal arm).
        loop_delay: ``tau_l``, the loop's lag the design allows for [s] (``T / 2``, the
            hold's, on the ideal arm).
        observer_bandwidth: the front end's observer bandwidth ``f_o`` [Hz] (``None``
            without a spec).
    """

    control_period: float | None
    period: float
    Kd: FloatArray
    alpha: float
    Gamma: FloatArray
    lambda_d: float
    poles: tuple[float, float]
    stabilizer: Stabilizer = field(repr=False)
    loop_gain: float
    adaptation_rate: float
    scales: FloatArray = field(repr=False)
    gamma: float
    spec: ArmSpec | None = field(default=None, repr=False)
    loop_delay: float = 0.0
    observer_bandwidth: float | None = None

    @property
    def Lambda(self) -> float:
        """Slotine–Li's ``Lambda`` [1/s] (the same loop as ``alpha``)."""
        return self.alpha

    @property
    def Kd_range(self) -> tuple[float, float]:
        """The smallest and largest designed damping [N m s/rad]."""
        return float(self.Kd.min()), float(self.Kd.max())

    def to_dict(self) -> dict[str, Any]:
        """The design as plain values (for reports and result files)."""
        return {
            "control_period": self.control_period,
            "period": self.period,
            "loop_gain": self.loop_gain,
            "Kd": self.Kd.tolist(),
            "alpha": self.alpha,
            "Lambda": self.alpha,
            "Gamma_range": [float(self.Gamma.min()), float(self.Gamma.max())],
            "gamma": self.gamma,
            "adaptation_rate": self.adaptation_rate,
            "lambda_d": self.lambda_d,
            "poles": list(self.poles),
            "stabilizer": self.stabilizer.describe(),
            "loop_delay": self.loop_delay,
            "observer_bandwidth": self.observer_bandwidth,
            "spec": None if self.spec is None else self.spec.describe(),
        }

    def __str__(self) -> str:
        lo, hi = self.Kd_range
        g_lo, g_hi = float(self.Gamma.min()), float(self.Gamma.max())
        period = "continuous" if self.control_period is None else f"T = {self.period:g} s"
        return (
            f"designed gains ({period}, rho = {self.loop_gain:g}): "
            f"Kd {lo:.3g}..{hi:.3g} N m s/rad, alpha = Lambda = {self.alpha:.3g} 1/s, "
            f"Gamma {g_lo:.3g}..{g_hi:.3g}, lambda_d = {self.lambda_d:g} N, "
            f"poles {self.poles[0]:.4g}, {self.poles[1]:.4g} 1/s"
        )


def design_period(control_period: float | None) -> float:
    """The ``T`` of the rule: the control period, or `CONTINUOUS_PERIOD`."""
    if control_period is None:
        return CONTINUOUS_PERIOD
    return check.positive(control_period, "control_period")


def trajectory_postures(trajectory: JointTrajectory, n: int = _DESIGN_SAMPLES) -> FloatArray:
    """``n`` postures evenly spread in time along ``trajectory``, shape (n, nq)."""
    return trajectory.sample(np.linspace(0.0, trajectory.duration, n)).q


def damping_loop_gain(model: Robot, Kd: FloatArray, period: float, postures: FloatArray) -> float:
    """``rho = T max over the postures of max eig(M_hat(q)^-1 diag(Kd))``.

    Args:
        model: the controller's model.
        Kd: the damping's diagonal, shape (nv,).
        period: ``T`` [s].
        postures: shape (n, nq).
    """
    K = np.diag(np.asarray(Kd, dtype=float))
    worst = max(
        float(scipy.linalg.eigh(K, model.mass_matrix(q), eigvals_only=True)[-1]) for q in postures
    )
    return period * worst


def parameter_scales(model: Robot, Kd: FloatArray | None = None) -> FloatArray:
    """The size ``s_i`` of each entry of ``theta``, shape (p,).

    Per body of mass ``m``, centre of mass ``c`` and rotational inertia ``I_c`` about it,
    with the length ``r = sqrt(|c|^2 + trace(I_c) / (2 m))``: ``m`` for the mass, ``m r``
    for the first moments and ``m r^2`` for the six inertias about the joint. A viscous
    damping's size is the larger of its value and a tenth of its joint's ``Kd`` (so that
    a damping the URDF leaves at zero still adapts).
    """
    pin_model = model.model
    scales = []
    for j in range(1, pin_model.njoints):
        body = pin_model.inertias[j]
        m = float(body.mass)
        c = np.array(body.lever)
        r = math.sqrt(float(c @ c) + float(np.trace(body.inertia)) / (2.0 * m))
        scales.extend([m, m * r, m * r, m * r] + [m * r * r] * 6)
    damping = model.damping
    floor = np.zeros(model.nv) if Kd is None else 0.1 * np.asarray(Kd, dtype=float)
    scales.extend(np.maximum(damping, floor))
    return np.array(scales)


def design_gains(
    model: Robot,
    trajectory: JointTrajectory | None = None,
    *,
    control_period: float | None = None,
    loop_gain: float = LOOP_GAIN,
    adaptation_rate: float = ADAPTATION_RATE,
    Kd: FloatArray | None = None,
    spec: ArmSpec | None = None,
) -> GainDesign:
    """Gains for every controller and stabilizer of finemotion, from the controller's model.

    Theory: [gains designed from the model][gains-designed-from-the-model].

    Args:
        model: the controller's model (its belief, not the true arm).
        trajectory: the desired motion: the design holds at its postures (41 in time) and
            scales the adaptation on its regressor. ``None``: the model's reference posture,
            at rest.
        control_period: the sampling period [s]; ``None`` for continuous control (the rule
            then uses `CONTINUOUS_PERIOD`).
        loop_gain: ``rho*``, in (0, 2).
        adaptation_rate: the fastest parameter combination's convergence rate, >= 0 [1/s]
            (0: no adaptation).
        Kd: a damping to keep, shape (nv,): the adaptation is then designed around it.
        spec: the real arm's figures ([`ArmSpec`][finemotion.ArmSpec]): the period is
            its ``control_period``, and the loops keep their margins for its delay and
            lag, its noise within its rate limit (Theory: [gains for a real
            arm][gains-for-a-real-arm]). An
            [`InfeasibleSpecWarning`][finemotion.InfeasibleSpecWarning] names a figure that
            makes the task infeasible.

    Returns:
        A [`GainDesign`][finemotion.GainDesign]; its fields are the keyword arguments of the
        controllers.

    Raises:
        ConfigError: a non-positive period, a loop gain outside (0, 2), a negative rate.

    Examples:
        >>> import finemotion as fm
        >>> design = fm.design_gains(fm.paper_arm(), control_period=1e-3)
        >>> design.Kd.round(0)    # [N m s/rad]
        array([582.,  72.])
    """
    if not isinstance(model, Robot):
        raise ConfigError(f"model must be a finemotion.Robot, got {model!r}", name="model")
    control_period = _period_of(spec, control_period)
    T = design_period(control_period)
    rho = check.positive(loop_gain, "loop_gain")
    if not rho < HELD_LOOP_BOUND:
        raise ConfigError(
            f"loop_gain must be in (0, {HELD_LOOP_BOUND:g}) for a stable held loop, got {rho}",
            name="loop_gain",
            value=loop_gain,
        )
    rate = check.positive(adaptation_rate, "adaptation_rate", allow_zero=True)
    if trajectory is None:
        postures = model.reference_configuration.reshape(1, -1)
        samples = None
    else:
        samples = trajectory.sample(np.linspace(0.0, trajectory.duration, _DESIGN_SAMPLES))
        postures = samples.q
    lag = loop_delay(spec, T)
    if Kd is None:
        rho = min(rho, DELAY_MARGIN * T / lag)
        D = np.min([effective_inertia(model.mass_matrix(q)) for q in postures], axis=0)
        Kd = D * (rho / damping_loop_gain(model, D, T, postures))
        bandwidth = None
        if spec is not None:
            bandwidth, Kd = _within_rate(spec, model, Kd)
            Kd = _within_rate_of_tracking(spec, model, Kd, TRACKING_GAIN / T)
            rho = damping_loop_gain(model, Kd, T, postures)
    else:
        Kd = check.vector(Kd, model.nv, "Kd")
        rho = damping_loop_gain(model, Kd, T, postures)
        bandwidth = None if spec is None else design_observer_bandwidth(spec, model, Kd)
    if spec is not None and trajectory is not None:
        _check_feasible(spec, model, trajectory, samples)
    scales = parameter_scales(model, Kd)
    gamma = 0.0
    if rate > 0.0:
        gamma = rate / _fastest_adaptation(model, Kd, scales, postures, samples)
    return GainDesign(
        control_period=control_period,
        period=T,
        Kd=_frozen(Kd),
        alpha=TRACKING_GAIN / T,
        Gamma=_frozen(gamma * scales**2),
        lambda_d=0.0,
        poles=design_poles(control_period, lag),
        stabilizer=design_stabilizer(
            control_period,
            loop_delay=lag,
            disturbance_cutoff=None
            if spec is None or bandwidth is None
            else design_disturbance_cutoff(spec, model, trajectory, bandwidth, postures),
        ),
        loop_gain=rho,
        adaptation_rate=rate,
        scales=_frozen(scales),
        gamma=gamma,
        spec=spec,
        loop_delay=lag,
        observer_bandwidth=bandwidth,
    )


def _period_of(spec: ArmSpec | None, control_period: float | None) -> float | None:
    """The control period: the spec's, which a different ``control_period`` contradicts."""
    if spec is None:
        return control_period
    if not isinstance(spec, ArmSpec):
        raise ConfigError(f"spec must be a finemotion.ArmSpec, got {spec!r}", name="spec")
    if control_period is not None and control_period != spec.control_period:
        raise ConfigError(
            f"control_period = {control_period!r} s contradicts the spec's "
            f"{spec.control_period!r} s: give one of them",
            name="control_period",
            value=control_period,
        )
    return spec.control_period


def loop_delay(spec: ArmSpec | None, period: float) -> float:
    """``tau_l``, the loop's lag the design allows for [s]: the hold's ``T / 2``, plus the
    spec's delay ``d T`` and actuator lag (the front end predicts across them, on a model
    that is not the arm: the design keeps the margin as if it did not)."""
    if spec is None:
        return 0.5 * period
    return period * (0.5 + spec.delay_periods) + spec.actuator_lag


def _encoder_steps(spec: ArmSpec, model: Robot) -> FloatArray:
    """One encoder count per joint [rad, or m on a prismatic joint] (0: exact)."""
    from finemotion._joints import joint_kind

    counts = spec.counts_per_revolution
    steps = np.zeros(model.nv)
    if counts is None:
        return steps
    pin_model = model.model
    for j in range(1, pin_model.njoints):
        joint = pin_model.joints[j]
        per_unit = 1.0 if joint_kind(pin_model, j) == "prismatic" else 2.0 * math.pi
        steps[joint.idx_v : joint.idx_v + joint.nv] = per_unit / counts
    return steps


def design_observer_bandwidth(spec: ArmSpec, model: Robot, Kd: FloatArray | None = None) -> float:
    """The front end's observer bandwidth ``f_o`` [Hz]: ``OBSERVER_BANDWIDTH / T``, lowered
    (down to a tenth of it) until the damping's noise, ``sqrt(2) Kd sigma_v`` with
    ``sigma_v`` the observer's velocity noise on the encoders' quantization
    (``Delta / sqrt(12)``), is within `NOISE_SHARE` of the rate budget ``r T``."""
    return _within_rate(spec, model, Kd, lower_kd=False)[0]


def _within_rate(
    spec: ArmSpec, model: Robot, Kd: FloatArray | None, *, lower_kd: bool = True
) -> tuple[float, FloatArray]:
    """The observer bandwidth, and ``Kd`` lowered where its noise still exceeds the
    budget at the lowest bandwidth (`design_observer_bandwidth`)."""
    T = spec.control_period
    bandwidth = OBSERVER_BANDWIDTH / T
    rate = spec.joint_levels(model.nv, model.torque_limits)["torque_rate_limit"]
    sigma_q = _encoder_steps(spec, model) / math.sqrt(12.0)
    Kd = np.zeros(model.nv) if Kd is None else np.asarray(Kd, dtype=float)
    if rate is None or not np.any(sigma_q > 0.0):
        return bandwidth, Kd
    budget = NOISE_SHARE * rate * T
    lowest = 0.1 * bandwidth
    while True:
        noise = math.sqrt(2.0) * Kd * sigma_q * observer_noise(T, bandwidth)
        if np.all(noise <= budget) or bandwidth <= lowest:
            break
        bandwidth = max(lowest, bandwidth / math.sqrt(2.0))
    if lower_kd:
        Kd = np.where(noise > budget, Kd * budget / np.maximum(noise, 1e-300), Kd)
    return bandwidth, Kd


def design_disturbance_cutoff(
    spec: ArmSpec,
    model: Robot,
    trajectory: JointTrajectory | None,
    bandwidth: float,
    postures: FloatArray,
) -> float | None:
    """The sampled stabilizer's disturbance filter ``f_d`` [Hz] on a real arm.

    The one-step estimate differentiates ``phi_dot``: the observer's velocity noise
    ``sigma_v`` (the encoders' quantization through the observer of bandwidth ``f_o``)
    becomes ``sigma_d = sqrt(2) |J_phi sigma_v| / T``. A first-order filter of gain ``g``
    moves by about ``g sigma_d`` per period, a torque change of ``|J_phi,i| m_phi g sigma_d``
    on joint ``i`` (``m_phi = 1 / (J_phi M^-1 J_phi^T)``); ``g`` is the largest that keeps it
    within `DISTURBANCE_SHARE` of ``r_i T`` at every posture, and ``f_d = -ln(1 - g) /
    (2 pi T)``, at most ``f_o``. Without encoders, a rate limit or a constraint: ``None``,
    the one-step estimate (nothing quantized to differentiate).
    """
    T = spec.control_period
    rate = spec.joint_levels(model.nv, model.torque_limits)["torque_rate_limit"]
    task = None if trajectory is None else getattr(trajectory, "task", None)
    sigma_q = _encoder_steps(spec, model) / math.sqrt(12.0)
    if rate is None or task is None or not np.any(sigma_q > 0.0):
        return None
    sigma_v = sigma_q * observer_noise(T, bandwidth)
    budget = DISTURBANCE_SHARE * rate * T
    gain = 1.0
    for q in postures:
        J = np.atleast_2d(task.jacobian(q))
        mobility = J @ np.linalg.solve(model.mass_matrix(q), J.T)
        for row, inverse_mass in zip(J, np.diag(mobility), strict=True):
            sigma_d = math.sqrt(2.0) * float(np.linalg.norm(row * sigma_v)) / T
            torque = np.abs(row) * sigma_d / float(inverse_mass)
            worst = float(np.max(torque / budget))
            if worst > 0.0:
                gain = min(gain, 1.0 / worst)
    if gain >= 1.0:
        return bandwidth
    return min(bandwidth, -math.log(1.0 - gain) / (2.0 * math.pi * T))


def _within_rate_of_tracking(
    spec: ArmSpec, model: Robot, Kd: FloatArray, alpha: float
) -> FloatArray:
    """``Kd`` lowered where the tracking loop would outrun the rate limit: a tracking error
    ``E`` (`RATE_ERROR`) at the loop's rate ``alpha`` asks the damping for a torque rate of
    about ``Kd alpha^2 E``, which must stay within ``r``."""
    rate = spec.joint_levels(model.nv, model.torque_limits)["torque_rate_limit"]
    if rate is None:
        return Kd
    return np.minimum(Kd, rate / (alpha * alpha * RATE_ERROR))


def _check_feasible(spec: ArmSpec, model: Robot, trajectory: JointTrajectory, samples: Any) -> None:
    """Warn ([`InfeasibleSpecWarning`][finemotion.InfeasibleSpecWarning]) when the encoders
    are too coarse for the clearance (the tool moves more than the clearance per count),
    or the motion's torque (the model's inverse dynamics along the plan) exceeds the
    limits or its rate the rate limit."""
    import pinocchio as pin

    levels = spec.joint_levels(model.nv, model.torque_limits)
    task = getattr(trajectory, "task", None)
    steps = _encoder_steps(spec, model)
    if task is not None and np.any(steps > 0.0):
        worst = 0.0
        for q in samples.q:
            J = model.tool_jacobian(q)
            worst = max(worst, float(np.linalg.norm(J, axis=0) @ steps))
        clearance = float(task.delta)
        if worst > clearance:
            counts = int(spec.counts_per_revolution or 0)
            needed = int(2 ** math.ceil(math.log2(counts * worst / (0.1 * clearance))))
            warnings.warn(
                InfeasibleSpecWarning(
                    f"counts_per_revolution = {counts} moves the tool up to {worst:.3g} m per "
                    f"count, more than the {clearance:g} m clearance: the band may not hold "
                    f"(it rests on the observer resolving below one count); {needed} counts "
                    "per revolution would put a count under a tenth of the clearance",
                    figure="counts_per_revolution",
                    needed=needed,
                ),
                stacklevel=3,
            )
    pin_model = model.model
    data = pin_model.createData()
    torques = np.array(
        [
            pin.rnea(pin_model, data, q, v, a)
            for q, v, a in zip(samples.q, samples.v, samples.a, strict=True)
        ]
    )
    limits = levels["torque_limits"]
    peak = np.abs(torques).max(axis=0)
    if limits is not None and np.any(peak > limits):
        warnings.warn(
            InfeasibleSpecWarning(
                f"torque_limits = {np.round(limits, 6).tolist()} N m are below the motion's "
                f"own torques, {np.round(peak, 3).tolist()} N m (the model along the plan): "
                "limits of at least these, or a slower or lighter task, would make it feasible",
                figure="torque_limits",
                needed=np.round(peak, 3).tolist(),
            ),
            stacklevel=3,
        )
    rate = levels["torque_rate_limit"]
    dt = float(np.diff(samples.t).min()) if samples.t.size > 1 else 0.0
    if rate is not None and dt > 0.0:
        rates = np.abs(np.diff(torques, axis=0)).max(axis=0) / dt
        if np.any(rates > rate):
            warnings.warn(
                InfeasibleSpecWarning(
                    f"torque_rate_limit = {np.round(rate, 6).tolist()} N m/s is below the "
                    f"motion's own torque rate, {np.round(rates, 3).tolist()} N m/s: a rate "
                    "limit of at least this, or a smoother task, would make it feasible",
                    figure="torque_rate_limit",
                    needed=np.round(rates, 3).tolist(),
                ),
                stacklevel=3,
            )


def fill_in(
    model: Robot,
    trajectory: JointTrajectory,
    control_period: float | None,
    given: dict[str, Any],
    spec: ArmSpec | None = None,
) -> tuple[dict[str, Any], GainDesign | None, tuple[str, ...]]:
    """A controller's gains: the ones ``given``, the others (``None``) designed.

    Args:
        given: gain name -> value or ``None``; names are [`GainDesign`][finemotion.GainDesign]
            fields
            (``Kd``, ``Gamma``, ``alpha``, ``Lambda``, ``lambda_d``, ``stabilizer``).

    Returns:
        The gains, the design (``None`` when every gain was given), and the names it filled.
    """
    designed = tuple(name for name, value in given.items() if value is None)
    if not designed:
        return dict(given), None, ()
    Kd = given.get("Kd")
    design = design_gains(
        model,
        trajectory,
        control_period=control_period,
        Kd=None if Kd is None else _kd_vector(Kd, model.nv),
        spec=spec,
    )
    gains = {k: getattr(design, k) if v is None else v for k, v in given.items()}
    return gains, design, designed


def _kd_vector(Kd: Any, nv: int) -> FloatArray:
    return check.diagonal_gain(Kd, nv, "Kd")


def design_poles(control_period: float | None, lag: float | None = None) -> tuple[float, float]:
    """Computed torque's poles for the period: ``-0.24 / T`` and ``-0.25 / T`` [1/s], both
    scaled down so that the faster one keeps ``|p| tau_l <= DELAY_MARGIN`` for a loop lag
    ``lag`` [s] (``None``: the hold's, ``T / 2``)."""
    T = design_period(control_period)
    fastest = max(_POLE_GAINS) / T
    scale = 1.0 if lag is None else min(1.0, DELAY_MARGIN / (fastest * lag))
    return (-scale * _POLE_GAINS[0] / T, -scale * _POLE_GAINS[1] / T)


def design_stabilizer(
    control_period: float | None,
    *,
    compensation: float = 1.0,
    delay_periods: int = 0,
    loop_delay: float | None = None,
    disturbance_cutoff: float | None = None,
) -> SampledSlidingModeStabilizer:
    """The sampled sliding-mode stabilizer at the period (`CONTINUOUS_PERIOD` when
    continuous), ``a = nu = min(10, 0.1 / T)`` [1/s], ``b = 50`` m/s^2, its layer's loop
    gain 0.5, lowered to ``LAYER_MARGIN T / tau_l`` for a loop lag ``loop_delay`` [s];
    ``compensation``, ``delay_periods`` and ``disturbance_cutoff`` are the stabilizer's
    options."""
    T = design_period(control_period)
    slope = min(_STABILIZER_RATE, 0.1 / T)
    gain = 0.5 if loop_delay is None else min(0.5, LAYER_MARGIN * T / loop_delay)
    return SampledSlidingModeStabilizer(
        slope,
        _STABILIZER_SWITCHING,
        slope,
        period=T,
        loop_gain=gain,
        compensation=compensation,
        delay_periods=delay_periods,
        disturbance_cutoff=disturbance_cutoff,
    )


def _fastest_adaptation(
    model: Robot,
    Kd: FloatArray,
    scales: FloatArray,
    postures: FloatArray,
    samples: Any,
) -> float:
    """``max over the postures of max eig(diag(s) Y_r^T Kd^-1 Y_r diag(s))`` on the desired
    motion (``v = v_r = v_d``, ``a_r = a_d``)."""
    pin_model = model.model
    data = pin_model.createData()
    weight = 1.0 / np.sqrt(Kd)
    worst = 0.0
    for k, q in enumerate(postures):
        if samples is None:
            v = a = np.zeros(model.nv)
        else:
            v, a = samples.v[k], samples.a[k]
        Y = slotine_li_regressor(pin_model, data, q, v, v, a)
        W = (weight[:, None] * Y) * scales[None, :]
        worst = max(worst, float(np.linalg.eigvalsh(W @ W.T)[-1]))
    if not worst > 0.0:
        raise ConfigError(
            "the regressor vanishes along the trajectory: nothing to adapt; "
            "give Gamma, or adaptation_rate = 0",
            name="Gamma",
        )
    return worst


def _frozen(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


def check_held_loop(
    gain: str, value: Any, loop_rate: float, period: float | None, *, stacklevel: int = 3
) -> None:
    """Warn ([`UnstableGainWarning`][finemotion.UnstableGainWarning]) when the loop of ``gain``
    held over ``period``
    is unstable: ``period * loop_rate >= 2``. Nothing under continuous control."""
    if period is None:
        return
    rho = period * loop_rate
    if rho < HELD_LOOP_BOUND:
        return
    largest = np.asarray(value, dtype=float) * (HELD_LOOP_BOUND / rho)
    shown = float(largest) if largest.ndim == 0 else np.round(largest, 6).tolist()
    warnings.warn(
        UnstableGainWarning(
            f"{gain} = {_shown(value)} makes the sampled loop unstable at T = {period:g} s: "
            f"rho = T mu = {rho:.3g} >= {HELD_LOOP_BOUND:g}; the largest stable {gain} is "
            f"{shown} (the designed gains keep rho = {LOOP_GAIN:g}: leave {gain} out to use them)",
            gain=gain,
            rho=rho,
            largest_stable=shown,
        ),
        stacklevel=stacklevel,
    )


def _shown(value: Any) -> Any:
    a = np.asarray(value, dtype=float)
    return float(a) if a.ndim == 0 else np.round(a, 6).tolist()
