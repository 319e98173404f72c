"""A solid infinite cylinder: ``Theta(x) = dist(x, axis) - r``, the exact signed distance."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.errors import SurfaceSingularityError
from finemotion.surfaces.plane import _unit
from finemotion.surfaces.surface import Surface

__all__ = ["CylinderSurface"]


class CylinderSurface(Surface):
    """The cylinder of ``radius`` about the line through ``point`` along ``axis``.

    With ``d = x - p``, ``d_perp = (I - a a^T) d``, ``rho = |d_perp|`` and
    ``u = d_perp / rho``: ``Theta = rho - r``, ``grad = u^T``,
    ``Hess = (I - a a^T - u u^T) / rho``.

    Args:
        point: a point of the axis, shape (3,) [m].
        axis: the axis direction, shape (3,), non-zero (normalized here).
        radius: > 0 [m].

    Raises:
        ConfigError: a zero axis, a non-positive radius, non-finite numbers.
    """

    def __init__(self, point: ArrayLike, axis: ArrayLike, radius: float) -> None:
        self._point = check.vector(point, 3, "point").copy()
        self._axis = _unit(axis, "axis")
        self._radius = check.positive(radius, "radius")
        self._projector = np.eye(3) - np.outer(self._axis, self._axis)

    @property
    def dim(self) -> int:
        return 1

    @property
    def point(self) -> FloatArray:
        """A point of the axis [m]."""
        return self._point.copy()

    @property
    def axis(self) -> FloatArray:
        """The unit axis direction."""
        return self._axis.copy()

    @property
    def radius(self) -> float:
        """The radius [m]."""
        return self._radius

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        d_perp = self._projector @ (x - self._point)
        rho = float(np.sqrt(d_perp.dot(d_perp)))
        if rho < 1e-12:
            raise SurfaceSingularityError(self, x, "the point is on the cylinder's axis")
        u = d_perp / rho
        hessian = (self._projector - np.outer(u, u)) / rho
        return np.array([rho - self._radius]), u.reshape(1, 3), hessian.reshape(1, 3, 3)

    def evaluate_rate(
        self, x: FloatArray, xdot: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        d_perp = self._projector @ (x - self._point)
        rho = math.sqrt(d_perp.dot(d_perp))
        if rho < 1e-12:
            raise SurfaceSingularityError(self, x, "the point is on the cylinder's axis")
        u = d_perp / rho
        # Hess xdot = (P xdot - u (u . xdot)) / rho
        rate = (self._projector @ xdot - u * u.dot(xdot)) / rho
        return np.array([rho - self._radius]), u[None, :], rate[None, :]

    def compiled(self) -> list[Any] | None:
        if STEP is None:
            return None
        return [STEP.CylinderSurface(self._point, self._axis, self._radius)]

    def __repr__(self) -> str:
        return (
            f"CylinderSurface(point={self._point.tolist()}, axis={self._axis.tolist()}, "
            f"radius={self._radius})"
        )
