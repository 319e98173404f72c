"""The one schema of study files: scenario files and campaign files alike.

A study file describes one physical scenario (the robot, the object's surface and the
clearance, the path, the gains and the stabilizer, how the controllers' model and the true
arm differ from the nominal arm, the start, the times), the controllers to compare, and the
conditions to run them under:

- a **scenario file** has the scenario's sections and, optionally, named ``[variants]``
  (a grid of named changes, as ``finemotion reproduce`` uses);
- a **campaign file** names a base scenario (``scenario = "paper_mirror"``), fixes changes
  to it (``[set]``) and draws ``samples`` conditions from distributions (``[vary]``), each
  from ``numpy.random.default_rng([seed, index])``.

Both are parsed here into a [`Study`][finemotion.studies.Study]; every key is checked, and an
unknown key, a
wrong type, a missing field, an impossible value or a file that is not UTF-8 TOML raises a
[`ConfigError`][finemotion.ConfigError] naming the key, the value and what is allowed, before
anything is built or run.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
from collections.abc import Callable, Iterator, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._validation import short as _short
from finemotion.errors import ConfigError, FinemotionError
from finemotion.hardware import PRESETS, VELOCITY_ESTIMATES
from finemotion.simulation import MAX_STEPS
from finemotion.studies.build import (
    PLANNING_PERIOD,
    build_path,
    build_surface,
    check_against_robot,
    moving_bodies,
    resolve_path,
    robot_check_key,
)
from finemotion.trajectory.planning import MAX_PLAN_SAMPLES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CONTROLLER_KINDS",
    "DISTRIBUTIONS",
    "MAX_DEPTH",
    "MAX_DURATION",
    "MAX_FORCE",
    "MAX_LENGTH",
    "MAX_MAGNITUDE",
    "MAX_PAYLOAD",
    "MAX_SAMPLES",
    "MAX_SPEED",
    "PATH_KEYS",
    "PATH_KINDS",
    "PUSH_KEYS",
    "SCALE_RANGE",
    "STABILIZER_KEYS",
    "STABILIZER_KINDS",
    "SURFACE_KEYS",
    "SURFACE_KINDS",
    "Scenario",
    "Study",
    "list_studies",
    "load_study",
    "parse_scenario",
    "parse_study",
]

CONTROLLER_KINDS = ("fine_motion", "slotine_li", "computed_torque")
"""The controllers a study can run, by kind."""

SURFACE_KINDS = ("plane", "sphere", "cylinder", "wave")
PATH_KINDS = {
    "plane": ("slide", "raster"),
    "sphere": ("arc", "arcs"),
    "cylinder": ("helix",),
    "wave": ("slide",),
}
"""The paths each surface kind offers."""

STABILIZER_KINDS = ("sampled_sliding_mode", "sliding_mode", "baumgarte", "pid", "none")
PLANT_KINDS = ("pinocchio", "mujoco")

SURFACE_KEYS: dict[str, tuple[str, ...]] = {
    "plane": ("point", "normal"),
    "sphere": ("center", "radius"),
    "cylinder": ("point", "axis", "radius"),
    "wave": ("amplitude", "wavelength_x", "wavelength_y", "height"),
}
"""The ``[surface]`` keys of each kind, beside ``kind`` and ``clearance``; any other is
refused."""

PATH_KEYS: dict[str, tuple[str, ...]] = {
    "slide": ("start", "direction", "ramp_time"),
    "raster": ("origin", "along", "across", "length", "width", "lines"),
    "arc": ("directions", "ramp_time"),
    "arcs": ("directions",),
    "helix": ("start_angle", "start_height", "pitch", "reference", "ramp_time"),
}
"""The ``[path]`` keys of each kind, beside ``kind`` and ``speed``; any other is refused
(a raster and the legs of ``arcs`` go rest to rest: they take no ``ramp_time``)."""

STABILIZER_KEYS: dict[str | None, tuple[str, ...]] = {
    None: ("delay_periods", "compensation"),
    "sampled_sliding_mode": (
        "a",
        "b",
        "nu",
        "loop_gain",
        "period",
        "delay_periods",
        "compensation",
    ),
    "sliding_mode": ("a", "b", "nu", "boundary_layer"),
    "baumgarte": ("a", "b"),
    "pid": ("kp", "ki", "kd"),
    "none": (),
}
"""The ``[stabilizer]`` keys of each kind, beside ``kind``; any other is refused. No kind
(``None``) is the designed stabilizer (the sampled sliding mode, its gains designed from the
control period), which takes only its two options; ``period`` is the sampled sliding
mode's period under continuous control only (under sampled control it runs at the control
period)."""

DISTRIBUTIONS = ("uniform", "normal", "choice", "direction")
"""The distributions of a ``[vary]`` entry."""

PUSH_KEYS = ("push.magnitude", "push.direction", "push.duration")
"""Derived keys: ``truth.push = magnitude * direction`` [N] and
``truth.push_end = truth.push_start + duration`` [s]."""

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

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\Z")


def _g(x: float) -> str:
    return f"{x:g}".replace("e+0", "e").replace("e-0", "e-").replace("e+", "e")


# ---------------------------------------------------------------------- value checks


def _number(value: Any) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and abs(value) <= MAX_MAGNITUDE
    )


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _within(low: float, high: float) -> Callable[[Any], bool]:
    return lambda x: _number(x) and low <= x <= high


def _vector(size: int, bound: float = MAX_MAGNITUDE) -> Callable[[Any], bool]:
    return lambda v: (
        isinstance(v, list) and len(v) == size and all(_number(x) and abs(x) <= bound for x in v)
    )


def _direction(value: Any) -> bool:
    """Three bounded numbers whose norm is not zero."""
    return _vector(3, MAX_LENGTH)(value) and math.hypot(*value) >= 1e-9


def _gain(allow_zero: bool) -> Callable[[Any], bool]:
    def ok(x: Any) -> bool:
        return _number(x) and (x >= 0 if allow_zero else x > 0)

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


_L, _LOW, _HIGH = _g(MAX_LENGTH), *(_g(x) for x in SCALE_RANGE)
_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "str": (lambda v: isinstance(v, str) and bool(v), "a non-empty string"),
    "text": (lambda v: isinstance(v, str), "a string"),
    "number": (_number, f"a number, |x| <= {_g(MAX_MAGNITUDE)}"),
    "positive": (lambda v: _number(v) and v > 0, f"a number > 0 and <= {_g(MAX_MAGNITUDE)}"),
    "non_negative": (
        lambda v: _number(v) and v >= 0,
        f"a number >= 0 and <= {_g(MAX_MAGNITUDE)}",
    ),
    "unit_interval": (_within(0.0, 1.0), "a number in [0, 1]"),
    "loop_gain": (lambda v: _number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "duration": (
        lambda v: _number(v) and 0 < v <= MAX_DURATION,
        f"a number > 0 and <= {_g(MAX_DURATION)} [s]",
    ),
    "time": (_within(0.0, MAX_DURATION), f"a time in [0, {_g(MAX_DURATION)}] [s]"),
    "length": (
        lambda v: _number(v) and 0 < v <= MAX_LENGTH,
        f"a length > 0 and <= {_L} [m]",
    ),
    "signed_length": (_within(-MAX_LENGTH, MAX_LENGTH), f"a number in [-{_L}, {_L}] [m]"),
    "speed": (
        lambda v: _number(v) and 0 < v <= MAX_SPEED,
        f"a speed > 0 and <= {_g(MAX_SPEED)} [m/s]",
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
    "mass": (_within(0.0, MAX_PAYLOAD), f"a mass in [0, {_g(MAX_PAYLOAD)}] [kg]"),
    "push_magnitude": (
        _within(-MAX_FORCE, MAX_FORCE),
        f"a force in [-{_g(MAX_FORCE)}, {_g(MAX_FORCE)}] [N]",
    ),
    "force": (
        _vector(3, MAX_FORCE),
        f"a list of 3 force components, each in [-{_g(MAX_FORCE)}, {_g(MAX_FORCE)}] [N]",
    ),
    "lines": (
        lambda v: _integer(v) and 2 <= v <= MAX_SIZE,
        f"an integer from 2 to {MAX_SIZE}",
    ),
    "position": (_vector(3, MAX_LENGTH), f"a list of 3 coordinates, each in [-{_L}, {_L}] [m]"),
    "direction": (_direction, f"a direction: 3 numbers, each in [-{_L}, {_L}], not all zero"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "gain": (_gain(False), "a number > 0 or a list of them"),
    "gain0": (_gain(True), "a number >= 0 or a list of them"),
    "poles": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(_number(x) and x < 0 for x in v),
        "two negative numbers",
    ),
    "controllers": (
        _controllers,
        f"a list of distinct {', '.join(CONTROLLER_KINDS)}, or [controllers.NAME] tables",
    ),
    "period": (
        lambda v: v == "continuous" or (_number(v) and 0 < v <= MAX_DURATION),
        f'a number > 0 and <= {_g(MAX_DURATION)} [s], or "continuous"',
    ),
    "plant": (
        lambda v: isinstance(v, str) and v in PLANT_KINDS,
        f"one of {', '.join(PLANT_KINDS)}",
    ),
    "surface_kind": (
        lambda v: isinstance(v, str) and v in SURFACE_KINDS,
        f"one of {', '.join(SURFACE_KINDS)}",
    ),
    "path_kind": (
        lambda v: isinstance(v, str) and v in PATH_KEYS,
        f"one of {', '.join(PATH_KEYS)}",
    ),
    "stabilizer_kind": (
        lambda v: isinstance(v, str) and v in STABILIZER_KINDS,
        f"one of {', '.join(STABILIZER_KINDS)}",
    ),
    "multiplier": (
        lambda v: isinstance(v, str) and v in ("estimate", "initial"),
        "'estimate' or 'initial'",
    ),
    "count": (lambda v: _integer(v) and 0 < v <= 2**40, "a whole number > 0"),
    "leakage_kind": (lambda v: isinstance(v, str) and v in ("sigma", "e"), "'sigma' or 'e'"),
    "periods": (lambda v: _integer(v) and 0 <= v <= 1000, "a whole number from 0 to 1000"),
    "delay_compensation": (
        lambda v: v == "hardware" or (_integer(v) and 0 <= v <= 1000),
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
    "integer": (lambda v: _integer(v) and 0 <= v < 2**32, "a whole number >= 0"),
    "hardware_preset": (
        lambda v: isinstance(v, str) and v in PRESETS,
        f"one of {', '.join(PRESETS)}",
    ),
    "vector_any": (
        lambda v: (
            isinstance(v, list)
            and 0 < len(v) <= MAX_SIZE
            and all(_number(x) and abs(x) <= MAX_LENGTH for x in v)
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
                and all(isinstance(k, str) and k and _number(x) for k, x in v.items())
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

# section -> key -> (check, required, default); the keys of [surface], [path] and
# [stabilizer] apply by kind (SURFACE_KEYS, PATH_KEYS, STABILIZER_KEYS), and a required
# key of a kind is one whose default is None.
_SECTIONS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "": {
        "name": ("str", True, None),
        "description": ("text", False, ""),
        "duration": ("duration", True, None),
        "dt": ("positive", False, 5e-4),
        "control_period": ("period", False, None),
        "controllers": ("controllers", False, list(CONTROLLER_KINDS)),
        "plant": ("plant", False, "pinocchio"),
        "settle_time": ("time", False, 0.5),
        "band": ("length", False, None),
        # The verdict's tracking bound [m]; None: a quarter of the path's length, see
        # SimulationResult.outcome.
        "tracking_bound": ("length", False, None),
    },
    "robot": {
        "example": ("str", False, None),
        "urdf": ("str", False, None),
        "tool_frame": ("str", False, None),
        "tool_offset": ("position", False, [0.0, 0.0, 0.0]),
        "q_guess": ("vector_any", False, None),
        "paper_arm": ("bool", False, False),
        "locked_joints": ("locked_joints", False, None),
        "package_dirs": ("paths", False, None),
        "reference_posture": ("vector_any", False, None),
    },
    "model": {
        "mass_scale": ("scale", False, 1.0),
        "inertia_scale": ("scale", False, 1.0),
    },
    "surface": {
        "kind": ("surface_kind", True, None),
        "clearance": ("length", True, None),
        "point": ("position", False, None),
        "normal": ("direction", False, None),
        "center": ("position", False, None),
        "radius": ("length", False, None),
        "axis": ("direction", False, None),
        "height": ("signed_length", False, 0.0),
        "amplitude": ("signed_length", False, None),
        "wavelength_x": ("length", False, None),
        "wavelength_y": ("length", False, None),
    },
    "path": {
        "kind": ("path_kind", True, None),
        "start": ("position", False, None),
        "direction": ("direction", False, None),
        "speed": ("speed", True, None),
        "ramp_time": ("time", False, 0.0),
        "origin": ("position", False, None),
        "along": ("direction", False, None),
        "across": ("direction", False, None),
        "length": ("length", False, None),
        "width": ("length", False, None),
        "lines": ("lines", False, None),
        "directions": ("directions", False, None),
        "start_angle": ("number", False, 0.0),
        "start_height": ("signed_length", False, 0.0),
        "pitch": ("signed_length", False, 0.0),
        "reference": ("direction", False, [1.0, 0.0, 0.0]),
    },
    # A gain left out (None) is designed from the model, the trajectory and the period.
    "gains": {
        "Kd": ("gain", False, None),
        "Gamma": ("gain0", False, None),
        "alpha": ("gain", False, None),
        "lambda_d": ("number", False, None),
        "multiplier": ("multiplier", False, "estimate"),
        "physically_consistent": ("bool", False, True),
        "dead_zone": ("non_negative", False, 0.0),
        "leakage": ("non_negative", False, 0.0),
        "leakage_kind": ("leakage_kind", False, "sigma"),
        "Lambda": ("gain", False, None),
        "poles": ("poles", False, None),
    },
    # No kind: the designed stabilizer (the sampled sliding mode at the period).
    "stabilizer": {
        "kind": ("stabilizer_kind", False, None),
        "a": ("non_negative", False, 10.0),
        "b": ("positive", False, 50.0),
        "nu": ("positive", False, 10.0),
        "boundary_layer": ("positive", False, 0.01),
        "kp": ("positive", False, 100.0),
        "ki": ("non_negative", False, 0.0),
        "kd": ("non_negative", False, 20.0),
        "period": ("duration", False, 1e-3),
        "loop_gain": ("loop_gain", False, 0.5),
        "delay_periods": ("delay_compensation", False, 0),
        "compensation": ("unit_interval", False, 1.0),
    },
    "truth": {
        "mass_scale": ("scale", False, 1.0),
        "inertia_scale": ("scale", False, 1.0),
        "payload_mass": ("mass", False, 0.0),
        "payload_com": ("position", False, [0.0, 0.0, 0.0]),
        "link_scales": ("scales", False, None),
        "push": ("force", False, [0.0, 0.0, 0.0]),
        "push_start": ("time", False, 1.0),
        "push_end": ("time", False, 1.5),
    },
    # Sensing, actuation and unmodelled friction (finemotion.Hardware); all off by default.
    "hardware": {
        "preset": ("hardware_preset", False, None),
        "counts_per_revolution": ("count", False, None),
        "position_noise": ("non_negative", False, 0.0),
        "velocity": ("velocity_kind", False, "exact"),
        "velocity_cutoff": ("positive", False, None),
        "delay_periods": ("periods", False, 0),
        "torque_noise": ("gain0", False, 0.0),
        "torque_limits": ("torque_limits", False, None),
        "torque_rate_limit": ("gain", False, None),
        "actuator_lag": ("non_negative", False, 0.0),
        "coulomb_friction": ("gain0", False, 0.0),
        "viscous_friction": ("gain0", False, 0.0),
        "stribeck_friction": ("gain0", False, None),
        "stribeck_velocity": ("positive", False, 0.01),
        "seed": ("integer", False, 0),
        # Scales on the levels above (or the preset's), for campaigns that vary them.
        "friction_scale": ("non_negative", False, 1.0),
        "torque_limit_scale": ("scale", False, 1.0),
        "torque_rate_scale": ("scale", False, 1.0),
    },
    "start": {
        "offset": ("vector_any", False, None),
        "along": ("signed_length", False, 0.0),
        "off": ("signed_length", False, 0.0),
    },
    "outputs": {
        "figures": ("bool", False, True),
        "animation": ("bool", False, True),
    },
}
_REQUIRED_SECTIONS = ("robot", "surface", "path")
_KIND_SECTIONS: dict[str, Mapping[Any, tuple[str, ...]]] = {
    "surface": SURFACE_KEYS,
    "path": PATH_KEYS,
    "stabilizer": STABILIZER_KEYS,
}
_EVERY_KIND = {"surface": ("kind", "clearance"), "path": ("kind", "speed"), "stabilizer": ("kind",)}
_OPTIONAL = ("kind", "across")  # left out: the designed stabilizer, the raster's own across
_DERIVED_CHECKS = {
    "push.magnitude": "push_magnitude",
    "push.direction": "direction",
    "push.duration": "duration",
}
_STUDY_KEYS = ("scenario", "samples", "seed")
_STUDY_SECTIONS = ("set", "vary", "variants")


def _fail(where: str, message: str, key: str, value: Any = None) -> ConfigError:
    return ConfigError(f"{where}: {message}", name=key, value=value)


def _check_structure(data: Any, where: str) -> None:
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
            raise _fail(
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
            raise _fail(
                where,
                f"tables and lists nested more than {MAX_DEPTH} deep (at {_short(path)})",
                path.split(".", 1)[0] or "study",
            )
        for key, item in items:
            if not isinstance(key, (str, int)) or (
                isinstance(value, dict) and type(key) is not str
            ):
                raise _fail(
                    where, f"keys are strings, got {_short(key)} at {_short(path)}", "study"
                )
            pending.append((item, depth + 1, f"{path}.{key}" if path else str(key)))


def _copy(value: Any) -> Any:
    """A copy of plain data (tables as dicts, lists; other values shared, as TOML's are
    immutable); the nesting was bounded by `_check_structure`."""
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


# ---------------------------------------------------------------------- one scenario


@dataclass(frozen=True)
class Scenario:
    """One validated scenario: every section's checked values, defaults filled in.

    Attributes:
        values: section -> key -> value (``""`` is the top level; ``control_period`` is
            ``None`` for continuous control).
        raw: the mapping as written (what dotted changes apply to).
        source: the file it came from (relative URDF paths resolve from it), or ``None``.
    """

    values: dict[str, dict[str, Any]]
    raw: dict[str, Any] = field(repr=False)
    source: Path | None = None

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.values[""]["name"])

    def section(self, name: str) -> dict[str, Any]:
        """One section's values (defaults filled in)."""
        return self.values[name]

    @property
    def clearance(self) -> float:
        """The growth surface's clearance ``delta`` [m]."""
        return float(self.values["surface"]["clearance"])

    @property
    def band(self) -> float:
        """The band's half-width the verdict uses [m]: ``band``, else the clearance."""
        band = self.values[""]["band"]
        return self.clearance if band is None else float(band)

    @property
    def settle_time(self) -> float:
        """From when the band is judged [s]."""
        return float(self.values[""]["settle_time"])

    @property
    def tracking_bound(self) -> float | None:
        """The largest tracking error the verdict allows [m]: ``tracking_bound``, or
        ``None`` for the default (a quarter of the desired path's length; see
        [`SimulationResult.outcome`][finemotion.SimulationResult.outcome])."""
        bound = self.values[""]["tracking_bound"]
        return None if bound is None else float(bound)

    def with_changes(self, changes: Mapping[str, Any], *, where: str = "") -> Scenario:
        """This scenario with dotted-key changes applied (``"truth.mass_scale"``, ``"dt"``,
        the derived push keys), validated again."""
        raw = apply_changes(self.raw, changes)
        return parse_scenario(raw, source=self.source, where=where or self.name)


def parse_scenario(
    data: Mapping[str, Any], *, source: str | os.PathLike[str] | None = None, where: str = ""
) -> Scenario:
    """Validate one scenario given as a mapping (the parsed TOML, without study keys).

    Every key is checked against its section, and in [surface], [path] and [stabilizer]
    against the chosen kind ([`SURFACE_KEYS`][finemotion.studies.schema.SURFACE_KEYS],
    [`PATH_KEYS`][finemotion.studies.schema.PATH_KEYS],
    [`STABILIZER_KEYS`][finemotion.studies.schema.STABILIZER_KEYS]): a key that does not
    apply is refused, never ignored. The scenario's ``values`` hold exactly the keys that
    apply, defaults filled in.

    Raises:
        ConfigError: the first problem found, with the key, the value and what is allowed.
    """
    label_source = where or (str(source) if source is not None else "scenario")
    if not isinstance(data, Mapping):
        raise _fail(label_source, f"a scenario is a table of keys, got {_short(data)}", "scenario")
    _check_structure(data, label_source)
    raw = _copy(data)
    values = _copy(_validated(raw, label_source))
    return Scenario(values=values, raw=raw, source=None if source is None else Path(source))


def _validated(
    raw: dict[str, Any],
    where: str,
    *,
    base: Scenario | None = None,
    changes: Mapping[str, Any] | None = None,
) -> dict[str, dict[str, Any]]:
    """The checked values of a raw scenario (sharing its lists), its cross-checks passed,
    and what the surface's and the path's builders refuse; with ``base`` and the
    ``changes`` that made ``raw`` from it, only what they touch is checked again."""
    touched = _touched(changes or {})
    values = _checked_values(raw, where, None if base is None else base.values, touched)
    _cross_check(values, where)
    if base is None or touched & {"surface", "path"}:
        problem = _geometry_problem(json.dumps({k: values[k] for k in ("surface", "path")}))
        if problem is not None:
            message, section, key, value = problem
            raise _fail(where, f"[{section}] {message}", key, value)
    return values


def _checked_values(
    data: dict[str, Any],
    where: str,
    base: dict[str, dict[str, Any]] | None = None,
    touched: AbstractSet[str] = frozenset(),
) -> dict[str, dict[str, Any]]:
    """Each section's checked values: the keys given, then the defaults of the keys that
    apply (sharing their lists with ``data`` and the defaults: copy before handing out).

    With ``base`` (the checked values of the scenario that ``data`` changes), only the
    ``touched`` sections ([`_touched`]) are checked again; the others are ``base``'s.
    """
    top = {k: v for k, v in data.items() if not isinstance(v, dict) or k == "controllers"}
    sections = {k: v for k, v in data.items() if isinstance(v, dict) and k != "controllers"}
    unknown = [k for k in sections if k not in _SECTIONS]
    if unknown:
        raise _fail(
            where,
            f"unknown section [{_short(unknown[0])[1:-1]}]; sections are "
            f"{sorted(s for s in _SECTIONS if s)}",
            unknown[0],
        )
    for needed in _REQUIRED_SECTIONS:
        if needed not in sections:
            raise _fail(where, f"missing section [{needed}]", needed)
    values: dict[str, dict[str, Any]] = {}
    for section in _SECTIONS:
        given = top if section == "" else sections.get(section, {})
        if base is not None and section not in touched:
            values[section] = base[section]
        else:
            values[section] = _checked_section(section, given, values, where)
    return values


def _touched(changes: Mapping[str, Any]) -> set[str]:
    """The sections dotted ``changes`` set, with those whose keys depend on them: the
    stabilizer on the top level (its period), the path on the surface (its kind)."""
    touched = {"truth" if k in PUSH_KEYS else k.rpartition(".")[0] for k in changes}
    if "" in touched:
        touched.add("stabilizer")
    if "surface" in touched:
        touched.add("path")
    return touched


def _checked_section(
    section: str, given: dict[str, Any], values: dict[str, dict[str, Any]], where: str
) -> dict[str, Any]:
    """One section's checked values (``values``: the sections before it)."""
    schema = _SECTIONS[section]
    label = "top level" if section == "" else f"[{section}]"
    for key in given:
        if key not in schema:
            raise _fail(
                where,
                f"unknown key {_short(key)} in {label}; allowed: {', '.join(sorted(schema))}",
                key,
                _short(given[key]),
            )
    keys: tuple[str, ...] = tuple(schema)
    if section in _KIND_SECTIONS:
        keys = _kind_keys(section, given, values, where)
    checked: dict[str, Any] = {}
    for key in keys:
        check, required, default = schema[key]
        if key not in given:
            if required:
                raise _fail(where, f"missing key '{key}' in {label}", key)
            if section in _KIND_SECTIONS and default is None and key not in _OPTIONAL:
                raise _fail(where, f"{label} kind '{checked['kind']}' needs key '{key}'", key)
            checked[key] = default
            continue
        test, allowed = _CHECKS[check]
        if not test(given[key]):
            raise _fail(
                where,
                f"{label} key '{key}' must be {allowed}, got {_short(given[key])}",
                key,
                _short(given[key]),
            )
        checked[key] = given[key]
    return checked


def _kind_keys(
    section: str, given: dict[str, Any], values: dict[str, dict[str, Any]], where: str
) -> tuple[str, ...]:
    """The keys of ``section`` that apply to its chosen kind (every given one must).

    Raises:
        ConfigError: a kind that is not one of the section's, or a key of another kind,
            naming the kind, its keys and the kinds the key belongs to.
    """
    schema = _SECTIONS[section]
    label = f"[{section}]"
    kind = given.get("kind", schema["kind"][2])
    test, allowed = _CHECKS[schema["kind"][0]]
    if "kind" in given and not test(kind):
        raise _fail(
            where, f"{label} key 'kind' must be {allowed}, got {_short(kind)}", "kind", kind
        )
    if section == "path" and kind is not None:
        surface = values["surface"]["kind"]
        if kind not in PATH_KINDS[surface]:
            raise _fail(
                where,
                f"[path] kind for a {surface} must be one of {', '.join(PATH_KINDS[surface])}, "
                f"got {_short(kind)}",
                "kind",
                kind,
            )
    table: Mapping[Any, tuple[str, ...]] = _KIND_SECTIONS[section]
    if kind not in table:  # a required kind left out: reported as missing
        return _EVERY_KIND[section]
    own = table[kind]
    sampled = values[""]["control_period"] not in (None, "continuous")
    if section == "stabilizer" and kind == "sampled_sliding_mode" and sampled:
        own = tuple(k for k in own if k != "period")
        if "period" in given:
            raise _fail(
                where,
                "[stabilizer] 'period' is the sampled sliding mode's period under continuous "
                "control; under sampled control (control_period = "
                f"{_g(values['']['control_period'])} s) it runs at the control period, so "
                "'period' would be ignored: remove it",
                "period",
                given["period"],
            )
    keys = (*_EVERY_KIND[section], *own)
    for key in given:
        if key in keys:
            continue
        others = [str(k) for k, ks in table.items() if key in ks and k is not None]
        if kind is None:
            message = (
                f"[stabilizer] key '{key}' needs a kind: without 'kind' the stabilizer is the "
                "designed one (the sampled sliding mode, its a, b, nu designed from the control "
                f"period), which takes only {', '.join(own)}; give kind = "
                f"{' or '.join(repr(k) for k in others)} to set '{key}'"
            )
        else:
            message = (
                f"{label} key '{key}' does not apply to kind '{kind}', which takes: "
                f"{', '.join(keys)}; '{key}' is a key of kind {', '.join(others)}"
            )
        raise _fail(where, message, key, _short(given[key]))
    return keys


@lru_cache(maxsize=256)
def _geometry_problem(geometry_json: str) -> tuple[str, str, str, Any] | None:
    """What the surface's or the path's builder refuses (parallel or normal directions, a
    start that no growth surface holds), as (message, section, key, value), or ``None``;
    cached per geometry, since a campaign's conditions rarely change it."""
    values = json.loads(geometry_json)
    try:
        surface = build_surface(values["surface"])
    except FinemotionError as e:
        name = getattr(e, "name", None) or "surface"
        return str(e), "surface", name, _short(getattr(e, "value", None))
    try:
        build_path(values, surface)
    except FinemotionError as e:
        name = getattr(e, "name", None) or "path"
        return str(e), "path", name, _short(getattr(e, "value", None))
    return None


def _whole(ratio: float) -> bool:
    """``ratio`` is a whole number >= 1, to a relative 1e-9."""
    return round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio)


def _cross_check(v: dict[str, dict[str, Any]], source: str) -> None:
    robot = v["robot"]
    chosen = [k for k in ("example", "urdf") if robot[k] is not None] + (
        ["paper_arm"] if robot["paper_arm"] else []
    )
    if len(chosen) != 1:
        raise _fail(
            source,
            "[robot] needs exactly one of 'example', 'urdf' or 'paper_arm = true'",
            "robot",
            chosen,
        )
    if robot["package_dirs"] is not None and robot["urdf"] is None:
        raise _fail(
            source,
            "[robot] 'package_dirs' goes with 'urdf' (example robots know their own)",
            "package_dirs",
            _short(robot["package_dirs"]),
        )
    for key in ("locked_joints", "reference_posture"):
        if robot[key] is not None and robot["paper_arm"]:
            raise _fail(
                source,
                f"[robot] '{key}' goes with 'example' or 'urdf', not with 'paper_arm = true'",
                key,
                _short(robot[key]),
            )
    path = v["path"]
    if path["kind"] == "arc" and len(path["directions"]) != 2:
        raise _fail(
            source,
            f"[path] kind 'arc' takes 2 directions (its start and end), got "
            f"{len(path['directions'])}; kind 'arcs' joins more",
            "directions",
            _short(path["directions"]),
        )
    truth = v["truth"]
    if any(x != 0.0 for x in truth["push"]) and not truth["push_end"] > truth["push_start"]:
        raise _fail(
            source,
            f"[truth] push_end ({truth['push_end']} s) must be after push_start "
            f"({truth['push_start']} s)",
            "push_end",
            truth["push_end"],
        )
    top = v[""]
    if top["control_period"] == "continuous":
        top["control_period"] = None
    dt, duration, period = top["dt"], top["duration"], top["control_period"]
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise _fail(
            source,
            f"duration / dt = {steps:.3g} steps exceeds the bound of {MAX_STEPS:,}: lengthen "
            f"dt ({dt:g} s) or shorten the duration ({duration:g} s)",
            "dt",
            dt,
        )
    if not _whole(duration / dt):
        raise _fail(
            source,
            f"duration ({duration:g} s) must be a whole multiple of dt ({dt:g} s), at least one",
            "duration",
            duration,
        )
    if period is not None:
        if not _whole(period / dt):
            raise _fail(
                source,
                f"control_period ({period:g} s) must be a whole multiple of dt ({dt:g} s), at "
                "least one, to a relative 1e-9",
                "control_period",
                period,
            )
        if not _whole(duration / period):
            raise _fail(
                source,
                f"duration ({duration:g} s) must be a whole number of control periods "
                f"({period:g} s), at least one: the control period cannot exceed the duration",
                "control_period",
                period,
            )
    if not top["settle_time"] < duration:
        raise _fail(
            source,
            f"settle_time ({top['settle_time']:g} s) must be shorter than the duration "
            f"({duration:g} s): the verdict judges the band and the path from the settle time "
            "on, so the run must last past it",
            "settle_time",
            top["settle_time"],
        )
    hardware = v["hardware"]
    defaults = _SECTIONS["hardware"]
    acting = [k for k, value in hardware.items() if k != "seed" and value != defaults[k][2]]
    if period is None and acting:
        raise _fail(
            source,
            f"[hardware] '{acting[0]}' needs sampled control: the hardware model (sensing, "
            "actuation, friction) acts at the control instants; give control_period",
            acting[0],
            _short(hardware[acting[0]]),
        )
    stabilizer_period = v["stabilizer"].get("period", 0.0)
    if stabilizer_period > duration:
        raise _fail(
            source,
            f"[stabilizer] period ({stabilizer_period:g} s) cannot exceed the duration "
            f"({duration:g} s)",
            "period",
            stabilizer_period,
        )


def _rekinded(table: dict[str, Any], kind: Any, section: str) -> dict[str, Any]:
    """A base's ``[section]`` for a change to another ``kind``: only its keys common to
    every kind (the clearance, the speed) carry over; the old kind's own keys cannot apply.
    The same kind: the table as it is."""
    if table.get("kind") == kind:
        return table
    return {k: v for k, v in table.items() if k in _EVERY_KIND[section] and k != "kind"}


def apply_changes(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` (a raw scenario mapping) with dotted-key changes applied, in a copy.

    ``"section.key"`` sets a key of a section, ``"key"`` a top-level key; the derived
    [`PUSH_KEYS`][finemotion.studies.PUSH_KEYS] set ``truth.push`` and ``truth.push_end``.
    A change of ``surface.kind``, ``path.kind`` or ``stabilizer.kind`` to another kind keeps,
    of the base's section, only the keys common to every kind (``clearance``, ``speed``).
    """
    _check_structure(changes, "changes")
    return _applied(base, changes, copy=True)


def _applied(base: Mapping[str, Any], changes: Mapping[str, Any], *, copy: bool) -> dict[str, Any]:
    """`apply_changes`; without ``copy``, the result shares its lists and the tables it does
    not change with ``base`` (for checks that only read it)."""
    if copy:
        scenario = _copy(dict(base))
    else:
        scenario = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for section in _KIND_SECTIONS:
        kind = changes.get(f"{section}.kind")
        if kind is not None and isinstance(scenario.get(section), dict):
            scenario[section] = _rekinded(scenario[section], kind, section)
    for key, value in changes.items():
        if key not in PUSH_KEYS:
            section, _, name = key.rpartition(".")
            if section:
                table = scenario.setdefault(section, {})
                if not isinstance(table, dict):
                    raise ConfigError(
                        f"'{key}' sets a key of [{section}], but '{section}' is not a section",
                        name=key,
                        value=_short(value),
                    )
                table[name] = _copy(value) if copy else value
            else:
                scenario[name] = _copy(value) if copy else value
    orphans = [k for k in PUSH_KEYS[1:] if k in changes and "push.magnitude" not in changes]
    if orphans:
        raise ConfigError(
            f"'{orphans[0]}' goes with 'push.magnitude' (together they set truth.push and "
            "truth.push_end); give push.magnitude, or set truth.push directly",
            name=orphans[0],
            value=_short(changes[orphans[0]]),
        )
    if "push.magnitude" in changes:
        truth = scenario.setdefault("truth", {})
        if not isinstance(truth, dict):
            raise ConfigError(
                "'push.magnitude' sets keys of [truth], but 'truth' is not a section",
                name="push.magnitude",
                value=_short(truth),
            )
        for key in PUSH_KEYS:
            test, allowed = _CHECKS[_DERIVED_CHECKS[key]]
            if key in changes and not test(changes[key]):
                raise ConfigError(
                    f"{key} must be {allowed}, got {_short(changes[key])}",
                    name=key,
                    value=_short(changes[key]),
                )
        magnitude = float(changes["push.magnitude"])
        direction = np.array(changes.get("push.direction", [1.0, 0.0, 0.0]), dtype=float)
        truth["push"] = (magnitude * direction / np.linalg.norm(direction)).tolist()
        start = truth.get("push_start", 1.0)
        duration = changes.get("push.duration", 0.5)
        if not _CHECKS["time"][0](start):
            raise ConfigError(
                f"[truth] push_start must be {_CHECKS['time'][1]}, got {_short(start)}",
                name="push_start",
                value=_short(start),
            )
        truth["push_end"] = float(start) + float(duration)
    return scenario


def _dotted(where: str, table: Any, section: str, *, leaf: Callable[[Any], bool]) -> dict:
    """A ``[set]``-like table as dotted key -> value (TOML's nested tables flattened)."""
    if not isinstance(table, dict):
        raise _fail(
            where, f"[{section}] must be a table of dotted keys, got {_short(table)}", section
        )
    out: dict[str, Any] = {}

    def walk(prefix: str, t: dict[str, Any]) -> None:
        for key, value in t.items():
            name = f"{prefix}.{key}" if prefix else key
            if isinstance(value, dict) and not leaf(value):
                walk(name, value)
            else:
                out[name] = value

    walk("", table)
    return out


# ---------------------------------------------------------------------- distributions


@dataclass(frozen=True)
class Distribution:
    """One ``[vary]`` entry: a dotted key and the law its value is drawn from."""

    key: str
    kind: str
    params: Any
    size: int | str | None

    def draw(self, rng: np.random.Generator, links: int) -> Any:
        """One value (``links``: the size of ``size = "links"`` draws)."""
        size = links if self.size == "links" else self.size
        if self.kind in ("uniform", "normal"):
            a, b = self.params
            count = 1 if size is None else int(size)
            draw = rng.uniform if self.kind == "uniform" else rng.normal
            value = [float(x) for x in draw(a, b, count)]
            return value[0] if size is None else value
        if self.kind == "choice":
            return _copy(self.params[int(rng.integers(len(self.params)))])
        if self.params == "sphere":
            u = rng.standard_normal(3)
            return (u / np.linalg.norm(u)).tolist()
        a, b = (np.asarray(v, dtype=float) for v in self.params)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        return (math.cos(angle) * a + math.sin(angle) * b).tolist()

    def spec(self) -> dict[str, Any]:
        """The entry as written."""
        out: dict[str, Any] = {self.kind: self.params}
        if self.size is not None:
            out["size"] = self.size
        return out


def _is_distribution(value: Any) -> bool:
    """A ``[vary]`` table is an entry unless it only holds tables (TOML's nested keys)."""
    return isinstance(value, dict) and (
        any(k in DISTRIBUTIONS for k in value)
        or not all(isinstance(v, dict) for v in value.values())
    )


def _parse_distribution(where: str, key: str, spec: Any) -> Distribution:
    if not isinstance(spec, dict):
        raise _fail(
            where,
            f"[vary] '{key}' must be a table such as {{ uniform = [0.7, 1.3] }}, got "
            f"{_short(spec)}",
            key,
            spec,
        )
    kinds = [k for k in spec if k in DISTRIBUTIONS]
    unknown = [k for k in spec if k not in (*DISTRIBUTIONS, "size")]
    if len(kinds) != 1 or unknown:
        raise _fail(
            where,
            f"[vary] '{key}' needs exactly one of {', '.join(DISTRIBUTIONS)} (and optionally "
            f"'size'), got {sorted(spec)}",
            key,
            spec,
        )
    kind = kinds[0]
    params = spec[kind]
    size = spec.get("size")
    if size is not None and not (size == "links" or (_integer(size) and 1 <= size <= MAX_SIZE)):
        raise _fail(
            where, f"[vary] '{key}' size must be 'links' or an integer 1..{MAX_SIZE}", key, size
        )
    numbers = isinstance(params, list) and all(_number(x) for x in params)
    if kind == "uniform" and not (numbers and len(params) == 2 and params[0] <= params[1]):
        raise _fail(where, f"[vary] '{key}' uniform needs [low, high], got {_short(params)}", key)
    if kind == "normal" and not (numbers and len(params) == 2 and params[1] >= 0):
        raise _fail(
            where, f"[vary] '{key}' normal needs [mean, std >= 0], got {_short(params)}", key
        )
    if kind == "choice" and not (isinstance(params, list) and params):
        raise _fail(
            where, f"[vary] '{key}' choice needs a non-empty list, got {_short(params)}", key
        )
    if kind == "direction":
        planar = (
            isinstance(params, list) and len(params) == 2 and all(_vector(3)(v) for v in params)
        )
        if params != "sphere" and not planar:
            raise _fail(
                where,
                f"[vary] '{key}' direction needs \"sphere\" or two orthonormal vectors "
                f"[[ux, uy, uz], [vx, vy, vz]] spanning a plane, got {_short(params)}",
                key,
            )
        if planar:
            a, b = (np.asarray(v, dtype=float) for v in params)
            if not np.allclose([a @ a, b @ b, a @ b], [1.0, 1.0, 0.0], atol=1e-9):
                raise _fail(where, f"[vary] '{key}' direction vectors must be orthonormal", key)
    if kind in ("choice", "direction") and size is not None:
        raise _fail(where, f"[vary] '{key}' {kind} takes no 'size'", key, size)
    return Distribution(key, kind, _copy(params), size)


def _support_problem(d: Distribution, links: int) -> str | None:
    """A value ``d`` can draw that its key refuses, in words, or ``None`` (an unknown key
    is left to the scenario's check)."""
    check = _DERIVED_CHECKS.get(d.key)
    section, _, leaf = d.key.rpartition(".")
    if check is None:
        entry = _SECTIONS.get(section, {}).get(leaf)
        if entry is None:
            return None
        check = entry[0]
    test, allowed = _CHECKS[check]
    size = links if d.size == "links" else d.size
    if d.kind in ("uniform", "normal"):
        low, high = (float(x) for x in d.params)
        if d.kind == "normal":
            low, high = low - NORMAL_SPAN * high, low + NORMAL_SPAN * high
        candidates: list[Any] = [x if size is None else [x] * int(size) for x in (low, high)]
    elif d.kind == "choice":
        candidates = list(d.params)
    else:
        candidates = [[1.0, 0.0, 0.0] if d.params == "sphere" else list(d.params[0])]
    for value in candidates:
        if not test(value):
            where = "the top level" if not section else f"[{section}]"
            span = " (a normal is checked over mean +- 6 std)" if d.kind == "normal" else ""
            return (
                f"[vary] '{d.key}' = {_short(d.spec())} can draw {_short(value)}{span}, which "
                f"{where} key '{leaf}' refuses: it must be {allowed}"
            )
    return None


# ---------------------------------------------------------------------- the study


@dataclass(frozen=True)
class Run:
    """One controller under one condition of a study: plain data, so it crosses processes.

    Attributes:
        study: the study's name.
        condition: the condition's index.
        variant: the condition's name (scenario variants), or ``None``.
        controller: the run's name in the study.
        kind: the controller kind ([`CONTROLLER_KINDS`][finemotion.studies.CONTROLLER_KINDS]).
        base: the study's scenario mapping (shared by its runs, never changed).
        changes: the controller's and the condition's dotted changes to it.
        source: the file relative paths resolve from.
        values: the condition's drawn values (the table's parameter columns).
    """

    study: str
    condition: int
    variant: str | None
    controller: str
    kind: str
    base: dict[str, Any] = field(repr=False)
    changes: dict[str, Any]
    source: str | None
    values: dict[str, Any]

    @property
    def scenario(self) -> dict[str, Any]:
        """The scenario mapping with every change applied (a new copy)."""
        return apply_changes(self.base, self.changes)


@dataclass(frozen=True)
class Task:
    """One task of a campaign that draws its conditions on several scenarios (``[tasks]``).

    Attributes:
        name: the task's name (the table's ``task`` column).
        scenario: its base scenario (its ``set`` applied).
        vary: its drawn entries (the campaign's ``[vary]``, then its own).
        samples: its number of conditions.
        offset: its first condition's index (the declared samples of the tasks before it,
            so a shorter run of the campaign numbers the conditions as the full one).
        links: its arm's moving bodies.
    """

    name: str
    scenario: Scenario
    vary: tuple[Distribution, ...]
    samples: int
    offset: int
    links: int


@dataclass(frozen=True)
class Study:
    """A validated study: one scenario, its controllers and the conditions to run them under.

    Build one with [`load_study`][finemotion.studies.load_study] or
    [`parse_study`][finemotion.studies.parse_study].

    Attributes:
        name: the study's name (a valid folder name: no separator, no ``..``).
        description: free text.
        scenario: the base scenario (``[set]`` applied).
        controllers: run name -> ``{"controller": kind, "set": {dotted key: value}}``.
        variants: condition name -> dotted changes (``[variants]``), in order; empty for
            drawn or single-condition studies.
        vary: the drawn entries (``[vary]``), in order.
        samples: the number of conditions (drawn studies); 1 or the number of variants.
        seed: condition ``i`` is drawn from ``default_rng([seed, i])``.
        source: the study file.
        links: the arm's moving bodies (the size of ``size = "links"`` draws).
        tasks: a campaign on several scenarios (``[tasks]``): its tasks, in order; then
            ``scenario`` is the first task's, and ``samples`` the sum of theirs.
    """

    name: str
    description: str
    scenario: Scenario
    controllers: dict[str, dict[str, Any]]
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    vary: tuple[Distribution, ...] = ()
    samples: int = 1
    seed: int = 0
    source: Path | None = None
    links: int = 1
    tasks: tuple[Task, ...] = ()

    @property
    def drawn(self) -> bool:
        """Whether the conditions are drawn from ``[vary]`` (a campaign)."""
        return bool(self.vary)

    @property
    def settle_time(self) -> float:
        """From when the band is judged [s]."""
        return self.scenario.settle_time

    @property
    def band(self) -> float:
        """The band's half-width the verdict uses [m]."""
        return self.scenario.band

    @property
    def tracking_bound(self) -> float | None:
        """The tracking bound the verdict uses [m] (``None``: the default)."""
        return self.scenario.tracking_bound

    def with_samples(self, samples: int) -> Study:
        """The same campaign with another number of conditions (the first ones are equal).

        Raises:
            ConfigError: not an integer in
                1..[`MAX_SAMPLES`][finemotion.studies.schema.MAX_SAMPLES], or a study whose
                conditions are not drawn.
        """
        if not (_integer(samples) and 1 <= samples <= MAX_SAMPLES):
            raise ConfigError(
                f"samples must be an integer from 1 to {MAX_SAMPLES}, got {_short(samples)}",
                name="samples",
                value=samples,
            )
        if not self.drawn:
            raise ConfigError(
                f"study '{self.name}' draws no conditions ([vary]); samples does not apply",
                name="samples",
                value=samples,
            )
        if self.tasks:  # the first ``samples`` conditions of each task
            tasks = tuple(replace(t, samples=min(samples, t.samples)) for t in self.tasks)
            return replace(self, tasks=tasks, samples=sum(t.samples for t in tasks))
        study = replace(self, samples=samples)
        if samples > self.samples:  # conditions not checked at load
            study.check()
        return study

    def _task_of(self, index: int) -> tuple[Task | None, int]:
        """The task of the ``index``-th condition run, and its condition number."""
        for task in self.tasks:
            if index < task.samples:
                return task, task.offset + index
            index -= task.samples
        return None, index

    def conditions(self) -> list[int]:
        """The condition numbers the study runs, in order."""
        if not self.tasks:
            return list(range(self.samples))
        return [t.offset + i for t in self.tasks for i in range(t.samples)]

    def condition_spans(self) -> str:
        """The condition numbers, in words (``0..N-1``, or each task's span)."""
        if not self.tasks:
            return f"0..{self.samples - 1}"
        return ", ".join(f"{t.offset}..{t.offset + t.samples - 1} ({t.name})" for t in self.tasks)

    def task(self, condition: int) -> Task | None:
        """The task condition number ``condition`` belongs to (``None``: no tasks)."""
        for task in self.tasks:
            if task.offset <= condition < task.offset + task.samples:
                return task
        return None

    def with_changes(self, changes: Mapping[str, Any]) -> Study:
        """The same study with dotted-key changes to its base scenario, validated again."""
        study = replace(self, scenario=self.scenario.with_changes(changes, where=self.name))
        study.check()
        return study

    def select_variants(self, names: list[str]) -> Study:
        """The same study restricted to some of its variants, in their order.

        Raises:
            ConfigError: a name that is not a variant of the study.
        """
        unknown = [n for n in names if n not in self.variants]
        if unknown:
            raise ConfigError(
                f"'{unknown[0]}' is not a variant of study '{self.name}'; variants are: "
                f"{', '.join(self.variants)}",
                name="variants",
                value=unknown[0],
            )
        chosen = {n: c for n, c in self.variants.items() if n in names}
        return replace(self, variants=chosen, samples=len(chosen))

    def condition(self, index: int) -> dict[str, Any]:
        """The changes of condition ``index``: its drawn values, or its variant's changes
        (with tasks, ``index`` is the condition number:
        [`conditions`][finemotion.studies.Study.conditions])."""
        if self.tasks:
            task = self.task(index)
            if task is None:
                raise ConfigError(
                    f"condition {index} is in no task of '{self.name}': {self.condition_spans()}",
                    name="condition",
                    value=index,
                )
            rng = np.random.default_rng([self.seed, index])
            return {d.key: d.draw(rng, task.links) for d in task.vary}
        if self.drawn:
            rng = np.random.default_rng([self.seed, index])
            return {d.key: d.draw(rng, self.links) for d in self.vary}
        if self.variants:
            return dict(list(self.variants.values())[index])
        return {}

    def condition_name(self, index: int) -> str | None:
        """The variant's name of condition ``index`` (``None`` for drawn conditions)."""
        if self.variants:
            return list(self.variants)[index]
        return None if self.drawn else "nominal"

    def runs(self) -> Iterator[Run]:
        """Every (condition, controller) run, condition-major."""
        for index in self.conditions():
            task = self.task(index)
            scenario = self.scenario if task is None else task.scenario
            source = None if scenario.source is None else str(scenario.source)
            values = self.condition(index)
            columns = values if task is None else {"task": task.name, **values}
            for name, spec in self.controllers.items():
                yield Run(
                    study=self.name,
                    condition=index,
                    variant=self.condition_name(index),
                    controller=name,
                    kind=spec["controller"],
                    base=scenario.raw,
                    changes={**spec["set"], **values},
                    source=source,
                    values=columns if self.drawn else {},
                )

    def run_scenario(self, run: Run) -> Scenario:
        """The validated scenario of one run."""
        where = f"{self.name}: condition {run.condition}, {run.controller}"
        return parse_scenario(run.scenario, source=run.source, where=where)

    def check(self) -> None:
        """Validate every controller under every condition (done at load): each drawn
        entry's range against its key, then each drawn condition or variant, as a
        scenario, before any run.

        A ``uniform`` is checked at its bounds, a ``normal`` over mean +- `NORMAL_SPAN`
        standard deviations, a ``choice`` at each option; then every condition the study
        draws is parsed with each controller's changes, so that a value drawn out of range
        is refused here, naming its distribution.

        Raises:
            ConfigError: a ``[set]``, ``[vary]`` or ``[variants]`` change, or a
                controller's ``set``, that makes an invalid scenario, or sizes that do not
                fit the arm ([`check_against_robot`][finemotion.studies.build.check_against_robot]).
            ModelLoadError: the arm cannot be loaded.
        """
        parts = [(t.vary, t.links, f" [tasks.{t.name}]") for t in self.tasks]
        for vary, links, label in parts or [(self.vary, self.links, "")]:
            for d in vary:
                problem = _support_problem(d, links)
                if problem is not None:
                    raise _fail(f"{self.name}{label}", problem, d.key, _short(d.spec()))
        distinct: dict[str, tuple[str, dict[str, Any]]] = {}
        for name, spec in self.controllers.items():
            key = json.dumps(spec["set"], sort_keys=True, default=repr)
            distinct.setdefault(key, (name, spec["set"]))
        checked_on_robot: set[str] = set()
        for index in self.conditions():
            task = self.task(index)
            base = self.scenario if task is None else task.scenario
            drawn = self.condition(index)
            label = self.condition_name(index) or f"condition {index}"
            if task is not None:
                label = f"task {task.name}, {label}"
            for name, changes in distinct.values():
                where = f"{self.name} ({label}, {name})"
                merged = {**changes, **drawn}
                try:
                    raw = _applied(base.raw, merged, copy=False)
                except ConfigError as e:
                    raise ConfigError(f"{where}: {e}", name=e.name, value=e.value) from e
                try:
                    values = _validated(raw, where, base=base, changes=merged)
                except ConfigError as e:
                    raise ConfigError(
                        f"{e}{self._drawn_note(e, drawn, task)}", name=e.name, value=e.value
                    ) from e
                scenario = Scenario(values=values, raw=raw, source=base.source)
                robot_key = robot_check_key(scenario)
                if robot_key not in checked_on_robot:
                    try:
                        check_against_robot(scenario, where)
                    except ConfigError as e:
                        note = self._drawn_note(e, drawn, task)
                        raise ConfigError(f"{e}{note}", name=e.name, value=e.value) from e
                    checked_on_robot.add(robot_key)

    def _drawn_note(self, error: ConfigError, drawn: dict[str, Any], task: Task | None) -> str:
        """Which ``[vary]`` entry drew the value an error names, in words (or "")."""
        vary = self.vary if task is None else task.vary
        for d in vary:
            if error.name in (d.key, d.key.rpartition(".")[2]) and d.key in drawn:
                return (
                    f" (drawn: {d.key} = {_short(drawn[d.key])} from [vary] "
                    f"{_short(d.spec())}; give a range the key allows)"
                )
        return ""

    def definition(self) -> dict[str, Any]:
        """Everything that decides the study's rows, as plain values (the journal's
        fingerprint is its hash): the resolved scenario, the controllers, the conditions,
        the seed, the verdict's settle time and band. The number of samples is not part
        of it, so a longer campaign reuses a shorter one's rows."""
        return {
            "name": self.name,
            "scenario": self.scenario.raw,
            "controllers": self.controllers,
            "variants": self.variants,
            "vary": [{"key": d.key, **d.spec()} for d in self.vary],
            "seed": self.seed,
            "settle_time": self.settle_time,
            "band": self.band,
            "tracking_bound": self.tracking_bound,
            "files": _file_digests(self.scenario),
            **(
                {
                    "tasks": [
                        {
                            "name": t.name,
                            "scenario": t.scenario.raw,
                            "vary": [{"key": d.key, **d.spec()} for d in t.vary],
                            "offset": t.offset,
                            "files": _file_digests(t.scenario),
                        }
                        for t in self.tasks
                    ]
                }
                if self.tasks
                else {}
            ),
        }

    def fingerprint(self, version: str) -> str:
        """The SHA-256 of [`definition`][finemotion.studies.Study.definition] and the package
        ``version``."""
        text = json.dumps({"definition": self.definition(), "finemotion": version}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def _file_digests(scenario: Scenario) -> dict[str, str]:
    """The SHA-256 of the URDF file a scenario loads (its contents are part of the question)."""
    urdf = scenario.values["robot"]["urdf"]
    if urdf is None:
        return {}
    path = resolve_path(urdf, scenario.source)
    try:
        return {str(path): hashlib.sha256(path.read_bytes()).hexdigest()}
    except OSError:
        return {str(path): "unreadable"}


def check_name(name: Any, where: str) -> str:
    """A study name, which also names its output folder: letters, digits, ``_ . -``.

    Raises:
        ConfigError: a separator, ``..``, a NUL or any other character, or an empty name.
    """
    if not (isinstance(name, str) and _NAME.match(name) and ".." not in name):
        raise _fail(
            where,
            f"'name' must be a plain folder name (letters, digits, '_', '.', '-'; no '/', "
            f"'\\\\', '..' or NUL), got {_short(name)}",
            "name",
            name,
        )
    return name


def parse_study(data: Mapping[str, Any], *, source: str | os.PathLike[str] | None = None) -> Study:
    """Validate a study file given as a mapping (the parsed TOML).

    Args:
        data: the file's content. ``scenario`` (optional) names a shipped scenario or a
            scenario file (relative to ``source``) to start from; the file's own sections
            and ``[set]`` change it.
        source: the file, for relative paths and messages.

    Raises:
        ConfigError: the first problem found, naming the key, the value and what is allowed.
    """
    where = str(source or "study")
    if not isinstance(data, Mapping):
        raise _fail(where, f"a study is a table of keys, got {_short(data)}", "study")
    _check_structure(data, where)
    if "tasks" in data:
        return _parse_tasks(data, source, where)
    study_source = None if source is None else Path(source)
    own = {k: v for k, v in data.items() if k not in (*_STUDY_KEYS, *_STUDY_SECTIONS)}
    scenario_source = study_source
    if "scenario" in data:
        base_path = _find_file(data["scenario"], study_source, where)
        base = _read_toml(base_path)
        nested = [k for k in (*_STUDY_KEYS, *_STUDY_SECTIONS) if k in base]
        if nested:
            raise _fail(
                where,
                f"the base scenario {base_path.name} has study key '{nested[0]}': a base must "
                "be a scenario file, not a study built on another",
                "scenario",
                data["scenario"],
            )
        merged = _copy(base)
        for key, value in own.items():
            if (
                isinstance(value, dict)
                and isinstance(merged.get(key), dict)
                and key != "controllers"
            ):
                if key in _KIND_SECTIONS and "kind" in value:  # another kind: start afresh
                    merged[key] = _rekinded(merged[key], value["kind"], key)
                merged[key].update(_copy(value))
            else:
                merged[key] = _copy(value)
        scenario_source = base_path.resolve()
    else:
        merged = _copy(dict(own))
    changes = _dotted(where, data.get("set", {}), "set", leaf=lambda v: False)
    try:
        raw = apply_changes(merged, changes)
    except ConfigError as e:
        raise _fail(where, f"[set]: {e}", e.name or "set", e.value) from e
    scenario = parse_scenario(raw, source=scenario_source, where=where)
    name = check_name(scenario.name, where)
    controllers = _parse_controllers(where, scenario.values[""]["controllers"])
    vary = tuple(
        _parse_distribution(where, key, spec)
        for key, spec in _dotted(where, data.get("vary", {}), "vary", leaf=_is_distribution).items()
    )
    variants: dict[str, dict[str, Any]] = {}
    if "variants" in data:
        table = data["variants"]
        if not isinstance(table, dict) or not table:
            raise _fail(where, "[variants] needs at least one [variants.NAME] table", "variants")
        for variant, changes_of in table.items():
            variants[variant] = _dotted(
                where, changes_of, f"variants.{variant}", leaf=lambda v: False
            )
    if vary and variants:
        raise _fail(where, "a study has [vary] (drawn conditions) or [variants], not both", "vary")
    for key in ("samples", "seed"):
        if key in data and not vary:
            raise _fail(where, f"'{key}' needs a [vary] table of drawn conditions", key, data[key])
    samples = data.get("samples", 1)
    if not (_integer(samples) and 1 <= samples <= MAX_SAMPLES):
        raise _fail(
            where,
            f"'samples' must be an integer from 1 to {MAX_SAMPLES}, got {_short(samples)}",
            "samples",
        )
    if vary and "samples" not in data:
        raise _fail(where, "a study with [vary] needs 'samples'", "samples")
    seed = data.get("seed", 0)
    if not (_integer(seed) and seed >= 0):
        raise _fail(where, f"'seed' must be an integer >= 0, got {_short(seed)}", "seed")
    study = Study(
        name=name,
        description=str(scenario.values[""]["description"]),
        scenario=scenario,
        controllers=controllers,
        variants=variants,
        vary=vary,
        samples=samples if vary else max(1, len(variants)),
        seed=seed,
        source=study_source,
        links=moving_bodies(scenario) if vary else 1,
    )
    study.check()
    return study


_TASK_KEYS = ("scenario", "samples", "set", "vary")
_TASKS_TOP = (
    "name",
    "description",
    "seed",
    "settle_time",
    "band",
    "tracking_bound",
    "controllers",
    "vary",
    "tasks",
)


def _parse_tasks(data: Mapping[str, Any], source: Any, where: str) -> Study:
    """A campaign on several scenarios: ``[tasks.NAME]`` tables (``scenario``,
    ``samples``, ``set``, ``vary``), sharing the top-level ``[vary]`` and controllers."""
    extra = [k for k in data if k not in _TASKS_TOP]
    if extra:
        raise _fail(
            where,
            f"a campaign with [tasks] takes '{extra[0]}' in each task, not at the top; the top "
            f"level allows: {', '.join(_TASKS_TOP)}",
            extra[0],
        )
    tables = data["tasks"]
    if not isinstance(tables, dict) or len(tables) < 1:
        raise _fail(where, "[tasks] needs at least one [tasks.NAME] table", "tasks")
    shared_vary = data.get("vary", {})
    parts: list[tuple[str, Study]] = []
    for task_name, table in tables.items():
        check_name(task_name, f"{where} [tasks.{task_name}]")
        if not isinstance(table, dict) or "scenario" not in table or "samples" not in table:
            raise _fail(
                where, f"[tasks.{task_name}] needs 'scenario' and 'samples'", "tasks", table
            )
        unknown = [k for k in table if k not in _TASK_KEYS]
        if unknown:
            raise _fail(
                where,
                f"[tasks.{task_name}] unknown key '{unknown[0]}'; allowed: {', '.join(_TASK_KEYS)}",
                unknown[0],
            )
        own = {k: data[k] for k in _TASKS_TOP if k in data and k not in ("vary", "tasks")}
        for section, value in (
            ("vary", shared_vary),
            (f"tasks.{task_name}.vary", table.get("vary", {})),
            (f"tasks.{task_name}.set", table.get("set", {})),
        ):
            if not isinstance(value, dict):
                raise _fail(
                    where, f"[{section}] must be a table, got {_short(value)}", section, value
                )
        vary = {**_copy(shared_vary), **_copy(table.get("vary", {}))}
        part = {**own, **{k: table[k] for k in ("scenario", "samples", "set") if k in table}}
        part["vary"] = vary
        if not vary:
            raise _fail(where, f"[tasks.{task_name}] draws nothing: give [vary]", "vary")
        try:
            parts.append((task_name, parse_study(part, source=source)))
        except ConfigError as e:
            raise ConfigError(f"[tasks.{task_name}] {e}", name=e.name, value=e.value) from e
    first = parts[0][1]
    tasks, offset = [], 0
    for task_name, study in parts:
        tasks.append(
            Task(task_name, study.scenario, study.vary, study.samples, offset, study.links)
        )
        offset += study.samples
    return Study(
        name=first.name,
        description=str(data.get("description", first.description)),
        scenario=first.scenario,
        controllers=first.controllers,
        vary=first.vary,
        samples=offset,
        seed=first.seed,
        source=first.source,
        links=first.links,
        tasks=tuple(tasks),
    )


def _parse_controllers(where: str, value: Any) -> dict[str, dict[str, Any]]:
    if isinstance(value, list):
        return {kind: {"controller": kind, "set": {}} for kind in value}
    specs: dict[str, dict[str, Any]] = {}
    for run, spec in value.items():
        check_name(run, f"{where} [controllers.{run}]")
        if not isinstance(spec, dict) or spec.get("controller") not in CONTROLLER_KINDS:
            raise _fail(
                where,
                f"[controllers.{run}] needs controller = one of {', '.join(CONTROLLER_KINDS)}",
                "controller",
                spec,
            )
        extra = [k for k in spec if k not in ("controller", "set")]
        if extra:
            raise _fail(
                where,
                f"[controllers.{run}] unknown key '{extra[0]}'; allowed: controller, set",
                extra[0],
            )
        changes = _dotted(
            where, spec.get("set", {}), f"controllers.{run}.set", leaf=lambda v: False
        )
        specs[run] = {"controller": spec["controller"], "set": changes}
    return specs


# ---------------------------------------------------------------------- files


def _shipped(folder: str) -> dict[str, Path]:
    directory = resources.files("finemotion") / folder
    with resources.as_file(directory) as path:
        return {p.stem: p for p in sorted(Path(path).glob("*.toml"))}


def list_studies(kind: str | None = None) -> dict[str, Path]:
    """The study files shipped with finemotion, by name.

    Args:
        kind: ``"scenario"`` (``finemotion/scenarios``), ``"campaign"``
            (``finemotion/campaigns``) or ``None`` for both.
    """
    if kind not in (None, "scenario", "campaign"):
        raise ConfigError(
            f"kind must be 'scenario', 'campaign' or None, got {_short(kind)}",
            name="kind",
            value=kind,
        )
    found: dict[str, Path] = {}
    if kind in (None, "scenario"):
        found.update(_shipped("scenarios"))
    if kind in (None, "campaign"):
        found.update(_shipped("campaigns"))
    return found


def _find_file(name: Any, base: Path | None, where: str) -> Path:
    shipped = list_studies("scenario")
    if isinstance(name, str) and name in shipped:
        return shipped[name]
    if isinstance(name, str) and name and "\0" not in name:
        path = resolve_path(name, base if base is not None else Path.cwd() / "study.toml")
        if path.is_file():
            return path
    raise _fail(
        where,
        f"scenario {_short(name)} is neither a shipped scenario ({', '.join(shipped)}) nor a file",
        "scenario",
        name,
    )


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(
                f"{path}: {size:,} bytes; a study file is at most {MAX_FILE_BYTES:,}",
                name="path",
                value=str(path),
            )
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {e.start}: {e.object[e.start : e.start + 1]!r}); "
            "study files are UTF-8 TOML",
            name="path",
            value=str(path),
        ) from e
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read: {e}", name="path", value=str(path)) from e
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}", name="path", value=str(path)) from e
    except RecursionError as e:  # tomllib recurses into nested arrays and inline tables
        raise ConfigError(
            f"{path}: arrays or inline tables nested too deep to read (at most {MAX_DEPTH})",
            name="path",
            value=str(path),
        ) from e
    _check_structure(data, str(path))
    return data


def load_study(path: str | os.PathLike[str]) -> Study:
    """Read and validate a study file, or a shipped study by name
    ([`list_studies`][finemotion.studies.list_studies]).

    Raises:
        ConfigError: the file is missing, not UTF-8 TOML, or not a valid study; a name
            that is neither a file nor a shipped study lists the shipped ones.

    Examples:
        >>> import finemotion as fm
        >>> study = fm.studies.load_study("paper_mirror")    # a shipped scenario, or a file's path
        >>> list(study.controllers)
        ['fine_motion', 'slotine_li', 'computed_torque']
    """
    shipped = list_studies()
    text = os.fspath(path)
    file = shipped.get(text) if isinstance(text, str) else None
    if file is None:
        candidate = Path(text) if "\0" not in str(text) else None
        if candidate is None or not candidate.is_file():
            raise ConfigError(
                f"study {_short(str(text))} is neither a file nor a shipped study; the shipped "
                "ones "
                f"are: {', '.join(shipped)}",
                name="path",
                value=str(text),
            )
        file = candidate
    return parse_study(_read_toml(file), source=file.resolve())
