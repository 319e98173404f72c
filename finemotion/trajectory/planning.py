"""From a Cartesian path on the growth surface to joint trajectories: constrained IK."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._joints import JointLimits, spread_configurations
from finemotion._ties import first_of_nearest
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.errors import ConfigError, IKError
from finemotion.integration import rk4_step
from finemotion.kinematics import NewtonResult, solve_newton
from finemotion.trajectory.joint import SampledJointTrajectory
from finemotion.trajectory.paths import CartesianPath

__all__ = ["MAX_PLAN_SAMPLES", "plan_on_surface"]

_PAD = 3

MAX_PLAN_SAMPLES = 1_000_000
"""The most samples [`plan_on_surface`][finemotion.plan_on_surface] plans (``duration /
sample_period``): beyond,
a [`ConfigError`][finemotion.ConfigError] is raised before any work (1000 s of path at 1 ms)."""

UNREACHABLE_RESIDUAL = 1e-4
"""A failed solve leaving more than this Cartesian error [m] from every start is reported
as unreachable."""

IK_STARTS = 8
"""How many starts spread within the joint limits the first solve tries after the guess."""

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
    ik_starts: int = IK_STARTS,
) -> SampledJointTrajectory:
    """Joint trajectory whose tool point follows ``path`` on the constraint's growth surface.

    The first sample solves the tool point onto ``x(0)`` by damped least squares on
    Pinocchio's Jacobian, with a posture term in the null space of the tool point's
    Jacobian::

        dq = J^+ e + (I - J^+ J)(posture - q),   J^+ = J^T (J J^T + damping^2 I)^{-1}

    It starts from ``q_guess`` and keeps that solution when it converges within the joint
    limits. Otherwise it solves from ``ik_starts`` more starts, the same on every call,
    spread over the joint limits (a low-discrepancy sequence); from each, the iterates
    are clipped to the limits and the null-space term pulls towards that start, so that
    the starts find different solutions. Of those that converge within the limits it
    keeps the one nearest ``q_guess`` (smallest ``|q (-) q_guess|``; distances within
    1e-9 of each other are a tie, which goes to the earlier start, so that rounding cannot
    flip the choice). So a stretched, singular guess (the paper arm's ``q = 0``) still
    finds the arm's posture: with no ``q_guess`` on the paper's mirror task the solution
    nearest ``q = 0`` is elbow up, ``q = (0.548, -1.672)`` rad (the scenario's ``q_guess``
    picks elbow down).

    Later samples follow the path by integrating (RK4, one step per sample period) the
    same resolution at the velocity level, ``qdot = J^+ xdot(t) + (I - J^+ J)
    posture_gain (posture - q)``, warm-started from the previous sample, and then
    correct the small remaining Cartesian error with ``J^+ e`` steps until it stops
    decreasing. The samples thus lie on one smooth curve, which
    [`SampledJointTrajectory`][finemotion.SampledJointTrajectory] (a quintic spline) joins, so
    ``v_d``, ``a_d`` and
    the jerk are consistent derivatives; on the samples ``|phi(q_d)| <= 1e-9`` m and
    ``v_d = Q(q_d) v1d``. Three samples on either side of ``[0, duration]`` (the path
    evaluated there: at rest before the start for the builders' time laws) keep the
    spline's end conditions outside the trajectory. If the constraint has no partition
    yet, it is chosen here over the samples
    ([`Constraint.choose_partition`][finemotion.Constraint.choose_partition]). The
    trajectory remembers ``constraint`` as its ``task``, so that every simulation tracking
    it, a baseline's too, is measured against this growth surface.

    Joint limits are checked joint by joint on every sample in ``[0, duration]``: a
    revolute or prismatic joint's coordinate against its limits; continuous joints
    (``(cos, sin)`` coordinates) have none. A revolute joint's angle counts by its
    equivalents ``q + 2 pi k``: the guess, the posture and the first solution are moved
    by whole turns into the limits (nearest the posture), and a whole trajectory of a
    joint is shifted by the turns that keep every one of its samples within them.

    Args:
        constraint: the robot, surface and clearance.
        path: the desired tool path, on the growth surface.
        duration: the end time [s].
        sample_period: time between samples [s].
        q_guess: where the first solve starts, shape (nq,) (``(cos, sin)`` pairs of
            continuous joints normalized) or joint angles, shape (nv,) [rad]; default the
            robot's reference posture.
        posture: the redundancy target, same forms; default ``q_guess``.
        posture_gain: how fast the null-space motion pulls towards ``posture`` [1/s].
        damping: the least-squares damping (``damping^2`` added to ``J J^T``).
        tolerance: the largest Cartesian error accepted at a sample [m].
        max_iterations: per sample (and per start of the first solve).
        ik_starts: how many spread starts the first solve tries after ``q_guess``
            (0: the guess only).

    Raises:
        IKError: at the first sample where the solve fails, with the time, the residual,
            the start it came from and the reason (``'unreachable'``, ``'singular
            start'``, ``'singular'``, ``'joint limit'`` with the joint, its value and
            limits, or ``'no convergence'``).
        ConfigError: a path sample off the growth surface, bad arguments.

    Examples:
        >>> import numpy as np
        >>> import finemotion as fm
        >>> arm = fm.paper_arm()
        >>> mirror = fm.PlaneSurface(point=[1.2, 0, 0], normal=[-1, 0, 0])
        >>> task = fm.Constraint(arm, mirror, clearance=0.001)
        >>> path = fm.slide_on_plane(mirror, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16,
        ...                          ramp_time=0.5)
        >>> desired = fm.plan_on_surface(task, path, duration=1.0, q_guess=[-0.88, 1.67])
        >>> bool(max(abs(task.phi(q)[0]) for q in desired.sample(np.linspace(0, 1, 11)).q) < 1e-12)
        True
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
    if isinstance(ik_starts, bool) or not isinstance(ik_starts, int) or ik_starts < 0:
        raise ConfigError(
            f"ik_starts must be an integer >= 0 (0: the guess only), got {ik_starts!r}",
            name="ik_starts",
            value=ik_starts,
        )
    n_steps = max(check.steps_of(duration, h), 5)
    times = np.linspace(0.0, duration, n_steps + 1)
    h = float(times[1] - times[0])
    if q_guess is None:
        guess = robot.as_configuration(robot.reference_configuration, "reference_configuration")
    else:
        guess = robot.as_configuration(q_guess, "q_guess")
    solver = _Solver(
        constraint,
        posture=guess if posture is None else robot.as_configuration(posture, "posture"),
        posture_gain=check.positive(posture_gain, "posture_gain", allow_zero=True),
        lam2=check.positive(damping, "damping") ** 2,
        tolerance=check.positive(tolerance, "tolerance"),
        max_iterations=int(max_iterations),
    )
    # PAD samples beyond each end keep the spline's end conditions off [0, duration].
    k_all = np.arange(-_PAD, times.size + _PAD)
    solutions = np.empty((k_all.size, robot.nq))
    q0 = solver.first_posture(guess, solver.target(path, 0.0), ik_starts)
    turns = _Turns(solver.limits, q0)
    for direction, ks in ((1, range(1, times.size + _PAD)), (-1, range(-1, -_PAD - 1, -1))):
        q = q0
        for k in ks:
            t = k * h
            q = solver.rk4(q, path, (k - direction) * h, direction * h)
            q = solver.solve(q, solver.target(path, t), t, with_posture=False)
            if float(np.abs(constraint.phi(q)).max()) > 1e-10:
                q = constraint.project(q)
            if 0 <= k < times.size:
                turns.track(q, t)
            solutions[k + _PAD] = q
    solutions[_PAD] = q0
    solutions += turns.offsets()
    inside = solutions[_PAD : _PAD + times.size]
    if constraint.partition is None:  # the trajectory's own task: the caller's is left as it is
        stride = max(1, times.size // 200)
        constraint = constraint.with_partition(constraint.choose_partition(inside[::stride]))
    return SampledJointTrajectory(robot, k_all * h, solutions, end_time=duration, task=constraint)


@dataclass(frozen=True)
class _Attempt:
    """One start of the first solve: where it began, what Newton ended with, and the
    solution moved by whole turns into the limits (``limit``: the joint still outside)."""

    start: FloatArray
    solved: NewtonResult
    q: FloatArray
    limit: int | None

    @property
    def accepted(self) -> bool:
        return self.solved.converged and self.limit is None


class _Turns:
    """The whole turns ``k`` by which each limited joint's samples may be shifted so that
    every sample so far lies within its limits (``k = 0`` alone for prismatic joints)."""

    def __init__(self, limits: JointLimits, q0: FloatArray) -> None:
        self.limits = limits
        self.nq = q0.size
        self.k_min, self.k_max = limits.turns(q0)

    def _nearest_zero(self) -> FloatArray:
        return np.clip(0.0, self.k_min, self.k_max)

    def track(self, q: FloatArray, t: float) -> None:
        """Narrow the ranges by sample ``q`` at time ``t`` [s].

        Raises:
            IKError: a joint has no shift that keeps all its samples within its limits.
        """
        if not self.limits.names:
            return
        k_min, k_max = self.limits.turns(q)
        k_min, k_max = np.maximum(self.k_min, k_min), np.minimum(self.k_max, k_max)
        empty = np.flatnonzero(k_min > k_max)
        if empty.size:
            j = int(empty[0])
            limits = self.limits
            value = float(q[limits.index[j]] + 2.0 * math.pi * self._nearest_zero()[j])
            raise IKError(
                f"inverse kinematics at t = {t:.6g} s leaves the limits of "
                f"{limits.describe(j, value)}: joint limit",
                time=t,
                residual=0.0,
                reason="joint limit",
                q=q.copy(),
                joint=limits.names[j],
                value=value,
                limits=(float(limits.lower[j]), float(limits.upper[j])),
            )
        self.k_min, self.k_max = k_min, k_max

    def offsets(self) -> FloatArray:
        """The shift of every coordinate, shape (nq,) [rad]: the turns nearest zero."""
        shift = np.zeros(self.nq)
        shift[self.limits.index] = 2.0 * math.pi * self._nearest_zero()
        return shift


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
        self.limits = JointLimits(self.kinematics.model)
        self.posture = self.limits.wrapped(posture, posture)
        self.gain = posture_gain
        self.lam2 = lam2
        self.tolerance = tolerance
        self.max_iterations = max_iterations
        self._generic_rank: int | None = None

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

    def _rank(self, J: FloatArray) -> int:
        if J.size == 0 or not np.isfinite(J).all():
            return 0
        s = np.linalg.svd(J, compute_uv=False)
        return int(np.sum(s > 1e-6 * s[0])) if s[0] > 0 else 0

    @property
    def generic_rank(self) -> int:
        """The tool point Jacobian's rank away from singularities: the largest over
        postures spread within the limits."""
        if self._generic_rank is None:
            spread = spread_configurations(self.kinematics.model, self.posture, IK_STARTS)
            self._generic_rank = max(
                self._rank(self.kinematics.jacobian(q)[1]) for q in [self.posture, *spread]
            )
        return self._generic_rank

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

    def _newton(
        self,
        q: FloatArray,
        x_target: FloatArray,
        *,
        with_posture: bool,
        posture: FloatArray | None = None,
        clamp: bool = False,
        backtrack: bool = False,
    ) -> NewtonResult:
        """Newton steps onto ``x_target``: polished until the error stops decreasing;
        with ``clamp``, each iterate's limited joints clipped into their limits."""
        kinematics = self.kinematics
        target = self.posture if posture is None else posture
        limits = self.limits

        def clamped(q_k: FloatArray, dq: FloatArray) -> FloatArray:
            return limits.clamped(kinematics.integrate(q_k, dq))

        def residual(q_k: FloatArray) -> tuple[FloatArray, FloatArray]:
            x, J = kinematics.jacobian(q_k)
            return x_target - x, J

        return solve_newton(
            residual,
            q,
            clamped if clamp else kinematics.integrate,
            tolerance=self.tolerance,
            max_iterations=self.max_iterations,
            damping=math.sqrt(self.lam2),
            posture=(lambda q_k: kinematics.difference(q_k, target)) if with_posture else None,
            polish=True,
            backtrack=backtrack,
        )

    def _lost_rank(self, J: FloatArray) -> bool:
        rank = self.generic_rank
        if rank == 0 or not np.isfinite(J).all():
            return False
        s = np.linalg.svd(J, compute_uv=False)
        return bool(s[rank - 1] < 1e-3 * max(float(s[0]), 1e-12))

    def first_posture(self, guess: FloatArray, x_target: FloatArray, starts: int) -> FloatArray:
        """The first sample: from ``guess``, then from ``starts`` spread starts (see
        [`plan_on_surface`][finemotion.plan_on_surface]), within the joint limits.

        Raises:
            IKError: no start converges within the limits; the reason says why.
        """
        limits, kinematics = self.limits, self.kinematics
        begin = limits.wrapped(guess, self.posture)
        spread = spread_configurations(kinematics.model, begin, starts)
        attempts: list[_Attempt] = []
        for start in [begin, *spread]:
            # From far away, with steps that decrease the residual (see solve_newton).
            if start is begin:
                solved = self._newton(start, x_target, with_posture=True, backtrack=True)
            else:  # clipped to the limits and pulled towards itself: its own solution
                solved = self._newton(
                    start, x_target, with_posture=True, posture=start, clamp=True, backtrack=True
                )
            q = limits.wrapped(solved.q, self.posture) if solved.converged else solved.q
            attempt = _Attempt(start, solved, q, limits.violation(q) if solved.converged else None)
            if attempt.accepted and not attempts:
                return q
            attempts.append(attempt)
        accepted = [a for a in attempts if a.accepted]
        if accepted:
            distances = [self._distance(begin, a.q) for a in accepted]
            return accepted[first_of_nearest(distances)].q
        raise self._first_failure(attempts, x_target)

    def _distance(self, guess: FloatArray, q: FloatArray) -> float:
        return float(np.linalg.norm(self.kinematics.difference(guess, q)))

    def _first_failure(self, attempts: list[_Attempt], x_target: FloatArray) -> IKError:
        """Why no start of the first solve (``attempts[0]``: the guess) was kept, as an
        [`IKError`][finemotion.IKError]."""
        guess = attempts[0].start
        origin, reach = self.kinematics.reach()
        distance = float(np.linalg.norm(x_target - origin))
        best = min(range(len(attempts)), key=lambda i: attempts[i].solved.error)
        converged = [i for i, a in enumerate(attempts) if a.solved.converged]
        joint = value = limits = None
        if distance > reach + 1e-9:
            reason = "unreachable"
            detail = (
                f"the target is {distance:.4g} m from the first joint, beyond the arm's "
                f"reach of {reach:.4g} m"
            )
        elif converged:
            reason = "joint limit"
            best = converged[
                first_of_nearest([self._distance(guess, attempts[i].q) for i in converged])
            ]
            # A converged attempt that was not kept has a joint outside its limits.
            j = attempts[best].limit or 0
            joint = self.limits.names[j]
            value = float(attempts[best].q[self.limits.index[j]])
            limits = (float(self.limits.lower[j]), float(self.limits.upper[j]))
            detail = "it converges only outside the limits, nearest the guess at " + (
                self.limits.describe(j, value)
            )
        elif (rank := self._rank(self.kinematics.jacobian(attempts[best].start)[1])) < (
            self.generic_rank
        ):
            reason = "singular start"
            detail = (
                f"the best start's Jacobian is rank deficient (rank {rank} < "
                f"{self.generic_rank}: e.g. a stretched arm) and the solve never left it"
            )
        elif attempts[best].solved.error > UNREACHABLE_RESIDUAL:
            reason = "unreachable"
            detail = f"the residual stays above {UNREACHABLE_RESIDUAL:g} m from every start"
        elif self._lost_rank(attempts[best].solved.jacobian):
            reason = "singular"
            detail = "the solve stalls where the Jacobian loses rank (the workspace's edge)"
        else:
            reason = "no convergence"
            detail = f"no start reaches the tolerance of {self.tolerance:g} m"
        attempt = attempts[best]
        which = "the guess" if best == 0 else f"spread start {best}"
        residual = attempt.solved.error
        tried = "the guess only" if len(attempts) == 1 else f"{len(attempts)} starts tried"
        return IKError(
            f"inverse kinematics failed at t = 0 s ({reason}): {detail}; best residual "
            f"{residual:.3g} m from {which} q = {np.round(attempt.start, 4).tolist()} "
            f"({tried}; target {x_target.tolist()} m)",
            time=0.0,
            residual=residual,
            reason=reason,
            q=attempt.q.copy(),
            start=attempt.start.copy(),
            joint=joint,
            value=value,
            limits=limits,
        )

    def solve(
        self, q: FloatArray, x_target: FloatArray, t: float, *, with_posture: bool
    ) -> FloatArray:
        """Newton steps onto ``x_target`` from the previous sample ``q``.

        Raises:
            IKError: no convergence: ``'singular'`` when close to the target with the
                Jacobian's rank lost, else ``'unreachable'``.
        """
        solved = self._newton(q, x_target, with_posture=with_posture)
        if solved.converged:
            return solved.q
        error = solved.error
        # Far from the target the point is out of reach (the arm ends stretched, hence
        # singular, too); close to it, a lost rank is what stalls the solve.
        lost_rank = self._lost_rank(solved.jacobian)
        reason = "singular" if lost_rank and error <= UNREACHABLE_RESIDUAL else "unreachable"
        raise IKError(
            f"inverse kinematics failed at t = {t:.6g} s: residual {error:.3g} m after "
            f"{self.max_iterations} iterations ({reason}; target {x_target.tolist()})",
            time=t,
            residual=error,
            reason=reason,
            q=solved.q.copy(),
            start=q.copy(),
        )
