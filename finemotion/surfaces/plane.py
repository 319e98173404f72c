"""A plane: ``Theta(x) = n . (x - p)``, the exact signed distance."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.surfaces.surface import Surface

__all__ = ["PlaneSurface"]


class PlaneSurface(Surface):
    """The plane through ``point`` with unit normal ``normal``, pointing into free space.

    Args:
        point: a point of the plane, shape (3,) [m].
        normal: the normal, shape (3,), any non-zero length (normalized here).

    Raises:
        ConfigError: a zero or non-finite normal, a non-finite point.
    """

    def __init__(self, point: ArrayLike, normal: ArrayLike) -> None:
        self._point = check.vector(point, 3, "point").copy()
        self._normal = _unit(normal, "normal")
        self._gradient = self._normal.reshape(1, 3)
        self._hessian = np.zeros((1, 3, 3))
        self._zero_rate = np.zeros((1, 3))

    @property
    def dim(self) -> int:
        return 1

    @property
    def point(self) -> FloatArray:
        """A point of the plane [m]."""
        return self._point.copy()

    @property
    def normal(self) -> FloatArray:
        """The unit normal, pointing into free space."""
        return self._normal.copy()

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        value = np.array([self._normal.dot(x - self._point)])
        return value, self._gradient, self._hessian

    def evaluate_rate(
        self, x: FloatArray, xdot: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        return np.array([self._normal.dot(x - self._point)]), self._gradient, self._zero_rate

    def compiled(self) -> list[Any] | None:
        return None if STEP is None else [STEP.PlaneSurface(self._point, self._normal)]

    def __repr__(self) -> str:
        return f"PlaneSurface(point={self._point.tolist()}, normal={self._normal.tolist()})"


def _unit(vector: ArrayLike, name: str) -> FloatArray:
    v = check.vector(vector, 3, name)
    norm = float(np.linalg.norm(v))
    if not norm > 1e-12:
        raise ConfigError(f"{name} must be a non-zero vector, got {v.tolist()}", name=name, value=v)
    return v / norm
