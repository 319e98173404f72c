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

import copy
import hashlib
import json
import math
import os
import re
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from finemotion.errors import ConfigError
from finemotion.hardware import PRESETS, VELOCITY_ESTIMATES
from finemotion.simulation import MAX_STEPS
from finemotion.studies.build import (
    PLANNING_PERIOD,
    check_against_robot,
    moving_bodies,
    resolve_path,
)
from finemotion.trajectory.planning import MAX_PLAN_SAMPLES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CONTROLLER_KINDS",
    "DISTRIBUTIONS",
    "MAX_DURATION",
    "MAX_SAMPLES",
    "PATH_KINDS",
    "PUSH_KEYS",
    "STABILIZER_KINDS",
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

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\Z")

# ---------------------------------------------------------------------- value checks


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _vector(size: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, list) and len(v) == size and all(_number(x) for x in v)


def _gain(allow_zero: bool) -> Callable[[Any], bool]:
    def ok(x: Any) -> bool:
        return _number(x) and (x >= 0 if allow_zero else x > 0)

    return lambda v: ok(v) or (isinstance(v, list) and bool(v) and all(ok(x) for x in v))


def _controllers(value: Any) -> bool:
    if isinstance(value, list):
        return bool(value) and all(x in CONTROLLER_KINDS for x in value)
    return isinstance(value, dict) and bool(value)


_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "str": (lambda v: isinstance(v, str) and bool(v), "a non-empty string"),
    "text": (lambda v: isinstance(v, str), "a string"),
    "number": (_number, "a number"),
    "positive": (lambda v: _number(v) and v > 0, "a number > 0"),
    "non_negative": (lambda v: _number(v) and v >= 0, "a number >= 0"),
    "unit_interval": (lambda v: _number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "duration": (
        lambda v: _number(v) and 0 < v <= MAX_DURATION,
        f"a number > 0 and <= {MAX_DURATION:g} [s]",
    ),
    "lines": (
        lambda v: _integer(v) and 2 <= v <= MAX_SIZE,
        f"an integer from 2 to {MAX_SIZE}",
    ),
    "vector3": (_vector(3), "a list of 3 numbers"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "gain": (_gain(False), "a number > 0 or a list of them"),
    "gain0": (_gain(True), "a number >= 0 or a list of them"),
    "poles": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(_number(x) and x < 0 for x in v),
        "two negative numbers",
    ),
    "controllers": (
        _controllers,
        f"a list of {', '.join(CONTROLLER_KINDS)}, or [controllers.NAME] tables",
    ),
    "period": (
        lambda v: v == "continuous" or (_number(v) and v > 0),
        'a number > 0 [s], or "continuous"',
    ),
    "plant": (lambda v: v in PLANT_KINDS, f"one of {', '.join(PLANT_KINDS)}"),
    "surface_kind": (lambda v: v in SURFACE_KINDS, f"one of {', '.join(SURFACE_KINDS)}"),
    "stabilizer_kind": (
        lambda v: v in STABILIZER_KINDS,
        f"one of {', '.join(STABILIZER_KINDS)}",
    ),
    "multiplier": (lambda v: v in ("estimate", "initial"), "'estimate' or 'initial'"),
    "count": (lambda v: _integer(v) and 0 < v <= 2**40, "a whole number > 0"),
    "leakage_kind": (lambda v: v in ("sigma", "e"), "'sigma' or 'e'"),
    "periods": (lambda v: _integer(v) and 0 <= v <= 1000, "a whole number from 0 to 1000"),
    "delay_compensation": (
        lambda v: v == "hardware" or (_integer(v) and 0 <= v <= 1000),
        "a whole number from 0 to 1000, or 'hardware' (the [hardware] delay)",
    ),
    "velocity_kind": (
        lambda v: v in VELOCITY_ESTIMATES,
        ", ".join(f"'{v}'" for v in VELOCITY_ESTIMATES[:-1]) + f" or '{VELOCITY_ESTIMATES[-1]}'",
    ),
    "torque_limits": (
        lambda v: v == "urdf" or _gain(False)(v),
        "'urdf', a number > 0 or a list of them [N m]",
    ),
    "integer": (lambda v: _integer(v) and 0 <= v < 2**32, "a whole number >= 0"),
    "hardware_preset": (lambda v: v in PRESETS, f"one of {', '.join(PRESETS)}"),
    "vector_any": (
        lambda v: isinstance(v, list) and 0 < len(v) <= MAX_SIZE and all(_number(x) for x in v),
        "a list of numbers",
    ),
    "vector_positive": (
        lambda v: (
            isinstance(v, list) and 0 < len(v) <= MAX_SIZE and all(_number(x) and x > 0 for x in v)
        ),
        "a list of numbers > 0",
    ),
    "directions": (
        lambda v: isinstance(v, list) and 2 <= len(v) <= MAX_SIZE and all(_vector(3)(x) for x in v),
        "a list of at least 2 directions [x, y, z]",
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

# section -> key -> (check, required, default)
_SECTIONS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "": {
        "name": ("str", True, None),
        "description": ("text", False, ""),
        "duration": ("duration", True, None),
        "dt": ("positive", False, 5e-4),
        "control_period": ("period", False, None),
        "controllers": ("controllers", False, list(CONTROLLER_KINDS)),
        "plant": ("plant", False, "pinocchio"),
        "settle_time": ("non_negative", False, 0.5),
        "band": ("positive", False, None),
    },
    "robot": {
        "example": ("str", False, None),
        "urdf": ("str", False, None),
        "tool_frame": ("str", False, None),
        "tool_offset": ("vector3", False, [0.0, 0.0, 0.0]),
        "q_guess": ("vector_any", False, None),
        "paper_arm": ("bool", False, False),
        "locked_joints": ("locked_joints", False, None),
        "package_dirs": ("paths", False, None),
        "reference_posture": ("vector_any", False, None),
    },
    "model": {
        "mass_scale": ("positive", False, 1.0),
        "inertia_scale": ("positive", False, 1.0),
    },
    "surface": {
        "kind": ("surface_kind", True, None),
        "clearance": ("non_negative", True, None),
        "point": ("vector3", False, None),
        "normal": ("vector3", False, None),
        "center": ("vector3", False, None),
        "radius": ("positive", False, None),
        "axis": ("vector3", False, None),
        "height": ("number", False, 0.0),
        "amplitude": ("number", False, None),
        "wavelength_x": ("positive", False, None),
        "wavelength_y": ("positive", False, None),
    },
    "path": {
        "kind": ("str", True, None),
        "start": ("vector3", False, None),
        "direction": ("vector3", False, None),
        "speed": ("positive", True, None),
        "ramp_time": ("non_negative", False, 0.0),
        "origin": ("vector3", False, None),
        "along": ("vector3", False, None),
        "across": ("vector3", False, None),
        "length": ("positive", False, None),
        "width": ("positive", False, None),
        "lines": ("lines", False, None),
        "directions": ("directions", False, None),
        "start_angle": ("number", False, 0.0),
        "start_height": ("number", False, 0.0),
        "pitch": ("number", False, 0.0),
        "reference": ("vector3", False, [1.0, 0.0, 0.0]),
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
        "period": ("positive", False, 1e-3),
        "loop_gain": ("positive", False, 0.5),
        "delay_periods": ("delay_compensation", False, 0),
        "compensation": ("unit_interval", False, 1.0),
    },
    "truth": {
        "mass_scale": ("positive", False, 1.0),
        "inertia_scale": ("positive", False, 1.0),
        "payload_mass": ("non_negative", False, 0.0),
        "payload_com": ("vector3", False, [0.0, 0.0, 0.0]),
        "link_scales": ("vector_positive", False, None),
        "push": ("vector3", False, [0.0, 0.0, 0.0]),
        "push_start": ("non_negative", False, 1.0),
        "push_end": ("non_negative", False, 1.5),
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
        "torque_limit_scale": ("positive", False, 1.0),
        "torque_rate_scale": ("positive", False, 1.0),
    },
    "start": {
        "offset": ("vector_any", False, None),
        "along": ("number", False, 0.0),
        "off": ("number", False, 0.0),
    },
    "outputs": {
        "figures": ("bool", False, True),
        "animation": ("bool", False, True),
    },
}
_REQUIRED_SECTIONS = ("robot", "surface", "path")
_SURFACE_NEEDS = {
    "plane": ("point", "normal"),
    "sphere": ("center", "radius"),
    "cylinder": ("point", "axis", "radius"),
    "wave": ("amplitude", "wavelength_x", "wavelength_y"),
}
_PATH_NEEDS = {
    "slide": ("start", "direction"),
    "raster": ("origin", "along", "length", "width", "lines"),
    "arc": ("directions",),
    "arcs": ("directions",),
    "helix": (),
}
_STUDY_KEYS = ("scenario", "samples", "seed")
_STUDY_SECTIONS = ("set", "vary", "variants")


def _fail(where: str, message: str, key: str, value: Any = None) -> ConfigError:
    return ConfigError(f"{where}: {message}", name=key, value=value)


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

    def with_changes(self, changes: Mapping[str, Any], *, where: str = "") -> Scenario:
        """This scenario with dotted-key changes applied (``"truth.mass_scale"``, ``"dt"``,
        the derived push keys), validated again."""
        raw = apply_changes(self.raw, changes)
        return parse_scenario(raw, source=self.source, where=where or self.name)


def parse_scenario(
    data: Mapping[str, Any], *, source: str | os.PathLike[str] | None = None, where: str = ""
) -> Scenario:
    """Validate one scenario given as a mapping (the parsed TOML, without study keys).

    Raises:
        ConfigError: the first problem found, with the key, the value and what is allowed.
    """
    label_source = where or (str(source) if source is not None else "scenario")
    if not isinstance(data, Mapping):
        raise _fail(label_source, f"a scenario is a table of keys, got {data!r}", "scenario")
    values: dict[str, dict[str, Any]] = {}
    top = {k: v for k, v in data.items() if not isinstance(v, dict) or k == "controllers"}
    sections = {k: v for k, v in data.items() if isinstance(v, dict) and k != "controllers"}
    unknown = [k for k in sections if k not in _SECTIONS]
    if unknown:
        raise _fail(
            label_source,
            f"unknown section [{unknown[0]}]; sections are {sorted(s for s in _SECTIONS if s)}",
            unknown[0],
        )
    for needed in _REQUIRED_SECTIONS:
        if needed not in sections:
            raise _fail(label_source, f"missing section [{needed}]", needed)
    for section, schema in _SECTIONS.items():
        given = top if section == "" else sections.get(section, {})
        label = "top level" if section == "" else f"[{section}]"
        for key in given:
            if key not in schema:
                raise _fail(
                    label_source,
                    f"unknown key '{key}' in {label}; allowed: {', '.join(sorted(schema))}",
                    key,
                    given[key],
                )
        checked: dict[str, Any] = {}
        for key, (check, required, default) in schema.items():
            if key not in given:
                if required:
                    raise _fail(label_source, f"missing key '{key}' in {label}", key)
                checked[key] = copy.deepcopy(default)
                continue
            test, allowed = _CHECKS[check]
            if not test(given[key]):
                raise _fail(
                    label_source,
                    f"{label} key '{key}' must be {allowed}, got {given[key]!r}",
                    key,
                    given[key],
                )
            checked[key] = copy.deepcopy(given[key])
        values[section] = checked
    _cross_check(values, label_source)
    return Scenario(
        values=values,
        raw=copy.deepcopy(dict(data)),
        source=None if source is None else Path(source),
    )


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
            robot["package_dirs"],
        )
    for key in ("locked_joints", "reference_posture"):
        if robot[key] is not None and robot["paper_arm"]:
            raise _fail(
                source,
                f"[robot] '{key}' goes with 'example' or 'urdf', not with 'paper_arm = true'",
                key,
                robot[key],
            )
    kind = v["surface"]["kind"]
    for key in _SURFACE_NEEDS[kind]:
        if v["surface"][key] is None:
            raise _fail(source, f"[surface] kind '{kind}' needs key '{key}'", key)
    path_kind = v["path"]["kind"]
    if path_kind not in PATH_KINDS[kind]:
        raise _fail(
            source,
            f"[path] kind for a {kind} must be one of {', '.join(PATH_KINDS[kind])}, "
            f"got {path_kind!r}",
            "kind",
            path_kind,
        )
    for key in _PATH_NEEDS[path_kind]:
        if v["path"][key] is None:
            raise _fail(source, f"[path] kind '{path_kind}' needs key '{key}'", key)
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
    steps = top["duration"] / top["dt"]
    if not steps <= MAX_STEPS:
        raise _fail(
            source,
            f"duration / dt = {steps:.3g} steps exceeds the bound of {MAX_STEPS:,}: lengthen "
            f"dt ({top['dt']:g} s) or shorten the duration ({top['duration']:g} s)",
            "dt",
            top["dt"],
        )
    for key, value in (("duration", top["duration"]), ("control_period", top["control_period"])):
        if value is None:
            continue
        ratio = value / top["dt"]
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise _fail(
                source,
                f"{key} ({value}) must be a whole multiple of dt ({top['dt']})",
                key,
                value,
            )
    period = top["control_period"]
    if (
        period is not None
        and abs(top["duration"] / period - round(top["duration"] / period)) > 1e-9
    ):
        raise _fail(
            source,
            f"duration ({top['duration']}) must be a whole number of control periods ({period})",
            "duration",
            top["duration"],
        )


def apply_changes(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` (a raw scenario mapping) with dotted-key changes applied, in a copy.

    ``"section.key"`` sets a key of a section, ``"key"`` a top-level key; the derived
    [`PUSH_KEYS`][finemotion.studies.PUSH_KEYS] set ``truth.push`` and ``truth.push_end``.
    """
    scenario = copy.deepcopy(dict(base))
    for key, value in changes.items():
        if key not in PUSH_KEYS:
            section, _, name = key.rpartition(".")
            if section:
                table = scenario.setdefault(section, {})
                if not isinstance(table, dict):
                    raise ConfigError(
                        f"'{key}' sets a key of [{section}], but '{section}' is not a section",
                        name=key,
                        value=value,
                    )
                table[name] = copy.deepcopy(value)
            else:
                scenario[name] = copy.deepcopy(value)
    if "push.magnitude" in changes:
        truth = scenario.setdefault("truth", {})
        magnitude = changes["push.magnitude"]
        direction = np.asarray(changes.get("push.direction", [1.0, 0.0, 0.0]), dtype=float)
        norm = float(np.linalg.norm(direction)) if direction.shape == (3,) else 0.0
        if not (_number(magnitude) and math.isfinite(norm) and norm > 0.0):
            raise ConfigError(
                f"push.magnitude must be a number and push.direction a non-zero [x, y, z], got "
                f"{magnitude!r} and {changes.get('push.direction')!r}",
                name="push.magnitude",
                value=magnitude,
            )
        truth["push"] = (float(magnitude) * direction / norm).tolist()
        start = truth.get("push_start", 1.0)
        duration = changes.get("push.duration", 0.5)
        if not (_number(start) and _number(duration) and duration > 0):
            raise ConfigError(
                f"push.duration must be a number > 0 [s], got {duration!r}",
                name="push.duration",
                value=duration,
            )
        truth["push_end"] = float(start) + float(duration)
    return scenario


def _dotted(where: str, table: Any, section: str, *, leaf: Callable[[Any], bool]) -> dict:
    """A ``[set]``-like table as dotted key -> value (TOML's nested tables flattened)."""
    if not isinstance(table, dict):
        raise _fail(where, f"[{section}] must be a table of dotted keys, got {table!r}", section)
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
            return copy.deepcopy(self.params[int(rng.integers(len(self.params)))])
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
            f"[vary] '{key}' must be a table such as {{ uniform = [0.7, 1.3] }}, got {spec!r}",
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
        raise _fail(where, f"[vary] '{key}' uniform needs [low, high], got {params!r}", key)
    if kind == "normal" and not (numbers and len(params) == 2 and params[1] >= 0):
        raise _fail(where, f"[vary] '{key}' normal needs [mean, std >= 0], got {params!r}", key)
    if kind == "choice" and not (isinstance(params, list) and params):
        raise _fail(where, f"[vary] '{key}' choice needs a non-empty list, got {params!r}", key)
    if kind == "direction":
        planar = (
            isinstance(params, list) and len(params) == 2 and all(_vector(3)(v) for v in params)
        )
        if params != "sphere" and not planar:
            raise _fail(
                where,
                f"[vary] '{key}' direction needs \"sphere\" or two orthonormal vectors "
                f"[[ux, uy, uz], [vx, vy, vz]] spanning a plane, got {params!r}",
                key,
            )
        if planar:
            a, b = (np.asarray(v, dtype=float) for v in params)
            if not np.allclose([a @ a, b @ b, a @ b], [1.0, 1.0, 0.0], atol=1e-9):
                raise _fail(where, f"[vary] '{key}' direction vectors must be orthonormal", key)
    if kind in ("choice", "direction") and size is not None:
        raise _fail(where, f"[vary] '{key}' {kind} takes no 'size'", key, size)
    return Distribution(key, kind, copy.deepcopy(params), size)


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

    def with_samples(self, samples: int) -> Study:
        """The same campaign with another number of conditions (the first ones are equal).

        Raises:
            ConfigError: not an integer in
                1..[`MAX_SAMPLES`][finemotion.studies.schema.MAX_SAMPLES], or a study whose
                conditions are not drawn.
        """
        if not (_integer(samples) and 1 <= samples <= MAX_SAMPLES):
            raise ConfigError(
                f"samples must be an integer from 1 to {MAX_SAMPLES}, got {samples!r}",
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
        return replace(self, samples=samples)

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
        """Validate every controller under condition 0 and every variant (done at load).

        Raises:
            ConfigError: a ``[set]``, ``[vary]`` or ``[variants]`` change, or a
                controller's ``set``, that makes an invalid scenario, or sizes that do not
                fit the arm ([`check_against_robot`][finemotion.studies.build.check_against_robot]).
            ModelLoadError: the arm cannot be loaded.
        """
        indices = list(range(len(self.variants))) if self.variants else [0]
        if self.tasks:
            indices = [t.offset for t in self.tasks]
        for index in indices:
            task = self.task(index)
            base = self.scenario if task is None else task.scenario
            for name, spec in self.controllers.items():
                changes = {**spec["set"], **self.condition(index)}
                label = self.condition_name(index) or f"condition {index}"
                if task is not None:
                    label = f"task {task.name}, {label}"
                where = f"{self.name} ({label}, {name})"
                try:
                    raw = apply_changes(base.raw, changes)
                except ConfigError as e:
                    raise ConfigError(f"{where}: {e}", name=e.name, value=e.value) from e
                scenario = parse_scenario(raw, source=base.source, where=where)
                check_against_robot(scenario, where)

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
            f"'\\\\', '..' or NUL), got {name!r}",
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
        raise _fail(where, f"a study is a table of keys, got {data!r}", "study")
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
        merged = copy.deepcopy(base)
        for key, value in own.items():
            if (
                isinstance(value, dict)
                and isinstance(merged.get(key), dict)
                and key != "controllers"
            ):
                merged[key].update(copy.deepcopy(value))
            else:
                merged[key] = copy.deepcopy(value)
        scenario_source = base_path.resolve()
    else:
        merged = copy.deepcopy(dict(own))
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
            f"'samples' must be an integer from 1 to {MAX_SAMPLES}, got {samples!r}",
            "samples",
        )
    if vary and "samples" not in data:
        raise _fail(where, "a study with [vary] needs 'samples'", "samples")
    seed = data.get("seed", 0)
    if not (_integer(seed) and seed >= 0):
        raise _fail(where, f"'seed' must be an integer >= 0, got {seed!r}", "seed")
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
_TASKS_TOP = ("name", "description", "seed", "settle_time", "band", "controllers", "vary", "tasks")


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
                raise _fail(where, f"[{section}] must be a table, got {value!r}", section, value)
        vary = {**copy.deepcopy(shared_vary), **copy.deepcopy(table.get("vary", {}))}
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
            f"kind must be 'scenario', 'campaign' or None, got {kind!r}", name="kind", value=kind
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
        f"scenario {name!r} is neither a shipped scenario ({', '.join(shipped)}) nor a file",
        "scenario",
        name,
    )


def _read_toml(path: Path) -> dict[str, Any]:
    try:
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
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}", name="path", value=str(path)) from e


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
                f"study {str(text)!r} is neither a file nor a shipped study; the shipped ones "
                f"are: {', '.join(shipped)}",
                name="path",
                value=str(text),
            )
        file = candidate
    return parse_study(_read_toml(file), source=file.resolve())
