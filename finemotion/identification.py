"""Best-guess parameters from excitation runs (paper Remark 3): record, then identify.

[`record_excitation`][finemotion.record_excitation] drives the true arm through ``a sin(w t)``
joint trajectories
under a tracking controller and records joint positions, velocities, torques and
accelerations; [`identify`][finemotion.identify] fits the base parameters by (weighted) least
squares on
the stacked regressor ``Y(q, v, a) theta = tau`` and returns an
[`Identification`][finemotion.Identification].
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import savgol_filter

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.controllers import ComputedTorqueController, Controller
from finemotion.dynamics import BaseParameters
from finemotion.errors import ConfigError
from finemotion.plants import true_plant
from finemotion.robot import Robot
from finemotion.simulation import simulate
from finemotion.trajectory import JointTrajectory, excitation_family

__all__ = [
    "PRIOR_WEIGHT",
    "ExcitationData",
    "Identification",
    "choose_excitation",
    "identify",
    "prediction_rms",
    "record_excitation",
]

SAVGOL_WINDOW = 101
"""Samples in the Savitzky-Golay window that differentiates noisy positions."""
SAVGOL_ORDER = 4
"""Polynomial order of that filter."""


@dataclass(frozen=True, kw_only=True)
class ExcitationData:
    """What excitation runs recorded, stacked over runs, time first.

    Attributes:
        t: (T,) [s]; q: (T, nq); v, a, tau: (T, nv).
        noise_std: the standard deviation of the noise added to q [rad].
        torque_noise_std: that of the noise added to tau [N m].
        runs: the number of runs stacked.
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray
    noise_std: float = 0.0
    torque_noise_std: float = 0.0
    runs: int = 1

    @property
    def samples(self) -> int:
        """The number of samples."""
        return int(self.t.size)


def record_excitation(
    plant_robot: Robot,
    *,
    amplitudes: Sequence[float | ArrayLike],
    frequencies: Sequence[float],
    duration: float,
    q0: ArrayLike | None = None,
    controller: Callable[[JointTrajectory], Controller] | None = None,
    trajectories: Sequence[JointTrajectory] | None = None,
    dt: float = 1e-3,
    noise_std: float = 0.0,
    torque_noise_std: float | None = None,
    rng: np.random.Generator | None = None,
    plant: str = "pinocchio",
) -> ExcitationData:
    """Run the true arm through ``a sin(w t)`` trajectories and record ``q, v, a, tau``.

    One run per (amplitude, frequency) pair ([`excitation_family`][finemotion.excitation_family])
    about ``q0``
    (default the reference posture), or the given ``trajectories``. Without noise the
    accelerations are the simulation's own (the true forward dynamics at the logged
    state and torque). With ``noise_std > 0``, Gaussian noise is added to the logged
    positions [rad] and torques [N m], and ``v`` and ``a`` are the first and second
    derivatives of a Savitzky–Golay fit of the noisy positions (window
    `SAVGOL_WINDOW`, order `SAVGOL_ORDER`), as on a real arm.

    Args:
        plant_robot: the true arm.
        controller: makes the tracking controller for a trajectory; default computed
            torque on ``plant_robot`` with poles (-20, -25).
        dt: the integration and logging step [s].
        rng: random generator for the noise.
        plant: the physics that plays the true arm ([`PLANT_NAMES`][finemotion.plants.PLANT_NAMES]);
            the noise-free accelerations are that plant's own.
    """
    duration = check.positive(duration, "duration")
    noise = check.positive(noise_std, "noise_std", allow_zero=True)
    torque_noise = (
        noise
        if torque_noise_std is None
        else check.positive(torque_noise_std, "torque_noise_std", allow_zero=True)
    )
    center = plant_robot.reference_configuration if q0 is None else q0
    runs = (
        list(trajectories)
        if trajectories is not None
        else excitation_family(plant_robot, center, amplitudes, frequencies, duration=duration)
    )
    if not runs:
        raise ConfigError("give at least one amplitude and one frequency", name="amplitudes")
    make = controller or (
        lambda traj: ComputedTorqueController(plant_robot, traj, poles=(-20.0, -25.0))
    )
    rng = np.random.default_rng() if rng is None else rng
    engine = true_plant(plant, plant_robot)
    parts: dict[str, list[FloatArray]] = {"t": [], "q": [], "v": [], "a": [], "tau": []}
    for trajectory in runs:
        s0 = trajectory.evaluate(0.0)
        result = simulate(
            engine,
            make(trajectory),
            duration=trajectory.duration,
            dt=dt,
            q0=s0.q,
            v0=s0.v,
            task=None,  # an excitation run measures no surface
        )
        if not result.completed:
            raise ConfigError(
                f"an excitation run ended early ({result.status}: {result.message}); "
                "lower the amplitudes or frequencies",
                name="amplitudes",
            )
        q, v, tau = result.q, result.v, result.tau
        a = np.array(
            [
                engine.acceleration(ti, qi, vi, taui)[0]
                for ti, qi, vi, taui in zip(result.t, q, v, tau, strict=True)
            ]
        )
        if noise > 0.0 or torque_noise > 0.0:
            q = q + noise * rng.standard_normal(q.shape)
            tau = tau + torque_noise * rng.standard_normal(tau.shape)
            v = savgol_filter(q, SAVGOL_WINDOW, SAVGOL_ORDER, deriv=1, delta=dt, axis=0)
            a = savgol_filter(q, SAVGOL_WINDOW, SAVGOL_ORDER, deriv=2, delta=dt, axis=0)
            trim = slice(SAVGOL_WINDOW, -SAVGOL_WINDOW)  # the filter's edges are biased
            q, v, a, tau = q[trim], v[trim], a[trim], tau[trim]
            t = result.t[trim]
        else:
            t = result.t
        for key, value in (("t", t), ("q", q), ("v", v), ("a", a), ("tau", tau)):
            parts[key].append(value)
    return ExcitationData(
        t=np.concatenate(parts["t"]),
        q=np.vstack(parts["q"]),
        v=np.vstack(parts["v"]),
        a=np.vstack(parts["a"]),
        tau=np.vstack(parts["tau"]),
        noise_std=noise,
        torque_noise_std=torque_noise,
        runs=len(runs),
    )


@dataclass(frozen=True, kw_only=True)
class Identification:
    """The result of [`identify`][finemotion.identify].

    Attributes:
        parameters: a full ``theta`` (as [`model_parameters`][finemotion.model_parameters] lays it
            out)
            with the identified base values; the unidentifiable directions keep the
            prior's values.
        base: the base-parameter structure used.
        base_parameters: the identified base values, shape (r,).
        condition_number: of the (weighted) stacked base regressor.
        residual_rms: RMS of ``tau - Y theta`` on the data, per joint [N m].
        prior: the robot whose parameters filled the unidentifiable directions.
    """

    parameters: FloatArray
    base: BaseParameters
    base_parameters: FloatArray
    condition_number: float
    residual_rms: FloatArray
    prior: Robot = field(repr=False)

    @property
    def robot(self) -> Robot:
        """A ``Robot`` carrying the estimate.

        Viscous coefficients within 1e-9 below zero (rounding of a true zero) are set to
        zero.

        Raises:
            ConfigError: the estimate is not a physical arm (a non-positive mass or a
                negative damping).
        """
        theta = self.parameters.copy()
        nv = self.prior.nv
        damping = theta[-nv:]
        damping[(damping < 0.0) & (damping > -1e-9)] = 0.0
        return self.prior.with_parameters(theta)

    def prediction_rms(self, data: ExcitationData) -> FloatArray:
        """RMS torque-prediction error of the estimate on (held-out) data, per joint [N m]."""
        return prediction_rms(self.prior, self.parameters, data)


def _stack(robot: Robot, data: ExcitationData) -> tuple[FloatArray, FloatArray]:
    rows = [robot.regressor(q, v, a) for q, v, a in zip(data.q, data.v, data.a, strict=True)]
    return np.vstack(rows), data.tau.reshape(-1)


def prediction_rms(robot: Robot, theta: ArrayLike, data: ExcitationData) -> FloatArray:
    """RMS of ``tau - Y(q, v, a) theta`` over the data, per joint [N m]."""
    theta = check.vector(theta, robot.num_parameters, "theta")
    W, y = _stack(robot, data)
    error = (y - W @ theta).reshape(-1, robot.nv)
    return np.sqrt(np.mean(error**2, axis=0))


def _log_cholesky_of(theta_body: FloatArray) -> FloatArray:
    """The log-Cholesky parameters of one physically consistent body (a small fit)."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    def residual(eta: FloatArray) -> FloatArray:
        return pin.LogCholeskyParameters(eta).toDynamicParameters() - theta_body

    def jacobian(eta: FloatArray) -> FloatArray:
        return np.array(pin.LogCholeskyParameters(eta).calculateJacobian())

    fit = least_squares(residual, np.zeros(10), jac=jacobian, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    return np.asarray(fit.x)


PRIOR_WEIGHT = 1e-6
"""Weight of ``|eta - eta_prior|^2`` in the physically consistent fit (fixes the directions
no data can see)."""


def _identify_consistent(
    robot: Robot, W: FloatArray, y: FloatArray, scale: FloatArray
) -> FloatArray:
    """Least squares over log-Cholesky parameters: every body stays physically valid."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    nv = robot.nv
    prior = robot.parameters
    n_bodies = (prior.size - nv) // 10
    eta0 = np.concatenate([_log_cholesky_of(prior[10 * j : 10 * j + 10]) for j in range(n_bodies)])
    x0 = np.concatenate([eta0, prior[-nv:]])
    Ws = W * scale[:, None]
    ys = y * scale
    weight = np.sqrt(PRIOR_WEIGHT) * max(1.0, float(np.abs(Ws).max()))

    def theta_of(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        theta = np.empty(prior.size)
        jac = np.zeros((prior.size, x.size))
        for j in range(n_bodies):
            lc = pin.LogCholeskyParameters(x[10 * j : 10 * j + 10])
            theta[10 * j : 10 * j + 10] = lc.toDynamicParameters()
            jac[10 * j : 10 * j + 10, 10 * j : 10 * j + 10] = lc.calculateJacobian()
        theta[-nv:] = x[-nv:]
        jac[-nv:, -nv:] = np.eye(nv)
        return theta, jac

    def residual(x: FloatArray) -> FloatArray:
        theta, _ = theta_of(x)
        return np.concatenate([Ws @ theta - ys, weight * (x[:-nv] - eta0)])

    def jacobian(x: FloatArray) -> FloatArray:
        _, jac = theta_of(x)
        prior_rows = np.zeros((x.size - nv, x.size))
        prior_rows[:, :-nv] = weight * np.eye(x.size - nv)
        return np.vstack([Ws @ jac, prior_rows])

    lower = np.concatenate([np.full(x0.size - nv, -np.inf), np.zeros(nv)])
    fit = least_squares(residual, x0, jac=jacobian, bounds=(lower, np.inf), xtol=1e-12, ftol=1e-12)
    return theta_of(np.asarray(fit.x))[0]


def choose_excitation(
    robot: Robot,
    *,
    q0: ArrayLike,
    amplitudes: Sequence[float],
    frequencies: Sequence[float],
    runs: int = 2,
    duration: float = 3.0,
    samples: int = 200,
) -> tuple[list[float], list[float], float]:
    """The amplitudes and frequencies whose ``a sin(w t)`` runs excite the base parameters best.

    Tries every choice of ``runs`` amplitudes and ``runs`` frequencies from the candidates,
    drops those that leave the joint limits, and keeps the one whose stacked base
    regressor (on the desired ``q_d, v_d, a_d`` at ``samples`` times per run) has the
    smallest condition number.

    Returns:
        ``(amplitudes, frequencies, condition_number)``.

    Raises:
        ConfigError: every candidate leaves the joint limits.
    """
    from itertools import combinations

    base = robot.base_parameters()
    lower, upper = robot.position_limits
    times = np.linspace(0.0, duration, samples)
    best: tuple[list[float], list[float], float] | None = None
    for amps in combinations(sorted(amplitudes), min(runs, len(amplitudes))):
        for freqs in combinations(sorted(frequencies), min(runs, len(frequencies))):
            family = excitation_family(robot, q0, list(amps), list(freqs), duration=duration)
            rows = []
            inside = True
            for trajectory in family:
                s = trajectory.sample(times)
                if np.any(s.q < lower) or np.any(s.q > upper):
                    inside = False
                    break
                rows += [robot.regressor(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)]
            if not inside:
                continue
            condition = float(np.linalg.cond(base.reduce(np.vstack(rows))))
            if best is None or condition < best[2]:
                best = (list(amps), list(freqs), condition)
    if best is None:
        raise ConfigError(
            "every candidate excitation leaves the joint limits; give smaller amplitudes",
            name="amplitudes",
            value=list(amplitudes),
        )
    return best


def identify(
    robot: Robot,
    data: ExcitationData,
    *,
    method: str = "least_squares",
    physically_consistent: bool = False,
    weights: ArrayLike | None = None,
    tolerance: float = 1e-10,
) -> Identification:
    """Fit the base parameters of ``robot`` to recorded data by weighted least squares.

    ``Y(q, v, a) theta = tau`` stacked over every sample, reduced to the base columns
    ([`Robot.base_parameters`][finemotion.Robot.base_parameters], pivoted QR at ``tolerance``),
    each joint's rows scaled
    by ``weights`` (e.g. the inverse of its torque-noise level; default equal).

    Args:
        robot: the arm's structure, and the prior for the unidentifiable directions.
        data: from [`record_excitation`][finemotion.record_excitation].
        method: ``"least_squares"``.
        physically_consistent: fit each body's log-Cholesky parameters instead
            (``pin.LogCholeskyParameters``, scipy's ``least_squares``, a weak pull of
            `PRIOR_WEIGHT` towards the prior for the unseen directions, damping
            bounded at 0): every body's pseudo-inertia is positive definite, so the
            estimate is a valid robot (positive masses, triangle inequalities).
        weights: per-joint weights, shape (nv,), > 0.

    Raises:
        ConfigError: an unknown method, too few samples for the base parameters.
    """
    if method != "least_squares":
        raise ConfigError(
            f"method must be 'least_squares', got {method!r}", name="method", value=method
        )
    base = robot.base_parameters(tolerance=tolerance)
    W, y = _stack(robot, data)
    w = np.ones(robot.nv) if weights is None else check.vector(weights, robot.nv, "weights")
    if np.any(w <= 0):
        raise ConfigError(f"weights must be > 0, got {w.tolist()}", name="weights", value=w)
    scale = np.tile(w, data.samples)
    Wb = base.reduce(W) * scale[:, None]
    if Wb.shape[0] < Wb.shape[1]:
        raise ConfigError(
            f"{data.samples} samples give {Wb.shape[0]} equations for "
            f"{Wb.shape[1]} base parameters",
            name="data",
        )
    prior = robot.parameters
    if physically_consistent:
        theta = _identify_consistent(robot, W, y, scale)
        solution = base.base_values(theta)
    else:
        solution, *_ = np.linalg.lstsq(Wb, y * scale, rcond=None)
        theta = prior.copy()
        # Keep the prior's dependent values; give the independent ones what the base needs.
        theta[base.independent] = solution - base.beta @ prior[base.dependent]
    residual = (y - W @ theta).reshape(-1, robot.nv)
    return Identification(
        parameters=theta,
        base=base,
        base_parameters=solution,
        condition_number=float(np.linalg.cond(Wb)),
        residual_rms=np.sqrt(np.mean(residual**2, axis=0)),
        prior=robot,
    )
