"""Plots of simulation results (matplotlib): one result or several to compare.

Every function takes a result or a mapping ``{label: result}``, draws on ``ax`` (a new
figure when ``None``), and returns the axes. One colour per label, the same in every
plot of a call. Import costs nothing until a function is called.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.results import SimulationResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from finemotion.studies import StudyResult

__all__ = [
    "controller_colours",
    "plot_band_error_histogram",
    "plot_clearance",
    "plot_condition",
    "plot_joint_errors",
    "plot_lyapunov",
    "plot_multiplier",
    "plot_outcomes",
    "plot_parameters",
    "plot_success_rates",
    "plot_task_sweeps",
    "plot_torques",
    "plot_tracking_error",
]

Results = SimulationResult | Mapping[str, SimulationResult]

_PALETTE = {
    "computed_torque": "#d62728",
    "slotine_li": "#ff7f0e",
    "fine_motion_baumgarte": "#9467bd",
    "fine_motion_sliding": "#1f77b4",
    "fine_motion_sampled_sliding": "#2ca02c",
}


def controller_colours(labels: list[str]) -> dict[str, str]:
    """A fixed colour per controller (by run name prefix), then matplotlib's cycle."""
    cycle = [
        "#8c564b",
        "#e377c2",
        "#7f7f7f",
        "#bcbd22",
        "#17becf",
        "#393b79",
        "#637939",
        "#843c39",
        "#7b4173",
        "#000000",
    ]
    colours = {}
    spare = iter(cycle * 4)
    for label in labels:
        match = next((c for k, c in _PALETTE.items() if label.startswith(k)), None)
        colours[label] = match if match is not None else next(spare)
    return colours


def _as_mapping(results: Results) -> dict[str, SimulationResult]:
    if isinstance(results, SimulationResult):
        name = str(results.config.get("controller", {}).get("name", "run"))
        return {name: results}
    return dict(results)


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(7, 3.5)).add_subplot()


def _style(kwargs: dict[str, Any], label: str, colour: str) -> dict[str, Any]:
    return {"color": colour, "label": label, "linewidth": 1.2, **kwargs}


def plot_clearance(
    results: Results, *, ax: Axes | None = None, band: bool = True, **kwargs: Any
) -> Axes:
    """Clearance to the real surface vs time [mm], with the object (0) and the band.

    The band is ``[0, 2 delta]``: within ``delta`` of the growth surface. Contact shows
    as the curve going below zero.
    """
    runs = _as_mapping(results)
    ax = _axes(ax)
    colours = controller_colours(list(runs))
    delta = np.nan
    for label, r in runs.items():
        if r.clearance.shape[1]:
            ax.plot(r.t, 1e3 * r.clearance.min(axis=1), **_style(kwargs, label, colours[label]))
            delta = r.delta
    ax.axhline(0.0, color="black", linewidth=1.5, label="object surface")
    if band and np.isfinite(delta):
        ax.axhspan(
            0.0,
            2e3 * delta,
            color="0.85",
            zorder=0,
            label=f"band (growth surface ± {1e3 * delta:g} mm)",
        )
        ax.axhline(1e3 * delta, color="0.5", linestyle="--", linewidth=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("clearance [mm]")
    ax.legend(fontsize="small")
    return ax


def plot_tracking_error(
    results: Results, *, axis: int = 2, ax: Axes | None = None, **kwargs: Any
) -> Axes:
    """Cartesian tracking error of the tool point along one axis (Z by default) [mm]."""
    runs = _as_mapping(results)
    ax = _axes(ax)
    colours = controller_colours(list(runs))
    for label, r in runs.items():
        ax.plot(r.t, 1e3 * r.cartesian_error[:, axis], **_style(kwargs, label, colours[label]))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"tracking error along {'XYZ'[axis]} [mm]")
    ax.legend(fontsize="small")
    return ax


def _plot_per_joint(
    results: Results, values: str, ylabel: str, ax: Axes | None, kwargs: dict[str, Any]
) -> Axes:
    runs = _as_mapping(results)
    ax = _axes(ax)
    colours = controller_colours(list(runs))
    styles = ["-", "--", ":", "-."]
    for label, r in runs.items():
        series = getattr(r, values)
        for j in range(series.shape[1]):
            ax.plot(
                r.t,
                series[:, j],
                linestyle=styles[j % len(styles)],
                **_style(kwargs, f"{label} joint {j + 1}", colours[label]),
            )
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize="x-small", ncol=2)
    return ax


def plot_torques(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """Joint torques vs time [N m]; joints drawn solid, dashed, dotted, ..."""
    return _plot_per_joint(results, "tau", "torque [N m]", ax, kwargs)


def plot_joint_errors(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """Joint tracking errors ``q - q_d`` vs time [rad]."""
    return _plot_per_joint(results, "joint_error", "joint error [rad]", ax, kwargs)


def plot_multiplier(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """The controller's multiplier ``lambda_hat`` vs time [N] (fine-motion runs)."""
    return _plot_per_joint(results, "lambda_hat", "lambda_hat [N]", ax, kwargs)


def _plot_log(
    results: Results, values: str, ylabel: str, ax: Axes | None, kwargs: dict[str, Any]
) -> Axes:
    runs = _as_mapping(results)
    ax = _axes(ax)
    colours = controller_colours(list(runs))
    for label, r in runs.items():
        series = getattr(r, values)
        if np.isfinite(series).any():
            ax.semilogy(r.t, series, **_style(kwargs, label, colours[label]))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize="small")
    return ax


def plot_condition(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """``|J_phi| |J2^-1|`` vs time (fine-motion runs), log scale."""
    return _plot_log(results, "condition_number", "cond(J2) = |J_phi| |J2^-1|", ax, kwargs)


def plot_parameters(
    result: SimulationResult,
    true_parameters: FloatArray,
    *,
    names: list[str] | None = None,
    ax: Axes | None = None,
) -> Axes:
    """``theta_hat(t)`` relative to the true parameters: ``theta_hat / theta`` per entry.

    Entries whose true value is zero are drawn as ``theta_hat`` itself.
    """
    ax = _axes(ax)
    theta = np.asarray(true_parameters, dtype=float)
    for k in range(result.theta_hat.shape[1]):
        scale = theta[k] if theta[k] != 0.0 else 1.0
        label = names[k] if names is not None else f"theta[{k}]"
        if np.ptp(result.theta_hat[:, k]) > 0.0 or theta[k] != 0.0:
            ax.plot(result.t, result.theta_hat[:, k] / scale, linewidth=1.0, label=label)
    ax.axhline(1.0, color="black", linewidth=1.0, linestyle="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("theta_hat / theta")
    ax.legend(fontsize="xx-small", ncol=3)
    return ax


def plot_lyapunov(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """``V(t)`` of eq. (20) (fine-motion runs), log scale."""
    return _plot_log(results, "V", "V [J]", ax, kwargs)


# ---------------------------------------------------------------------- campaigns


def plot_success_rates(result: StudyResult, *, ax: Axes | None = None) -> Axes:
    """Success rate per controller, with its 95 % Wilson interval as an error bar."""
    ax = _axes(ax)
    rates = result.rates()
    names = [r["controller"] for r in rates]
    colours = controller_colours(names)
    rate = np.array([r["rate"] for r in rates], dtype=float)
    # Rounding can put the rate a hair outside its interval when it sits at an end.
    below = np.maximum(rate - np.array([r["wilson_low"] for r in rates], dtype=float), 0.0)
    above = np.maximum(np.array([r["wilson_high"] for r in rates], dtype=float) - rate, 0.0)
    ax.bar(names, rate, color=[colours[n] for n in names], yerr=[below, above], capsize=4)
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success rate")
    ax.set_title(f"{result.study.name}: {result.study.samples} conditions")
    ax.tick_params(axis="x", labelrotation=20)
    return ax


def plot_outcomes(result: StudyResult, parameters: list[str]) -> Figure:
    """Band error against each varied parameter, one panel each: where failures live.

    Successes are dots, failures crosses, one colour per controller; the verdict's band
    (the clearance by default) is the dashed line. The band error is drawn on a log axis
    in mm.
    """
    import matplotlib.pyplot as plt

    table = result.table
    names = list(result.study.controllers)
    colours = controller_colours(names)
    columns = min(3, len(parameters))
    rows = -(-len(parameters) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.4 * columns, 3.2 * rows), squeeze=False)
    half_width = result.study.band
    for ax, parameter in zip(axes.flat, parameters, strict=False):
        for name in names:
            mine = table[table["controller"] == name]
            band = np.maximum(1e3 * mine["band_error_m"].astype(float).to_numpy(), 1e-6)
            ok = mine["success"].to_numpy(dtype=bool)
            x = mine[parameter].astype(float).to_numpy()
            ax.scatter(x[ok], band[ok], s=6, color=colours[name], label=name)
            ax.scatter(x[~ok], band[~ok], s=14, marker="x", color=colours[name])
        ax.axhline(1e3 * half_width, color="k", linestyle="--", linewidth=0.8)
        ax.set_yscale("log")
        ax.set_xlabel(parameter)
        ax.set_ylabel("band error [mm]")
    for ax in list(axes.flat)[len(parameters) :]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7, markerscale=2)
    fig.tight_layout()
    return fig


def plot_task_sweeps(result: StudyResult) -> Figure:
    """Success rate against each level a task sweeps, one panel per task (a campaign with
    ``[tasks]``), one line per controller, with 95 % Wilson intervals as bands.

    The levels are evenly spaced on the x axis and labelled with their values.
    """
    import matplotlib.pyplot as plt

    from finemotion.studies.report import level, swept_keys
    from finemotion.studies.runner import wilson_interval

    study = result.study
    panels = [(task, key) for task in study.tasks for key in swept_keys(task)]
    if not panels:
        raise ValueError(f"campaign {study.name!r} has no task that sweeps a choice of numbers")
    table = result.table
    names = list(study.controllers)
    colours = controller_colours(names)
    columns = min(5, len(panels))
    rows = -(-len(panels) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.3 * columns, 2.9 * rows), squeeze=False)
    for ax, (task, key) in zip(axes.flat, panels, strict=False):
        mine = table[table["task"] == task.name]
        levels = sorted(mine[key].dropna().unique().tolist())
        x = np.arange(len(levels))
        for name in names:
            runs = mine[mine["controller"] == name]
            counts = [
                (int(runs.loc[runs[key] == v, "success"].sum()), int((runs[key] == v).sum()))
                for v in levels
            ]
            rate = np.array([w / n if n else np.nan for w, n in counts])
            low, high = np.array([wilson_interval(w, n) for w, n in counts]).T
            ax.plot(x, rate, marker="o", markersize=3, color=colours[name], label=name)
            ax.fill_between(x, low, high, color=colours[name], alpha=0.12, linewidth=0)
        ax.set_xticks(x, [level(v) for v in levels], fontsize=7)
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(task.name, fontsize=9)
        ax.set_xlabel(key.split(".")[-1], fontsize=8)
        ax.set_ylabel("success rate", fontsize=8)
    for ax in list(axes.flat)[len(panels) :]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    ncol = min(4, len(names))
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    legend_rows = -(-len(names) // ncol)
    height = 2.9 * rows  # inches; a legend row takes about 0.3 in
    fig.tight_layout(rect=(0, min(0.4, (0.3 * legend_rows + 0.2) / height), 1, 1))
    return fig


def plot_band_error_histogram(result: StudyResult, *, ax: Axes | None = None) -> Axes:
    """Histograms of the band error (log-spaced bins, mm), one per controller."""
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
    ax.axvline(1e3 * result.study.band, color="k", linestyle="--", linewidth=0.8, label="band")
    ax.set_xscale("log")
    ax.set_xlabel("band error after settling [mm]")
    ax.set_ylabel("runs")
    ax.legend(fontsize=7)
    return ax
