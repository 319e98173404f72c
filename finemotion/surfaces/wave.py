"""A wavy panel: the height field ``z = height + A sin(kx x) cos(ky y)``, as a surface."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.surfaces.surface import Surface

__all__ = ["WaveSurface"]


class WaveSurface(Surface):
    """``Theta(x) = z - (height + A sin(kx x) cos(ky y))``, with ``k = 2 pi / wavelength``.

    Free space is above the panel (``Theta > 0``). Value, gradient and Hessian are
    analytic; [`clearance`][finemotion.Surface.clearance] is first order, ``Theta / |grad Theta|``
    (the panel is
    not a signed-distance function).

    Args:
        amplitude: ``A`` [m].
        wavelength_x: along x, > 0 [m].
        wavelength_y: along y, > 0 [m].
        height: the panel's mean height [m].
    """

    def __init__(
        self, *, amplitude: float, wavelength_x: float, wavelength_y: float, height: float = 0.0
    ) -> None:
        self.amplitude = float(amplitude)
        if not math.isfinite(self.amplitude):
            raise ConfigError(
                f"amplitude must be finite, got {amplitude!r}", name="amplitude", value=amplitude
            )
        self.wavelength_x = check.positive(wavelength_x, "wavelength_x")
        self.wavelength_y = check.positive(wavelength_y, "wavelength_y")
        self.height = float(height)
        if not math.isfinite(self.height):
            raise ConfigError(f"height must be finite, got {height!r}", name="height", value=height)
        self._kx = 2.0 * math.pi / self.wavelength_x
        self._ky = 2.0 * math.pi / self.wavelength_y

    @property
    def dim(self) -> int:
        return 1

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        A, kx, ky = self.amplitude, self._kx, self._ky
        sx, cx = math.sin(kx * x[0]), math.cos(kx * x[0])
        sy, cy = math.sin(ky * x[1]), math.cos(ky * x[1])
        value = np.array([x[2] - self.height - A * sx * cy])
        gradient = np.array([[-A * kx * cx * cy, A * ky * sx * sy, 1.0]])
        hessian = np.array(
            [
                [
                    [A * kx * kx * sx * cy, A * kx * ky * cx * sy, 0.0],
                    [A * kx * ky * cx * sy, A * ky * ky * sx * cy, 0.0],
                    [0.0, 0.0, 0.0],
                ]
            ]
        )
        return value, gradient, hessian

    def height_along(
        self, start: FloatArray, direction: FloatArray, s: float
    ) -> tuple[float, float, float, float]:
        """The panel's height above ``start + s direction`` (a horizontal line) and its first
        three derivatives with respect to ``s``.

        ``A sin(u) cos(w) = A/2 (sin(u + w) + sin(u - w))`` makes each derivative a sum of
        two shifted sines: ``d^n/ds^n sin(p + o s) = o^n sin(p + o s + n pi/2)``.

        Args:
            start: a point, shape (3,) (its z is ignored) [m].
            direction: the line's horizontal direction, shape (3,) (its z is ignored).
            s: the distance along it [m].
        """
        a, b = self._kx * direction[0], self._ky * direction[1]
        u0, w0 = self._kx * start[0], self._ky * start[1]
        terms = ((u0 + w0, a + b), (u0 - w0, a - b))
        half = 0.5 * self.amplitude
        out = [0.0, 0.0, 0.0, 0.0]
        for p, o in terms:
            scale = half  # A/2 o^n, by products (an overflow is inf, not an error)
            for n in range(4):
                out[n] += scale * math.sin(p + o * s + 0.5 * n * math.pi)
                scale *= o
        return self.height + out[0], out[1], out[2], out[3]

    def compiled(self) -> list[Any] | None:
        if STEP is None:
            return None
        return [STEP.WaveSurface(self.amplitude, self.wavelength_x, self.wavelength_y, self.height)]

    def __repr__(self) -> str:
        return (
            f"WaveSurface(amplitude={self.amplitude}, wavelength_x={self.wavelength_x}, "
            f"wavelength_y={self.wavelength_y}, height={self.height})"
        )
