"""Linear parametrization of the rigid-body dynamics (paper eqs. 15–16).

The parameter vector ``theta`` (shape ``(p,)``, ``p = 10 * n_bodies + nv``) stacks, for
each moving body in joint order, the ten dynamic parameters of
``pin.Inertia.toDynamicParameters()`` — ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy,
I_xz, I_yz, I_zz)`` with the inertia about the joint frame's origin — followed by one
viscous coefficient per velocity coordinate (the diagonal of ``B0``).

The functions here work on a ``pin.Model`` and a ``pin.Data`` that the caller owns;
[`finemotion.Robot`][finemotion.Robot] wraps them with argument checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg

from finemotion._validation import FloatArray, IndexArray
from finemotion.errors import IndefiniteModelError

__all__ = [
    "BaseParameters",
    "compute_base_parameters",
    "constrained_multiplier",
    "indefinite_model_error",
    "joint_torque_regressor",
    "model_parameters",
    "parameter_names",
    "set_model_parameters",
    "slotine_li_regressor",
    "slotine_li_rigid_body_regressor",
]

_INERTIA_PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def model_parameters(model: pin.Model) -> FloatArray:
    """Return ``theta`` of ``model``, shape ``(10 * (njoints - 1) + nv,)``."""
    inertial = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    return np.concatenate([*inertial, np.asarray(model.damping, dtype=float)])


def set_model_parameters(model: pin.Model, theta: FloatArray) -> None:
    """Write ``theta`` (the layout of [`model_parameters`][finemotion.model_parameters]) into
    ``model``, in place."""
    n10 = 10 * (model.njoints - 1)
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(theta[10 * (j - 1) : 10 * j])
    model.damping = np.array(theta[n10:], dtype=float)


def parameter_names(model: pin.Model) -> list[str]:
    """Return a readable name for each entry of ``theta``, e.g. ``'joint2.mcx'``, ``'joint1.b'``."""
    names = [
        f"{model.names[j]}.{p}" for j in range(1, model.njoints) for p in _INERTIA_PARAMETER_NAMES
    ]
    for j in range(1, model.njoints):
        joint = model.joints[j]
        for k in range(joint.nv):
            suffix = "" if joint.nv == 1 else f"[{k}]"
            names.append(f"{model.names[j]}{suffix}.b")
    return names


def joint_torque_regressor(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, a: FloatArray
) -> FloatArray:
    """Regressor ``Y(q, v, a)`` with ``Y theta = M a + C(q, v) v + g + B0 v`` (paper eq. 15).

    Args:
        model: the Pinocchio model.
        data: a data of it.
        q: joint positions, shape (nq,) [rad or m].
        v: joint velocities, shape (nv,) [rad/s or m/s].
        a: joint accelerations, shape (nv,) [rad/s^2 or m/s^2].

    Returns:
        ``Y``, shape (nv, p): ``pin.computeJointTorqueRegressor`` beside the viscous
        columns ``diag(v)``.
    """
    nv = model.nv
    out = np.zeros((nv, 10 * (model.njoints - 1) + nv))
    out[:, :-nv] = pin.computeJointTorqueRegressor(model, data, q, v, a)
    out[:, -nv:].flat[:: nv + 1] = v
    return out


_INV_SQRT5 = 1.0 / np.sqrt(5.0)


def slotine_li_regressor(
    model: pin.Model,
    data: pin.Data,
    q: FloatArray,
    v: FloatArray,
    v_r: FloatArray,
    a_r: FloatArray,
) -> FloatArray:
    """Slotine–Li regressor ``Y_r`` with ``Y_r theta = M a_r + C(q, v) v_r + g + B0 v_r`` (eq. 16).

    Theory: [the exact Slotine–Li regressor by polarization][the-exact-slotine-li-regressor].

    ``c(x) = C(q, x) x`` is a quadratic form whose polar form is the Christoffel
    product, ``c(a v + b w) = a^2 c(v) + 2 a b C(q, v) w + b^2 c(w)``. Two plain
    regressor calls at the same acceleration then give ``Y_r`` exactly::

        Y_r = (5 Y(q, (v + v_r) / sqrt(5), a_r) - Y(q, v - v_r, a_r)) / 4   (+ diag(v_r))

    (weights 5/4 and -1/4 sum to one, which keeps ``M a_r + g``; the ``c(v)`` and
    ``c(v_r)`` terms cancel and the cross term has weight one). This is the plain
    polarization with one ``computeJointTorqueRegressor`` call fewer; no finite
    difference is involved.

    Args:
        q: joint positions, shape (nq,).
        v: joint velocities, shape (nv,).
        v_r: reference velocity, shape (nv,).
        a_r: reference acceleration, shape (nv,).

    Returns:
        ``Y_r``, shape (nv, p).
    """
    nv = model.nv
    Y_rb = slotine_li_rigid_body_regressor(model, data, q, v, v_r, a_r)
    out = np.zeros((nv, Y_rb.shape[1] + nv))
    out[:, :-nv] = Y_rb
    out[:, -nv:].flat[:: nv + 1] = v_r
    return out


def slotine_li_rigid_body_regressor(
    model: pin.Model,
    data: pin.Data,
    q: FloatArray,
    v: FloatArray,
    v_r: FloatArray,
    a_r: FloatArray,
) -> FloatArray:
    """The rigid-body columns of ``Y_r``, shape (nv, 10 n_bodies): the control loops' kernel.

    ``(5 Y(q, (v + v_r)/sqrt 5, a_r) - Y(q, v - v_r, a_r)) / 4`` (see
    [`slotine_li_regressor`][finemotion.slotine_li_regressor]); the viscous columns ``diag(v_r)``
    are left to the caller,
    which applies them to vectors (``theta_b * v_r``), cheaper than on the matrix.
    """
    Y = pin.computeJointTorqueRegressor(model, data, q, (v + v_r) * _INV_SQRT5, a_r)
    Y *= 1.25
    minus = pin.computeJointTorqueRegressor(model, data, q, v - v_r, a_r)
    minus *= 0.25
    Y -= minus
    return Y


def constrained_multiplier(
    model: pin.Model,
    data: pin.Data,
    q: FloatArray,
    v: FloatArray,
    tau: FloatArray,
    J: FloatArray,
    drift: FloatArray,
) -> FloatArray:
    """The multiplier of ``M qdd + n = tau + J^T lambda`` with ``J qdd = -drift`` (eqs. 4–5).

    Theory: [the constrained dynamics][the-constrained-dynamics].

    Pinocchio's constrained forward dynamics of ``model`` (deprecated in C++, so kept
    behind this one function). ``model``'s damping is not included: pass it in ``tau``.
    ``data.ddq`` holds the constrained acceleration afterwards.

    Raises:
        IndefiniteModelError: the model's mass matrix is not positive definite, so the
            constrained dynamics have no solution.
    """
    pin.crba(model, data, q)
    pin.nonLinearEffects(model, data, q, v)
    pin.forwardDynamics(model, data, tau, J, drift, 0.0)
    if not data.D.min() > 0.0:
        raise indefinite_model_error(q, np.array(data.D))
    return np.array(data.lambda_c)


def indefinite_model_error(q: FloatArray, pivots: FloatArray) -> IndefiniteModelError:
    """The error of a mass matrix with the ``LDL^T`` pivots ``pivots`` at ``q``, not all
    positive."""
    return IndefiniteModelError(
        "the model's mass matrix is not positive definite (smallest LDL^T pivot "
        f"{float(pivots.min()):.3g}): its parameters (a controller's estimate) are not a "
        "physical arm",
        q=q.copy(),
        pivots=pivots,
    )


@dataclass(frozen=True, kw_only=True)
class BaseParameters:
    """The identifiable (base) combinations of ``theta``.

    The columns of the stacked regressor ``W`` split into ``independent`` ones and
    ``dependent`` ones with ``W[:, dependent] = W[:, independent] @ beta``, so that

        ``Y theta = Y[:, independent] @ (theta[independent] + beta @ theta[dependent])``

    for every state: ``base_values(theta)`` is that vector, and every column of
    ``null_space`` is a direction of ``theta`` that no motion can reveal.

    Attributes:
        independent: indices into ``theta`` of the base columns, shape (r,).
        dependent: indices of the other columns, shape (p - r,).
        beta: the linear map from dependent to base values, shape (r, p - r).
        null_space: basis of the unidentifiable directions, shape (p, p - r).
        names: readable names of the independent columns.
        tolerance: the relative tolerance that fixed the rank.
        singular_values: the stacked regressor's singular values (descending).
    """

    independent: IndexArray
    dependent: IndexArray
    beta: FloatArray
    null_space: FloatArray
    names: tuple[str, ...]
    tolerance: float
    singular_values: FloatArray = field(repr=False)

    @property
    def count(self) -> int:
        """The number of base parameters (the numerical rank)."""
        return int(self.independent.size)

    def base_values(self, theta: FloatArray) -> FloatArray:
        """Return the base parameters of a full ``theta``, shape (r,)."""
        theta = np.asarray(theta, dtype=float)
        return theta[self.independent] + self.beta @ theta[self.dependent]

    def reduce(self, Y: FloatArray) -> FloatArray:
        """Return the base regressor: the independent columns of a full regressor ``Y``."""
        return np.asarray(Y)[..., self.independent]


def compute_base_parameters(
    W: FloatArray, names: list[str], *, tolerance: float = 1e-10
) -> BaseParameters:
    """Base parameters of a stacked regressor ``W`` (rows: states; columns: ``theta``).

    QR with column pivoting; a column counts as independent when its pivot
    ``|R_kk|`` exceeds ``tolerance * |R_00|``.

    Args:
        W: stacked regressor, shape (n_rows, p), from many random states.
        names: the names of the ``p`` columns.
        tolerance: relative threshold on the pivots of R.
    """
    _, R, perm = scipy.linalg.qr(W, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > tolerance * diag[0])) if diag.size and diag[0] > 0 else 0
    independent = np.sort(perm[:rank])
    dependent = np.sort(perm[rank:])
    # Least squares of the dependent columns on the independent ones (exact to round-off).
    beta = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)[0].astype(np.float64)
    p = W.shape[1]
    null_space = np.zeros((p, dependent.size))
    null_space[dependent, np.arange(dependent.size)] = 1.0
    null_space[independent, :] = -beta
    return BaseParameters(
        independent=independent,
        dependent=dependent,
        beta=beta,
        null_space=null_space,
        names=tuple(names[i] for i in independent),
        tolerance=tolerance,
        singular_values=scipy.linalg.svdvals(W),
    )


def effective_inertia(M: FloatArray) -> FloatArray:
    """``1 / diag(M^-1)``, shape (nv,): the inertia joint ``i`` accelerates when a torque
    acts on it alone and the other joints are free (in kg m^2 for a revolute joint)."""
    return 1.0 / np.diag(np.linalg.inv(M))
