"""An intersection of surfaces: the tool point on all of them at once (m = 2 or 3)."""

from __future__ import annotations

from typing import Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.surfaces.surface import Surface

__all__ = ["IntersectionSurface"]


class IntersectionSurface(Surface):
    """The components of two or three surfaces stacked: two planes make a line, three a point.

    ``Theta = (Theta_1, ..., Theta_k)`` with ``m = sum of the members' m <= 3``; the same
    clearance applies to every component.

    Raises:
        ConfigError: fewer than two members, a member that is not a Surface, or m > 3.
    """

    def __init__(self, *surfaces: Surface) -> None:
        if len(surfaces) < 2:
            raise ConfigError(
                f"an intersection needs 2 or 3 surfaces, got {len(surfaces)}",
                name="surfaces",
                value=surfaces,
            )
        for s in surfaces:
            if not isinstance(s, Surface):
                raise ConfigError(
                    f"intersection members must be Surface objects, got {s!r}",
                    name="surfaces",
                    value=s,
                )
        dim = sum(s.dim for s in surfaces)
        if dim > 3:
            raise ConfigError(
                f"an intersection can hold at most 3 scalar constraints in 3-D, got m = {dim}",
                name="surfaces",
                value=surfaces,
            )
        self._surfaces = tuple(surfaces)
        self._dim = dim

    @property
    def dim(self) -> int:
        return self._dim

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        """The member surfaces, in order."""
        return self._surfaces

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        parts = [s.evaluate(x) for s in self._surfaces]
        return (
            np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
        )

    def evaluate_rate(
        self, x: FloatArray, xdot: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        parts = [s.evaluate_rate(x, xdot) for s in self._surfaces]
        return (
            np.concatenate([p[0] for p in parts]),
            np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
        )

    def compiled(self) -> list[Any] | None:
        parts: list[Any] = []
        for member in self._surfaces:
            compiled = member.compiled()
            if compiled is None:
                return None
            parts.extend(compiled)
        return parts

    def __repr__(self) -> str:
        return f"IntersectionSurface{self._surfaces!r}"
