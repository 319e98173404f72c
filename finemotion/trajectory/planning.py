"""From a Cartesian path on the growth surface to joint trajectories: constrained IK."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.errors import ConfigError, IKError
from finemotion.integration import rk4_step
from finemotion.kinematics import solve_newton
from finemotion.trajectory.joint import SampledJointTrajectory
from finemotion.trajectory.paths import CartesianPath

__all__ = ["MAX_PLAN_SAMPLES", "plan_on_surface"]

_PAD = 3

MAX_PLAN_SAMPLES = 1_000_000
"""The most samples :func:`plan_on_surface` plans (``duration / sample_period``): beyond,
a :class:`~finemotion.ConfigError` is raised before any work (1000 s of path at 1 ms)."""

UNREACHABLE_RESIDUAL = 1e-4
"""A failed solve leaving more than this Cartesian error [m] is reported as unreachable."""

PATH_TOLERANCE = 1e-9
"""Largest ``|Theta(x(t)) - delta|`` of a path sample accepted as on the growth surface [m]."""


def plan_on_surface(
    constraint: Constraint,
    path: CartesianPath,
    *,
    duration: float,
    sample_period: float = 1e-3,
    q_guess: ArrayLike | None = None,
    posture: ArrayLike | None = None,
    posture_gain: float = 1.0,
    damping: float = 1e-6,
    tolerance: float = 1e-10,
    max_iterations: int = 200,
) -> SampledJointTrajectory:
    """Joint trajectory whose tool point follows ``path`` on the constraint's growth surface.

    The first sample solves the tool point onto ``x(0)`` by damped least squares on
    Pinocchio's Jacobian, starting from ``q_guess``, with a posture term in the null space
    of the tool point's Jacobian::

        dq = J^+ e + (I - J^+ J)(posture - q),   J^+ = J^T (J J^T + damping^2 I)^{-1}

    Later samples follow the path by integrating (RK4, one step per sample period) the
    same resolution at the velocity level, ``qdot = J^+ xdot(t) + (I - J^+ J)
    posture_gain (posture - q)``, warm-started from the previous sample, and then
    correct the small remaining Cartesian error with ``J^+ e`` steps until it stops
    decreasing. The samples thus lie on one smooth curve, which
    :class:`SampledJointTrajectory` (a quintic spline) joins, so ``v_d``, ``a_d`` and
    the jerk are consistent derivatives; on the samples ``|phi(q_d)| <= 1e-9`` m and
    ``v_d = Q(q_d) v1d``. Three samples on either side of ``[0, duration]`` (the path
    evaluated there: at rest before the start for the builders' time laws) keep the
    spline's end conditions outside the trajectory. If the constraint has no partition
    yet, it is chosen here over the samples (:meth:`Constraint.choose_partition`). The
    trajectory remembers ``constraint`` as its ``task``, so that every simulation tracking
    it, a baseline's too, is measured against this growth surface.

    Args:
        constraint: the robot, surface and clearance.
        path: the desired tool path, on the growth surface.
        duration: the end time [s].
        sample_period: time between samples [s].
        q_guess: where the first solve starts; default the robot's reference posture.
        posture: the redundancy target; default ``q_guess``.
        posture_gain: how fast the null-space motion pulls towards ``posture`` [1/s].
        damping: the least-squares damping (``damping^2`` added to ``J J^T``).
        tolerance: the largest Cartesian error accepted at a sample [m].
        max_iterations: per sample.

    Raises:
        IKError: at the first sample where the solve fails, with the time, the residual
            and the reason (``'unreachable'``, ``'singular'`` or ``'joint limit'``).
        ConfigError: a path sample off the growth surface, bad arguments.
    """
    robot = constraint.robot
    duration = check.positive(duration, "duration")
    h = check.positive(sample_period, "sample_period")
    if not duration / h <= MAX_PLAN_SAMPLES:
        raise ConfigError(
            f"duration / sample_period = {duration / h:.3g} samples exceeds the planner's "
            f"bound of {MAX_PLAN_SAMPLES:,}: shorten the duration ({duration:g} s) or lengthen "
            f"the sample period ({h:g} s)",
            name="duration",
            value=duration,
        )
    n_steps = max(math.ceil(duration / h - 1e-9), 5)
    times = np.linspace(0.0, duration, n_steps + 1)
    h = float(times[1] - times[0])
    if q_guess is None:
        q = robot.reference_configuration.copy()
    else:
        q = check.vector(q_guess, robot.nq, "q_guess").copy()
    solver = _Solver(
        constraint,
        posture=q.copy() if posture is None else check.vector(posture, robot.nq, "posture"),
        posture_gain=check.positive(posture_gain, "posture_gain", allow_zero=True),
        lam2=check.positive(damping, "damping") ** 2,
        tolerance=check.positive(tolerance, "tolerance"),
        max_iterations=int(max_iterations),
    )
    # PAD samples beyond each end keep the spline's end conditions off [0, duration].
    k_all = np.arange(-_PAD, times.size + _PAD)
    solutions = np.empty((k_all.size, robot.nq))
    x_target = solver.target(path, 0.0)
    q0 = solver.solve(q, x_target, 0.0, with_posture=True)
    for direction, ks in ((1, range(1, times.size + _PAD)), (-1, range(-1, -_PAD - 1, -1))):
        q = q0
        for k in ks:
            t = k * h
            q = solver.rk4(q, path, (k - direction) * h, direction * h)
            q = solver.solve(q, solver.target(path, t), t, with_posture=False)
            if 0 <= k < times.size:
                solver.check_limits(q, t)
            if float(np.abs(constraint.phi(q)).max()) > 1e-10:
                q = constraint.project(q)
            solutions[k + _PAD] = q
    solver.check_limits(q0, 0.0)
    solutions[_PAD] = q0
    inside = solutions[_PAD : _PAD + times.size]
    if constraint.partition is None:
        stride = max(1, times.size // 200)
        constraint.choose_partition(inside[::stride])
    return SampledJointTrajectory(robot, k_all * h, solutions, end_time=duration, task=constraint)


class _Solver:
    """Damped least-squares kinematics of the tool point on a private model and data."""

    def __init__(
        self,
        constraint: Constraint,
        *,
        posture: FloatArray,
        posture_gain: float,
        lam2: float,
        tolerance: float,
        max_iterations: int,
    ) -> None:
        robot = constraint.robot
        self.robot = robot
        self.constraint = constraint
        self.kinematics = robot.tool_kinematics()
        self.posture = posture
        self.gain = posture_gain
        self.lam2 = lam2
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        lower, upper = robot.position_limits
        self.lower, self.upper = lower, upper
        self.bounded = np.isfinite(lower) & np.isfinite(upper) & (robot.nq == robot.nv)
        self.full_rank = self._rank(posture)

    def target(self, path: CartesianPath, t: float) -> FloatArray:
        x = path.position(t)
        if not np.isfinite(x).all():
            raise ConfigError(
                f"the path is not finite at t = {t:.6g} s (x = {x.tolist()}): check its "
                "speed, lengths and pitch",
                name="path",
                value=path,
            )
        surface, delta = self.constraint.surface, self.constraint.delta
        off = float(np.abs(surface.evaluate(x)[0] - delta).max())
        if not off <= PATH_TOLERANCE:
            raise ConfigError(
                f"the path leaves the growth surface at t = {t:.6g} s "
                f"(|Theta(x) - delta| = {off:.3g} m > {PATH_TOLERANCE:g} m)",
                name="path",
                value=path,
            )
        return x

    def _rank(self, q: FloatArray) -> int:
        s = np.linalg.svd(self.kinematics.jacobian(q)[1], compute_uv=False)
        return int(np.sum(s > 1e-6 * s[0])) if s[0] > 0 else 0

    def _pseudo_inverse_apply(self, J: FloatArray, w: FloatArray) -> FloatArray:
        return J.T @ np.linalg.solve(J @ J.T + self.lam2 * np.eye(3), w)

    def velocity(self, q: FloatArray, xdot: FloatArray) -> FloatArray:
        """``J^+ xdot + (I - J^+ J) gain (posture - q)``."""
        J = self.kinematics.jacobian(q)[1]
        pull = self.gain * self.kinematics.difference(q, self.posture)
        return self._pseudo_inverse_apply(J, xdot) + pull - self._pseudo_inverse_apply(J, J @ pull)

    def rk4(self, q: FloatArray, path: CartesianPath, t: float, h: float) -> FloatArray:
        """One RK4 step of the velocity-level resolution from ``t`` to ``t + h``."""
        return rk4_step(
            lambda time, q_k: self.velocity(q_k, path.evaluate(time).xd),
            t,
            q,
            h,
            self.kinematics.integrate,
        )

    def solve(
        self, q: FloatArray, x_target: FloatArray, t: float, *, with_posture: bool
    ) -> FloatArray:
        """Newton steps onto ``x_target``: polished until the error stops decreasing."""
        kinematics = self.kinematics

        def residual(q_k: FloatArray) -> tuple[FloatArray, FloatArray]:
            x, J = kinematics.jacobian(q_k)
            return x_target - x, J

        solved = solve_newton(
            residual,
            q,
            kinematics.integrate,
            tolerance=self.tolerance,
            max_iterations=self.max_iterations,
            damping=math.sqrt(self.lam2),
            posture=(lambda q_k: kinematics.difference(q_k, self.posture))
            if with_posture
            else None,
            polish=True,
        )
        if solved.converged:
            return solved.q
        q, error = solved.q, solved.error
        rank, J = self.full_rank, solved.jacobian
        lost_rank = False
        if rank > 0 and np.isfinite(J).all():
            s = np.linalg.svd(J, compute_uv=False)
            lost_rank = bool(s[rank - 1] < 1e-3 * max(float(s[0]), 1e-12))
        # Far from the target the point is out of reach (the arm ends stretched, hence
        # singular, too); close to it, a lost rank is what stalls the solve.
        reason = "singular" if lost_rank and error <= UNREACHABLE_RESIDUAL else "unreachable"
        raise IKError(
            f"inverse kinematics failed at t = {t:.6g} s: residual {error:.3g} m after "
            f"{self.max_iterations} iterations ({reason}; target {x_target.tolist()})",
            time=t,
            residual=error,
            reason=reason,
            q=q.copy(),
        )

    def check_limits(self, q: FloatArray, t: float) -> None:
        if not np.any(self.bounded):
            return
        outside = self.bounded & ((q < self.lower - 1e-9) | (q > self.upper + 1e-9))
        if np.any(outside):
            j = int(np.flatnonzero(outside)[0])
            raise IKError(
                f"inverse kinematics at t = {t:.6g} s leaves the limits of joint "
                f"'{self.robot.joint_names[j]}' (q = {q[j]:.6g}, limits "
                f"[{self.lower[j]:.6g}, {self.upper[j]:.6g}]): joint limit",
                time=t,
                residual=0.0,
                reason="joint limit",
                q=q.copy(),
            )
