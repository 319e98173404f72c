"""Figures of campaigns (matplotlib), from a study's rows: success rates, where the failures
live, the tolerated levels of each task's sweep, the band errors.

Each takes a [`StudyResult`][finemotion.studies.StudyResult] and draws with the colours and
conventions of [`finemotion.plot`][finemotion.plot]; ``finemotion campaign`` writes them into
its report ([`write_campaign_outputs`][finemotion.studies.write_campaign_outputs]).
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.plot import _axes, _legend, controller_colours
from finemotion.studies.runner import StudyResult, wilson_interval
from finemotion.studies.study import swept_keys

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "plot_band_error_histogram",
    "plot_outcomes",
    "plot_success_rates",
    "plot_task_sweeps",
]

_UNITS: dict[str, tuple[str, float]] = {
    "duration": ("s", 1.0),
    "dt": ("ms", 1e3),
    "control_period": ("ms", 1e3),
    "settle_time": ("s", 1.0),
    "band": ("mm", 1e3),
    "robot.q_guess": ("rad", 1.0),
    "robot.reference_posture": ("rad", 1.0),
    "robot.tool_offset": ("m", 1.0),
    "model.mass_scale": ("-", 1.0),
    "model.inertia_scale": ("-", 1.0),
    "surface.clearance": ("mm", 1e3),
    "surface.point": ("m", 1.0),
    "surface.normal": ("-", 1.0),
    "surface.center": ("m", 1.0),
    "surface.radius": ("m", 1.0),
    "surface.axis": ("-", 1.0),
    "surface.height": ("m", 1.0),
    "surface.amplitude": ("mm", 1e3),
    "surface.wavelength_x": ("m", 1.0),
    "surface.wavelength_y": ("m", 1.0),
    "path.speed": ("m/s", 1.0),
    "path.ramp_time": ("s", 1.0),
    "path.start": ("m", 1.0),
    "path.origin": ("m", 1.0),
    "path.direction": ("-", 1.0),
    "path.along": ("-", 1.0),
    "path.across": ("-", 1.0),
    "path.length": ("m", 1.0),
    "path.width": ("m", 1.0),
    "path.start_angle": ("rad", 1.0),
    "path.start_height": ("m", 1.0),
    "path.pitch": ("m", 1.0),
    "gains.Kd": ("N m s/rad", 1.0),
    "gains.alpha": ("1/s", 1.0),
    "gains.Lambda": ("1/s", 1.0),
    "gains.Gamma": ("-", 1.0),
    "gains.lambda_d": ("N", 1.0),
    "gains.Kp": ("1/s^2", 1.0),
    "gains.Kv": ("1/s", 1.0),
    "stabilizer.period": ("ms", 1e3),
    "stabilizer.delay_periods": ("periods", 1.0),
    "stabilizer.compensation": ("-", 1.0),
    "truth.mass_scale": ("-", 1.0),
    "truth.inertia_scale": ("-", 1.0),
    "truth.link_scales": ("-", 1.0),
    "truth.payload_mass": ("kg", 1.0),
    "truth.payload_com": ("m", 1.0),
    "truth.push": ("N", 1.0),
    "truth.push_start": ("s", 1.0),
    "truth.push_end": ("s", 1.0),
    "push.magnitude": ("N", 1.0),
    "push.direction": ("-", 1.0),
    "push.duration": ("s", 1.0),
    "hardware.counts_per_revolution": ("counts/rev", 1.0),
    "hardware.position_noise": ("rad", 1.0),
    "hardware.velocity_cutoff": ("Hz", 1.0),
    "hardware.delay_periods": ("periods", 1.0),
    "hardware.torque_noise": ("N m", 1.0),
    "hardware.torque_limits": ("N m", 1.0),
    "hardware.torque_rate_limit": ("N m/s", 1.0),
    "hardware.actuator_lag": ("ms", 1e3),
    "hardware.coulomb_friction": ("N m", 1.0),
    "hardware.viscous_friction": ("N m s/rad", 1.0),
    "hardware.stribeck_friction": ("N m", 1.0),
    "hardware.stribeck_velocity": ("rad/s", 1.0),
    "hardware.friction_scale": ("-", 1.0),
    "hardware.torque_limit_scale": ("-", 1.0),
    "hardware.torque_rate_scale": ("-", 1.0),
    "start.offset": ("rad", 1.0),
    "start.along": ("m", 1.0),
    "start.off": ("m", 1.0),
}
"""Per scenario key: the unit its axis is drawn in (``-``: a ratio or a direction) and the
factor from the file's SI value to it."""

_BINS = 6
"""A parameter drawn from a range is cut into this many equal-width bins."""

_LEVELS = 6
"""A parameter with at most this many values is drawn at each of them."""


def _unit(key: str) -> tuple[str, float]:
    """The unit of a table column (``truth.payload_com[2]``: its key's) and its factor."""
    return _UNITS.get(re.sub(r"\[\d+\]$", "", key), ("as in the scenario file", 1.0))


def _axis_label(key: str, *, short: bool = False) -> str:
    """``"truth.payload_mass [kg]"``; ``short``: the key's last part only."""
    name = key.split(".")[-1] if short else key
    return f"{name} [{_unit(key)[0]}]"


def _tick(value: float) -> str:
    """A level as a tick: 2^k for large powers of two, 1/k for small ones, else ``%g``."""
    if value >= 1024 and float(value).is_integer() and int(value) & (int(value) - 1) == 0:
        return f"$2^{{{int(value).bit_length() - 1}}}$"
    if 0 < value < 1 and float(1 / value).is_integer():
        return f"1/{int(1 / value)}"
    return f"{value:g}"


def _rates(success: Any, groups: list[Any]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Success rate [%] of each group of rows (boolean masks), and its 95 % Wilson interval."""
    counts = [(int(success[g].sum()), int(g.sum())) for g in groups]
    rate = np.array([100.0 * w / n if n else np.nan for w, n in counts])
    low, high = (100.0 * np.array([wilson_interval(w, n) for w, n in counts], dtype=float)).T
    return rate, low, high


def _draw_rates(
    ax: Axes,
    x: FloatArray,
    spacing: float,
    series: list[tuple[str, str, tuple[FloatArray, FloatArray, FloatArray]]],
) -> None:
    """One line per controller at positions ``x``, side by side within ``spacing``, with its
    95 % interval as a faint vertical bar."""
    for k, (name, colour, (rate, low, high)) in enumerate(series):
        shift = (k - (len(series) - 1) / 2) * 0.5 * spacing / max(len(series), 1)
        ax.vlines(x + shift, low, high, color=colour, linewidth=0.8, alpha=0.4)
        ax.plot(
            x + shift, rate, color=colour, marker="o", markersize=3.5, linewidth=1.2, label=name
        )
    ax.set_ylim(-4.0, 104.0)
    ax.set_yticks([0, 25, 50, 75, 100])


def _figure_legend(fig: Figure, ax: Axes, names: list[str]) -> None:
    """The controllers' legend above the panels, in as many columns as fit the width."""
    handles, labels = ax.get_legend_handles_labels()
    width = 0.07 * max(len(n) for n in names) + 0.5  # inches per column at 10 pt
    ncol = max(1, min(len(names), int(fig.get_figwidth() // width)))
    fig.legend(handles, labels, loc="outside upper center", ncol=ncol, frameon=False)


def plot_success_rates(result: StudyResult, *, ax: Axes | None = None) -> Axes:
    """Success rate per controller [%], one bar each, with its 95 % Wilson interval."""
    ax = _axes(ax)
    rates = result.rates()
    names = [r["controller"] for r in rates]
    colours = controller_colours(names)
    rate = 100.0 * np.array([r["rate"] for r in rates], dtype=float)
    # Rounding can put the rate a hair outside its interval when it sits at an end.
    low = 100.0 * np.array([r["wilson_low"] for r in rates], dtype=float)
    high = 100.0 * np.array([r["wilson_high"] for r in rates], dtype=float)
    y = np.arange(len(names))[::-1]
    ax.barh(
        y,
        rate,
        color=[colours[n] for n in names],
        xerr=[np.maximum(rate - low, 0.0), np.maximum(high - rate, 0.0)],
        capsize=3,
    )
    for k in range(len(names)):
        inside = high[k] > 85.0  # no room right of the bar: the number goes inside it
        ax.text(
            rate[k] - 1.5 if inside else high[k] + 1.5,
            y[k],
            f"{rate[k]:.1f} %",
            va="center",
            ha="right" if inside else "left",
            color="white" if inside else "black",
        )
    ax.set_yticks(y, names)
    ax.set_xlim(0.0, 100.0)
    ax.set_xlabel("success rate [%]")
    ax.set_title(f"{result.study.name}: {result.study.samples} conditions")
    return ax


def _outcome_panels(table: Any, parameters: list[str]) -> list[tuple[str, list[str]]]:
    """The panels of ``plot_outcomes``: (axis key, columns). The entries of one vector
    key drawn as a choice of a few vectors (each entry fixing the others) share a panel."""
    panels: list[tuple[str, list[str]]] = []
    for column in parameters:
        base = re.sub(r"\[\d+\]$", "", column)
        joined = False
        for key, columns in panels:
            if key == base and table[column].nunique() <= _LEVELS:
                pairs = table[[columns[0], column]].drop_duplicates()
                if len(pairs) == table[column].nunique() == table[columns[0]].nunique():
                    columns.append(column)
                    joined = True
                    break
        if not joined:
            panels.append((base if table[column].nunique() <= _LEVELS else column, [column]))
    return [(key if len(columns) > 1 else columns[0], columns) for key, columns in panels]


def plot_outcomes(result: StudyResult, parameters: list[str]) -> Figure:
    """Success rate [%] against each varied parameter, one panel each: where failures live.

    A parameter drawn from at most six values is shown at each value (the entries of a
    vector drawn as one choice, such as ``robot.q_guess``, share one panel); one drawn from
    a range is cut into six equal-width bins, shown at their centres. One line per
    controller, side by side at each position, with its 95 % Wilson interval as a faint
    vertical bar. The legend is above the panels.
    """
    import matplotlib.pyplot as plt

    table = result.table
    names = list(result.study.controllers)
    colours = controller_colours(names)
    panels = _outcome_panels(table, parameters)
    columns = min(3, len(panels))
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(7.5, 1.0 + 2.2 * rows),
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    success = table["success"].to_numpy(dtype=bool)
    for ax, (key, chosen) in zip(axes.flat, panels, strict=False):
        unit, scale = _unit(key)
        values = table[chosen].astype(float).to_numpy()
        if len(chosen) > 1 or table[chosen[0]].nunique() <= _LEVELS:
            levels = np.unique(values, axis=0)
            at = [np.all(values == level, axis=1) for level in levels]
            x, spacing = np.arange(len(levels), dtype=float), 1.0
            if len(chosen) > 1:
                ticks = [
                    "(" + ",\n".join(f"{scale * v:g}" for v in level) + ")" for level in levels
                ]
            else:
                ticks = [_tick(scale * level[0]) for level in levels]
            ax.set_xticks(x, ticks)
            ax.set_xlim(-0.6, len(levels) - 0.4)
        else:
            edges = np.linspace(values.min(), values.max(), _BINS + 1)
            bins = np.clip(np.searchsorted(edges, values[:, 0], side="right") - 1, 0, _BINS - 1)
            at = [bins == b for b in range(_BINS)]
            x = scale * 0.5 * (edges[1:] + edges[:-1])
            spacing = float(scale * (edges[1] - edges[0]))
        series = [
            (
                name,
                colours[name],
                _rates(success, [(table["controller"] == name).to_numpy() & g for g in at]),
            )
            for name in names
        ]
        _draw_rates(ax, np.asarray(x, dtype=float), spacing, series)
        ax.set_xlabel(f"{key} [{unit}]")
        if ax.get_subplotspec().is_first_col():
            ax.set_ylabel("success rate [%]")
        else:
            ax.tick_params(labelleft=False)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    _figure_legend(fig, axes.flat[0], names)
    return fig


def _distinct_words(names: list[str]) -> list[str]:
    """The names without the ``_``-separated words they all share (``paper_delay_alone``,
    ``panda_delay`` -> ``paper alone``, ``panda``); a name left empty is kept whole."""
    words = [name.split("_") for name in names]
    shared = set.intersection(*(set(w) for w in words)) if len(names) > 1 else set()
    return [
        " ".join(w for w in split if w not in shared) or name
        for split, name in zip(words, names, strict=True)
    ]


def plot_task_sweeps(result: StudyResult) -> Figure:
    """Success rate [%] against each level a task sweeps (a campaign with ``[tasks]``): one
    row of panels per swept key, one panel per task that sweeps it (titled by the words of
    its name that the row's other tasks do not share), one line per controller with its
    95 % Wilson interval as a faint bar.

    The levels are evenly spaced on the x axis and labelled with their values (large
    powers of two as ``2^k``, small ones as ``1/k``). The legend is above the panels.
    """
    import matplotlib.pyplot as plt

    study = result.study
    rows: dict[str, list[Any]] = {}
    for task in study.tasks:
        for key in swept_keys(task):
            rows.setdefault(key, []).append(task)
    if not rows:
        raise ValueError(f"campaign {study.name!r} has no task that sweeps a choice of numbers")
    table = result.table
    names = list(study.controllers)
    colours = controller_colours(names)
    columns = max(len(tasks) for tasks in rows.values())
    fig, axes = plt.subplots(
        len(rows),
        columns,
        figsize=(7.5, 1.2 + 2.1 * len(rows)),
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    for row, (key, tasks) in zip(axes, rows.items(), strict=True):
        titles = _distinct_words([task.name for task in tasks])
        for ax, task, title in zip(row, tasks, titles, strict=False):
            mine = table[table["task"] == task.name]
            levels = sorted(mine[key].dropna().unique().tolist())
            success = mine["success"].to_numpy(dtype=bool)
            series = [
                (
                    name,
                    colours[name],
                    _rates(
                        success,
                        [
                            (mine["controller"] == name).to_numpy() & (mine[key] == v).to_numpy()
                            for v in levels
                        ],
                    ),
                )
                for name in names
            ]
            x = np.arange(len(levels), dtype=float)
            _draw_rates(ax, x, 1.0, series)
            ax.set_xticks(x, [_tick(_unit(key)[1] * v) for v in levels])
            ax.set_xlim(-0.6, len(levels) - 0.4)
            ax.set_title(title, fontsize=10)
            label = _axis_label(key, short=True)
            ax.set_xlabel(label if len(label) <= 22 else label.replace(" [", "\n["))
            if ax.get_subplotspec().is_first_col():
                ax.set_ylabel("success rate [%]")
            else:
                ax.tick_params(labelleft=False)
        for ax in row[len(tasks) :]:
            ax.set_visible(False)
    _figure_legend(fig, axes.flat[0], names)
    return fig


def plot_band_error_histogram(result: StudyResult, *, ax: Axes | None = None) -> Axes:
    """Histograms of the band error after settling [mm] (log-spaced bins), one per
    controller, with the verdict's band dashed."""
    ax = _axes(ax)
    table = result.table
    names = list(result.study.controllers)
    colours = controller_colours(names)
    values = 1e3 * table["band_error_m"].astype(float).to_numpy()
    finite = values[np.isfinite(values) & (values > 0)]
    low = max(finite.min(), 1e-6) if finite.size else 1e-6
    high = max(finite.max(), 10 * low) if finite.size else 1.0
    bins = np.geomspace(low, high, 40).tolist()
    for name in names:
        band = 1e3 * table.loc[table["controller"] == name, "band_error_m"].astype(float)
        band = band[np.isfinite(band) & (band > 0)]
        ax.hist(band, bins=bins, histtype="step", color=colours[name], label=name)
    ax.axvline(
        1e3 * result.study.band, color="k", linestyle="--", linewidth=0.8, label="band half-width"
    )
    ax.set_xscale("log")
    ax.set_xlabel("band error after settling [mm]")
    ax.set_ylabel("runs per bin [-]")
    _legend(ax)
    return ax
