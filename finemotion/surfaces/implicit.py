"""A user-given C^2 function ``Theta(x)``, with derivatives given or by central differences."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, NumericalDerivativeWarning, SurfaceSingularityError
from finemotion.surfaces.surface import Surface

__all__ = ["GRADIENT_STEP", "HESSIAN_STEP", "HESSIAN_STEP_FROM_GRADIENT", "ImplicitSurface"]

GRADIENT_STEP = 1e-5
"""Central-difference step of a missing gradient [m] (error ~1e-10 for unit-scale functions)."""

HESSIAN_STEP = 1e-4
"""Second-difference step of a missing Hessian when the gradient is missing too [m]."""

HESSIAN_STEP_FROM_GRADIENT = 1e-5
"""Central-difference step of a missing Hessian from an analytic gradient [m]."""

_EYE = np.eye(3)


class ImplicitSurface(Surface):
    """Any C^2 scalar function ``Theta(x)``: positive in free space, zero on the object.

    Missing derivatives are computed by central differences (steps
    `GRADIENT_STEP`, `HESSIAN_STEP`, `HESSIAN_STEP_FROM_GRADIENT`),
    and a [`NumericalDerivativeWarning`][finemotion.NumericalDerivativeWarning] says so once, when
    the
    surface is made. [`clearance`][finemotion.Surface.clearance] is first order: ``Theta / |grad
    Theta|``.

    Args:
        fn: ``Theta(x)`` for ``x`` of shape (3,), returning a float.
        gradient: ``dTheta/dx(x)``, shape (3,), or ``None``.
        hessian: ``d^2 Theta/dx^2(x)``, shape (3, 3), or ``None``.
        name: a name for messages.

    Raises:
        ConfigError: ``fn`` (or a derivative) is not callable; at evaluation, a
            result of the wrong shape.
    """

    def __init__(
        self,
        fn: Callable[[FloatArray], float],
        *,
        gradient: Callable[[FloatArray], ArrayLike] | None = None,
        hessian: Callable[[FloatArray], ArrayLike] | None = None,
        name: str = "implicit surface",
    ) -> None:
        for label, f in (("fn", fn), ("gradient", gradient), ("hessian", hessian)):
            if f is not None and not callable(f):
                raise ConfigError(f"{label} must be callable, got {f!r}", name=label, value=f)
        self._fn = fn
        self._gradient_fn = gradient
        self._hessian_fn = hessian
        self._name = name
        missing = [
            label for label, f in (("gradient", gradient), ("hessian", hessian)) if f is None
        ]
        if missing:
            warnings.warn(
                f"{name}: {' and '.join(missing)} not given; using central differences "
                f"(steps {GRADIENT_STEP:g} m for the gradient, "
                f"{HESSIAN_STEP_FROM_GRADIENT if gradient else HESSIAN_STEP:g} m for the Hessian)",
                NumericalDerivativeWarning,
                stacklevel=2,
            )

    @property
    def dim(self) -> int:
        return 1

    def _value(self, x: FloatArray) -> float:
        value = self._fn(x)
        try:
            result = float(value)
        except (TypeError, ValueError) as e:
            raise ConfigError(
                f"{self._name}: fn must return a float, got {value!r}", name="fn", value=value
            ) from e
        return result

    def _grad(self, x: FloatArray) -> FloatArray:
        if self._gradient_fn is not None:
            return _shaped(self._gradient_fn(x), (3,), self._name, "gradient")
        h = GRADIENT_STEP
        return np.array([(self._value(x + h * e) - self._value(x - h * e)) / (2 * h) for e in _EYE])

    def _hess(self, x: FloatArray, f0: float) -> FloatArray:
        if self._hessian_fn is not None:
            return _shaped(self._hessian_fn(x), (3, 3), self._name, "hessian")
        if self._gradient_fn is not None:
            h = HESSIAN_STEP_FROM_GRADIENT
            columns = [(self._grad(x + h * e) - self._grad(x - h * e)) / (2 * h) for e in _EYE]
            H = np.column_stack(columns)
            return 0.5 * (H + H.T)
        h = HESSIAN_STEP
        H = np.empty((3, 3))
        f = self._value
        for i in range(3):
            ei = h * _EYE[i]
            H[i, i] = (f(x + ei) - 2.0 * f0 + f(x - ei)) / h**2
            for j in range(i + 1, 3):
                ej = h * _EYE[j]
                H[i, j] = H[j, i] = (
                    f(x + ei + ej) - f(x + ei - ej) - f(x - ei + ej) + f(x - ei - ej)
                ) / (4 * h**2)
        return H

    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        f0 = self._value(x)
        g = self._grad(x)
        H = self._hess(x, f0)
        if not (np.isfinite(f0) and np.isfinite(g).all() and np.isfinite(H).all()):
            raise SurfaceSingularityError(self, x, "the function or a derivative is not finite")
        return np.array([f0]), g.reshape(1, 3), H.reshape(1, 3, 3)

    def __repr__(self) -> str:
        return f"ImplicitSurface({self._name!r})"


def _shaped(value: ArrayLike, shape: tuple[int, ...], surface: str, what: str) -> FloatArray:
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ConfigError(
            f"{surface}: {what} must return shape {shape}, got {a.shape}", name=what, value=value
        )
    return a
