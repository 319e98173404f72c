"""A study: one scenario, its controllers, and the conditions to run them under.

A [`Study`][finemotion.studies.Study] lists its runs
([`Study.runs`][finemotion.studies.Study.runs]), each a [`Run`][finemotion.studies.Run] that
holds its parsed and checked scenario: a condition's scenario is parsed once, here, and a
worker builds it as it is. The conditions a study writes out (its variants, or its one
nominal condition) are checked when the file is read; those it draws, when they are drawn
(listing the runs), since a draw of one value per moving body needs the arm.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._validation import short
from finemotion.errors import ConfigError
from finemotion.studies.arms import moving_bodies
from finemotion.studies.distributions import Distribution, support_problem
from finemotion.studies.files import resolve_path
from finemotion.studies.scenario import Scenario, applied, check_hardware, validated
from finemotion.studies.values import MAX_SAMPLES, fail, integer

__all__ = ["Run", "Study", "Task", "swept_keys"]


@dataclass(frozen=True)
class Run:
    """One controller under one condition of a study: plain data, so it crosses processes.

    Attributes:
        study: the study's name.
        condition: the condition's index.
        variant: the condition's name (scenario variants), or ``None``.
        controller: the run's name in the study.
        kind: the controller kind ([`CONTROLLER_KINDS`][finemotion.studies.CONTROLLER_KINDS]).
        scenario: the run's scenario, parsed and checked: the study's with the controller's
            and the condition's changes (runs with equal changes share it).
        changes: the controller's and the condition's dotted changes to the study's scenario.
        values: the condition's drawn values (the table's parameter columns).
    """

    study: str
    condition: int
    variant: str | None
    controller: str
    kind: str
    scenario: Scenario = field(repr=False)
    changes: dict[str, Any]
    values: dict[str, Any]

    @property
    def where(self) -> str:
        """The run in words, for messages: the study, the condition, the controller."""
        return _label(
            self.study, self.condition, self.variant, self.values.get("task"), self.controller
        )


def _label(
    study: str, condition: int, variant: str | None, task: str | None, controller: str
) -> str:
    label = variant or f"condition {condition}"
    if task is not None:
        label = f"task {task}, {label}"
    return f"{study} ({label}, {controller})"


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
    """

    name: str
    scenario: Scenario
    vary: tuple[Distribution, ...]
    samples: int
    offset: int

    @cached_property
    def links(self) -> int:
        """Its arm's moving bodies (the size of ``size = "links"`` draws; the arm is loaded
        the first time it is asked)."""
        return moving_bodies(self.scenario)


def swept_keys(task: Task) -> list[str]:
    """The columns a task sweeps: its choices among numbers."""
    return [
        d.key
        for d in task.vary
        if d.kind == "choice" and all(isinstance(v, (int, float)) for v in d.params)
    ]


def _draw(rng: np.random.Generator, vary: Sequence[Distribution], links: Callable[[], int]) -> Any:
    """One condition's drawn values; ``links()`` (the arm's moving bodies) only if a draw
    needs it."""
    count = links() if any(d.size == "links" for d in vary) else 1
    return {d.key: d.draw(rng, count) for d in vary}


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
        tasks: a campaign on several scenarios (``[tasks]``): its tasks, in order; then
            ``scenario`` is the first task's, and ``samples`` the sum of theirs.
        selected: the condition numbers to run, when only some are
            ([`select_conditions`][finemotion.studies.Study.select_conditions]); ``None``:
            all of them.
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
    tasks: tuple[Task, ...] = ()
    selected: tuple[int, ...] | None = None

    @property
    def drawn(self) -> bool:
        """Whether the conditions are drawn from ``[vary]`` (a campaign)."""
        return bool(self.vary)

    @cached_property
    def links(self) -> int:
        """The arm's moving bodies (the size of ``size = "links"`` draws; the arm is loaded
        the first time it is asked)."""
        return moving_bodies(self.scenario)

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
                1..[`MAX_SAMPLES`][finemotion.studies.values.MAX_SAMPLES], or a study whose
                conditions are not drawn.
        """
        if not (integer(samples) and 1 <= samples <= MAX_SAMPLES):
            raise ConfigError(
                f"samples must be an integer from 1 to {MAX_SAMPLES}, got {short(samples)}",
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

    def select_conditions(self, conditions: Sequence[int]) -> Study:
        """The same study run under some of its conditions only, by number, in the study's
        order (the rows they give are the full study's: the fingerprint is the same).

        Raises:
            ConfigError: a number that is not one of the study's conditions.
        """
        valid = self.conditions()
        unknown = [c for c in conditions if not (integer(c) and c in valid)]
        if unknown or not conditions:
            raise ConfigError(
                f"conditions must be some of {self.condition_spans()}, got "
                f"{short(unknown[0] if unknown else list(conditions))}",
                name="conditions",
                value=unknown[0] if unknown else list(conditions),
            )
        chosen = set(conditions)
        return replace(self, selected=tuple(c for c in valid if c in chosen))

    def conditions(self) -> list[int]:
        """The condition numbers the study runs, in order."""
        if not self.tasks:
            every = list(range(self.samples))
        else:
            every = [t.offset + i for t in self.tasks for i in range(t.samples)]
        if self.selected is None:
            return every
        chosen = set(self.selected)
        return [c for c in every if c in chosen]

    def condition_spans(self) -> str:
        """The condition numbers, in words (``0..N-1``, or each task's span)."""
        if self.selected is not None:
            return ", ".join(str(c) for c in self.conditions())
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
            return _draw(np.random.default_rng([self.seed, index]), task.vary, lambda: task.links)
        if self.drawn:
            return _draw(np.random.default_rng([self.seed, index]), self.vary, lambda: self.links)
        if self.variants:
            return dict(list(self.variants.values())[index])
        return {}

    def condition_name(self, index: int) -> str | None:
        """The variant's name of condition ``index`` (``None`` for drawn conditions)."""
        if self.variants:
            return list(self.variants)[index]
        return None if self.drawn else "nominal"

    def runs(self) -> Iterator[Run]:
        """Every (condition, controller) run, condition-major, each with its scenario
        parsed and checked (once per study, on the first call).

        Raises:
            ConfigError: a condition, with a controller's changes, that makes an invalid
                scenario (naming the ``[vary]`` entry that drew the value, if one did).
        """
        return iter(self._runs)

    def require_controller(self, controller: str) -> None:
        """Refuse a controller the study does not have, naming those it has.

        Raises:
            ConfigError: ``controller`` is not one of the study's controllers.
        """
        if controller not in self.controllers:
            raise ConfigError(
                f"controller {controller!r} is not in study '{self.name}'; its controllers "
                f"are: {', '.join(self.controllers)}",
                name="controller",
                value=controller,
            )

    def run(self, condition: int, controller: str) -> Run:
        """One run: ``controller`` under condition number ``condition``, its scenario parsed
        and checked (without listing the others).

        Raises:
            ConfigError: an unknown controller or condition, or an invalid scenario.
        """
        if controller not in self.controllers or condition not in self.conditions():
            raise ConfigError(
                f"no run of {controller!r} under condition {condition!r} in study "
                f"'{self.name}': controllers {', '.join(self.controllers)}, conditions "
                f"{self.condition_spans()}",
                name="run",
                value=(condition, controller),
            )
        self._check_links_draws()
        drawn = self.condition(condition)
        scenario = self._scenario(condition, drawn, self.controllers[controller]["set"], controller)
        return self._run(condition, controller, scenario, drawn)

    def run_scenario(self, run: Run) -> Scenario:
        """The validated scenario of one run."""
        return run.scenario

    @cached_property
    def _runs(self) -> tuple[Run, ...]:
        self._check_links_draws()
        # Controllers with equal changes share each condition's scenario.
        distinct: dict[str, str] = {}
        for name, spec in self.controllers.items():
            distinct.setdefault(json.dumps(spec["set"], sort_keys=True, default=repr), name)
        runs = []
        for index in self.conditions():
            drawn = self.condition(index)
            shared = {
                key: self._scenario(index, drawn, self.controllers[name]["set"], name)
                for key, name in distinct.items()
            }
            for name, spec in self.controllers.items():
                key = json.dumps(spec["set"], sort_keys=True, default=repr)
                runs.append(self._run(index, name, shared[key], drawn))
        return tuple(runs)

    def _run(self, index: int, name: str, scenario: Scenario, values: dict[str, Any]) -> Run:
        task = self.task(index)
        columns = values if task is None else {"task": task.name, **values}
        spec = self.controllers[name]
        return Run(
            study=self.name,
            condition=index,
            variant=self.condition_name(index),
            controller=name,
            kind=spec["controller"],
            scenario=scenario,
            changes={**spec["set"], **values},
            values=columns if self.drawn else {},
        )

    def _where(self, index: int, controller: str) -> str:
        task = self.task(index)
        name = None if task is None else task.name
        return _label(self.name, index, self.condition_name(index), name, controller)

    def _scenario(
        self, index: int, drawn: dict[str, Any], changes: dict[str, Any], controller: str
    ) -> Scenario:
        """Condition ``index``'s scenario under a controller's ``changes``, checked (only
        the sections the changes touch again)."""
        task = self.task(index)
        base = self.scenario if task is None else task.scenario
        where = self._where(index, controller)
        merged = {**changes, **drawn}
        try:
            raw = applied(base.raw, merged, copy=False)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}", name=e.name, value=e.value) from e
        try:
            scenario = Scenario(
                values=validated(raw, where, base=base, changes=merged),
                raw=raw,
                source=base.source,
            )
            check_hardware(scenario, where)
        except ConfigError as e:
            raise self.explained(e, index) from e
        return scenario

    def check(self) -> None:
        """Validate what the study file writes out (done at load): each drawn entry's range
        against its key, and every condition it does not draw (each variant, or the one
        nominal condition) with each controller's changes.

        A ``uniform`` is checked at its bounds, a ``normal`` over mean +- `NORMAL_SPAN`
        standard deviations, a ``choice`` at each option; a draw of one value per moving
        body, and each drawn condition, when the runs are listed
        ([`runs`][finemotion.studies.Study.runs]). What depends on the arm is checked when
        the scenarios are built
        ([`check_against_robot`][finemotion.studies.build.check_against_robot]), which
        [`run_study`][finemotion.studies.run_study] does before any run.

        Raises:
            ConfigError: a ``[set]``, ``[vary]`` or ``[variants]`` change, or a
                controller's ``set``, that makes an invalid scenario.
        """
        self._check_supports(None)
        if not self.drawn:
            _ = self._runs

    def _check_links_draws(self) -> None:
        """The ranges of the draws of one value per moving body, on their arm."""
        for task in self.tasks:
            if any(d.size == "links" for d in task.vary):
                self._check_supports(task.links, [(task.vary, f" [tasks.{task.name}]")])
        if not self.tasks and any(d.size == "links" for d in self.vary):
            self._check_supports(self.links, [(self.vary, "")])

    def _check_supports(
        self, links: int | None, parts: list[tuple[tuple[Distribution, ...], str]] | None = None
    ) -> None:
        if parts is None:
            parts = [(t.vary, f" [tasks.{t.name}]") for t in self.tasks] or [(self.vary, "")]
        for vary, label in parts:
            for d in vary:
                problem = support_problem(d, links)
                if problem is not None:
                    raise fail(f"{self.name}{label}", problem, d.key, short(d.spec()))

    def explained(self, error: ConfigError, condition: int) -> ConfigError:
        """``error``, refusing condition number ``condition``, with the ``[vary]`` entry that
        drew the value it names, if one did."""
        task = self.task(condition)
        vary = self.vary if task is None else task.vary
        drawn = self.condition(condition) if vary else {}
        for d in vary:
            if error.name in (d.key, d.key.rpartition(".")[2]) and d.key in drawn:
                note = (
                    f" (drawn: {d.key} = {short(drawn[d.key])} from [vary] "
                    f"{short(d.spec())}; give a range the key allows)"
                )
                return ConfigError(f"{error}{note}", name=error.name, value=error.value)
        return ConfigError(str(error), name=error.name, value=error.value)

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
