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

__all__ = [
    "controller_colours",
    "plot_clearance",
    "plot_condition",
    "plot_joint_errors",
    "plot_lyapunov",
    "plot_multiplier",
    "plot_parameters",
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
