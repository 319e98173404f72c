"""Argument checks shared by the package (private).

Pinocchio's C++ does not check sizes in release builds, so every array that
reaches it from a public function passes through here first.
"""

from __future__ import annotations

import math
import reprlib
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from finemotion.errors import ConfigError, InvalidArrayError

FloatArray = NDArray[np.floating[Any]]
IndexArray = NDArray[np.intp]

_short = reprlib.Repr()
_short.maxlist = _short.maxtuple = 12
_short.maxstring = _short.maxother = 80
_short.maxlevel = 3


def short(x: object) -> str:
    """A repr of ``x`` that stays short (a few entries of a long list), for messages."""
    if isinstance(x, np.ndarray):
        if x.size > 12:
            return (
                f"an array of shape {x.shape} ({_short.repr(x.ravel()[:12].tolist())[:-1]}, ...])"
            )
        x = x.tolist()
    return _short.repr(x)


def _not_real(x: object) -> bool:
    """Whether ``x`` holds something numpy would turn into a float that is not a real number
    here: a bool (``float(True) = 1.0``), a string (``float('50') = 50.0``) or a complex."""
    if isinstance(x, bool | np.bool_ | str | bytes | complex | np.complexfloating):
        return True
    if isinstance(x, np.ndarray):
        kind = x.dtype.kind
        return kind in "bcSUV" or (kind == "O" and any(_not_real(e) for e in x.flat))
    if isinstance(x, list | tuple):
        return any(_not_real(e) for e in x)
    return False


def real(x: Any, name: str) -> Any:
    """Return ``x`` if it is a real number or an array of them, else raise.

    Gains and times are real numbers: numpy reads ``True`` as 1.0 and ``'50'`` as 50.0, so a
    typo or a flag in the wrong place would otherwise run as a gain.

    Raises:
        ConfigError: ``x`` is or holds a bool, a string or a complex number.
    """
    if _not_real(x):
        raise ConfigError(
            f"{name} must be a real number (or an array of them), not a bool, a string or a "
            f"complex number, got {short(x)}",
            name=name,
            value=x,
        )
    return x


def _as_vector(x: ArrayLike, size: int, name: str) -> FloatArray:
    if type(x) is np.ndarray and x.shape == (size,) and x.dtype == np.float64:
        return x
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidArrayError(
            f"{name} must be an array of {size} numbers, got {short(x)}",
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
        f"{name} must be finite, got {short(a)}",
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
            f"{name} must be a {shape[0]}x{shape[1]} array of numbers, got {short(x)}",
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
            f"{name} must be finite, got {short(a)}",
            name=name,
            value=x,
            expected_shape=shape,
        )
    return a


def positive(x: float, name: str, *, allow_zero: bool = False) -> float:
    """Return ``x`` as a float that is finite and > 0 (>= 0 with ``allow_zero``), or raise."""
    real(x, name)
    try:
        value = float(x)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name} must be a number, got {short(x)}", name=name, value=x) from e
    bound_ok = value >= 0.0 if allow_zero else value > 0.0
    if not (math.isfinite(value) and bound_ok):
        rule = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be finite and {rule}, got {short(x)}", name=name, value=x)
    return value


def whole_multiple(value: float, unit: float) -> int | None:
    """``value / unit`` when it is a whole number >= 1, else ``None``.

    The rule is relative, so that it holds at every scale (a period of 1.5e-10 s is not a
    whole multiple of a step of 1e-10 s): ``ratio = value / unit`` must be >= 1 and within
    ``1e-9 max(1, ratio)`` of a whole number.
    """
    ratio = value / unit
    count = round(ratio)
    if not (ratio >= 1.0 - 1e-9 and abs(ratio - count) <= 1e-9 * max(1.0, ratio)):
        return None
    return count


def steps_of(value: float, unit: float) -> int:
    """The fewest steps of at most ``unit`` that make ``value``: ``value / unit`` when that is
    a whole number (by `whole_multiple`'s rule, the one meaning of "a whole multiple"), else
    its ceiling; at least 1."""
    whole = whole_multiple(value, unit)
    return whole if whole is not None else max(1, math.ceil(value / unit))


def diagonal_gain(
    value: ArrayLike, size: int, name: str, *, allow_zero: bool = False
) -> FloatArray:
    """A diagonal gain as its diagonal: a scalar for all, or shape (size,); positive entries.

    Raises:
        ConfigError: a wrong size, a non-finite or non-positive (negative with
            ``allow_zero``) entry, a bool or a string.
    """
    a = np.asarray(real(value, name), dtype=float)
    if a.ndim == 0:
        a = np.full(size, float(a))
    elif a.ndim == 2 and a.shape == (size, size):
        if np.any(a != np.diag(np.diag(a))):
            raise ConfigError(f"{name} must be diagonal, got {short(a)}", name=name, value=value)
        a = np.diag(a).copy()
    # A copy: the validated gain is frozen below, and the caller's array must stay theirs.
    gain = vector(a, size, name).copy()
    bad = gain < 0.0 if allow_zero else gain <= 0.0
    if np.any(bad):
        rule = ">= 0" if allow_zero else "> 0"
        raise ConfigError(
            f"{name} must have every diagonal entry {rule} (a positive-definite gain), "
            f"got {short(gain)}",
            name=name,
            value=value,
        )
    gain.flags.writeable = False
    return gain
