"""Physically consistent adaptation by projection: every estimate used is a real arm (private)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray

PSEUDO_INERTIA_FLOOR = 1e-6
"""Smallest eigenvalue kept in a body's pseudo-inertia, relative to its positive ones' sum."""


class ConsistentProjection:
    """``theta_hat`` projected onto the physically consistent set at every use.

    The state keeps the plain estimate ``theta`` of the adaptation law; the controller
    uses ``P(theta)``: each body's 4x4 pseudo-inertia with its eigenvalues raised to at
    least :data:`PSEUDO_INERTIA_FLOOR` times the sum of its positive ones (the trace itself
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
        eigenvalue at or above the floor."""
        out = theta.copy()
        for j in range(self.n_bodies):
            rows = slice(10 * j, 10 * j + 10)
            pseudo = pin.PseudoInertia.FromDynamicParameters(theta[rows]).toMatrix()
            values, vectors = np.linalg.eigh(pseudo)
            floor = PSEUDO_INERTIA_FLOOR * max(float(values[values > 0.0].sum()), 1e-9)
            if values[0] < floor:
                clipped = (vectors * np.maximum(values, floor)) @ vectors.T
                out[rows] = pin.PseudoInertia.FromMatrix(clipped).toDynamicParameters()
        damping = out[-self.nv :]
        damping[damping < 0.0] = 0.0
        return out

    def pull(self, theta: FloatArray, projected: FloatArray) -> FloatArray:
        """The rate that brings the state back onto the set in one period."""
        return (projected - theta) * self.inverse_period
