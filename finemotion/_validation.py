"""Argument checks shared by the package (private).

Pinocchio's C++ does not check sizes in release builds, so every array that
reaches it from a public function passes through here first.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from finemotion.errors import ConfigError, InvalidArrayError

FloatArray = NDArray[np.floating[Any]]
IndexArray = NDArray[np.intp]


def _as_vector(x: ArrayLike, size: int, name: str) -> FloatArray:
    if type(x) is np.ndarray and x.shape == (size,) and x.dtype == np.float64:
        return x
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidArrayError(
            f"{name} must be an array of {size} numbers, got {x!r}",
            name=name,
            value=x,
            expected_shape=(size,),
        ) from e
    if a.shape != (size,):
        raise InvalidArrayError(
            f"{name} must have shape ({size},), got shape {a.shape}",
            name=name,
            value=x,
            expected_shape=(size,),
        )
    return a


def _raise_non_finite(a: FloatArray, name: str) -> None:
    raise InvalidArrayError(
        f"{name} must be finite, got {a.tolist()}",
        name=name,
        value=a,
        expected_shape=a.shape,
    )


def vector(x: ArrayLike, size: int, name: str) -> FloatArray:
    """Return ``x`` as a float vector of shape ``(size,)``, finite, or raise.

    Raises:
        InvalidArrayError: wrong shape, not numeric, or non-finite entries.
    """
    a = _as_vector(x, size, name)
    if not np.isfinite(a).all():
        _raise_non_finite(a, name)
    return a


def shaped(x: ArrayLike, size: int, name: str) -> FloatArray:
    """Return ``x`` as a float vector of shape ``(size,)`` or raise; finiteness unchecked.

    For inputs whose non-finite values surely reach the result: pair it with
    `finite_result`, which checks once for all of them.
    """
    return _as_vector(x, size, name)


def finite_result(out: FloatArray, inputs: dict[str, FloatArray]) -> FloatArray:
    """Return ``out`` if finite; else raise on the first non-finite input, or on overflow."""
    if np.isfinite(out).all():
        return out
    for name, a in inputs.items():
        if not np.isfinite(a).all():
            _raise_non_finite(a, name)
    name = ", ".join(inputs)
    raise InvalidArrayError(
        f"the result overflowed for finite {name}: the values are too large to be a robot state",
        name=name,
        value=tuple(inputs.values()),
        expected_shape=out.shape,
    )


def matrix(x: ArrayLike, shape: tuple[int, int], name: str) -> FloatArray:
    """Return ``x`` as a finite float matrix of the given shape, or raise."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidArrayError(
            f"{name} must be a {shape[0]}x{shape[1]} array of numbers, got {x!r}",
            name=name,
            value=x,
            expected_shape=shape,
        ) from e
    if a.shape != shape:
        raise InvalidArrayError(
            f"{name} must have shape {shape}, got shape {a.shape}",
            name=name,
            value=x,
            expected_shape=shape,
        )
    if not np.isfinite(a).all():
        raise InvalidArrayError(
            f"{name} must be finite, got {a.tolist()}",
            name=name,
            value=x,
            expected_shape=shape,
        )
    return a


def positive(x: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``x`` as a float that is finite and > 0 (>= 0 with ``allow_zero``), or raise."""
    try:
        value = float(x)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name} must be a number, got {x!r}", name=name, value=x) from e
    bound_ok = value >= 0.0 if allow_zero else value > 0.0
    if not (math.isfinite(value) and bound_ok):
        rule = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be finite and {rule}, got {x!r}", name=name, value=x)
    return value


def whole_multiple(value: float, unit: float) -> int | None:
    """``value / unit`` when it is a whole number >= 1 (to 1e-9 relative), else ``None``."""
    count = round(value / unit)
    if count < 1 or abs(count * unit - value) > 1e-9 * max(1.0, value):
        return None
    return count
