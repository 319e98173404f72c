"""Study files read into a [`Study`][finemotion.studies.Study]: scenario files and campaign
files alike.

- a **scenario file** has the scenario's sections and, optionally, named ``[variants]``
  (a grid of named changes, as ``finemotion reproduce`` uses);
- a **campaign file** names a base scenario (``scenario = "paper_mirror"``), fixes changes
  to it (``[set]``) and draws ``samples`` conditions from distributions (``[vary]``), each
  from ``numpy.random.default_rng([seed, index])``; or it draws them on several scenarios,
  one ``[tasks.NAME]`` table each, which may extend ``[shared.NAME]`` tables of settings
  they have in common.

Reading is pure: an unknown key, a wrong type, a missing field, an impossible value or a file
that is not UTF-8 TOML raises a [`ConfigError`][finemotion.ConfigError] naming the key, the
value and what is allowed, and no arm is loaded. What depends on the arm is checked when the
scenario is built, before any run ([`run_study`][finemotion.studies.run_study]).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from finemotion._validation import short
from finemotion.errors import ConfigError
from finemotion.studies.distributions import is_distribution, parse_distribution
from finemotion.studies.files import find_scenario_file, list_studies, read_toml
from finemotion.studies.scenario import apply_changes, dotted, parse_scenario, rekinded
from finemotion.studies.sections import CONTROLLER_KINDS, KIND_SECTIONS
from finemotion.studies.study import Study, Task
from finemotion.studies.values import MAX_SAMPLES, check_structure, copy_plain, fail, integer

__all__ = ["check_name", "load_study", "parse_study"]

_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*\Z")
_STUDY_KEYS = ("scenario", "samples", "seed")
_STUDY_SECTIONS = ("set", "vary", "variants")


def check_name(name: Any, where: str) -> str:
    """A study name, which also names its output folder: letters, digits, ``_ . -``.

    Raises:
        ConfigError: a separator, ``..``, a NUL or any other character, or an empty name.
    """
    if not (isinstance(name, str) and _NAME.match(name) and ".." not in name):
        raise fail(
            where,
            f"'name' must be a plain folder name (letters, digits, '_', '.', '-'; no '/', "
            f"'\\\\', '..' or NUL), got {short(name)}",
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
        raise fail(where, f"a study is a table of keys, got {short(data)}", "study")
    check_structure(data, where)
    if "tasks" in data:
        return _parse_tasks(data, source, where)
    if "shared" in data:
        raise fail(
            where,
            "[shared] holds settings that [tasks.NAME] tables extend; a study without "
            "[tasks] gives its settings in [set]",
            "shared",
        )
    study_source = None if source is None else Path(source)
    own = {k: v for k, v in data.items() if k not in (*_STUDY_KEYS, *_STUDY_SECTIONS)}
    scenario_source = study_source
    if "scenario" in data:
        base_path = find_scenario_file(data["scenario"], study_source, where)
        base = read_toml(base_path)
        nested = [k for k in (*_STUDY_KEYS, *_STUDY_SECTIONS) if k in base]
        if nested:
            raise fail(
                where,
                f"the base scenario {base_path.name} has study key '{nested[0]}': a base must "
                "be a scenario file, not a study built on another",
                "scenario",
                data["scenario"],
            )
        merged = copy_plain(base)
        for key, value in own.items():
            if (
                isinstance(value, dict)
                and isinstance(merged.get(key), dict)
                and key != "controllers"
            ):
                if key in KIND_SECTIONS and "kind" in value:  # another kind: start afresh
                    merged[key] = rekinded(merged[key], value["kind"], key)
                merged[key].update(copy_plain(value))
            else:
                merged[key] = copy_plain(value)
        scenario_source = base_path.resolve()
    else:
        merged = copy_plain(dict(own))
    changes = dotted(where, data.get("set", {}), "set", leaf=lambda v: False)
    try:
        raw = apply_changes(merged, changes)
    except ConfigError as e:
        raise fail(where, f"[set]: {e}", e.name or "set", e.value) from e
    scenario = parse_scenario(raw, source=scenario_source, where=where)
    name = check_name(scenario.name, where)
    controllers = _parse_controllers(where, scenario.values[""]["controllers"])
    vary = tuple(
        parse_distribution(where, key, spec)
        for key, spec in dotted(where, data.get("vary", {}), "vary", leaf=is_distribution).items()
    )
    variants: dict[str, dict[str, Any]] = {}
    if "variants" in data:
        table = data["variants"]
        if not isinstance(table, dict) or not table:
            raise fail(where, "[variants] needs at least one [variants.NAME] table", "variants")
        for variant, changes_of in table.items():
            variants[variant] = dotted(
                where, changes_of, f"variants.{variant}", leaf=lambda v: False
            )
    if vary and variants:
        raise fail(where, "a study has [vary] (drawn conditions) or [variants], not both", "vary")
    for key in ("samples", "seed"):
        if key in data and not vary:
            raise fail(where, f"'{key}' needs a [vary] table of drawn conditions", key, data[key])
    samples = data.get("samples", 1)
    if not (integer(samples) and 1 <= samples <= MAX_SAMPLES):
        raise fail(
            where,
            f"'samples' must be an integer from 1 to {MAX_SAMPLES}, got {short(samples)}",
            "samples",
        )
    if vary and "samples" not in data:
        raise fail(where, "a study with [vary] needs 'samples'", "samples")
    seed = data.get("seed", 0)
    if not (integer(seed) and seed >= 0):
        raise fail(where, f"'seed' must be an integer >= 0, got {short(seed)}", "seed")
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
    )
    study.check()
    return study


_TASK_KEYS = ("scenario", "samples", "set", "vary")
_EXTENDS = "extends"
_TASKS_TOP = (
    "name",
    "description",
    "seed",
    "settle_time",
    "band",
    "tracking_bound",
    "controllers",
    "vary",
    "shared",
    "tasks",
)


def _parse_tasks(data: Mapping[str, Any], source: Any, where: str) -> Study:
    """A campaign on several scenarios: ``[tasks.NAME]`` tables (``scenario``,
    ``samples``, ``set``, ``vary``, ``extends``), sharing the top-level ``[vary]`` and
    controllers."""
    extra = [k for k in data if k not in _TASKS_TOP]
    if extra:
        raise fail(
            where,
            f"a campaign with [tasks] takes '{extra[0]}' in each task, not at the top; the top "
            f"level allows: {', '.join(_TASKS_TOP)}",
            extra[0],
        )
    tables = data["tasks"]
    if not isinstance(tables, dict) or len(tables) < 1:
        raise fail(where, "[tasks] needs at least one [tasks.NAME] table", "tasks")
    shared = data.get("shared", {})
    if not isinstance(shared, dict):
        raise fail(
            where,
            f"[shared] must be a table of [shared.NAME] tables, got {short(shared)}",
            "shared",
        )
    shared_vary = data.get("vary", {})
    parts: list[tuple[str, Study]] = []
    for task_name, given in tables.items():
        check_name(task_name, f"{where} [tasks.{task_name}]")
        table = _extended(where, f"tasks.{task_name}", given, shared, ())
        if "scenario" not in table or "samples" not in table:
            raise fail(where, f"[tasks.{task_name}] needs 'scenario' and 'samples'", "tasks", given)
        own = {k: data[k] for k in _TASKS_TOP if k in data and k not in ("vary", "shared", "tasks")}
        if not isinstance(shared_vary, dict):
            raise fail(
                where, f"[vary] must be a table, got {short(shared_vary)}", "vary", shared_vary
            )
        vary = {**copy_plain(shared_vary), **copy_plain(table.get("vary", {}))}
        part: dict[str, Any] = {**own}
        part.update({k: table[k] for k in ("scenario", "samples", "set") if k in table})
        part["vary"] = vary
        if not vary:
            raise fail(where, f"[tasks.{task_name}] draws nothing: give [vary]", "vary")
        try:
            parts.append((task_name, parse_study(part, source=source)))
        except ConfigError as e:
            raise ConfigError(f"[tasks.{task_name}] {e}", name=e.name, value=e.value) from e
    first = parts[0][1]
    tasks, offset = [], 0
    for task_name, study in parts:
        tasks.append(Task(task_name, study.scenario, study.vary, study.samples, offset))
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
        tasks=tuple(tasks),
    )


def _extended(
    where: str, label: str, table: Any, shared: dict[str, Any], chain: tuple[str, ...]
) -> dict[str, Any]:
    """A ``[tasks.NAME]`` or ``[shared.NAME]`` table with the shared table it extends (and
    that one's, in turn): its ``set`` and ``vary`` hold its own entries, then the shared ones
    (flattened to dotted keys), so that a task's own draws come first, whatever it extends;
    a key given both ways is refused.

    Raises:
        ConfigError: not a table, an unknown key, an ``extends`` that names no shared table
            or comes back to itself, or a key both in the table and in what it extends.
    """
    allowed = (*_TASK_KEYS, _EXTENDS)
    if not isinstance(table, dict):
        raise fail(where, f"[{label}] must be a table, got {short(table)}", label, table)
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise fail(
            where,
            f"[{label}] unknown key '{unknown[0]}'; allowed: {', '.join(allowed)}",
            unknown[0],
        )
    for section in ("set", "vary"):
        if section in table and not isinstance(table[section], dict):
            raise fail(
                where,
                f"[{label}.{section}] must be a table, got {short(table[section])}",
                f"{label}.{section}",
                table[section],
            )
    if _EXTENDS not in table:
        return dict(table)
    name = table[_EXTENDS]
    if not (isinstance(name, str) and name in shared):
        names = ", ".join(shared) if shared else "there are none"
        raise fail(
            where,
            f"[{label}] extends {short(name)}, which is not a [shared.NAME] table (the shared "
            f"tables: {names})",
            _EXTENDS,
            name,
        )
    if name in chain:
        raise fail(
            where,
            f"[{label}] extends '{name}', which extends it in turn "
            f"({' -> '.join((*chain, name))}): a shared table cannot extend itself",
            _EXTENDS,
            name,
        )
    check_name(name, f"{where} [shared.{name}]")
    base = _extended(where, f"shared.{name}", shared[name], shared, (*chain, name))
    out = {k: v for k, v in base.items() if k != _EXTENDS}
    for key, value in table.items():
        if key == _EXTENDS:
            continue
        if key in ("set", "vary"):
            leaf = is_distribution if key == "vary" else (lambda v: False)
            inherited = dotted(where, base.get(key, {}), f"shared.{name}.{key}", leaf=leaf)
            written = dotted(where, value, f"{label}.{key}", leaf=leaf)
            both = [k for k in written if k in inherited]
            if both:
                raise fail(
                    where,
                    f"[{label}.{key}] gives '{both[0]}', which [shared.{name}] (that it "
                    "extends) gives too: give each key in one of them",
                    both[0],
                    short(written[both[0]]),
                )
            out[key] = {**written, **inherited}
        elif key in out:
            raise fail(
                where,
                f"[{label}] gives '{key}', which [shared.{name}] (that it extends) gives too: "
                "give it in one of them",
                key,
                short(value),
            )
        else:
            out[key] = value
    return out


def _parse_controllers(where: str, value: Any) -> dict[str, dict[str, Any]]:
    if isinstance(value, list):
        return {kind: {"controller": kind, "set": {}} for kind in value}
    specs: dict[str, dict[str, Any]] = {}
    for run, spec in value.items():
        check_name(run, f"{where} [controllers.{run}]")
        if not isinstance(spec, dict) or spec.get("controller") not in CONTROLLER_KINDS:
            raise fail(
                where,
                f"[controllers.{run}] needs controller = one of {', '.join(CONTROLLER_KINDS)}",
                "controller",
                spec,
            )
        extra = [k for k in spec if k not in ("controller", "set")]
        if extra:
            raise fail(
                where,
                f"[controllers.{run}] unknown key '{extra[0]}'; allowed: controller, set",
                extra[0],
            )
        changes = dotted(where, spec.get("set", {}), f"controllers.{run}.set", leaf=lambda v: False)
        specs[run] = {"controller": spec["controller"], "set": changes}
    return specs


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
                f"study {short(str(text))} is neither a file nor a shipped study; the shipped "
                "ones "
                f"are: {', '.join(shipped)}",
                name="path",
                value=str(text),
            )
        file = candidate
    return parse_study(read_toml(file), source=file.resolve())
