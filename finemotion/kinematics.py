"""The tool point's kinematics, and the one Newton solver every inverse problem uses.

[`ToolKinematics`][finemotion.ToolKinematics] owns a private Pinocchio model and data: each owner
(a robot, a
constraint, a plant, a planner, the simulation's measurements) makes its own with
[`Robot.tool_kinematics`][finemotion.Robot.tool_kinematics], so that no two owners
share kinematic state. It runs forward kinematics once per call and returns what the
caller needs from that pass.

[`solve_newton`][finemotion.solve_newton] is the damped least-squares Newton iteration behind
every inverse
problem of the package: the tool point onto a target
([`plan_on_surface`][finemotion.plan_on_surface],
a scenario's moved start) and a configuration onto the growth surface
([`Constraint.project`][finemotion.Constraint.project]).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from finemotion._joints import joint_kind
from finemotion._validation import FloatArray

__all__ = ["NewtonResult", "ToolKinematics", "solve_newton"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ToolKinematics:
    """Position, velocity and Jacobians of one frame's point, on a private model and data.

    Build it with [`Robot.tool_kinematics`][finemotion.Robot.tool_kinematics]. No
    method checks its arguments: the callers are the library's loops, which check once.

    Args:
        model: a Pinocchio model; this object keeps its own copy.
        frame_id: the frame whose origin is the tool point.
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        self.model = model.copy()
        self.data = self.model.createData()
        self.frame_id = int(frame_id)
        self._zero_v = np.zeros(self.model.nv)

    def position(self, q: FloatArray) -> FloatArray:
        """``x = p(q)``, shape (3,) [m] (a copy)."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, self.frame_id).translation.copy()

    def jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``x`` (3,) [m] and ``J_p`` (3, nv) in LOCAL_WORLD_ALIGNED, from one pass."""
        model, data = self.model, self.data
        J = pin.computeFrameJacobian(model, data, q, self.frame_id, _LWA)
        return data.oMf[self.frame_id].translation.copy(), np.array(J[:3])

    def velocity(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``x`` (3,) [m] and ``xdot = J_p v`` (3,) [m/s], from one pass."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v)
        x = pin.updateFramePlacement(model, data, self.frame_id).translation.copy()
        return x, pin.getFrameVelocity(model, data, self.frame_id, _LWA).linear.copy()

    def drift_acceleration(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """``a0 = Jdot_p v``, the point's classical acceleration at zero joint acceleration."""
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, self._zero_v)
        return pin.getFrameClassicalAcceleration(model, data, self.frame_id, _LWA).linear.copy()

    def second_order(
        self, q: FloatArray, v: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``x`` (3,), ``J_p`` (3, nv) and ``Jdot_p`` (3, nv), from one pass.

        The arrays are views into the data: read them before the next call.
        """
        model, data, frame = self.model, self.data, self.frame_id
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        x = pin.updateFramePlacement(model, data, frame).translation
        J_p = pin.getFrameJacobian(model, data, frame, _LWA)[:3]
        dJ_p = pin.getFrameJacobianTimeVariation(model, data, frame, _LWA)[:3]
        return x, J_p, dJ_p

    def reach(self) -> tuple[FloatArray, float]:
        """A ball that holds the tool point in every configuration: centre (3,) [m], radius [m].

        The centre is the origin of the first moving joint of the tool frame's chain (at
        its zero displacement); the radius is the sum of the distances between the
        origins of consecutive joints of the chain (constant: each joint's origin turns
        about its parent's axis) and from the last joint to the tool point, plus the
        largest travel of each prismatic or helical joint. A joint that can translate
        without limit, or of another kind, makes the radius ``inf``.
        """
        model = self.model
        frame = model.frames[self.frame_id]
        chain = []
        joint = frame.parentJoint
        while joint > 0:
            chain.append(joint)
            joint = model.parents[joint]
        chain.reverse()
        if not chain:
            return frame.placement.translation.copy(), 0.0
        radius = float(np.linalg.norm(frame.placement.translation))
        for position, joint in enumerate(chain):
            if position > 0:
                radius += float(np.linalg.norm(model.jointPlacements[joint].translation))
            kind = joint_kind(model, joint)
            if kind in ("prismatic", "helical"):
                i = model.joints[joint].idx_q
                lo, up = model.lowerPositionLimit[i], model.upperPositionLimit[i]
                radius += float(max(abs(lo), abs(up)))
            elif kind not in ("revolute", "continuous", "rotation"):
                radius = math.inf
        return model.jointPlacements[chain[0]].translation.copy(), radius

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``q (+) dq`` on the configuration space."""
        return pin.integrate(self.model, q, dq)

    def difference(self, q0: FloatArray, q1: FloatArray) -> FloatArray:
        """``q1 (-) q0``, shape (nv,)."""
        return pin.difference(self.model, q0, q1)


BACKTRACKS = 30
"""How many times [`solve_newton`][finemotion.solve_newton] halves a step that does not
decrease the residual (down to ``2^-30`` of the Newton step)."""


@dataclass(frozen=True)
class NewtonResult:
    """What [`solve_newton`][finemotion.solve_newton] ended with.

    Attributes:
        q: the best iterate (smallest residual norm).
        error: its residual norm.
        converged: ``error <= tolerance``.
        jacobian: the residual's Jacobian at ``q``, shape (rows, nv).
        iterations: the steps taken.
    """

    q: FloatArray
    error: float
    converged: bool
    jacobian: FloatArray
    iterations: int


def solve_newton(
    residual: Callable[[FloatArray], tuple[FloatArray, FloatArray]],
    q: FloatArray,
    integrate: Callable[[FloatArray, FloatArray], FloatArray],
    *,
    tolerance: float,
    max_iterations: int,
    damping: float = 0.0,
    posture: Callable[[FloatArray], FloatArray] | None = None,
    polish: bool = False,
    backtrack: bool = False,
) -> NewtonResult:
    """Damped least-squares Newton steps that drive ``e(q)`` to zero.

    Each step is ``dq = J^T (J J^T + damping^2 I)^{-1} e``, or with ``damping = 0`` the
    minimum-norm least-squares step ``J^+ e`` (which also serves a ``J`` of lower rank than
    its rows, e.g. a planar arm's 3 x 2 Jacobian), plus, with ``posture``, the part of
    ``posture(q)`` (a joint-space displacement) that the residual does not see:
    ``(I - J^+ J) posture(q)``. With
    ``e = target - x(q)`` this is inverse kinematics; with ``e = -phi(q)`` the nearest
    configuration on a surface.

    Args:
        residual: ``q -> (e, J)``: the residual ``e = target - f(q)`` and ``J = df/dq``
            (rows, nv).
        q: the start.
        integrate: ``q (+) dq``.
        tolerance: converged when ``|e| <= tolerance``.
        max_iterations: steps at most.
        damping: the least-squares damping.
        posture: ``q -> dq`` towards a preferred posture, or ``None``.
        polish: go on after convergence while the residual still decreases (and the
            posture term has settled), to reach rounding level.
        backtrack: halve steps that do not decrease the residual (see below): for a solve
            from far away (a first posture), not for a correction near the solution.

    With ``backtrack``, until the residual is within ``tolerance``, a step that does not
    decrease ``|e|`` is halved until it does (at most :data:`BACKTRACKS` times; the last
    half-step is taken anyway). Full steps from far away, or from a singular start, make
    the iteration a chaotic map whose end is decided by rounding, so that another
    processor's last digit lands it on another solution; decreasing steps end where the
    start leads. A step that decreases the residual is taken whole, as plain Newton does.

    Returns:
        The best iterate; the caller decides what a failure means.
    """
    best_q, best_error = q, math.inf
    best_J: FloatArray = np.zeros((0, 0))
    lam2 = damping * damping

    def apply(J: FloatArray, w: FloatArray) -> FloatArray:
        """``J^+ w``: damped normal equations, or the minimum-norm least squares."""
        if lam2:
            return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), w)
        return np.linalg.lstsq(J, w, rcond=None)[0]

    iterations = 0
    e, J = residual(q)
    for iterations in range(max_iterations + 1):
        error = float(np.sqrt(e.dot(e)))
        improved = error < best_error
        if improved or iterations == 0:
            best_q, best_error, best_J = q, error, J
        if iterations == max_iterations or not math.isfinite(error):
            break
        try:
            step = apply(J, e)
        except np.linalg.LinAlgError:
            break
        settled = True
        if posture is not None:
            pull = posture(q)
            null = pull - apply(J, J @ pull)
            step = step + null
            settled = float(np.sqrt(null.dot(null))) <= 1e-9
        if best_error <= tolerance and settled:
            if not polish:
                break
            if not improved or float(np.sqrt(step.dot(step))) <= 1e-15:
                break  # rounding stops further progress
        if not np.isfinite(step).all():
            break
        q_next = integrate(q, step)
        e, J = residual(q_next)
        if backtrack and error > tolerance:
            for _ in range(BACKTRACKS):
                if float(np.sqrt(e.dot(e))) < error:
                    break
                step = 0.5 * step
                q_next = integrate(q, step)
                e, J = residual(q_next)
        q = q_next
    return NewtonResult(
        q=best_q,
        error=best_error,
        converged=bool(best_error <= tolerance),
        jacobian=best_J,
        iterations=iterations,
    )
