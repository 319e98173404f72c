"""Fuzzing the study files: every mutation of a shipped file is a typed error, or a study that
means what it says (and, for a few, a run that ends with a status).

Hypothesis mutates the shipped scenario and campaign files: a key removed, a value replaced
by one of another type or size, an unknown key, a key of another kind (a radius on a plane,
a raster's lines on a slide, a stabilizer gain without a kind), tables and lists nested
hundreds deep, lists of 300,000 entries, drawn conditions out of their key's range. The
parse-level test parses each mutant and lists its runs (every condition checked on its arm,
as before any run); one that passes must hold every key it gives, each read
by the factory, and a changed scenario changes the study's definition. The run-level test
builds and simulates a smaller set for a few control periods. Nothing may escape but a
:class:`~finemotion.FinemotionError`.
"""

from __future__ import annotations

import copy
import math
import sys
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import finemotion as fm
from finemotion.studies import (
    build_controller,
    build_plant,
    build_setup,
    build_stabilizer,
    list_studies,
)
from finemotion.studies.build import build_path, build_surface
from finemotion.studies.schema import Scenario
from finemotion.studies.sections import SECTIONS

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FILES = {name: tomllib.loads(path.read_text()) for name, path in list_studies().items()}
SOURCES = dict(list_studies())
FUZZ_SAMPLES = 2
"""The conditions a campaign mutant draws (per task): each is checked before any run."""
for _data in FILES.values():
    if "samples" in _data:
        _data["samples"] = FUZZ_SAMPLES
    for _table in (*_data.get("tasks", {}).values(), *_data.get("shared", {}).values()):
        if "samples" in _table:  # a task's own, or that of the shared table it extends
            _table["samples"] = FUZZ_SAMPLES
ORIGINALS = {
    name: fm.studies.parse_study(data, source=SOURCES[name]) for name, data in FILES.items()
}

numbers = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -1, 1e-300, 3e6, 2**70, 1e300, 1.8e308, -0.0, 0.5, 2.0, 1e-3, 1e12]),
)
scalars = st.one_of(
    numbers, st.booleans(), st.text(max_size=8), st.sampled_from(["continuous", "50", "1e-3"])
)
values = st.one_of(
    scalars,
    st.lists(numbers, max_size=8),
    st.lists(st.lists(numbers, max_size=4), max_size=4),
    st.dictionaries(st.text(max_size=6), scalars, max_size=3),
)
SECTION_KEYS = {section: sorted(keys) for section, keys in SECTIONS.items() if section}
"""Every key of each section: one of another kind must be refused, never ignored."""
VALID = {
    "length": 0.3,
    "signed_length": 0.05,
    "position": [0.5, 0.1, 0.3],
    "direction": [0.0, 1.0, 0.0],
    "number": 0.5,
    "positive": 2.0,
    "non_negative": 1.0,
    "time": 0.2,
    "duration": 0.002,
    "lines": 3,
    "loop_gain": 0.5,
    "unit_interval": 0.5,
    "scale": 1.2,
    "mass": 0.2,
    "speed": 0.1,
    "directions": [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    "stabilizer_kind": "pid",
    "delay_compensation": 1,
}
"""A value each check takes, by check: a key given one is refused only when it does not
apply."""
DRAWS = [
    {"uniform": [-0.5, 1.0]},
    {"uniform": [0.0, 1e300]},
    {"uniform": [0.5, 2.0]},
    {"uniform": [0.0, 0.5], "size": 3},
    {"normal": [1.0, 0.05]},
    {"normal": [0.0, 1.0]},
    {"choice": [0.0, -1.0]},
    {"choice": [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]},
    {"direction": "sphere"},
]
DRAWN_KEYS = [
    "truth.payload_mass",
    "truth.mass_scale",
    "model.inertia_scale",
    "surface.clearance",
    "surface.normal",
    "path.direction",
    "path.speed",
    "control_period",
    "stabilizer.a",
    "push.magnitude",
    "truth.push_start",
]


def _paths(data: dict[str, Any], prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for key, value in data.items():
        out.append((*prefix, key))
        if isinstance(value, dict) and len(prefix) < 8:  # not into a nested mutant
            out += _paths(value, (*prefix, key))
    return out


@st.composite
def mutants(draw: st.DrawFn) -> tuple[str, dict[str, Any]]:
    name = draw(st.sampled_from(sorted(FILES)))
    data = copy.deepcopy(FILES[name])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = _paths(data)
        action = draw(
            st.sampled_from(
                ["tweak", "tweak", "tweak", "replace", "delete", "add", "other_kind", "nest",
                 "long", "vary"]
            )
        )  # fmt: skip
        if action == "other_kind":  # any key of a section, whatever its kind
            section = draw(st.sampled_from(sorted(SECTION_KEYS)))
            table = _section_of(data, section)
            key = draw(st.sampled_from(SECTION_KEYS[section]))
            valid = VALID.get(SECTIONS[section][key][0], SECTIONS[section][key][2])
            table[key] = draw(
                st.one_of(
                    st.just(valid),  # a value the key takes: only its kind can refuse it
                    values,
                    st.sampled_from([[0.0, 0.0, 0.0], [1e300, 0.0, 0.0], 0.0, 1e12, 1.8e308]),
                )
            )
            continue
        if action == "vary" and "tasks" not in data:
            vary = data.setdefault("vary", {})
            if isinstance(vary, dict):
                vary[draw(st.sampled_from(DRAWN_KEYS))] = copy.deepcopy(
                    draw(st.sampled_from(DRAWS))
                )
                data.setdefault("samples", FUZZ_SAMPLES)
            continue
        if action in ("add", "vary") or not paths:
            table = data
            if paths and draw(st.booleans()):
                where = draw(st.sampled_from(paths))
                parent = _get(data, where[:-1])
                table = parent if isinstance(parent, dict) else data
            table[draw(st.sampled_from(["speed", "x", "kind", "truth", "Kd"]))] = draw(values)
            continue
        path = draw(st.sampled_from(paths))
        parent = _get(data, path[:-1])
        if action == "delete":
            del parent[path[-1]]
        elif action == "tweak":
            parent[path[-1]] = draw(_tweaked(parent[path[-1]]))
        elif action == "nest":  # tables and lists nested deep
            value = parent[path[-1]]
            for level in range(draw(st.sampled_from([3, 31, 40, 400, 1200]))):
                value = [value] if level % 2 else {"x": value}
            parent[path[-1]] = value
        elif action == "long":
            size = draw(st.sampled_from([2, 1001, 20_000, 300_000]))
            parent[path[-1]] = [draw(st.sampled_from([0.5, 1.0]))] * size
        else:
            parent[path[-1]] = draw(values)
    return name, data


def _section_of(data: dict[str, Any], section: str) -> dict[str, Any]:
    """The mutant's own ``[section]`` (merged over a campaign's base scenario; a task's
    [set] changes its scenario, or that of the [shared] table it extends, which gives the
    base's changes), a new table where a mutation broke the way to it."""
    owner = data
    tasks = data.get("tasks")
    if isinstance(tasks, dict) and tasks and isinstance(task := next(iter(tasks.values())), dict):
        shared = data.get("shared")
        seen: set[str] = set()  # each shared table once: a chain that loops ends
        while isinstance(shared, dict) and isinstance(name := task.get("extends"), str):
            if name in seen or not isinstance(shared.get(name), dict):
                break
            seen.add(name)
            task = shared[name]
        if not isinstance(task.get("set"), dict):
            task["set"] = {}
        owner = task["set"]
    if not isinstance(owner.get(section), dict):
        owner[section] = {}
    return owner[section]


KINDS = ["plane", "sphere", "cylinder", "wave", "slide", "raster", "arc", "arcs", "helix",
         "sliding_mode", "baumgarte", "pid", "none", "sampled_sliding_mode", "pinocchio",
         "mujoco", "fine_motion", "slotine_li", "computed_torque"]  # fmt: skip
FACTORS = [-1.0, 0.0, 1e-9, 1e-3, 0.5, 2.0, 1e3, 1e9, 1e300]


def _tweaked(value: Any) -> st.SearchStrategy[Any]:
    """A value of the same kind as ``value``, near or far: what a typo or a slip writes."""
    if isinstance(value, bool):
        return st.just(not value)
    if isinstance(value, (int, float)):
        return st.sampled_from(FACTORS).map(lambda f: _same_type(value, value * f if value else f))
    if isinstance(value, str):
        return st.sampled_from([*KINDS, value.upper(), value + "s", ""])
    if isinstance(value, list):
        return st.one_of(
            st.just(value[:-1]),
            st.just([*value, value[-1] if value else 0.0]),
            st.sampled_from(FACTORS).map(lambda f: _scaled(value, f)),
        )
    return values


def _same_type(old: Any, new: float) -> Any:
    """``new`` as an int when ``old`` was one (and it is finite)."""
    return int(new) if isinstance(old, int) and math.isfinite(new) else new


def _scaled(value: list[Any], factor: float) -> list[Any]:
    return [
        _scaled(v, factor)
        if isinstance(v, list)
        else (v * factor if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
        for v in value
    ]


def _get(data: dict[str, Any], path: tuple[str, ...]) -> Any:
    for key in path:
        data = data[key]
    return data


MAX_FUZZ_STEPS = 400
"""The most simulation steps a mutant's run takes here (the fuzzer checks outcomes, not physics)."""


def _short(study: fm.studies.Study) -> fm.studies.Study | None:
    """The study cut to at most 20 ms and :data:`MAX_FUZZ_STEPS` steps, or ``None`` when one
    control period alone is longer than that (such a run is built but not simulated)."""
    top = study.scenario.section("")
    unit = top["control_period"] or top["dt"]
    steps_per_unit = round(unit / top["dt"])
    if steps_per_unit > MAX_FUZZ_STEPS:
        return None
    units = max(1, min(math.floor(0.02 / unit), MAX_FUZZ_STEPS // steps_per_unit))
    if units * unit >= top["duration"]:
        return study
    duration = units * unit
    # The verdict's settle time comes before the end (a file whose settle time is past its
    # duration is refused): the short run is judged from its middle at the latest.
    settle = min(top["settle_time"], duration / 2)
    return study.with_changes({"duration": duration, "settle_time": settle})


MAX_MESSAGE = 4_000
"""The longest error message a mutant may give [characters]."""


@settings(
    max_examples=1_200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(mutants())
def test_every_mutation_of_a_shipped_file_is_refused_or_means_what_it_says(mutant):
    name, data = mutant
    try:
        study = fm.studies.parse_study(data, source=SOURCES[name])
        runs = fm.studies.check_runs(study)  # every condition, on its arm: before any run
    except fm.FinemotionError as e:
        message = str(e)
        assert len(message) <= MAX_MESSAGE, message[:300]
        return
    scenarios = [t.scenario for t in study.tasks] or [study.scenario]
    for scenario in scenarios:
        _holds_every_key_it_gives(scenario)
        _factory_reads_every_value(scenario)
    original = ORIGINALS[name]
    if study.scenario.raw != original.scenario.raw:
        assert study.fingerprint("0") != original.fingerprint("0")
    for run in runs[:: max(1, len(study.controllers))][:4]:
        _holds_every_key_it_gives(run.scenario)


def _holds_every_key_it_gives(scenario: Scenario) -> None:
    """Every key of the resolved file is in the scenario's values, unchanged: a key that
    parses but is dropped would be silently ignored."""
    for section, table in scenario.raw.items():
        if isinstance(table, dict) and section != "controllers":
            for key, value in table.items():
                assert scenario.values[section][key] == value, (section, key)
        else:
            expected = None if (section, table) == ("control_period", "continuous") else table
            assert scenario.values[""][section] == expected, section


class _Reads(dict):
    """A section whose reads are recorded."""

    def __init__(self, items: dict[str, Any]) -> None:
        super().__init__(items)
        self.read: set[str] = set()

    def __getitem__(self, key: str) -> Any:
        self.read.add(key)
        return super().__getitem__(key)


def _factory_reads_every_value(scenario: Scenario) -> None:
    """The factory reads every key the scenario holds for its surface, path and stabilizer:
    a key it holds but no builder reads would be ignored."""
    v = scenario.values
    surface, path = _Reads(v["surface"]), _Reads(v["path"])
    build_path({"surface": surface, "path": path}, build_surface(surface))
    assert surface.read == set(v["surface"]), set(v["surface"]) - surface.read
    assert path.read == set(v["path"]), set(v["path"]) - path.read
    stabilizer = _Reads(v["stabilizer"])
    recorded = Scenario({**v, "stabilizer": stabilizer}, scenario.raw, scenario.source)
    try:
        build_stabilizer(recorded)
    except fm.ConfigError:
        return  # a stabilizer that refuses its gains is a typed answer
    assert stabilizer.read == set(v["stabilizer"]), set(v["stabilizer"]) - stabilizer.read


@pytest.mark.slow
# Extreme values may overflow numpy arithmetic on the way to a "diverged" status: numpy's
# RuntimeWarning is no failure here; any exception but a FinemotionError is.
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(mutants())
def test_every_mutation_of_a_shipped_file_is_a_run_a_status_or_a_typed_error(mutant):
    name, data = mutant
    try:
        with warnings.catch_warnings(record=True) as caught:
            # A typed warning (an unstable explicit gain) is an answer; any other warning
            # still fails the test (pytest's filter turns it into an error).
            warnings.simplefilter("always", fm.FinemotionWarning)
            result = _build_and_run(name, data)
    except fm.FinemotionError:
        return
    assert all(isinstance(w.message, fm.FinemotionWarning) for w in caught)
    if result is None:
        return
    assert result.status in fm.STATUSES
    outcome = result.outcome(settle_time=0.0)
    assert isinstance(outcome.success, bool)
    assert np.all(np.isfinite(result.t))


def _build_and_run(name, data):
    """Parse, build and (when short enough) simulate one mutant; ``None`` when not run."""
    study = fm.studies.parse_study(data, source=SOURCES[name])
    short = _short(study) or study
    run = next(iter(short.runs()))
    scenario = run.scenario
    setup = build_setup(scenario)
    controller = build_controller(run.kind, scenario, setup)
    plant = build_plant(scenario, setup)
    top = scenario.section("")
    if _short(study) is None:
        return None  # built; one control period alone is too long to simulate here
    return fm.simulate(
        plant,
        controller,
        duration=top["duration"],
        dt=top["dt"],
        q0=setup.q0,
        control_period=top["control_period"],
        task=setup.task,
    )
