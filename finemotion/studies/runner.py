"""The one runner of the study layer: every run of every command goes through
[`run_study`][finemotion.studies.run_study].

A study's runs ([`Study.runs`][finemotion.studies.Study.runs]) are plain data, each with its
scenario parsed and checked; before any run, each scenario is checked on its arm
([`check_runs`][finemotion.studies.check_runs]), so that a bad condition stops the study
before it starts. A worker builds ([`finemotion.studies.build`][finemotion.studies.build]) and
simulates each run as it is (it parses nothing again) and turns
its [`SimulationResult`][finemotion.SimulationResult] into a row through the one verdict,
[`SimulationResult.outcome`][finemotion.SimulationResult.outcome]. A run that cannot
be built, or whose controller raises, is a row with status ``"error"``; a run that
diverges is a row with its status. A condition's controllers run together, one future per
condition. With an output folder the rows are journaled as they arrive
([`finemotion.studies.journal`][finemotion.studies.journal]), and a rerun of the same study
resumes. Runs the
executor loses (a worker died, the cluster went away) are never rows:
[`run_study`][finemotion.studies.run_study]
raises [`ExecutorError`][finemotion.ExecutorError] once the rest is done.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import math
import os
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from finemotion.errors import ConfigError, ExecutorError, FinemotionError, FinemotionWarning
from finemotion.results import STATUSES, SimulationResult
from finemotion.simulation import simulate
from finemotion.studies.build import (
    build_controller,
    build_hardware,
    build_plant,
    build_setup,
    check_against_robot,
    robot_check_key,
)
from finemotion.studies.executors import check_executor, open_executor
from finemotion.studies.journal import Journal
from finemotion.studies.outputs import output_folder
from finemotion.studies.scenario import Scenario
from finemotion.studies.study import Run, Study

logger = logging.getLogger(__name__)

__all__ = [
    "ROW_COLUMNS",
    "ROW_STATUSES",
    "StudyResult",
    "check_runs",
    "execute",
    "execute_batch",
    "run_one",
    "run_study",
    "wilson_interval",
]

ROW_COLUMNS = (
    "condition",
    "variant",
    "controller",
    "success",
    "reason",
    "status",
    "message",
    "contact",
    "first_contact_s",
    "band_error_m",
    "settle_time_s",
    "band_m",
    "tracking_error_m",
    "tracking_bound_m",
    "path_length_m",
    "max_penetration_m",
    "max_abs_phi_m",
    "final_tracking_error_m",
    "rms_torque_Nm",
    "torque_variation_Nm",
    "max_contact_force_N",
    "duration_s",
    "saturation_events",
    "rate_limit_events",
)
"""The columns of a study's rows; a drawn condition's values follow, one column each
(``truth.link_scales[1]``, ...). ``None`` (``NaN`` in a table) marks what was not measured."""

ROW_STATUSES = {**STATUSES, "error": "the run could not be built, or its controller raised"}
"""A row's status: a run's status, or ``"error"``."""


def _parameter_columns(values: Mapping[str, Any]) -> dict[str, Any]:
    columns: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, list):
            for i, x in enumerate(value):
                columns[f"{key}[{i}]"] = x if not isinstance(x, list) else str(x)
        else:
            columns[key] = value
    return columns


def _empty_row(run: Run) -> dict[str, Any]:
    row: dict[str, Any] = dict.fromkeys(ROW_COLUMNS)
    row.update(
        condition=run.condition,
        variant=run.variant,
        controller=run.controller,
        success=False,
        status="error",
        message="",
    )
    row.update(_parameter_columns(run.values))
    return row


def execute(
    run: Run, *, keep_result: bool = False
) -> tuple[dict[str, Any], SimulationResult | None]:
    """Build and simulate one run in this process: its row, and its result if asked.

    Never raises for the run's own failures: a scenario that cannot be built on the arm,
    a controller that refuses its gains, are a row with status ``"error"`` and the reason.
    """
    row = _empty_row(run)
    # finemotion's warnings (an unstable explicit gain, a step too long) belong to the
    # run: they go into its row's message, once each, instead of every worker's stderr.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FinemotionWarning)
        scenario = run.scenario
        try:
            result = _simulate(scenario, run.kind)
        except (FinemotionError, ValueError, ArithmeticError, np.linalg.LinAlgError) as e:
            row["message"] = _with_warnings(f"{type(e).__name__}: {e}", caught)
            row["reason"] = f"the run could not be built or run ({type(e).__name__})"
            return row, None
    summary = result.summary(
        settle_time=scenario.settle_time,
        band=scenario.band,
        tracking_bound=scenario.tracking_bound,
    )
    row.update({k: v for k, v in summary.items() if k in ROW_COLUMNS})
    row["message"] = _with_warnings(row["message"], caught)
    return row, result if keep_result else None


def _with_warnings(message: str, caught: Sequence[warnings.WarningMessage]) -> str:
    said = list(dict.fromkeys(f"{type(w.message).__name__}: {w.message}" for w in caught))
    for text in said:
        logger.info("%s", text)
    return "; ".join([m for m in (message, *said) if m])


def run_one(study: Study, controller: str, condition: int | str = 0) -> SimulationResult:
    """Build and simulate one controller of a study under one condition, in this process.

    Args:
        study: the study.
        controller: one of its controllers' run names.
        condition: the condition's index, or its variant's name.

    Raises:
        ConfigError: an unknown controller or condition (the options listed).
        FinemotionError: the run cannot be built (unlike
            [`run_study`][finemotion.studies.run_study], which makes it
            an ``"error"`` row).
    """
    study.require_controller(controller)
    index = condition
    if isinstance(condition, str):
        names = list(study.variants) or ["nominal"]
        if condition not in names:
            raise ConfigError(
                f"condition {condition!r} is not a variant of study '{study.name}'; variants: "
                f"{', '.join(names)}",
                name="condition",
                value=condition,
            )
        index = names.index(condition)
    valid = study.conditions()
    if not (isinstance(index, int) and index in valid):
        raise ConfigError(
            f"condition must be an index in {study.condition_spans()} or a variant's name, got "
            f"{condition!r}",
            name="condition",
            value=condition,
        )
    run = study.run(index, controller)
    return _simulate(run.scenario, run.kind)


def _simulate(scenario: Scenario, kind: str) -> SimulationResult:
    """The factory's objects of one scenario, simulated for its duration."""
    setup = build_setup(scenario)
    top = scenario.values[""]
    return simulate(
        build_plant(scenario, setup),
        build_controller(kind, scenario, setup),
        duration=top["duration"],
        dt=top["dt"],
        q0=setup.q0,
        control_period=top["control_period"],
        task=setup.task,
        hardware=build_hardware(scenario),
    )


def check_runs(study: Study) -> list[Run]:
    """Every run of ``study``, each scenario parsed and checked on its arm
    ([`check_against_robot`][finemotion.studies.build.check_against_robot], once per
    distinct [`robot_check_key`][finemotion.studies.build.robot_check_key]): what
    [`run_study`][finemotion.studies.run_study] does before any run. A command calls it
    before it writes anything, so that a bad condition is refused first.

    Raises:
        ConfigError: a condition that makes an invalid scenario, or one that does not fit
            its arm, naming the condition, the controller and the ``[vary]`` entry that drew
            the value, if one did.
        ModelLoadError: an arm cannot be loaded.
    """
    runs = list(study.runs())
    checked: set[str] = set()
    for run in runs:
        key = robot_check_key(run.scenario)
        if key in checked:
            continue
        try:
            check_against_robot(run.scenario, run.where)
        except ConfigError as e:
            raise study.explained(e, run.condition) from e
        checked.add(key)
    return runs


def execute_batch(
    runs: Sequence[Run], keep: Sequence[bool] | None = None
) -> list[tuple[dict[str, Any], SimulationResult | None]]:
    """[`execute`][finemotion.studies.execute] on each of ``runs``, in order (one condition's
    controllers); ``keep``
    says, run by run, whether to return its result."""
    flags = [False] * len(runs) if keep is None else list(keep)
    return [execute(run, keep_result=k) for run, k in zip(runs, flags, strict=True)]


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default); ``(nan, nan)`` if n = 0."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class StudyResult:
    """The rows of a study, one per condition x controller, and what they say.

    Attributes:
        study: the study that was run.
        rows: plain dicts, in (condition, controller) order
            ([`ROW_COLUMNS`][finemotion.studies.ROW_COLUMNS], then the
            condition's drawn values).
        results: (condition, controller) -> the run's
            [`SimulationResult`][finemotion.SimulationResult], for the
            runs computed in this call with ``keep_results=True``.
        elapsed_s: wall time of this call [s] (not part of the rows).
    """

    study: Study
    rows: list[dict[str, Any]]
    results: dict[tuple[int, str], SimulationResult] = field(default_factory=dict)
    elapsed_s: float = 0.0

    def row(self, controller: str, condition: int | str = 0) -> dict[str, Any]:
        """The row of ``controller`` under a condition (its index, or its variant's name).

        Raises:
            ConfigError: no such row.
        """
        for r in self.rows:
            if r["controller"] == controller and condition in (r["condition"], r["variant"]):
                return r
        raise ConfigError(
            f"no row for controller {controller!r} under condition {condition!r}; controllers: "
            f"{', '.join(self.study.controllers)}",
            name="controller",
            value=controller,
        )

    def result(self, controller: str, condition: int | str = 0) -> SimulationResult:
        """The [`SimulationResult`][finemotion.SimulationResult] of a run kept by
        ``keep_results=True``.

        Raises:
            ConfigError: the run's result was not kept (or the run could not be built).
        """
        row = self.row(controller, condition)
        kept = self.results.get((row["condition"], controller))
        if kept is None:
            raise ConfigError(
                f"the result of {controller!r} under condition {condition!r} was not kept "
                f"(status {row['status']}); run the study with keep_results=True",
                name="controller",
                value=controller,
            )
        return kept

    def rates(self, rows: Sequence[Mapping[str, Any]] | None = None) -> list[dict[str, Any]]:
        """Per controller: runs, successes, rate and its 95 % Wilson interval, and how many
        runs touched the object, left the band (completed without contact, with a band
        error above the band), left the path (completed, with a tracking error above the
        bound), diverged, did not complete, or could not run (errors)."""
        rows = self.rows if rows is None else rows
        out = []
        for name in self.study.controllers:
            mine = [r for r in rows if r["controller"] == name]
            wins = sum(bool(r["success"]) for r in mine)
            low, high = wilson_interval(wins, len(mine))
            out.append(
                {
                    "controller": name,
                    "runs": len(mine),
                    "successes": wins,
                    "rate": wins / len(mine) if mine else math.nan,
                    "wilson_low": low,
                    "wilson_high": high,
                    "contacts": sum(r["contact"] is True for r in mine),
                    "out_of_band": sum(_out_of_band(r) for r in mine),
                    "off_path": sum(_off_path(r) for r in mine),
                    "not_completed": sum(r["status"] != "completed" for r in mine),
                    "diverged": sum(r["status"] == "diverged" for r in mine),
                    "errors": sum(r["status"] == "error" for r in mine),
                }
            )
        return out

    def success_rates(self) -> Any:
        """[`rates`][finemotion.studies.StudyResult.rates] as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.rates())

    @property
    def table(self) -> Any:
        """The rows as a pandas DataFrame (``NaN`` for what was not measured)."""
        import pandas as pd

        frame = pd.DataFrame(self.rows)
        columns = [c for c in ROW_COLUMNS if c in frame] + [
            c for c in frame.columns if c not in ROW_COLUMNS
        ]
        return frame[columns]


def _out_of_band(row: Mapping[str, Any]) -> bool:
    """Whether a completed run that never touched left the band after the settle time."""
    error, band = row.get("band_error_m"), row.get("band_m")
    return (
        row["status"] == "completed"
        and row["contact"] is False
        and error is not None
        and band is not None
        and float(error) > float(band)
    )


def _off_path(row: Mapping[str, Any]) -> bool:
    """Whether a completed run's tool was further from its path than the bound allows."""
    error, bound = row.get("tracking_error_m"), row.get("tracking_bound_m")
    return (
        row["status"] == "completed"
        and error is not None
        and bound is not None
        and float(error) > float(bound)
    )


def run_study(
    study: Study,
    *,
    executor: Any = "local",
    max_workers: int | None = None,
    progress: bool = True,
    out: str | os.PathLike[str] | None = None,
    restart: bool = False,
    keep_results: bool | Callable[[Run], bool] = False,
) -> StudyResult:
    """Run every (condition, controller) of ``study``: one code path for every executor.

    Args:
        study: what to run.
        executor: ``"local"``, ``"serial"``, ``"dask"``, a Dask address, or any
            ``concurrent.futures.Executor``
            ([`finemotion.studies.executors`][finemotion.studies.executors]).
        max_workers: processes for ``"local"`` and ``"dask"`` (default: every core).
        progress: show a progress bar.
        out: a folder to journal the rows in (``rows.jsonl``) as they arrive; rows already
            there for this same study (its fingerprint) are not run again.
        restart: discard the folder's journal first.
        keep_results: also return each run's [`SimulationResult`][finemotion.SimulationResult], or
            those of the
            runs a predicate ``run -> bool`` picks (results cross processes: for a few
            runs, not for campaigns).

    Returns:
        A [`StudyResult`][finemotion.studies.StudyResult], rows in (condition, controller) order.

    Raises:
        JournalMismatchError: ``out`` holds the rows of another question.
        ExecutorError: the executor lost runs; the rows it finished are journaled.
        ConfigError: a bad executor, worker count or output folder, or a condition that
            makes an invalid scenario or does not fit its arm
            ([`check_runs`][finemotion.studies.check_runs]), before any run.

    Examples:
        >>> import finemotion as fm
        >>> study = fm.studies.load_study("paper_mirror")
        >>> result = fm.studies.run_study(study, executor="serial", progress=False)
        >>> rates = result.success_rates()
        >>> dict(zip(rates.controller, rates.successes.tolist()))
        {'fine_motion': 1, 'slotine_li': 0, 'computed_torque': 0}
    """
    from finemotion import __version__
    from finemotion._compiled import note_python_path

    check_executor(executor, max_workers)
    note_python_path()  # here, once: the workers that run the conditions stay quiet
    started = time.perf_counter()
    runs = check_runs(study)
    journal = None
    if out is not None:
        journal = Journal(
            output_folder(out), study.fingerprint(__version__), study.name, restart=restart
        )
    done: dict[tuple[int, str], dict[str, Any]] = {}
    results: dict[tuple[int, str], SimulationResult] = {}
    if journal is not None:
        wanted = {(r.condition, r.controller) for r in runs}
        done = {k: row for k, row in journal.rows.items() if k in wanted}
    pending = [r for r in runs if (r.condition, r.controller) not in done]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(runs), initial=len(runs) - len(pending), unit="run", desc=study.name)
    lost: list[tuple[int, BaseException]] = []
    try:
        if pending:
            tasks = len({r.condition for r in pending})  # one future per condition
            with open_executor(executor, max_workers, tasks=tasks) as pool:
                batches: dict[int, list[Run]] = {}
                for r in pending:
                    batches.setdefault(r.condition, []).append(r)
                keep = keep_results if callable(keep_results) else (lambda _: bool(keep_results))
                futures = {
                    pool.submit(execute_batch, batch, [keep(r) for r in batch]): batch
                    for batch in batches.values()
                }
                for future in cf.as_completed(futures):
                    batch = futures[future]
                    error = future.exception()
                    if error is not None:
                        lost.append((len(batch), error))
                    else:
                        for row, result in future.result():
                            key = (row["condition"], row["controller"])
                            done[key] = row
                            if journal is not None:
                                journal.append(row)
                            if result is not None:
                                results[key] = result
                    if bar is not None:
                        bar.update(len(batch))
    finally:
        if bar is not None:
            bar.close()
        if journal is not None:
            journal.close()
    if lost:
        count = sum(n for n, _ in lost)
        error = lost[0][1]
        hint = ""
        if isinstance(error, BrokenProcessPool):
            hint = (
                " (a worker process died; in a script, put the call under "
                '`if __name__ == "__main__":` so that the pool\'s workers do not run it again)'
            )
        kept = f"; the {len(done)} finished rows are in {journal.path}" if journal else ""
        raise ExecutorError(
            f"the executor lost {count} of {len(runs)} runs: {type(error).__name__}: "
            f"{error}{hint}{kept}; run again to retry them",
            lost=count,
        ) from error
    ordered = [done[(r.condition, r.controller)] for r in runs]
    return StudyResult(
        study=study, rows=ordered, results=results, elapsed_s=time.perf_counter() - started
    )
