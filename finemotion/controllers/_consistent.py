"""Physically consistent adaptation by projection: every estimate used is a real arm (private)."""

from __future__ import annotations

import numpy as np

from finemotion._validation import FloatArray

PSEUDO_INERTIA_FLOOR = 1e-6
"""Smallest eigenvalue kept in a body's pseudo-inertia, relative to its positive ones' sum."""


class ConsistentProjection:
    """``theta_hat`` projected onto the physically consistent set at every use.

    The state keeps the plain estimate ``theta`` of the adaptation law; the controller
    uses ``P(theta)``: each body's 4x4 pseudo-inertia with its eigenvalues raised to at
    least `PSEUDO_INERTIA_FLOOR` times the sum of its positive ones (the trace itself
    can be negative far outside the set), which makes it positive definite (positive mass,
    triangle inequalities), and damping clipped at zero. The state's rate adds
    ``(P(theta) - theta) / period``, so that the estimate itself returns to the set within
    about a control period instead of drifting away from what the controller uses.
    """

    def __init__(self, n_bodies: int, nv: int, period: float) -> None:
        self.n_bodies, self.nv = n_bodies, nv
        self.inverse_period = 1.0 / period

    def project(self, theta: FloatArray) -> FloatArray:
        """``P(theta)``: per body, the pseudo-inertia nearest in Frobenius norm with every
        eigenvalue at or above the floor.

        A body's ten parameters ``(m, h, I)`` (mass, first moment, rotational inertia about
        the joint frame) give the pseudo-inertia ``J = [[tr(I)/2 1 - I, h], [h^T, m]]``. A
        batched Cholesky tells whether any body lies below the floor; only then are all
        bodies decomposed, in one batched ``eigh``. ``theta`` may also be a stack of
        estimates, shape (T, p) (a logged run), projected row by row.
        """
        n = 10 * self.n_bodies
        lead = theta.shape[:-1]
        rows = theta[..., :n].reshape(*lead, self.n_bodies, 10)
        pseudo = _pseudo_inertias(rows)
        out = theta.copy()
        if not _all_above_floor(rows, pseudo):  # usually they are: no eigh then
            out[..., :n] = _raised(rows, pseudo).reshape(*lead, n)
        damping = out[..., n:]
        damping[damping < 0.0] = 0.0
        return out

    def pull(self, theta: FloatArray, projected: FloatArray) -> FloatArray:
        """The rate that brings the state back onto the set in one period."""
        return (projected - theta) * self.inverse_period


def _linear_maps() -> tuple[FloatArray, FloatArray]:
    """The constant matrices ``A`` (10, 16) and ``B`` (16, 10) with ``vec(J) = theta A`` and
    ``theta = vec(J) B``: a body's pseudo-inertia is linear in its ten parameters."""
    blocks = np.zeros((10, 4, 4))
    blocks[0, 3, 3] = 1.0  # m
    for k in range(3):  # h
        blocks[1 + k, k, 3] = blocks[1 + k, 3, k] = 1.0
    # I in the order xx, xy, yy, xz, yz, zz; the block is tr(I)/2 1 - I.
    pairs = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]
    for k, (a, b) in enumerate(pairs):
        unit = np.zeros((3, 3))
        unit[a, b] = unit[b, a] = 1.0
        blocks[4 + k, :3, :3] = 0.5 * np.trace(unit) * np.eye(3) - unit
    A = blocks.reshape(10, 16)
    return A, np.linalg.pinv(A)


_TO_PSEUDO, _FROM_PSEUDO = _linear_maps()
_TRACE = np.array([1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.5, 0.0, 0.0, 0.5])  # tr(J) = theta @ _TRACE
_EYE = np.eye(4)


def _all_above_floor(rows: FloatArray, pseudo: FloatArray) -> bool:
    """Whether every pseudo-inertia's eigenvalues are all above the floor, without them.

    If ``J - floor 1`` is positive definite with ``floor`` the floor of
    ``tr(J) = m + tr(I)/2``, every eigenvalue is positive, so their positive sum is
    ``tr(J)`` and ``floor`` is the projection's own: nothing is raised. A Cholesky decides
    it; where it fails (a body at or below the floor, or within rounding of it) the
    projection decomposes.
    """
    floor = PSEUDO_INERTIA_FLOOR * np.maximum(rows @ _TRACE, 1e-9)
    try:
        np.linalg.cholesky(pseudo - floor[..., None, None] * _EYE)
    except np.linalg.LinAlgError:
        return False
    return True


def _raised(rows: FloatArray, pseudo: FloatArray) -> FloatArray:
    """``rows`` with each body whose smallest eigenvalue is below the floor replaced by
    its pseudo-inertia with the eigenvalues raised to it."""
    values, vectors = np.linalg.eigh(pseudo)
    positive = np.where(values > 0.0, values, 0.0).sum(axis=-1)
    floor = PSEUDO_INERTIA_FLOOR * np.maximum(positive, 1e-9)
    bad = values[..., 0] < floor
    fixed = rows.copy()
    if np.any(bad):
        raised = np.maximum(values[bad], floor[bad][:, None])
        clipped = np.einsum("bij,bj,bkj->bik", vectors[bad], raised, vectors[bad])
        fixed[bad] = _parameters(clipped)
    return fixed


def _pseudo_inertias(rows: FloatArray) -> FloatArray:
    """``J`` of each body, shape (b, 4, 4), from its rows ``(m, hx, hy, hz, Ixx, Ixy, Iyy,
    Ixz, Iyz, Izz)`` (Pinocchio's dynamic parameters)."""
    return (rows @ _TO_PSEUDO).reshape(*rows.shape[:-1], 4, 4)


def _parameters(J: FloatArray) -> FloatArray:
    """The rows ``(m, h, I)`` of symmetric pseudo-inertias ``J``, shape (b, 10)."""
    return J.reshape(-1, 16) @ _FROM_PSEUDO
