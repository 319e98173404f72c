"""Plots of simulation results (matplotlib): one result or several to compare.

Every function takes a result or a mapping ``{label: result}``, draws on ``ax`` (a new
figure when ``None``), and returns the axes. Every label has its own colour
([`controller_colours`][finemotion.plot.controller_colours]: the shipped controllers' are
fixed, any other label's is fixed by its name), every axis is labelled with its unit, and
legends sit outside the data. Import costs nothing until a function is called.
"""

from __future__ import annotations

import colorsys
import re
import zlib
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
    "fine_motion": "#08519c",
    "fine_motion_baumgarte": "#9467bd",
    "fine_motion_sliding": "#1f77b4",
    "fine_motion_sampled_sliding": "#2ca02c",
}
"""The shipped controllers' colours, by exact name."""

_SPARE = (
    "#8c564b",  # brown
    "#e377c2",  # pink
    "#bcbd22",  # olive
    "#637939",  # moss
    "#843c39",  # maroon
    "#7b4173",  # plum
    "#e7ba52",  # gold
    "#17becf",  # cyan
    "#00a087",  # teal
    "#74c476",  # light green
)
"""Colours for every other label: none is black or grey (the object, the band) nor one of
``_PALETTE``'s."""


def _generated(k: int) -> str:
    """The ``k``-th colour beyond ``_SPARE``: hues a golden angle apart."""
    r, g, b = colorsys.hsv_to_rgb((0.11 + 0.618034 * k) % 1.0, 0.8, 0.85 - 0.25 * (k % 2))
    return f"#{round(255 * r):02x}{round(255 * g):02x}{round(255 * b):02x}"


def _controller_name(label: str) -> str:
    """A label as a controller's name: ``"Slotine-Li"`` and ``"fine motion"`` are
    ``slotine_li`` and ``fine_motion``."""
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")


def controller_colours(labels: list[str]) -> dict[str, str]:
    """One colour per label, every one different, each fixed by the label where it can be.

    A shipped controller's name (``fine_motion_sliding``, ``computed_torque``, ...), however
    it is written (``"Slotine-Li"``, ``"computed torque"``), has that controller's colour;
    any other label (a variant such as ``fine_motion_sliding_1khz``, a notebook's
    ``"fine_motion (learned guess)"``) takes the spare colour its name hashes to (CRC-32, the
    same in every process), or, if an earlier label of ``labels`` holds that, the next free
    one. So a label keeps its colour from figure to figure unless two labels of one figure
    hash alike (or name the same controller).

    Examples:
        >>> from finemotion.plot import controller_colours
        >>> controller_colours(["computed_torque", "Slotine-Li"])
        {'computed_torque': '#d62728', 'Slotine-Li': '#ff7f0e'}
    """
    colours: dict[str, str] = {}
    for label in labels:
        fixed = _PALETTE.get(_controller_name(label))
        if fixed is not None and fixed not in colours.values():
            colours[label] = fixed
    used = set(colours.values())
    for label in labels:
        if label in colours:
            continue
        start = zlib.crc32(label.encode("utf-8")) % len(_SPARE)
        free = [_SPARE[(start + k) % len(_SPARE)] for k in range(len(_SPARE))]
        free = [c for c in free if c not in used]
        extra = 0
        while not free:
            candidate = _generated(extra)
            free = [candidate] if candidate not in used else []
            extra += 1
        colours[label] = free[0]
        used.add(free[0])
    return {label: colours[label] for label in labels}


def _legend(ax: Axes, **kwargs: Any) -> None:
    """The axes' legend to the right of its data area, where it hides no data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
            frameon=False,
            **kwargs,
        )


def _as_mapping(results: Results) -> dict[str, SimulationResult]:
    if isinstance(results, SimulationResult):
        name = str(results.config.get("controller", {}).get("name", "run"))
        return {name: results}
    return dict(results)


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=(8.0, 3.5), layout="constrained").add_subplot()


def _style(kwargs: dict[str, Any], label: str, colour: str) -> dict[str, Any]:
    return {"color": colour, "label": label, "linewidth": 1.2, **kwargs}


def plot_clearance(
    results: Results, *, ax: Axes | None = None, band: bool = True, **kwargs: Any
) -> Axes:
    """Clearance to the real surface vs time [mm], with the object (0) and the band.

    The band is ``[0, 2 delta]``: within ``delta`` of the growth surface. Contact shows
    as the curve going below zero.

    Examples:
        >>> import matplotlib
        >>> matplotlib.use("Agg")
        >>> import finemotion as fm
        >>> from finemotion import plot
        >>> study = fm.studies.load_study("paper_mirror")
        >>> runs = {name: fm.studies.run_one(study, name) for name in study.controllers}
        >>> ax = plot.plot_clearance(runs)
        >>> ax.get_ylabel()
        'clearance [mm]'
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
    _legend(ax)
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
    _legend(ax)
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
    _legend(ax)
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
    _legend(ax)
    return ax


def plot_condition(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """``|J_phi| |J2^-1|`` vs time (fine-motion runs), log scale."""
    return _plot_log(results, "condition_number", "cond(J2) = |J_phi| |J2^-1| [-]", ax, kwargs)


def plot_parameters(
    result: SimulationResult,
    true_parameters: FloatArray,
    *,
    names: list[str] | None = None,
    ax: Axes | None = None,
) -> Axes:
    """``theta_hat(t)`` relative to the true parameters: ``theta_hat / theta`` per entry.

    Entries whose true value is zero are drawn as ``theta_hat`` itself (their legend entry
    says so); entries that neither move nor have a true value are left out. Each entry has
    its own colour.
    """
    ax = _axes(ax)
    theta = np.asarray(true_parameters, dtype=float)
    shown = [
        k
        for k in range(result.theta_hat.shape[1])
        if np.ptp(result.theta_hat[:, k]) > 0.0 or theta[k] != 0.0
    ]
    labels = {k: names[k] if names is not None else f"theta[{k}]" for k in shown}
    colours = controller_colours(list(labels.values()))
    for k in shown:
        scale = theta[k] if theta[k] != 0.0 else 1.0
        label = labels[k] if theta[k] != 0.0 else f"{labels[k]} (true 0: theta_hat)"
        ax.plot(
            result.t,
            result.theta_hat[:, k] / scale,
            linewidth=1.0,
            color=colours[labels[k]],
            label=label,
        )
    ax.axhline(1.0, color="black", linewidth=1.0, linestyle="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("theta_hat / theta [-]")
    _legend(ax, ncol=1 if len(shown) <= 10 else 2)
    return ax


def plot_lyapunov(results: Results, *, ax: Axes | None = None, **kwargs: Any) -> Axes:
    """``V(t)`` of eq. (20) (fine-motion runs), log scale."""
    return _plot_log(results, "V", "V [J]", ax, kwargs)


# ---------------------------------------------------------------------- campaigns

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
    from finemotion.studies.runner import wilson_interval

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

    from finemotion.studies.report import swept_keys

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
