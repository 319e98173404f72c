"""The holonomic constraint ``phi(q) = Theta(p(q)) - delta`` and the joint-space decomposition.

Paper §2–3. The growth surface is ``Theta(x) = delta`` at clearance
``delta`` in front of the object (``Theta = 0``). With ``J_phi = [J1 J2]`` split into the
``n - m`` position-controlled joints ``q1`` and the ``m`` joints ``q2``:

- ``Omega = -J2^{-1} J1`` (eq. 12–13), ``Q = P^T [I; Omega]`` (eq. 14), so ``J_phi Q = 0``
  and on the manifold ``v = Q v1``;
- ``Qdot = P^T [0; -J2^{-1} Jdot_phi Q]``, with
  ``Jdot_phi = (Hess(Theta) xdot)^T J_p + dTheta/dx . Jdot_p``;
- ``phi_dd = J_phi qdd + gamma`` with ``gamma = dTheta/dx . a0 + xdot^T Hess(Theta) xdot``.

``P`` is the permutation that puts the ``q2`` joints last; finemotion never builds it and
writes the ``q1`` and ``q2`` rows of ``Q`` in place instead.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._ties import first_of_nearest
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, ProjectionError, SingularConstraintError
from finemotion.kinematics import solve_newton
from finemotion.robot import Robot
from finemotion.surfaces.surface import Surface

__all__ = ["DEFAULT_MAX_CONDITION", "Constraint", "ConstraintState"]

DEFAULT_MAX_CONDITION = 1e6
"""Largest ``|J_phi| |J2^{-1}|`` before the decomposition counts as singular."""

ROUNDING_SINGULAR = 1e12
"""A ``|J_phi| |J2^{-1}|`` beyond which ``J2`` is singular to rounding: the sign of its
determinant is rounding's, so the partition choice treats it as singular."""


@dataclass(frozen=True)
class ConstraintState:
    """Everything about the constraint at one state ``(q, v)``, from one kinematics pass.

    Attributes:
        x: tool point, shape (3,) [m].
        xdot: tool point velocity, shape (3,) [m/s].
        phi: ``phi(q)``, shape (m,) [m].
        phi_dot: ``J_phi v``, shape (m,) [m/s].
        J_phi: shape (m, nv).
        gamma: drift, ``phi_dd = J_phi qdd + gamma``, shape (m,) [m/s^2].
        Jdot_phi: shape (m, nv).
        J_p: the tool point's Jacobian, shape (3, nv).
        Omega: shape (m, nv - m).
        Q: shape (nv, nv - m).
        Qdot: shape (nv, nv - m).
        condition_number: ``|J_phi| |J2^{-1}|``.
    """

    x: FloatArray
    xdot: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    J_phi: FloatArray
    gamma: FloatArray
    Jdot_phi: FloatArray
    J_p: FloatArray
    Omega: FloatArray
    Q: FloatArray
    Qdot: FloatArray
    condition_number: float


class Constraint:
    """A robot's tool point held on a growth surface: ``phi(q) = Theta(p(q)) - delta = 0``.

    Theory: [the growth surface and the constraint][the-growth-surface-and-the-constraint],
    [the joint-space decomposition][theory-decomposition].

    Args:
        robot: the arm; the constraint keeps its own copy of the (kinematic) model, so
            the same constraint serves a plant and a controller whose inertias differ.
        surface: the object's surface ``Theta``.
        clearance: ``delta >= 0``, the distance of the growth surface from the object [m].
        partition: the ``m`` joints of ``q2`` (names or velocity indices); ``None`` lets
            [`choose_partition`][finemotion.Constraint.choose_partition] pick them, or the first
            configuration seen.
        max_condition: the largest ``|J_phi| |J2^{-1}|`` accepted; beyond it
            [`SingularConstraintError`][finemotion.SingularConstraintError] is raised.

    Raises:
        ConfigError: a negative clearance, a surface with ``m >= nv``, a bad partition.

    Examples:
        >>> import finemotion as fm
        >>> arm = fm.paper_arm()
        >>> mirror = fm.PlaneSurface(point=[1.2, 0, 0], normal=[-1, 0, 0])   # free space at x < 1.2
        >>> task = fm.Constraint(arm, mirror, clearance=0.001)
        >>> round(float(task.phi([-0.88, 1.67])[0]), 5)    # [m]: 1.2 mm past the growth surface
        -0.00123
    """

    def __init__(
        self,
        robot: Robot,
        surface: Surface,
        clearance: float,
        *,
        partition: Sequence[str | int] | None = None,
        max_condition: float = DEFAULT_MAX_CONDITION,
    ) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError(f"robot must be a finemotion.Robot, got {robot!r}", name="robot")
        if not isinstance(surface, Surface):
            raise ConfigError(
                f"surface must be a finemotion Surface, got {surface!r}", name="surface"
            )
        self._robot = robot
        self._surface = surface
        self._delta = check.positive(clearance, "clearance", allow_zero=True)
        self._max_condition = check.positive(max_condition, "max_condition")
        self._kinematics = robot.tool_kinematics()
        self._m = surface.dim
        self._nv = robot.nv
        if self._m >= self._nv:
            raise ConfigError(
                f"a surface with m = {self._m} constraints needs an arm with more than "
                f"{self._m} joints; {robot.name} has nv = {self._nv}",
                name="surface",
                value=surface,
            )
        self._partition: tuple[int, ...] | None = None
        if partition is not None:
            self._set_partition(self._resolve(partition))

    # ------------------------------------------------------------------ facts

    @property
    def robot(self) -> Robot:
        """The arm the constraint was built for."""
        return self._robot

    @property
    def surface(self) -> Surface:
        """The object's surface."""
        return self._surface

    @property
    def delta(self) -> float:
        """The clearance ``delta`` of the growth surface [m]."""
        return self._delta

    @property
    def dim(self) -> int:
        """``m``, the number of scalar constraints."""
        return self._m

    @property
    def max_condition(self) -> float:
        """Threshold on ``|J_phi| |J2^{-1}|`` beyond which the decomposition is singular."""
        return self._max_condition

    @property
    def partition(self) -> tuple[int, ...] | None:
        """Velocity indices of the ``q2`` joints, or ``None`` until chosen."""
        return self._partition

    @property
    def q1_indices(self) -> tuple[int, ...]:
        """Velocity indices of the ``n - m`` position-controlled joints ``q1``."""
        partition = self._require_partition(None)
        return tuple(i for i in range(self._nv) if i not in partition)

    @property
    def q2_indices(self) -> tuple[int, ...]:
        """Velocity indices of the ``m`` joints ``q2`` (same as
        [`partition`][finemotion.Constraint.partition])."""
        return self._require_partition(None)

    def __repr__(self) -> str:
        return (
            f"Constraint(robot={self._robot.name!r}, surface={self._surface!r}, "
            f"clearance={self._delta}, partition={self._partition})"
        )

    # ------------------------------------------------------------------ partition

    def _resolve(self, partition: Sequence[str | int]) -> tuple[int, ...]:
        names = self._robot.joint_names
        indices = []
        for item in partition:
            if isinstance(item, str):
                if item not in names:
                    raise ConfigError(
                        f"partition joint '{item}' is not a joint; joints are {list(names)}",
                        name="partition",
                        value=item,
                    )
                model = self._kinematics.model
                joint = model.joints[model.getJointId(item)]
                if joint.nv != 1:
                    raise ConfigError(
                        f"partition joint '{item}' has {joint.nv} velocities; name its indices",
                        name="partition",
                        value=item,
                    )
                indices.append(int(joint.idx_v))
            elif isinstance(item, (int, np.integer)) and 0 <= int(item) < self._nv:
                indices.append(int(item))
            else:
                raise ConfigError(
                    f"partition entry {item!r} must be a joint name or a velocity index in "
                    f"0..{self._nv - 1}",
                    name="partition",
                    value=item,
                )
        if len(indices) != self._m or len(set(indices)) != self._m:
            raise ConfigError(
                f"the partition needs {self._m} distinct joints (m = {self._m}), "
                f"got {list(partition)}",
                name="partition",
                value=partition,
            )
        return tuple(sorted(indices))

    def _set_partition(self, partition: tuple[int, ...]) -> None:
        self._partition = partition
        self._q2 = np.array(partition)
        self._q1 = np.array([i for i in range(self._nv) if i not in partition])
        self._q2_list = list(partition)
        self._q_zeros = np.zeros((self._nv, self._nv - self._m))
        self._q_template = self._q_zeros.copy()
        self._q_template[self._q1, np.arange(self._nv - self._m)] = 1.0
        self._eye1 = np.arange(self._nv - self._m)

    def _require_partition(self, q: FloatArray | None) -> tuple[int, ...]:
        if self._partition is None:
            if q is None:
                raise ConfigError(
                    "no partition yet: name one (Constraint(..., partition=...)), build one with "
                    "constraint.with_partition(constraint.choose_partition(configurations)), or "
                    "evaluate Q at a configuration first",
                    name="partition",
                )
            # A constraint evaluated directly, without one: the best there, from now on.
            self._set_partition(self.choose_partition([q]))
        return cast(tuple[int, ...], self._partition)

    def partition_conditions(
        self, configurations: Iterable[ArrayLike]
    ) -> dict[tuple[int, ...], float]:
        """Each candidate ``q2`` set and its worst ``|J_phi| |J2^{-1}|`` on the configurations.

        A candidate whose ``det J2`` changes sign between configurations passes through a
        singular ``J2`` on the way (however well conditioned the samples are): its worst
        condition is ``inf``; so is one singular to rounding (a condition above
        :data:`ROUNDING_SINGULAR`) at any configuration, whose sign of ``det J2`` rounding
        decides.
        """
        qs = [check.vector(q, self._robot.nq, "configuration") for q in configurations]
        if not qs:
            raise ConfigError("give at least one configuration", name="configurations")
        jacobians = [self._jacobian(q) for q in qs]
        worst = {}
        for combo in itertools.combinations(range(self._nv), self._m):
            columns = list(combo)
            conditions = [_condition(J, columns) for J in jacobians]
            signs = {bool(np.linalg.det(J[:, columns]) > 0.0) for J in jacobians}
            worst[combo] = (
                math.inf
                if len(signs) > 1 or max(conditions) > ROUNDING_SINGULAR
                else max(conditions)
            )
        return worst

    def choose_partition(self, configurations: Iterable[ArrayLike]) -> tuple[int, ...]:
        """The best partition for the configurations: the ``m`` joints whose ``J2`` is best
        conditioned over them (the smallest worst-case ``|J_phi| |J2^{-1}|``). Conditions
        within a relative 1e-9 of the smallest are a tie, which goes to the first candidate
        in joint order (``itertools.combinations`` of the velocity indices), so that
        rounding cannot flip the choice.

        Theory: [the partition choice][the-partition-choice].

        The constraint does not change: build the one with that partition with
        [`with_partition`][finemotion.Constraint.with_partition]. A constraint that has a
        partition returns it (a run never switches partition).

        Raises:
            SingularConstraintError: every candidate is singular at some configuration.
        """
        configurations = list(configurations)
        if self._partition is not None:
            return self._partition
        worst = self.partition_conditions(configurations)
        combos = list(worst)
        best = combos[first_of_nearest([worst[combo] for combo in combos])]
        if not worst[best] <= self._max_condition:
            raise SingularConstraintError(
                f"every choice of q2 joints is singular somewhere on the configurations given "
                f"(best worst-case |J_phi||J2^-1| = {worst[best]:.3g} > {self._max_condition:.3g})",
                q=configurations[0],
                condition_number=worst[best],
                threshold=self._max_condition,
                partition=None,
            )
        return best

    def with_partition(
        self, partition: Sequence[str | int] | None, *, robot: Robot | None = None
    ) -> Constraint:
        """A new constraint on the same surface and clearance with ``partition`` (names or
        velocity indices; ``None``: none yet), on ``robot`` (default: the same arm, e.g. a
        controller's belief in its place). This one does not change."""
        return Constraint(
            self._robot if robot is None else robot,
            self._surface,
            self._delta,
            partition=partition,
            max_condition=self._max_condition,
        )

    # ------------------------------------------------------------------ kinematics

    def _position(self, q: FloatArray) -> FloatArray:
        return self._kinematics.position(q)

    def _jacobian(self, q: FloatArray) -> FloatArray:
        x, J_p = self._kinematics.jacobian(q)
        return self._surface.evaluate(x)[1] @ J_p

    def _second_order(
        self, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """x, xdot, J_p, Jdot_p and the surface's value, gradient and ``Hess @ xdot`` at (q, v)."""
        x, J_p, dJ_p = self._kinematics.second_order(q, v)
        xdot = J_p @ v
        theta, G, HX = self._surface.evaluate_rate(x, xdot)
        return x, xdot, J_p, dJ_p, theta, G, HX

    def phi(self, q: ArrayLike) -> FloatArray:
        """``phi(q) = Theta(p(q)) - delta``, shape (m,) [m] (eq. 1)."""
        q = check.vector(q, self._robot.nq, "q")
        return self._surface.evaluate(self._position(q))[0] - self._delta

    def clearance(self, q: ArrayLike) -> FloatArray:
        """Signed distance from the tool point to the real object's surface, shape (m,) [m]."""
        q = check.vector(q, self._robot.nq, "q")
        return self._surface.clearance(self._position(q).copy())

    def jacobian(self, q: ArrayLike) -> FloatArray:
        """``J_phi = dTheta/dx J_p``, shape (m, nv) (eq. 3)."""
        return self._jacobian(check.vector(q, self._robot.nq, "q"))

    def drift(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``gamma`` with ``phi_dd = J_phi qdd + gamma``, shape (m,) [m/s^2]."""
        q, v = self._state(q, v)
        _, xdot, _, dJ_p, _, G, HX = self._second_order(q, v)
        return G @ (dJ_p @ v) + HX @ xdot

    def jacobian_derivative(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``Jdot_phi = (Hess(Theta) xdot)^T J_p + dTheta/dx Jdot_p``, shape (m, nv)."""
        q, v = self._state(q, v)
        _, _, J_p, dJ_p, _, G, HX = self._second_order(q, v)
        return HX @ J_p + G @ dJ_p

    def condition_number(self, q: ArrayLike) -> float:
        """``|J_phi|_2 |J2^{-1}|_2`` (``inf`` when ``J2`` is singular).

        It is ``cond(J2)`` scaled by how much of ``J_phi`` lies in ``J2`` (for ``m = 1``,
        ``|J_phi| / |J2|``), so it also flags a ``J2`` that is well conditioned but tiny.
        """
        q = check.vector(q, self._robot.nq, "q")
        J = self._jacobian(q)
        return _condition(J, list(self._require_partition(q)))

    def Omega(self, q: ArrayLike) -> FloatArray:
        """``Omega = -J2^{-1} J1``, shape (m, nv - m) (eq. 13)."""
        q = check.vector(q, self._robot.nq, "q")
        return self._omega(q, self._jacobian(q))

    def Q(self, q: ArrayLike) -> FloatArray:
        """``Q = P^T [I; Omega]``, shape (nv, nv - m), with ``J_phi Q = 0`` (eq. 14)."""
        q = check.vector(q, self._robot.nq, "q")
        return self._q_matrix(self._omega(q, self._jacobian(q)))

    def Qdot(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``dQ/dt = P^T [0; -J2^{-1} Jdot_phi Q]``, shape (nv, nv - m)."""
        return self.evaluate(q, v).Qdot

    def evaluate(self, q: ArrayLike, v: ArrayLike) -> ConstraintState:
        """Every constraint quantity at ``(q, v)`` from one kinematics pass.

        Raises:
            SingularConstraintError: ``J2`` is near singular at ``q``.
        """
        q, v = self._state(q, v)
        self._require_partition(q)
        x, xdot, J_p, dJ_p, theta, G, HX = self._second_order(q, v)
        phi, phi_dot, J_phi, gamma, Jdot_phi, Omega, Q, Qdot, condition = self._decompose(
            q, v, xdot, J_p, dJ_p, theta, G, HX
        )
        return ConstraintState(
            x=x.copy(),
            xdot=xdot,
            phi=phi,
            phi_dot=phi_dot,
            J_phi=J_phi,
            gamma=gamma,
            Jdot_phi=Jdot_phi,
            J_p=np.array(J_p),
            Omega=Omega,
            Q=Q,
            Qdot=Qdot,
            condition_number=condition,
        )

    def evaluate_unchecked(
        self, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The hot path of controllers and plants: ``(phi, J_phi, Jdot_phi)`` at ``(q, v)``.

        No argument checks, and no partition needed. ``phi_dot = J_phi v`` and
        ``gamma = Jdot_phi v``; ``Q`` and ``Qdot`` are never formed (a controller lifts its
        reference velocity onto the tangent space directly, see
        `FineMotionController.step`).
        """
        _, _, J_p, dJ_p, theta, G, HX = self._second_order(q, v)
        return theta - self._delta, G @ J_p, HX @ J_p + G @ dJ_p

    def checked_condition(self, J_phi: FloatArray, q: FloatArray) -> float:
        """``|J_phi| |J2^{-1}|`` for the set partition, from a ``J_phi`` already computed.

        The hot-path counterpart of [`condition_number`][finemotion.Constraint.condition_number]
        (no argument checks; the
        partition must be set).

        Raises:
            SingularConstraintError: it exceeds
                [`max_condition`][finemotion.Constraint.max_condition].
        """
        if self._m == 1:
            row = J_phi[0]
            J2 = float(row[self._q2_list[0]])
            condition = math.sqrt(row.dot(row)) / abs(J2) if J2 != 0.0 else math.inf
        else:
            condition = _condition(J_phi, self._q2_list)
        if not condition <= self._max_condition:
            self._omega_from(J_phi, condition, q)  # raises
        return condition

    def _decompose(
        self,
        q: FloatArray,
        v: FloatArray,
        xdot: FloatArray,
        J_p: FloatArray,
        dJ_p: FloatArray,
        theta: FloatArray,
        G: FloatArray,
        HX: FloatArray,
    ) -> tuple[
        FloatArray,
        FloatArray,
        FloatArray,
        FloatArray,
        FloatArray,
        FloatArray,
        FloatArray,
        FloatArray,
        float,
    ]:
        """phi, phi_dot, J_phi, gamma, Jdot_phi, Omega, Q, Qdot and the condition number."""
        Omega: FloatArray
        if self._m == 1:
            # One constraint: rows and scalar divisions (the hot path of m = 1 tasks).
            g = G[0]
            row = g @ J_p
            dot_row = HX[0] @ J_p + g @ dJ_p
            i2 = self._q2_list[0]
            J2 = float(row[i2])
            condition = math.sqrt(row.dot(row)) / abs(J2) if J2 != 0.0 else math.inf
            J_phi = row[None, :]
            if not condition <= self._max_condition:
                self._omega_from(J_phi, condition, q)  # raises
            inverse = -1.0 / J2
            Omega = row[self._q1] * inverse
            Q = self._q_template.copy()
            Q[i2] = Omega
            Qdot = self._q_zeros.copy()
            Qdot[i2] = (dot_row @ Q) * inverse
            phi = theta - self._delta
            return (
                phi,
                np.array([row.dot(v)]),
                J_phi,
                np.array([dot_row.dot(v)]),
                dot_row[None, :],
                Omega[None, :],
                Q,
                Qdot,
                condition,
            )
        J_phi = G @ J_p
        Jdot_phi = HX @ J_p + G @ dJ_p
        condition = _condition(J_phi, self._q2_list)
        Omega = self._omega_from(J_phi, condition, q)
        Q = self._q_matrix(Omega)
        Qdot = np.zeros_like(Q)
        Qdot[self._q2, :] = np.linalg.solve(J_phi[:, self._q2], -(Jdot_phi @ Q))
        return (
            theta - self._delta,
            J_phi @ v,
            J_phi,
            Jdot_phi @ v,  # gamma = dTheta/dx a0 + xdot^T Hess xdot
            Jdot_phi,
            Omega,
            Q,
            Qdot,
            condition,
        )

    def _state(self, q: ArrayLike, v: ArrayLike) -> tuple[FloatArray, FloatArray]:
        return check.vector(q, self._robot.nq, "q"), check.vector(v, self._nv, "v")

    def _omega(self, q: FloatArray, J_phi: FloatArray) -> FloatArray:
        partition = self._require_partition(q)
        return self._omega_from(J_phi, _condition(J_phi, list(partition)), q)

    def _omega_from(self, J_phi: FloatArray, condition: float, q: FloatArray) -> FloatArray:
        if not condition <= self._max_condition:
            raise self.singular_error(q, condition)
        Omega: FloatArray = np.linalg.solve(J_phi[:, self._q2], -J_phi[:, self._q1])
        return Omega

    def singular_error(self, q: FloatArray, condition: float) -> SingularConstraintError:
        """The error of a decomposition too ill-conditioned at ``q`` (``condition`` above
        [`max_condition`][finemotion.Constraint.max_condition])."""
        return SingularConstraintError(
            f"J2 is near singular at q = {q.tolist()}: |J_phi||J2^-1| = {condition:.3g} "
            f"exceeds {self._max_condition:.3g} for q2 joints {self._partition}",
            q=q.copy(),
            condition_number=condition,
            threshold=self._max_condition,
            partition=self._partition,
        )

    def _q_matrix(self, Omega: FloatArray) -> FloatArray:
        Q = np.zeros((self._nv, self._nv - self._m))
        Q[self._q1, self._eye1] = 1.0
        Q[self._q2, :] = Omega
        return Q

    # ------------------------------------------------------------------ projection

    def project(
        self, q: ArrayLike, *, tolerance: float = 1e-12, max_iterations: int = 50
    ) -> FloatArray:
        """The nearest configuration on the growth surface: Gauss–Newton on ``phi`` with
        the minimal joint motion ``dq = -J_phi^T (J_phi J_phi^T)^{-1} phi`` per step.

        Args:
            q: the start, shape (nq,).
            tolerance: stop when ``max |phi| <= tolerance`` [m].
            max_iterations: give up after this many steps.

        Raises:
            ProjectionError: no convergence, or ``J_phi`` lost rank on the way.
        """
        q_start = check.vector(q, self._robot.nq, "q").copy()

        def residual(q_k: FloatArray) -> tuple[FloatArray, FloatArray]:
            x, J_p = self._kinematics.jacobian(q_k)
            value, G, _ = self._surface.evaluate(x)
            return self._delta - value, G @ J_p

        solved = solve_newton(
            residual,
            q_start,
            self._kinematics.integrate,
            tolerance=tolerance,
            max_iterations=max_iterations,
        )
        if solved.converged:
            return solved.q
        J = solved.jacobian
        lost_rank = bool(J.size) and np.isfinite(J).all() and np.linalg.cond(J @ J.T) > 1e12
        raise ProjectionError(
            (
                f"J_phi lost rank while projecting onto the growth surface (|phi| = "
                f"{solved.error:.3g} m) at q = {solved.q.tolist()}"
            )
            if lost_rank
            else (
                f"no convergence onto the growth surface in {max_iterations} steps "
                f"(|phi| = {solved.error:.3g} m > {tolerance:g} m) at q = {solved.q.tolist()}"
            ),
            q=solved.q,
            residual=solved.error,
        )


def _condition(J_phi: FloatArray, q2: list[int]) -> float:
    J2 = J_phi[:, q2]
    if J2.shape[0] == 1:
        smallest = abs(float(J2[0, 0]))
        largest = float(np.sqrt(J_phi[0] @ J_phi[0]))
    else:
        smallest = float(np.linalg.svd(J2, compute_uv=False)[-1])
        largest = float(np.linalg.norm(J_phi, 2))
    if smallest <= 1e-300:
        return math.inf
    return largest / smallest
