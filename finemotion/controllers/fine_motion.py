"""The paper's passivity-based adaptive controller for fine motion tasks (§4–5)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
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
from finemotion.dynamics import constrained_multiplier, slotine_li_rigid_body_regressor
from finemotion.errors import ConfigError
from finemotion.frontend import FrontEnd
from finemotion.robot import Robot
from finemotion.spec import ArmSpec
from finemotion.stabilizers.stabilizer import Stabilizer
from finemotion.trajectory.joint import JointSamples, JointTrajectory

__all__ = ["MULTIPLIER_MODES", "FineMotionConfig", "FineMotionController"]

MULTIPLIER_MODES = ("estimate", "initial")
"""Which model gives ``lambda_hat``: the current ``theta_hat``, or the fixed initial guess."""

TRAJECTORY_TOLERANCE = 1e-6
"""Largest ``|phi(q_d(t))|`` [m] accepted for a desired trajectory on the growth surface."""


@dataclass(frozen=True, kw_only=True)
class FineMotionConfig:
    """Gains and options of [`FineMotionController`][finemotion.FineMotionController] (diagonals
    of the gain matrices).

    Theory: [physically consistent adaptation][theory-consistent-adaptation], [robust
        adaptation][robust-adaptation].

    Attributes:
        Kd: (nv,) > 0 [N m s/rad]. Gamma: (p,) >= 0 (0: no adaptation of that entry).
        alpha: (nv - m,) > 0 [1/s]. lambda_d: (m,) desired multiplier [N].
        multiplier: ``'estimate'`` or ``'initial'``.
    """

    Kd: FloatArray
    Gamma: FloatArray
    alpha: FloatArray
    lambda_d: FloatArray
    multiplier: str = "estimate"

    def __post_init__(self) -> None:
        if self.multiplier not in MULTIPLIER_MODES:
            raise ConfigError(
                f"multiplier must be one of {MULTIPLIER_MODES}, got {self.multiplier!r}",
                name="multiplier",
                value=self.multiplier,
            )
        diagonal_gain(self.Kd, self.Kd.size, "Kd")
        diagonal_gain(self.Gamma, self.Gamma.size, "Gamma", allow_zero=True)
        diagonal_gain(self.alpha, self.alpha.size, "alpha")
        check.vector(self.lambda_d, self.lambda_d.size, "lambda_d")

    @property
    def adapts(self) -> bool:
        """Whether any parameter adapts (some ``Gamma > 0``)."""
        return bool(np.any(self.Gamma > 0.0))


class FineMotionController(Controller):
    """Adaptive tracking on the growth surface, with the multiplier that keeps the tool there.

    Theory: [the control and adaptation laws][the-control-and-adaptation-laws], [the stability
        argument][the-stability-argument].

    With the partition ``q = (q1, q2)`` of the constraint (§3) and ``Q``, ``Qdot``
    of the joint-space decomposition (eqs. 12–14)::

        dq1 = q1 - q1d
        v_r = Q (v1d - alpha dq1)                                  (eq. 16)
        a_r = Qdot (v1d - alpha dq1) + Q (a1d - alpha (v1 - v1d))  (exact, no differences)
        S   = v - v_r
        U   = Y_r(q, v, v_r, a_r) theta_hat - Kd S - J_phi^T lambda_d   (eq. 18)
        d/dt theta_hat = -Gamma Y_r^T S                            (eq. 19)

    and ``tau = U + J_phi^T lambda_hat``, where ``lambda_hat`` solves the constrained
    dynamics of the controller's own model (``theta_hat``, or the initial guess) under
    ``U`` so that ``phi_dd = u_cs`` (Remark 2)::

        M_hat qdd + n_hat = U + J_phi^T lambda_hat,   J_phi qdd + gamma = u_cs(phi, phi_dot)

    The state ``z`` is ``theta_hat`` followed by the stabilizer's state.

    Args:
        model: the controller's belief about the arm; its parameters are ``theta_hat(0)``.
        constraint: the growth surface (any robot with the same kinematics).
        trajectory: the desired joint trajectory, on the growth surface.
        control_period: the sampling period the gains are for [s]; ``None`` for
            continuous control.
        Kd: damping gain, scalar or (nv,), > 0 [N m s/rad].
        Gamma: adaptation gain, scalar or (p,), >= 0 (0 switches adaptation off).
        alpha: scalar or (nv - m,), > 0 [1/s].
        lambda_d: the desired multiplier, scalar or (m,) [N].
        stabilizer: the constraint stabilizer (Baumgarte, sliding mode, ...).
        multiplier: ``'estimate'`` (current ``theta_hat``) or ``'initial'`` (fixed guess).
        physically_consistent: use the estimate projected onto the physically consistent
            set (each body's pseudo-inertia positive definite, damping >= 0), so that
            ``M_hat`` stays positive definite and ``lambda_hat`` computable; the state is
            pulled back onto the set at the rate ``(P(theta_hat) - theta_hat) /
            consistency_period`` (docs: Identification and consistent adaptation). On by
            default; ``False`` is the paper's plain gradient law.
        consistency_period: that time [s]; default the control period (1 ms when
            continuous).
        dead_zone: ``eps`` [rad/s]: adaptation uses ``S - eps sat(S / eps)`` (0: off).
        leakage: ``sigma``: adds ``-sigma (theta_hat - theta_0)`` (``'sigma'``, [1/s]) or
            ``-sigma |S| (theta_hat - theta_0)`` (``'e'``, [s/rad]) to the adaptation (0: off).
        leakage_kind: ``'sigma'`` or ``'e'``-modification.
        spec: the real arm's figures ([`ArmSpec`][finemotion.ArmSpec]): the gains are
            designed for it, the control period is its own, and the law runs behind the
            front end it needs ([`FrontEnd`][finemotion.FrontEnd]); ``None``: the ideal arm.
        front_end: the front end's options (``None``: as the spec needs); needs ``spec``.

    A gain left out (``None``) is designed by [`design_gains`][finemotion.design_gains] from the
    model, the trajectory and ``control_period``; `design` holds the design and
    `designed` the names it filled in. An explicit ``Kd`` or ``alpha`` whose held
    loop is unstable at ``control_period`` (``T max eig(M_hat^-1 Kd) >= 2``) raises an
    [`UnstableGainWarning`][finemotion.UnstableGainWarning] naming the gain, ``rho`` and the largest
    stable value.

    Raises:
        ConfigError: non-positive gains, wrong sizes, a trajectory off the growth
            surface, an unknown multiplier mode.

    Examples:
        >>> import finemotion as fm
        >>> study = fm.studies.load_study("paper_mirror")     # the paper's mirror task
        >>> setup = fm.studies.build_setup(study.scenario)    # its model, task and plan
        >>> controller = fm.FineMotionController(setup.model, setup.task, setup.trajectory,
        ...                                      control_period=1e-3)
        >>> controller.design.Kd.round(0)    # designed from the model [N m s/rad]
        array([3170.,  713.])
    """

    def __init__(
        self,
        model: Robot,
        constraint: Constraint,
        trajectory: JointTrajectory,
        *,
        control_period: float | None = None,
        Kd: ArrayLike | None = None,
        Gamma: ArrayLike | None = None,
        alpha: ArrayLike | None = None,
        lambda_d: ArrayLike | None = None,
        stabilizer: Stabilizer | None = None,
        multiplier: str = "estimate",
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
        if not isinstance(constraint, Constraint):
            raise ConfigError(
                f"constraint must be a finemotion.Constraint, got {constraint!r}",
                name="constraint",
            )
        nv, m = model.nv, constraint.dim
        if constraint.robot.nv != nv:
            raise ConfigError(
                f"the constraint is for an arm with nv = {constraint.robot.nv}, the model has {nv}",
                name="constraint",
            )
        p = model.num_parameters
        given = {
            "Kd": Kd,
            "Gamma": Gamma,
            "alpha": alpha,
            "lambda_d": lambda_d,
            "stabilizer": stabilizer,
        }
        self.design: GainDesign | None
        self.designed: tuple[str, ...]
        gains, self.design, self.designed = fill_in(model, trajectory, control_period, given, spec)
        Kd, Gamma, alpha, lambda_d, stabilizer = gains.values()
        if not isinstance(stabilizer, Stabilizer):
            raise ConfigError(
                f"stabilizer must be a finemotion Stabilizer, got {stabilizer!r}",
                name="stabilizer",
            )
        lam = np.asarray(check.real(lambda_d, "lambda_d"), dtype=float)
        self.config = FineMotionConfig(
            Kd=diagonal_gain(Kd, nv, "Kd"),
            Gamma=diagonal_gain(Gamma, p, "Gamma", allow_zero=True),
            alpha=diagonal_gain(alpha, nv - m, "alpha"),
            lambda_d=check.vector(np.full(m, float(lam)) if lam.ndim == 0 else lam, m, "lambda_d"),
            multiplier=multiplier,
        )
        # A private copy, on the controller's belief, with its own partition: the controller
        # never shares kinematics data, and never changes the constraint it was given.
        self._constraint = constraint.with_partition(
            _partition_for(constraint, trajectory), robot=model
        )
        self._check_trajectory(trajectory)
        self._stabilizer = stabilizer
        self._rates = {
            "Kd": self._damping_rate(self.config.Kd),
            "alpha": float(self.config.alpha.max()),
            "stabilizer": stabilizer.rate(),
        }
        if "Kd" not in self.designed:
            check_held_loop("Kd", Kd, self._rates["Kd"], control_period)
        if "alpha" not in self.designed:
            check_held_loop("alpha", alpha, self._rates["alpha"], control_period)
        self._m = m
        self._p = p
        self._n10 = p - nv
        self._q1 = np.array(self._constraint.q1_indices)
        self._q2 = np.array(self._constraint.q2_indices)
        self._i2 = int(self._q2[0])
        self._theta0 = model.parameters
        self._theta0.flags.writeable = False
        self._adapts = self.config.adapts
        self._estimate = self.config.multiplier == "estimate" and self._adapts
        # Precomputed pieces of the law, so that a step is a few array operations.
        c = self.config
        self._minus_gamma_rb = -c.Gamma[: self._n10]
        self._minus_gamma_b = -c.Gamma[self._n10 :]
        self._damping0 = self._theta0[self._n10 :].copy()
        self._zero_rate = np.zeros(p)
        self._adapting = (c.Gamma > 0.0).astype(float)
        self._consistent = (
            ConsistentProjection(
                (p - nv) // 10,
                nv,
                check.positive(
                    design_period(control_period)
                    if consistency_period is None
                    else consistency_period,
                    "consistency_period",
                ),
            )
            if physically_consistent
            else None
        )
        self._attach_front_end(
            spec, front_end, None if self.design is None else self.design.observer_bandwidth
        )

    def _desired_row(self, s: JointSamples, i: int) -> tuple[FloatArray, ...]:
        """``(q_d, q1d, v1d, v1r_offset, a1r_offset)`` at sample ``i``.

        The q1 rows of the reference are ``v1r = v1r_offset - alpha q1`` and
        ``a1r = a1r_offset - alpha v1``, with ``v1r_offset = v1d + alpha q1d`` and
        ``a1r_offset = a1d + alpha v1d`` (on continuous joints ``v1r_offset = v1d`` and
        the error is taken on the configuration space).
        """
        q1, alpha = self._q1, self.config.alpha
        q1d, v1d, a1d = s.q[i][q1] if self._nq_is_nv else s.q[i][:0], s.v[i][q1], s.a[i][q1]
        v1r_offset = v1d + alpha * q1d if self._nq_is_nv else v1d
        return s.q[i], q1d, v1d, v1r_offset, a1d + alpha * v1d

    # ------------------------------------------------------------------ facts

    @property
    def constraint(self) -> Constraint:
        """The controller's copy of the task constraint."""
        return self._constraint

    @property
    def stabilizer(self) -> Stabilizer:
        """The constraint stabilizer."""
        return self._stabilizer

    @property
    def num_parameters(self) -> int:
        return self._p

    def compiled(self) -> Any:
        if STEP is None:
            return None
        constraint, stabilizer = self._constraint, self._stabilizer
        surface, law = constraint.surface.compiled(), stabilizer.compiled()
        if surface is None or law is None:
            return None
        c = self.config
        out = STEP.FineMotionController()
        out.adaptation = compiled_adaptation(
            c.Kd, c.Gamma, self._theta0, self._consistent, self._robust
        )
        out.alpha = c.alpha
        out.lambda_d = c.lambda_d
        out.damping0 = self._damping0
        out.q1 = [int(i) for i in constraint.q1_indices]
        out.q2 = [int(i) for i in constraint.q2_indices]
        out.adapts = self._adapts
        out.estimate = self._estimate
        out.stabilizer = law
        out.surface = surface
        out.delta = constraint.delta
        out.max_condition = constraint.max_condition
        out.frame = self._robot.tool_kinematics().frame_id
        return out

    def kept_directions(self, q: FloatArray) -> FloatArray:
        """``J_phi(q) M_hat(q)^-1``: the shaping keeps the constraint's acceleration."""
        J = self._constraint.jacobian(q)
        return np.linalg.solve(self._robot.mass_matrix(q), J.T).T

    def describe(self) -> dict[str, Any]:
        return config_dict(
            "fine_motion",
            self.config,
            stabilizer=self._stabilizer.describe(),
            partition=list(self._constraint.q2_indices),
            physically_consistent=self._consistent is not None,
            control_period=self.control_period,
            designed=list(self.designed),
            dead_zone=robust_value(self._robust, "dead_zone"),
            leakage=robust_value(self._robust, "leakage"),
            leakage_kind=self._robust.leakage_kind if self._robust else "sigma",
            **self.front_end_description(),
        )

    def loop_rates(self) -> dict[str, float]:
        return dict(self._rates)

    def _check_trajectory(self, trajectory: JointTrajectory) -> None:
        for t in np.linspace(0.0, trajectory.duration, 11):
            phi = self._constraint.phi(trajectory.evaluate(t).q)
            if float(np.abs(phi).max()) > TRAJECTORY_TOLERANCE:
                raise ConfigError(
                    f"the desired trajectory is off the growth surface at t = {t:.4g} s "
                    f"(|phi(q_d)| = {float(np.abs(phi).max()):.3g} m > "
                    f"{TRAJECTORY_TOLERANCE:g} m): "
                    "plan it with plan_on_surface on this constraint",
                    name="trajectory",
                    value=float(np.abs(phi).max()),
                )

    # ------------------------------------------------------------------ control

    def law_init(self) -> FloatArray:
        return np.concatenate([self._theta0, self._stabilizer.initial_state(self._m)])

    def theta_hat(self, z: FloatArray) -> FloatArray:
        if self._consistent is None:
            return z[..., : self._p]
        return self._consistent.project(z[..., : self._p])

    def law(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray
    ) -> tuple[Command, FloatArray]:
        c = self.config
        alpha = c.alpha
        q_d, q1d, v1d, v1r_offset, a1r_offset = self._desired(t)
        phi, J, Jdot = self._constraint.evaluate_unchecked(q, v)
        condition = self._constraint.checked_condition(J, q)
        q1 = self._q1
        if self._nq_is_nv:
            position = q[q1]
            dq1 = position - q1d
            w = v1r_offset - alpha * position  # = v1d - alpha dq1
        else:
            dq1 = self._error(q, q_d)[q1]
            w = v1d - alpha * dq1
        b = a1r_offset - alpha * v[q1]  # = a1d - alpha (v1 - v1d)
        # v_r = Q w and a_r = Qdot w + Q b, without forming Q: the q1 rows are w and b,
        # the q2 rows follow from J_phi v_r = 0 and J_phi a_r + Jdot_phi v_r = 0.
        v_r = np.empty_like(v)
        a_r = np.empty_like(v)
        v_r[q1] = w
        a_r[q1] = b
        if self._m == 1:
            row = J[0]
            i2 = self._i2
            inverse = -1.0 / row[i2]
            row1 = row[q1]
            v_r[i2] = inverse * row1.dot(w)
            a_r[i2] = inverse * (row1.dot(b) + Jdot[0].dot(v_r))
            phi_dot = J @ v
            gamma = Jdot @ v
        else:
            q2 = self._q2
            J1, J2 = J[:, q1], J[:, q2]
            v_r[q2] = np.linalg.solve(J2, -(J1 @ w))
            a_r[q2] = np.linalg.solve(J2, -(J1 @ b + Jdot @ v_r))
            phi_dot = J @ v
            gamma = Jdot @ v
        S = v - v_r
        n10, p = self._n10, self._p
        if self._consistent is None:
            theta_rb, theta_b = z[:n10], z[n10:p]
        else:
            used = self._consistent.project(z[:p])
            theta_rb, theta_b = used[:n10], used[n10:]
        Y_rb = slotine_li_rigid_body_regressor(self._pin_model, self._pin_data, q, v, v_r, a_r)
        # Y_r theta = Y_rb theta_rb + theta_b * v_r (the viscous columns are diag(v_r)).
        lambda_d = c.lambda_d
        feedforward = Y_rb @ theta_rb + theta_b * v_r - c.Kd * S
        U = feedforward - J[0] * lambda_d[0] if self._m == 1 else feedforward - J.T @ lambda_d
        u_cs, stabilizer_rate = self._stabilizer.evaluate(phi, phi_dot, z[p:])
        lambda_hat = self._multiplier(q, v, U, J, gamma - u_cs, theta_rb, theta_b)
        if self._adapts:
            # d/dt theta_hat = -Gamma Y_r^T S, with Y_r^T S split as (S Y_rb, v_r * S).
            S_a = S if self._robust is None else self._robust.signal(S)
            rate_rb = self._minus_gamma_rb * (S_a @ Y_rb)
            rate_b = self._minus_gamma_b * (v_r * S_a)
            if self._robust is None and self._consistent is None:  # the paper's law
                z_dot = np.concatenate((rate_rb, rate_b, stabilizer_rate))
            else:
                rate = np.concatenate((rate_rb, rate_b))
                if self._robust is not None:
                    rate = rate + self._adapting * self._robust.leak(S, z[:p], self._theta0)
                if self._consistent is not None:
                    rate = rate + self._consistent.pull(z[:p], used)
                z_dot = np.concatenate((rate, stabilizer_rate))
        else:
            z_dot = np.concatenate((self._zero_rate, stabilizer_rate))
        tau = U + J[0] * lambda_hat[0] if self._m == 1 else U + J.T @ lambda_hat
        return Command(tau, lambda_hat, u_cs, S, dq1, condition), z_dot

    def lyapunov(
        self,
        truth: Robot,
        q: FloatArray,
        S: FloatArray,
        tracking_error: FloatArray,
        theta_hat: FloatArray,
    ) -> FloatArray | None:
        """``V = (S^T M S + dtheta^T Gamma^-1 dtheta + dq1^T P dq1) / 2`` (eq. 20), true M, theta.

        Theory: [the stability argument][the-stability-argument].

        ``P = 2 alpha K1`` with ``K1`` the q1 block of ``Kd + B0`` (the true damping);
        entries of ``theta`` with ``Gamma = 0`` do not adapt and are left out (their error
        is constant). ``None`` with the physically consistent projection, whose pull is
        not part of the paper's argument.
        """
        if self._consistent is not None:
            return None
        model = truth.model
        data = model.createData()
        c = self.config
        adapting = c.Gamma > 0.0
        P = 2.0 * c.alpha * (c.Kd + truth.damping)[self._q1]
        d_theta = theta_hat[:, adapting] - truth.parameters[adapting]
        kinetic = np.array(
            [s @ pin.crba(model, data, q_k) @ s for s, q_k in zip(S, q, strict=True)]
        )
        return 0.5 * (
            kinetic.reshape(-1)
            + (d_theta**2 / c.Gamma[adapting]).sum(axis=1)
            + (tracking_error**2 * P).sum(axis=1)
        )

    def _multiplier(
        self,
        q: FloatArray,
        v: FloatArray,
        U: FloatArray,
        J: FloatArray,
        drift: FloatArray,
        theta_rb: FloatArray,
        theta_b: FloatArray,
    ) -> FloatArray:
        """``lambda_hat`` from the controller's model, so that its ``phi_dd = gamma - drift``."""
        model, data = self._pin_model, self._pin_data
        if self._estimate:
            _set_inertias(model, theta_rb)
            damping = theta_b
        else:
            damping = self._damping0
        return constrained_multiplier(model, data, q, v, U - damping * v, J, drift)


def _set_inertias(model: pin.Model, theta_rb: FloatArray) -> None:
    """Write the rigid-body part of ``theta`` into ``model``'s inertias."""
    inertias = model.inertias
    from_parameters = pin.Inertia.FromDynamicParameters
    for j, row in enumerate(theta_rb.reshape(-1, 10), start=1):
        inertias[j] = from_parameters(row)


def _partition_for(constraint: Constraint, trajectory: JointTrajectory) -> tuple[int, ...]:
    """The constraint's partition; without one, that of the task the trajectory was planned
    on when it is the same surface and clearance ([`plan_on_surface`][finemotion.plan_on_surface]
    chose it along the whole path), else the best over 51 samples of the trajectory."""
    if constraint.partition is not None:
        return constraint.partition
    planned = trajectory.task
    if (
        planned is not None
        and planned.partition is not None
        and planned.surface is constraint.surface
        and planned.delta == constraint.delta
        and planned.robot.nv == constraint.robot.nv
    ):
        return planned.partition
    times = np.linspace(0.0, trajectory.duration, 51)
    return constraint.choose_partition([trajectory.evaluate(t).q for t in times])
