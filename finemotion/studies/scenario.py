"""One scenario: the checked values of a scenario mapping, and dotted changes to it.

A scenario is the sections of a study file (the robot, the object's surface and the
clearance, the path, the gains and the stabilizer, how the controllers' model and the true
arm differ from the nominal arm, the start, the times). Every key is checked against its
section's table ([`finemotion.studies.sections`][finemotion.studies.sections]) and, in
``[surface]``, ``[path]`` and ``[stabilizer]``, against the chosen kind; then the values are
checked together, and the surface and the path are built to refuse what their builders
refuse (and, for a study's runs, the hardware's effects:
[`check_hardware`][finemotion.studies.scenario.check_hardware]). No arm is built: what
depends on the arm (sizes, the hardware's per-joint levels) is checked when the scenario is
built ([`check_against_robot`][finemotion.studies.build.check_against_robot]).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from collections.abc import Set as AbstractSet
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._validation import short, whole_multiple
from finemotion.errors import ConfigError, FinemotionError
from finemotion.simulation import MAX_STEPS
from finemotion.studies.devices import given_keys, section_hardware
from finemotion.studies.geometry import build_path, build_surface
from finemotion.studies.sections import (
    DERIVED_CHECKS,
    EVERY_KIND,
    KIND_SECTIONS,
    OPTIONAL,
    PATH_KINDS,
    PUSH_KEYS,
    REQUIRED_SECTIONS,
    SAMPLED_PERIOD_IGNORED,
    SECTIONS,
    stabilizer_keys,
)
from finemotion.studies.values import CHECKS, check_structure, copy_plain, fail, g

__all__ = ["Scenario", "apply_changes", "check_hardware", "parse_scenario"]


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
    against the chosen kind ([`SURFACE_KEYS`][finemotion.studies.sections.SURFACE_KEYS],
    [`PATH_KEYS`][finemotion.studies.sections.PATH_KEYS],
    [`STABILIZER_KEYS`][finemotion.studies.sections.STABILIZER_KEYS]): a key that does not
    apply is refused, never ignored. The scenario's ``values`` hold exactly the keys that
    apply, defaults filled in.

    Raises:
        ConfigError: the first problem found, with the key, the value and what is allowed.
    """
    label_source = where or (str(source) if source is not None else "scenario")
    if not isinstance(data, Mapping):
        raise fail(label_source, f"a scenario is a table of keys, got {short(data)}", "scenario")
    check_structure(data, label_source)
    raw = copy_plain(data)
    values = copy_plain(validated(raw, label_source))
    return Scenario(values=values, raw=raw, source=None if source is None else Path(source))


def validated(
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
            raise fail(where, f"[{section}] {message}", key, value)
    return values


def check_hardware(scenario: Scenario, where: str) -> None:
    """What [`Hardware`][finemotion.Hardware] and its presets refuse of a complete scenario's
    ``[hardware]`` (a velocity filter without its cutoff, a scale on limits that are not
    there); the arm's own torque limits are left unscaled. A study checks each run's
    scenario so (a base scenario may leave a key to its conditions' draws).

    Raises:
        ConfigError: naming the key.
    """
    try:
        section_hardware(scenario.values["hardware"], given_keys(scenario.raw), None)
    except ConfigError as e:
        message = str(e) if str(e).startswith("[hardware]") else f"[hardware] {e}"
        raise fail(where, message, e.name or "hardware", e.value) from e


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
    unknown = [k for k in sections if k not in SECTIONS]
    if unknown:
        raise fail(
            where,
            f"unknown section [{short(unknown[0])[1:-1]}]; sections are "
            f"{sorted(s for s in SECTIONS if s)}",
            unknown[0],
        )
    for needed in REQUIRED_SECTIONS:
        if needed not in sections:
            raise fail(where, f"missing section [{needed}]", needed)
    values: dict[str, dict[str, Any]] = {}
    for section in SECTIONS:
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
    schema = SECTIONS[section]
    label = "top level" if section == "" else f"[{section}]"
    for key in given:
        if key not in schema:
            raise fail(
                where,
                f"unknown key {short(key)} in {label}; allowed: {', '.join(sorted(schema))}",
                key,
                short(given[key]),
            )
    keys: tuple[str, ...] = tuple(schema)
    if section in KIND_SECTIONS:
        keys = _kind_keys(section, given, values, where)
    checked: dict[str, Any] = {}
    for key in keys:
        check, required, default = schema[key]
        if key not in given:
            if required:
                raise fail(where, f"missing key '{key}' in {label}", key)
            if section in KIND_SECTIONS and default is None and key not in OPTIONAL:
                raise fail(where, f"{label} kind '{checked['kind']}' needs key '{key}'", key)
            checked[key] = default
            continue
        test, allowed = CHECKS[check]
        if not test(given[key]):
            raise fail(
                where,
                f"{label} key '{key}' must be {allowed}, got {short(given[key])}",
                key,
                short(given[key]),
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
    schema = SECTIONS[section]
    label = f"[{section}]"
    kind = given.get("kind", schema["kind"][2])
    test, allowed = CHECKS[schema["kind"][0]]
    if "kind" in given and not test(kind):
        raise fail(where, f"{label} key 'kind' must be {allowed}, got {short(kind)}", "kind", kind)
    if section == "path" and kind is not None:
        surface = values["surface"]["kind"]
        if kind not in PATH_KINDS[surface]:
            raise fail(
                where,
                f"[path] kind for a {surface} must be one of {', '.join(PATH_KINDS[surface])}, "
                f"got {short(kind)}",
                "kind",
                kind,
            )
    table: Mapping[Any, tuple[str, ...]] = KIND_SECTIONS[section]
    if kind not in table:  # a required kind left out: reported as missing
        return EVERY_KIND[section]
    own = table[kind]
    if section == "stabilizer":
        period = values[""]["control_period"]
        own = stabilizer_keys(kind, sampled=period not in (None, "continuous"))
        if "period" in given and "period" in table[kind] and "period" not in own:
            raise fail(
                where, SAMPLED_PERIOD_IGNORED.format(period=g(period)), "period", given["period"]
            )
    keys = (*EVERY_KIND[section], *own)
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
        raise fail(where, message, key, short(given[key]))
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
        return str(e), "surface", name, short(getattr(e, "value", None))
    try:
        build_path(values, surface)
    except FinemotionError as e:
        name = getattr(e, "name", None) or "path"
        return str(e), "path", name, short(getattr(e, "value", None))
    return None


def _cross_check(v: dict[str, dict[str, Any]], source: str) -> None:
    robot = v["robot"]
    chosen = [k for k in ("example", "urdf") if robot[k] is not None] + (
        ["paper_arm"] if robot["paper_arm"] else []
    )
    if len(chosen) != 1:
        raise fail(
            source,
            "[robot] needs exactly one of 'example', 'urdf' or 'paper_arm = true'",
            "robot",
            chosen,
        )
    if robot["package_dirs"] is not None and robot["urdf"] is None:
        raise fail(
            source,
            "[robot] 'package_dirs' goes with 'urdf' (example robots know their own)",
            "package_dirs",
            short(robot["package_dirs"]),
        )
    for key in ("locked_joints", "reference_posture"):
        if robot[key] is not None and robot["paper_arm"]:
            raise fail(
                source,
                f"[robot] '{key}' goes with 'example' or 'urdf', not with 'paper_arm = true'",
                key,
                short(robot[key]),
            )
    path = v["path"]
    if path["kind"] == "arc" and len(path["directions"]) != 2:
        raise fail(
            source,
            f"[path] kind 'arc' takes 2 directions (its start and end), got "
            f"{len(path['directions'])}; kind 'arcs' joins more",
            "directions",
            short(path["directions"]),
        )
    truth = v["truth"]
    if any(x != 0.0 for x in truth["push"]) and not truth["push_end"] > truth["push_start"]:
        raise fail(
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
        raise fail(
            source,
            f"duration / dt = {steps:.3g} steps exceeds the bound of {MAX_STEPS:,}: lengthen "
            f"dt ({dt:g} s) or shorten the duration ({duration:g} s)",
            "dt",
            dt,
        )
    if whole_multiple(duration, dt) is None:
        raise fail(
            source,
            f"duration ({duration:g} s) must be a whole multiple of dt ({dt:g} s), at least one",
            "duration",
            duration,
        )
    if period is not None:
        if whole_multiple(period, dt) is None:
            raise fail(
                source,
                f"control_period ({period:g} s) must be a whole multiple of dt ({dt:g} s), at "
                "least one, to a relative 1e-9",
                "control_period",
                period,
            )
        if whole_multiple(duration, period) is None:
            raise fail(
                source,
                f"duration ({duration:g} s) must be a whole number of control periods "
                f"({period:g} s), at least one: the control period cannot exceed the duration",
                "control_period",
                period,
            )
    if not top["settle_time"] < duration:
        raise fail(
            source,
            f"settle_time ({top['settle_time']:g} s) must be shorter than the duration "
            f"({duration:g} s): the verdict judges the band and the path from the settle time "
            "on, so the run must last past it",
            "settle_time",
            top["settle_time"],
        )
    hardware = v["hardware"]
    defaults = SECTIONS["hardware"]
    acting = [k for k, value in hardware.items() if k != "seed" and value != defaults[k][2]]
    if period is None and acting:
        raise fail(
            source,
            f"[hardware] '{acting[0]}' needs sampled control: the hardware model (sensing, "
            "actuation, friction) acts at the control instants; give control_period",
            acting[0],
            short(hardware[acting[0]]),
        )
    stabilizer_period = v["stabilizer"].get("period", 0.0)
    if stabilizer_period > duration:
        raise fail(
            source,
            f"[stabilizer] period ({stabilizer_period:g} s) cannot exceed the duration "
            f"({duration:g} s)",
            "period",
            stabilizer_period,
        )


def rekinded(table: dict[str, Any], kind: Any, section: str) -> dict[str, Any]:
    """A base's ``[section]`` for a change to another ``kind``: only its keys common to
    every kind (the clearance, the speed) carry over; the old kind's own keys cannot apply.
    The same kind: the table as it is."""
    if table.get("kind") == kind:
        return table
    return {k: v for k, v in table.items() if k in EVERY_KIND[section] and k != "kind"}


def apply_changes(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` (a raw scenario mapping) with dotted-key changes applied, in a copy.

    ``"section.key"`` sets a key of a section, ``"key"`` a top-level key; the derived
    [`PUSH_KEYS`][finemotion.studies.sections.PUSH_KEYS] set ``truth.push`` and ``truth.push_end``.
    A change of ``surface.kind``, ``path.kind`` or ``stabilizer.kind`` to another kind keeps,
    of the base's section, only the keys common to every kind (``clearance``, ``speed``).
    """
    check_structure(changes, "changes")
    return applied(base, changes, copy=True)


def applied(base: Mapping[str, Any], changes: Mapping[str, Any], *, copy: bool) -> dict[str, Any]:
    """`apply_changes`; without ``copy``, the result shares its lists and the tables it does
    not change with ``base`` (for checks that only read it)."""
    if copy:
        scenario = copy_plain(dict(base))
    else:
        scenario = {k: dict(v) if isinstance(v, dict) else v for k, v in base.items()}
    for section in KIND_SECTIONS:
        kind = changes.get(f"{section}.kind")
        if kind is not None and isinstance(scenario.get(section), dict):
            scenario[section] = rekinded(scenario[section], kind, section)
    for key, value in changes.items():
        if key not in PUSH_KEYS:
            section, _, name = key.rpartition(".")
            if section:
                table = scenario.setdefault(section, {})
                if not isinstance(table, dict):
                    raise ConfigError(
                        f"'{key}' sets a key of [{section}], but '{section}' is not a section",
                        name=key,
                        value=short(value),
                    )
                table[name] = copy_plain(value) if copy else value
            else:
                scenario[name] = copy_plain(value) if copy else value
    orphans = [k for k in PUSH_KEYS[1:] if k in changes and "push.magnitude" not in changes]
    if orphans:
        raise ConfigError(
            f"'{orphans[0]}' goes with 'push.magnitude' (together they set truth.push and "
            "truth.push_end); give push.magnitude, or set truth.push directly",
            name=orphans[0],
            value=short(changes[orphans[0]]),
        )
    if "push.magnitude" in changes:
        truth = scenario.setdefault("truth", {})
        if not isinstance(truth, dict):
            raise ConfigError(
                "'push.magnitude' sets keys of [truth], but 'truth' is not a section",
                name="push.magnitude",
                value=short(truth),
            )
        for key in PUSH_KEYS:
            test, allowed = CHECKS[DERIVED_CHECKS[key]]
            if key in changes and not test(changes[key]):
                raise ConfigError(
                    f"{key} must be {allowed}, got {short(changes[key])}",
                    name=key,
                    value=short(changes[key]),
                )
        magnitude = float(changes["push.magnitude"])
        direction = np.array(changes.get("push.direction", [1.0, 0.0, 0.0]), dtype=float)
        truth["push"] = (magnitude * direction / np.linalg.norm(direction)).tolist()
        start = truth.get("push_start", 1.0)
        duration = changes.get("push.duration", 0.5)
        if not CHECKS["time"][0](start):
            raise ConfigError(
                f"[truth] push_start must be {CHECKS['time'][1]}, got {short(start)}",
                name="push_start",
                value=short(start),
            )
        truth["push_end"] = float(start) + float(duration)
    return scenario


def dotted(where: str, table: Any, section: str, *, leaf: Callable[[Any], bool]) -> dict:
    """A ``[set]``-like table as dotted key -> value (TOML's nested tables flattened)."""
    if not isinstance(table, dict):
        raise fail(
            where, f"[{section}] must be a table of dotted keys, got {short(table)}", section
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
