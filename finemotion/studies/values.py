"""The small type language of study files: the bounds of their values and the named checks
that the section tables ([`finemotion.studies.sections`][finemotion.studies.sections]) give
each key, with what each allows, in words, for the messages.

Also the structural rules every file and every mapping passes before anything is copied:
nesting and size bounded, keys strings.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from typing import Any

from finemotion._validation import short
from finemotion.errors import ConfigError
from finemotion.hardware import PRESETS, VELOCITY_ESTIMATES
from finemotion.spec import REPORTED_VELOCITIES
from finemotion.studies.sections import (
    CONTROLLER_KINDS,
    PATH_KEYS,
    PLANT_KINDS,
    STABILIZER_KINDS,
    SURFACE_KINDS,
)
from finemotion.trajectory.planning import MAX_PLAN_SAMPLES

__all__ = [
    "CHECKS",
    "MAX_DEPTH",
    "MAX_DURATION",
    "MAX_ENTRIES",
    "MAX_FILE_BYTES",
    "MAX_FORCE",
    "MAX_LENGTH",
    "MAX_MAGNITUDE",
    "MAX_PAYLOAD",
    "MAX_SAMPLES",
    "MAX_SIZE",
    "MAX_SPEED",
    "NORMAL_SPAN",
    "PLANNING_PERIOD",
    "SCALE_RANGE",
]

PLANNING_PERIOD = 1e-3
"""The sample period at which a study's desired trajectory is planned [s]."""

MAX_DURATION = MAX_PLAN_SAMPLES * PLANNING_PERIOD
"""The longest run a study file may ask for [s] (the planner's bound at 1 ms)."""

MAX_SAMPLES = 20_000
"""The most conditions a campaign may draw (its runs are listed before they start)."""

MAX_SIZE = 1_000
"""The largest ``size`` of a drawn vector, and the most raster lines."""

MAX_MAGNITUDE = 1e12
"""The largest magnitude of any number in a study file (a product of two stays finite)."""

MAX_LENGTH = 1e3
"""The largest coordinate, length or joint position in a study file [m or rad]."""

MAX_SPEED = 100.0
"""The fastest path a study file may ask for [m/s]."""

SCALE_RANGE = (1e-6, 1e6)
"""The range of the mass, inertia and link scales of ``[model]`` and ``[truth]``."""

MAX_PAYLOAD = 1e3
"""The heaviest payload [kg]."""

MAX_FORCE = 1e6
"""The largest push component [N]."""

MAX_DEPTH = 32
"""The deepest nesting of tables and lists in a study file."""

MAX_ENTRIES = 100_000
"""The most tables, lists and values in a study file."""

MAX_FILE_BYTES = 4_000_000
"""The largest study file [bytes]."""

NORMAL_SPAN = 6.0
"""A ``normal = [mean, std]`` draw is checked against its key over ``mean +- 6 std``."""


def g(x: float) -> str:
    """A number for a message: ``%g`` with a short exponent (``1e-5``, ``1e6``)."""
    return f"{x:g}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


def fail(where: str, message: str, key: str, value: Any = None) -> ConfigError:
    """The error of a study file: ``where: message``, naming the key and the value."""
    return ConfigError(f"{where}: {message}", name=key, value=value)


# ---------------------------------------------------------------------- value checks


def number(value: Any) -> bool:
    """A finite real number (not a bool), ``|x| <=`` `MAX_MAGNITUDE`."""
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and abs(value) <= MAX_MAGNITUDE
    )


def integer(value: Any) -> bool:
    """A whole number (not a bool)."""
    return isinstance(value, int) and not isinstance(value, bool)


def _within(low: float, high: float) -> Callable[[Any], bool]:
    return lambda x: number(x) and low <= x <= high


def vector(size: int, bound: float = MAX_MAGNITUDE) -> Callable[[Any], bool]:
    """The check of a list of ``size`` numbers, each ``|x| <= bound``."""
    return lambda v: (
        isinstance(v, list) and len(v) == size and all(number(x) and abs(x) <= bound for x in v)
    )


def _direction(value: Any) -> bool:
    """Three bounded numbers whose norm is not zero."""
    return vector(3, MAX_LENGTH)(value) and math.hypot(*value) >= 1e-9


def _gain(allow_zero: bool) -> Callable[[Any], bool]:
    def ok(x: Any) -> bool:
        return number(x) and (x >= 0 if allow_zero else x > 0)

    return lambda v: (
        ok(v) or (isinstance(v, list) and 0 < len(v) <= MAX_SIZE and all(ok(x) for x in v))
    )


def _controllers(value: Any) -> bool:
    if isinstance(value, list):
        return (
            bool(value)
            and all(isinstance(x, str) and x in CONTROLLER_KINDS for x in value)
            and len(set(value)) == len(value)  # a name twice would be one run
        )
    return isinstance(value, dict) and bool(value)


def _one_of(options: Any) -> tuple[Callable[[Any], bool], str]:
    return (lambda v: isinstance(v, str) and v in options, f"one of {', '.join(options)}")


_L, _LOW, _HIGH = g(MAX_LENGTH), *(g(x) for x in SCALE_RANGE)
CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "str": (lambda v: isinstance(v, str) and bool(v), "a non-empty string"),
    "text": (lambda v: isinstance(v, str), "a string"),
    "number": (number, f"a number, |x| <= {g(MAX_MAGNITUDE)}"),
    "positive": (lambda v: number(v) and v > 0, f"a number > 0 and <= {g(MAX_MAGNITUDE)}"),
    "non_negative": (
        lambda v: number(v) and v >= 0,
        f"a number >= 0 and <= {g(MAX_MAGNITUDE)}",
    ),
    "unit_interval": (_within(0.0, 1.0), "a number in [0, 1]"),
    "loop_gain": (lambda v: number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "duration": (
        lambda v: number(v) and 0 < v <= MAX_DURATION,
        f"a number > 0 and <= {g(MAX_DURATION)} [s]",
    ),
    "time": (_within(0.0, MAX_DURATION), f"a time in [0, {g(MAX_DURATION)}] [s]"),
    "length": (
        lambda v: number(v) and 0 < v <= MAX_LENGTH,
        f"a length > 0 and <= {_L} [m]",
    ),
    "signed_length": (_within(-MAX_LENGTH, MAX_LENGTH), f"a number in [-{_L}, {_L}] [m]"),
    "speed": (
        lambda v: number(v) and 0 < v <= MAX_SPEED,
        f"a speed > 0 and <= {g(MAX_SPEED)} [m/s]",
    ),
    "scale": (_within(*SCALE_RANGE), f"a factor in [{_LOW}, {_HIGH}]"),
    "scales": (
        lambda v: (
            isinstance(v, list)
            and 0 < len(v) <= MAX_SIZE
            and all(_within(*SCALE_RANGE)(x) for x in v)
        ),
        f"a list of factors, each in [{_LOW}, {_HIGH}]",
    ),
    "mass": (_within(0.0, MAX_PAYLOAD), f"a mass in [0, {g(MAX_PAYLOAD)}] [kg]"),
    "push_magnitude": (
        _within(-MAX_FORCE, MAX_FORCE),
        f"a force in [-{g(MAX_FORCE)}, {g(MAX_FORCE)}] [N]",
    ),
    "force": (
        vector(3, MAX_FORCE),
        f"a list of 3 force components, each in [-{g(MAX_FORCE)}, {g(MAX_FORCE)}] [N]",
    ),
    "lines": (
        lambda v: integer(v) and 2 <= v <= MAX_SIZE,
        f"an integer from 2 to {MAX_SIZE}",
    ),
    "position": (vector(3, MAX_LENGTH), f"a list of 3 coordinates, each in [-{_L}, {_L}] [m]"),
    "direction": (_direction, f"a direction: 3 numbers, each in [-{_L}, {_L}], not all zero"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "gain": (_gain(False), "a number > 0 or a list of them"),
    "gain0": (_gain(True), "a number >= 0 or a list of them"),
    "poles": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(number(x) and x < 0 for x in v),
        "two negative numbers",
    ),
    "controllers": (
        _controllers,
        f"a list of distinct {', '.join(CONTROLLER_KINDS)}, or [controllers.NAME] tables",
    ),
    "period": (
        lambda v: v == "continuous" or (number(v) and 0 < v <= MAX_DURATION),
        f'a number > 0 and <= {g(MAX_DURATION)} [s], or "continuous"',
    ),
    "plant": _one_of(PLANT_KINDS),
    "surface_kind": _one_of(SURFACE_KINDS),
    "path_kind": _one_of(PATH_KEYS),
    "stabilizer_kind": _one_of(STABILIZER_KINDS),
    "multiplier": (
        lambda v: isinstance(v, str) and v in ("estimate", "initial"),
        "'estimate' or 'initial'",
    ),
    "count": (lambda v: integer(v) and 0 < v <= 2**40, "a whole number > 0"),
    "leakage_kind": (lambda v: isinstance(v, str) and v in ("sigma", "e"), "'sigma' or 'e'"),
    "periods": (lambda v: integer(v) and 0 <= v <= 1000, "a whole number from 0 to 1000"),
    "delay_compensation": (
        lambda v: v == "hardware" or (integer(v) and 0 <= v <= 1000),
        "a whole number from 0 to 1000, or 'hardware' (the [hardware] delay)",
    ),
    "velocity_kind": (
        lambda v: isinstance(v, str) and v in VELOCITY_ESTIMATES,
        ", ".join(f"'{v}'" for v in VELOCITY_ESTIMATES[:-1]) + f" or '{VELOCITY_ESTIMATES[-1]}'",
    ),
    "torque_limits": (
        lambda v: v == "urdf" or _gain(False)(v),
        "'urdf', a number > 0 or a list of them [N m]",
    ),
    "integer": (lambda v: integer(v) and 0 <= v < 2**32, "a whole number >= 0"),
    "hardware_preset": _one_of(PRESETS),
    "spec_arm": _one_of(("hardware", *PRESETS)),
    "reported_velocity": _one_of(REPORTED_VELOCITIES),
    "vector_any": (
        lambda v: (
            isinstance(v, list)
            and 0 < len(v) <= MAX_SIZE
            and all(number(x) and abs(x) <= MAX_LENGTH for x in v)
        ),
        f"a list of numbers, each in [-{_L}, {_L}]",
    ),
    "directions": (
        lambda v: isinstance(v, list) and 2 <= len(v) <= MAX_SIZE and all(_direction(x) for x in v),
        "a list of at least 2 directions [x, y, z], none zero",
    ),
    "locked_joints": (
        lambda v: (
            (
                isinstance(v, dict)
                and all(isinstance(k, str) and k and number(x) for k, x in v.items())
            )
            or (isinstance(v, list) and all(isinstance(x, str) and x for x in v))
        ),
        "a table of joint name = position [rad or m], or a list of joint names (locked at "
        "the reference posture)",
    ),
    "paths": (
        lambda v: isinstance(v, list) and all(isinstance(x, str) and x for x in v),
        "a list of directory paths (relative to the study file)",
    ),
}
"""Each check by name: the test a value must pass, and what it allows, in words."""


# ---------------------------------------------------------------------- structure


def check_structure(data: Any, where: str) -> None:
    """Tables and lists nested at most `MAX_DEPTH` deep, at most `MAX_ENTRIES` in all, and
    every table's keys strings (as in TOML); checked without recursion, before any copy.

    Raises:
        ConfigError: the first rule broken, with the path that breaks it.
    """
    pending: list[tuple[Any, int, str]] = [(data, 1, "")]
    entries = 0
    while pending:
        value, depth, path = pending.pop()
        entries += 1
        if entries > MAX_ENTRIES:
            raise fail(
                where,
                f"more than {MAX_ENTRIES:,} values, lists and tables: a study file is small",
                "study",
            )
        if isinstance(value, dict) or (depth == 1 and isinstance(value, Mapping)):
            items: Iterator[tuple[Any, Any]] = iter(value.items())
        elif isinstance(value, list):
            items = iter(enumerate(value))
        else:
            continue
        if depth > MAX_DEPTH:
            raise fail(
                where,
                f"tables and lists nested more than {MAX_DEPTH} deep (at {short(path)})",
                path.split(".", 1)[0] or "study",
            )
        for key, item in items:
            if not isinstance(key, (str, int)) or (
                isinstance(value, dict) and type(key) is not str
            ):
                raise fail(where, f"keys are strings, got {short(key)} at {short(path)}", "study")
            pending.append((item, depth + 1, f"{path}.{key}" if path else str(key)))


def copy_plain(value: Any) -> Any:
    """A copy of plain data (tables as dicts, lists; other values shared, as TOML's are
    immutable); the nesting was bounded by `check_structure`."""
    if isinstance(value, dict):
        return {k: copy_plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [copy_plain(v) for v in value]
    return value
