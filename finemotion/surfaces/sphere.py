"""A solid sphere: ``Theta(x) = |x - c| - r``, the exact signed distance."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.errors import SurfaceSingularityError
from finemotion.surfaces.surface import Surface

__all__ = ["SphereSurface"]

_EYE = np.eye(3)


class SphereSurface(Surface):
    """The sphere of ``radius`` about ``center``; the object is the solid ball.

    ``Theta = |x - c| - r``, ``grad = u^T`` and ``Hess = (I - u u^T) / |x - c|`` with
    ``u = (x - c) / |x - c|``.

    Args:
        center: shape (3,) [m].
        radius: > 0 [m].

    Raises:
        ConfigError: a non-positive or non-finite radius, a non-finite center.
    """

    def __init__(self, center: ArrayLike, radius: float) -> None:
        self._center = check.vector(center, 3, "center").copy()
        self._radius = check.positive(radius, "radius")

    @property
    def dim(self) -> int:
        return 1

    @property
    def center(self) -> FloatArray:
        """The centre [m]."""
        return self._center.copy()

    @property
    def radius(self) -> float:
        """The radius [m]."""
        return self._radius

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = x - self._center
        rho = float(np.sqrt(d.dot(d)))
        if rho < 1e-12:
            raise SurfaceSingularityError(self, x, "the point is at the sphere's centre")
        u = d / rho
        hessian = (_EYE - np.outer(u, u)) / rho
        return np.array([rho - self._radius]), u.reshape(1, 3), hessian.reshape(1, 3, 3)

    def evaluate_rate(
        self, x: FloatArray, xdot: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = x - self._center
        rho = math.sqrt(d.dot(d))
        if rho < 1e-12:
            raise SurfaceSingularityError(self, x, "the point is at the sphere's centre")
        u = d / rho
        # Hess xdot = (xdot - u (u . xdot)) / rho
        rate = (xdot - u * u.dot(xdot)) / rho
        return np.array([rho - self._radius]), u[None, :], rate[None, :]

    def compiled(self) -> list[Any] | None:
        return None if STEP is None else [STEP.SphereSurface(self._center, self._radius)]

    def __repr__(self) -> str:
        return f"SphereSurface(center={self._center.tolist()}, radius={self._radius})"
