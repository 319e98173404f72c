"""The outputs of ``finemotion run`` and ``finemotion campaign``, from a study's rows.

Every number comes from the rows, and every verdict is the row's (the one verdict of
[`SimulationResult.outcome`][finemotion.SimulationResult.outcome]). Files are
written as they exist: ``summary.json`` and ``report.md`` first, then the figures and the
animation, each skipped with one line when what it needs is missing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from finemotion.errors import ConfigError, FinemotionError
from finemotion.results import TRACKING_FRACTION
from finemotion.studies.figures import (
    plot_band_error_histogram,
    plot_outcomes,
    plot_success_rates,
    plot_task_sweeps,
)
from finemotion.studies.outputs import skip, write_figure, write_json, write_text
from finemotion.studies.runner import ROW_COLUMNS, StudyResult, wilson_interval
from finemotion.studies.study import Study, swept_keys

__all__ = [
    "CAMPAIGN_FORMATS",
    "fmt",
    "outcome_cell",
    "rates_lines",
    "read_campaign_result",
    "write_campaign_outputs",
    "write_campaign_report",
    "write_run_outputs",
]

CAMPAIGN_FORMATS = ("parquet", "csv")


def fmt(value: Any, scale: float = 1.0, digits: int = 3) -> str:
    """A number for a report: ``"-"`` for what was not measured."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value * scale:.{digits}f}"


def outcome_cell(row: Mapping[str, Any]) -> str:
    """``"success"`` or ``"fail: <reason>"``: the row's verdict in words."""
    return "success" if row["success"] else f"fail: {row['reason']}"


def _contact_cell(row: Mapping[str, Any]) -> str:
    if row["contact"] is None:
        return "not measured"
    return "none" if not row["contact"] else fmt(row["first_contact_s"])


def rates_lines(result: StudyResult, rows: Sequence[Mapping[str, Any]] | None = None) -> list[str]:
    """The success-rate table of a study (Wilson intervals, contacts, failures by cause)."""
    lines = [
        "| controller | runs | successes | rate | 95 % interval | contacts | out of the band "
        "| off the path | not completed | diverged | errors |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rates(rows):
        lines.append(
            f"| {r['controller']} | {r['runs']} | {r['successes']} | {fmt(r['rate'])} | "
            f"[{fmt(r['wilson_low'])}, {fmt(r['wilson_high'])}] | {r['contacts']} | "
            f"{r['out_of_band']} | {r['off_path']} | {r['not_completed']} | {r['diverged']} | "
            f"{r['errors']} |"
        )
    return lines


def errors_lines(result: StudyResult) -> list[str]:
    """Per controller, the band and tracking errors after the settle time over its measured
    runs (median and largest, in mm) and the tracking bounds they were judged against."""
    settle = f"{result.study.settle_time:g} s"
    lines = [
        f"| controller | band error after {settle}: median, max [mm] | tracking error after "
        f"{settle}: median, max [mm] | tracking bound [mm] |",
        "|---|---|---|---|",
    ]
    for name in result.study.controllers:
        mine = [r for r in result.rows if r["controller"] == name]
        cells = []
        for key in ("band_error_m", "tracking_error_m"):
            values = [float(r[key]) for r in mine if r.get(key) is not None]
            cells.append(
                f"{fmt(float(np.median(values)), 1e3)}, {fmt(max(values), 1e3)}" if values else "-"
            )
        bounds = [float(r["tracking_bound_m"]) for r in mine if r.get("tracking_bound_m")]
        if not bounds:
            cells.append("-")
        elif max(bounds) - min(bounds) <= 1e-9 * max(bounds):
            cells.append(fmt(bounds[0], 1e3))
        else:
            cells.append(f"{fmt(min(bounds), 1e3)} to {fmt(max(bounds), 1e3)}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def _verdict_words(result: StudyResult) -> str:
    s = result.study
    if s.tracking_bound is None:
        tracking = (
            f"within {TRACKING_FRACTION:.0%} of the desired path's length "
            "of where the path wants it"
        )
    else:
        tracking = f"within {1e3 * s.tracking_bound:g} mm of where the path wants it"
    return (
        f"Success: the run completed, never touched the object, |phi| <= "
        f"{1e3 * s.band:g} mm and the tool {tracking}, from {s.settle_time:g} s on; a metric "
        "that was not measured (shown as -) fails."
    )


# ---------------------------------------------------------------------- finemotion run


def write_run_outputs(
    result: StudyResult, folder: Path, *, figures: bool = True, animation: bool = True
) -> list[Path]:
    """``summary.json``, ``report.md``, ``clearance.png`` and ``animation.html`` of a run.

    Returns:
        The paths written.
    """
    study = result.study
    written = [
        write_json(
            folder / "summary.json",
            {
                "study": study.name,
                "description": study.description,
                "scenario": study.scenario.values,
                "controllers": study.controllers,
                "variants": study.variants,
                "settle_time_s": study.settle_time,
                "band_m": study.band,
                "runs": result.rows,
                "rates": result.rates(),
            },
        )
    ]
    report = folder / "report.md"
    names: list[str] = []
    written.append(write_text(report, _run_report(result, names)))
    if figures and result.results:
        names.append(write_figure(folder, "clearance.png", lambda plt: _clearance(plt, result)))
        written.append(folder / "clearance.png")
        write_text(report, _run_report(result, names))
    if animation and result.results:
        from finemotion import viz
        from finemotion.studies.build import build_setup

        run = next(r for r in study.runs() if r.condition == 0)
        setup = build_setup(run.scenario)  # the first condition's surface
        first = {
            name: r for (condition, name), r in sorted(result.results.items()) if condition == 0
        }
        try:
            viz.animate(
                first, path=folder / "animation.html", robot=setup.nominal, surface=setup.surface
            )
            written.append(folder / "animation.html")
        except (FinemotionError, ValueError, OSError) as e:
            # The runs and their reports are written: a scene that cannot be drawn (a URDF
            # gone since the run) is said, not fatal. Missing meshes only warn: the arm is
            # drawn with its collision geometry or with primitives.
            skip("animation.html", f"{type(e).__name__}: {e}")
    return written


def _clearance(plt: Any, result: StudyResult) -> Any:
    from finemotion import plot

    study = result.study
    delta = study.scenario.clearance
    runs = {
        name
        if condition == 0 and study.samples == 1
        else f"{study.condition_name(condition)}/{name}": r
        for (condition, name), r in sorted(result.results.items())
    }
    fig, ax = plt.subplots(figsize=(7.5, 3.6), layout="constrained")
    plot.plot_clearance(runs, ax=ax)
    ax.set_ylim(-3 * 1e3 * delta - 1, 6 * 1e3 * delta + 1)
    ax.set_title(study.name)
    return fig


def _run_report(result: StudyResult, figures: Iterable[str]) -> str:
    study = result.study
    lines = [
        f"# {study.name}",
        "",
        study.description,
        "",
        f"Plant: {study.scenario.values['']['plant']}. {_verdict_words(result)}",
        "",
        "| condition | controller | outcome | first contact [s] | band error after "
        f"{study.settle_time:g} s [mm] | tracking error after {study.settle_time:g} s [mm] "
        "| tracking bound [mm] | max abs(phi) [mm] | max contact force [N] | status |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        lines.append(
            f"| {r['variant'] if r['variant'] is not None else r['condition']} | "
            f"{r['controller']} | {outcome_cell(r)} | {_contact_cell(r)} | "
            f"{fmt(r['band_error_m'], 1e3)} | {fmt(r['tracking_error_m'], 1e3)} | "
            f"{fmt(r['tracking_bound_m'], 1e3)} | {fmt(r['max_abs_phi_m'], 1e3)} | "
            f"{fmt(r['max_contact_force_N'], digits=1)} | {r['status']} |"
        )
    lines += _hardware_lines(result)
    lines += ["", "## Success rates", "", *rates_lines(result), ""]
    lines += ["## Errors after the settle time", "", *errors_lines(result), ""]
    lines += gains_lines(result)
    captions = {
        "clearance.png": "Clearance of the tool to the object [mm] against time [s], every "
        "run: the black line is the object's surface, the grey band the growth surface ± "
        f"{1e3 * study.scenario.clearance:g} mm; below zero the tool is in the object.",
    }
    for name in figures:
        lines += [f"![{name}]({name})", "", f"*{captions[name]}*", ""]
    return "\n".join(lines)


def _hardware_lines(result: StudyResult) -> list[str]:
    """The runs through a hardware model: how often the actuators changed the command."""
    rows = [r for r in result.rows if r.get("saturation_events") is not None]
    if not rows:
        return []
    lines = [
        "",
        "Through the hardware model ([hardware]), the control instants at which the actuators "
        "changed the command:",
        "",
        "| condition | controller | saturation | rate limit |",
        "|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['variant'] if r['variant'] is not None else r['condition']} | "
            f"{r['controller']} | {r['saturation_events']} | {r['rate_limit_events']} |"
        )
    return lines


def gains_lines(result: StudyResult) -> list[str]:
    """The gains each controller ran with in the first condition, and which were designed
    from the model ([`design_gains`][finemotion.design_gains]); nothing when no result was kept."""
    first = {name: r for (condition, name), r in sorted(result.results.items()) if condition == 0}
    if not first:
        return []
    lines = [
        "## Gains",
        "",
        "Gains a scenario leaves out are designed from the controllers' model, the path and "
        "the control period (`finemotion.design_gains`).",
        "",
        "| controller | gains | designed |",
        "|---|---|---|",
    ]
    front_ends = []
    for name, r in first.items():
        described = r.config.get("controller", {})
        lines.append(
            f"| {name} | {_gains_cell(described)} | "
            f"{', '.join(described.get('designed', [])) or 'none'} |"
        )
        chosen = described.get("front_end")
        if isinstance(chosen, Mapping):
            front_ends.append((name, chosen))
    if front_ends:
        lines += [
            "",
            "A controller with an arm's spec runs behind a front end; what it chose, and why:",
            "",
            "| controller | remedy | chosen | why |",
            "|---|---|---|---|",
        ]
        for name, chosen in front_ends:
            for remedy, entry in chosen.items():
                value = entry.get("value")
                shown = f"{value:.3g}" if isinstance(value, float) else str(value)
                lines.append(f"| {name} | {remedy} | {shown} | {entry.get('why')} |")
    return [*lines, ""]


def _gains_cell(described: Mapping[str, Any]) -> str:
    def span(key: str, unit: str = "") -> str | None:
        value = described.get(key)
        if value is None:
            return None
        a = np.atleast_1d(np.asarray(value, dtype=float))
        shown = f"{a.min():.3g}" if a.min() == a.max() else f"{a.min():.3g} to {a.max():.3g}"
        return f"{key} {shown}{unit}"

    parts = [
        span("Kd", " N m s/rad"),
        span("alpha", " 1/s"),
        span("Lambda", " 1/s"),
        span("Gamma"),
        span("lambda_d", " N"),
        span("Kp", " 1/s^2"),
        span("Kv", " 1/s"),
    ]
    stabilizer = described.get("stabilizer")
    if isinstance(stabilizer, Mapping):
        parts.append(f"stabilizer {stabilizer.get('name')}")
    if described.get("physically_consistent"):
        parts.append("physically consistent")
    if "multiplier" in described:
        parts.append(f"multiplier {described['multiplier']}")
    return ", ".join(p for p in parts if p)


# ---------------------------------------------------------------------- finemotion campaign


def write_campaign_outputs(
    result: StudyResult, folder: Path, *, format: str = "parquet", figures: bool = True
) -> list[Path]:
    """The table (``results.parquet`` or ``results.csv``), ``report.md`` and figures.

    Returns:
        The paths written.
    """
    table = result.table
    path = folder / f"results.{format}"
    if format == "parquet":
        table.to_parquet(path, index=False)
    else:
        table.to_csv(path, index=False)
    return [path, *write_campaign_report(result, folder, table=path.name, figures=figures)]


def write_campaign_report(
    result: StudyResult, folder: Path, *, table: str = "results.parquet", figures: bool = True
) -> list[Path]:
    """A campaign's ``report.md`` and its figures, from its rows alone.

    What [`write_campaign_outputs`][finemotion.studies.write_campaign_outputs] writes after
    the table. Given the rows a campaign stored
    ([`read_campaign_result`][finemotion.studies.report.read_campaign_result]), it rewrites
    that campaign's report and figures without running anything again.

    Args:
        result: the campaign's rows.
        folder: where to write.
        table: the name of the table file the report points to.
        figures: also write the figures (``success_rates.png``, ``band_error.png``, and
            ``sweeps.png`` for a campaign of tasks or ``outcomes.png`` for one that varies
            numbers); the report shows each with its caption.

    Returns:
        The paths written.
    """
    report = folder / "report.md"
    names: list[str] = []
    written = [write_text(report, _campaign_report(result, table, names))]
    if figures:
        for name, draw in _campaign_figures(result):
            names.append(write_figure(folder, name, draw))
        written += [folder / n for n in names]
        write_text(report, _campaign_report(result, table, names))
    return written


def read_campaign_result(folder: Path, study: Study) -> StudyResult:
    """The rows a campaign of ``study`` stored in ``folder`` (``results.parquet``, else
    ``results.csv``), as its [`StudyResult`][finemotion.studies.StudyResult]; what was not
    measured is ``None``, as in fresh rows.

    Raises:
        ConfigError: no table in ``folder``, or one whose runs are not ``study``'s.
    """
    import pandas as pd

    for name, read in (("results.parquet", pd.read_parquet), ("results.csv", pd.read_csv)):
        if (folder / name).is_file():
            frame = read(folder / name)
            break
    else:
        raise ConfigError(
            f"{str(folder)!r} holds no results.parquet or results.csv to report from",
            name="folder",
            value=str(folder),
        )
    found = list(zip(frame["condition"].astype(int), frame["controller"].astype(str), strict=True))
    wanted = [(r.condition, r.controller) for r in study.runs()]
    if found != wanted:
        raise ConfigError(
            f"the table in {str(folder)!r} has {len(found)} runs that are not the "
            f"{len(wanted)} runs of campaign {study.name!r} (its conditions x controllers, "
            "in order): report it with the campaign that wrote it",
            name="study",
            value=study.name,
        )
    rows = [
        {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
        for r in frame.to_dict("records")
    ]
    return StudyResult(study=study, rows=rows)


def _campaign_figures(result: StudyResult) -> list[tuple[str, Any]]:
    """Each figure of a campaign's report: its file name and how it is drawn."""
    names = list(result.study.controllers)

    def success_rates(plt: Any) -> Any:
        fig, ax = plt.subplots(figsize=(7.5, 1.2 + 0.4 * len(names)), layout="constrained")
        plot_success_rates(result, ax=ax)
        return fig

    def band_error(plt: Any) -> Any:
        fig, ax = plt.subplots(figsize=(7.5, 3.6), layout="constrained")
        plot_band_error_histogram(result, ax=ax)
        return fig

    out: list[tuple[str, Any]] = [
        ("success_rates.png", success_rates),
        ("band_error.png", band_error),
    ]
    if result.study.tasks:
        out.append(("sweeps.png", lambda _: plot_task_sweeps(result)))
    parameters = [] if result.study.tasks else _numeric_parameters(result)
    if parameters:
        out.append(("outcomes.png", lambda _: plot_outcomes(result, parameters)))
    return out


def _campaign_captions(result: StudyResult) -> dict[str, str]:
    """The caption under each figure of a campaign's report."""
    c = result.study
    return {
        "success_rates.png": f"Success rate of each controller over the {c.samples} conditions "
        "[%]; the error bars are 95 % Wilson intervals.",
        "band_error.png": f"Band error after {c.settle_time:g} s of every run [mm], one "
        f"histogram per controller (log-spaced bins); the dashed line is the band's "
        f"half-width, {1e3 * c.band:g} mm. A run that touched the object fails whatever its "
        "band error.",
        "outcomes.png": "Success rate [%] against each varied parameter: one drawn from a "
        "range in six equal-width bins (at their centres), one drawn from a few values at "
        "each value. The controllers' points sit side by side at each position, with their "
        "95 % Wilson intervals as faint bars.",
        "sweeps.png": "Success rate [%] at each level of each task's sweep: one row per swept "
        "key, one panel per task that sweeps it (titled by the words of the task's name that "
        "set it apart in its row), the levels evenly spaced. The controllers' points sit side "
        "by side at each level, with their 95 % Wilson intervals as faint bars.",
    }


def _numeric_parameters(result: StudyResult) -> list[str]:
    table = result.table
    columns = [c for c in table.columns if c not in ROW_COLUMNS]
    return [c for c in columns if table[c].dtype.kind in "fi" and table[c].nunique() > 1]


def _campaign_report(result: StudyResult, table_name: str, figures: Sequence[str]) -> str:
    c = result.study
    lines = [
        f"# Campaign {c.name}",
        "",
        c.description,
        "",
        f"{c.samples} conditions x {len(c.controllers)} controllers = {len(result.rows)} runs, "
        f"seed {c.seed}; base scenario `{Path(str(c.scenario.source or '')).name}`. "
        f"{_verdict_words(result)} Intervals are 95 % Wilson score intervals.",
        "",
        "## What varies",
        "",
    ]
    if c.tasks:
        lines += _task_lines(result)
    else:
        lines += [f"- `{d.key}`: {d.spec()}" for d in c.vary]
        lines += ["", "## Success rates", "", *rates_lines(result)]
        lines += _breakdowns(result)
    lines += ["", "## Errors after the settle time", "", *errors_lines(result)]
    lines += ["", f"The table, one row per condition x controller: `{table_name}`.", ""]
    captions = _campaign_captions(result)
    for name in figures:
        lines += [f"![{name}]({name})", "", f"*{captions[name]}*", ""]
    return "\n".join(lines)


TOLERATED = 0.8
"""The success rate at which a level counts as tolerated in a task campaign's report."""


def tolerated_levels(table: Any, controller: str, key: str) -> list[float]:
    """The levels of ``key`` at which ``controller`` succeeds in at least
    [`TOLERATED`][finemotion.studies.report.TOLERATED]
    of the rows of ``table`` (one task's), in increasing order."""
    mine = table[table["controller"] == controller]
    return [
        v
        for v in sorted(mine[key].dropna().unique().tolist())
        if mine.loc[mine[key] == v, "success"].mean() >= TOLERATED
    ]


def level(value: float) -> str:
    """A swept level for a report: whole numbers in full (``1048576``), others as ``%g``."""
    return f"{int(value)}" if float(value).is_integer() else f"{value:g}"


def _levels_cell(levels: list[float]) -> str:
    return ", ".join(level(v) for v in levels) if levels else "none"


def _tolerance_lines(result: StudyResult) -> list[str]:
    """Per task and controller, the levels of its sweep it tolerates."""
    table = result.table
    names = list(result.study.controllers)
    lines = [
        "",
        "## Tolerated levels",
        "",
        f"Per task, the levels of the swept effect at which a controller succeeds in at least "
        f"{100 * TOLERATED:.0f} % of the conditions (`none`: at no level).",
        "",
        "| task | effect | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for task in result.study.tasks:
        mine = table[table["task"] == task.name]
        for key in swept_keys(task):
            cells = [_levels_cell(tolerated_levels(mine, name, key)) for name in names]
            lines.append(f"| {task.name} | `{key}` | " + " | ".join(cells) + " |")
    return lines


def _task_lines(result: StudyResult) -> list[str]:
    """Per task: what it draws, its success rates and the rate at each level it sweeps."""
    table = result.table
    lines: list[str] = _tolerance_lines(result)
    for task in result.study.tasks:
        rows = [r for r in result.rows if r.get("task") == task.name]
        lines += [
            "",
            f"## Task `{task.name}`",
            "",
            f"{task.samples} conditions on `{Path(str(task.scenario.source or '')).name}`, "
            "drawing:",
            "",
            *[f"- `{d.key}`: {d.spec()}" for d in task.vary],
            "",
            *rates_lines(result, rows),
        ]
        mine = table[table["task"] == task.name]
        lines += _torque_lines(result, mine)
        for key in swept_keys(task):
            lines += _breakdown(result, mine, key)
    return lines


def _torque_lines(result: StudyResult, table: Any) -> list[str]:
    """What holding the band costs: the torque of the successful runs, per controller."""
    lines = [
        "",
        "Torque of the successful runs (the torque the arm received), median [N m]:",
        "",
        "| controller | successes | rms torque | torque variation |",
        "|---|---|---|---|",
    ]
    for name in result.study.controllers:
        won = table[(table["controller"] == name) & table["success"].astype(bool)]
        rms = float(won["rms_torque_Nm"].median()) if len(won) else None
        variation = float(won["torque_variation_Nm"].median()) if len(won) else None
        lines.append(f"| {name} | {len(won)} | {fmt(rms, digits=1)} | {fmt(variation, digits=1)} |")
    return lines


def _wilson_cell(chosen: Any) -> str:
    wins, n = int(chosen["success"].sum()), len(chosen)
    low, high = wilson_interval(wins, n)
    return f"{wins}/{n} [{fmt(low, digits=2)}, {fmt(high, digits=2)}]"


def _rate_cell(chosen: Any) -> str:
    return f"{fmt(float(chosen['success'].mean()))} (n = {len(chosen)})"


def _breakdown(result: StudyResult, table: Any, column: str, cell: Any = _wilson_cell) -> list[str]:
    """Success rate per value of one parameter drawn from a few values, one ``cell`` per
    controller and value (successes, runs and the Wilson interval by default)."""
    values = sorted(table[column].dropna().unique().tolist())
    lines = [
        "",
        f"### Success rate by `{column}`",
        "",
        "| controller | " + " | ".join(level(v) for v in values) + " |",
        "|---|" + "---|" * len(values),
    ]
    for name in result.study.controllers:
        mine = table[table["controller"] == name]
        cells = [cell(mine[mine[column] == v]) for v in values]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def _breakdowns(result: StudyResult) -> list[str]:
    """Success rates per value of each parameter drawn from a few values (a choice)."""
    table = result.table
    lines: list[str] = []
    for column in [c for c in table.columns if c not in ROW_COLUMNS]:
        if 1 < table[column].dropna().nunique() <= 6:
            lines += _breakdown(result, table, column, _rate_cell)
    return lines
