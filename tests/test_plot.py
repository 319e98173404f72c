"""Plots draw the results' own numbers, with one colour per controller (Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import re

import matplotlib.pyplot as plt
import numpy as np
import pytest
from helpers import REPO, study
from matplotlib.colors import to_hex
from matplotlib.text import Text

import finemotion as fm
from finemotion import paper_arm, plot


@pytest.fixture(scope="module")
def runs():
    paper = study("paper_study", duration=0.3, dt=1e-3)
    return {
        "fine_motion_baumgarte": fm.studies.run_one(paper, "fine_motion_baumgarte"),
        "slotine_li": fm.studies.run_one(paper, "slotine_li"),
    }


def test_clearance_plot_draws_the_clearance_in_mm_with_the_band(runs):
    ax = plot.plot_clearance(runs)
    lines = {line.get_label(): line for line in ax.get_lines()}
    r = runs["fine_motion_baumgarte"]
    np.testing.assert_allclose(lines["fine_motion_baumgarte"].get_ydata(), 1e3 * r.clearance[:, 0])
    np.testing.assert_allclose(lines["fine_motion_baumgarte"].get_xdata(), r.t)
    assert lines["object surface"].get_ydata()[0] == 0.0
    assert any("band" in p.get_label() for p in ax.patches)
    assert ax.get_ylabel() == "clearance [mm]"
    assert (
        lines["fine_motion_baumgarte"].get_color()
        == plot.controller_colours(["fine_motion_baumgarte"])["fine_motion_baumgarte"]
    )
    assert lines["slotine_li"].get_color() != lines["fine_motion_baumgarte"].get_color()
    plt.close("all")


def test_per_joint_and_other_plots(runs):
    r = runs["fine_motion_baumgarte"]
    ax = plot.plot_torques(runs)
    assert len(ax.get_lines()) == 4
    np.testing.assert_allclose(ax.get_lines()[1].get_ydata(), r.tau[:, 1])
    ax = plot.plot_joint_errors(r)
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), r.joint_error[:, 0])
    ax = plot.plot_tracking_error(runs, axis=2)
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), 1e3 * r.cartesian_error[:, 2])
    assert "Z" in ax.get_ylabel()
    ax = plot.plot_multiplier({"fm": r})
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), r.lambda_hat[:, 0])
    ax = plot.plot_lyapunov(runs)
    assert len(ax.get_lines()) == 1  # Slotine-Li has no V
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), r.V)
    ax = plot.plot_condition(runs)
    assert len(ax.get_lines()) == 1
    truth = paper_arm().parameters
    ax = plot.plot_parameters(r, truth)
    first = ax.get_lines()[0]
    np.testing.assert_allclose(first.get_ydata(), r.theta_hat[:, 0] / truth[0])
    assert first.get_ydata()[0] == pytest.approx(0.9)  # the -10 % model
    plt.close("all")


# ---------------------------------------------------------------------- readable figures

SHOWN_WIDTH_PX = 700
"""The widest a figure is shown on the documentation site (Material's content column) [px];
a wider PNG is scaled down to it."""

SAVED_DPI = 110
"""The resolution the reports save their figures at (``write_figure``'s default)."""

UNIT = re.compile(r"\[[^\[\]]+\]\s*$")

VARIANTS = (
    "fine_motion (learned guess)",
    "fine_motion (no camera)",
    "paper sliding mode, 1 kHz",
    "sampled sliding mode, 1 kHz",
    "fine_motion_sliding",
    "fine_motion_sliding_1khz",
    "fine_motion_sampled_sliding_1khz",
    "fine_motion_sampled_sliding_2ms",
)
"""Labels that used to share a colour (a prefix, or the order of the spare colours)."""


def stored(name: str) -> fm.studies.StudyResult:
    from finemotion.studies.report import read_campaign_result

    return read_campaign_result(REPO / "docs" / "campaigns" / name, fm.studies.load_study(name))


def drawn(lines) -> list:
    """The lines that draw data: not the reference lines (the object's surface at 0, the
    growth surface dashed, the band, ``1``) that every run shares."""
    return [
        line
        for line in lines
        if not line.get_label().startswith("_") and line.get_label() != "object surface"
    ]


def assert_distinct_colours(fig) -> None:
    """In every panel, every run's line has its own colour (per joint: its own style)."""
    for ax in fig.axes:
        styles = [
            (to_hex(line.get_color()), line.get_linestyle()) for line in drawn(ax.get_lines())
        ]
        assert len(set(styles)) == len(styles), (ax.get_title(), styles)
        runs = {line.get_label().rsplit(" joint ", 1)[0] for line in drawn(ax.get_lines())}
        colours = {to_hex(line.get_color()) for line in drawn(ax.get_lines())}
        assert len(colours) == len(runs), (ax.get_title(), runs, colours)


def assert_units(fig) -> None:
    """Every visible axis with numbers is labelled with its unit in brackets (a panel whose
    ticks are hidden shares that axis with a labelled one); a categorical y axis is named by
    its ticks."""
    fig.canvas.draw()
    for ax in [ax for ax in fig.axes if ax.get_visible()]:
        for which in ("x", "y"):
            label = getattr(ax, f"get_{which}label")()
            ticks = [
                t.get_text()
                for t in getattr(ax, f"get_{which}ticklabels")()
                if t.get_visible() and t.get_text()
            ]
            if label:
                assert UNIT.search(label), (ax.get_title(), label)
            elif not ticks:
                siblings = getattr(ax, f"get_shared_{which}_axes")().get_siblings(ax)
                labels = [getattr(s, f"get_{which}label")() for s in siblings]
                assert any(UNIT.search(s) for s in labels), (ax.get_title(), which)
            else:  # categorical: the ticks name the bars
                assert which == "y", (ax.get_title(), ticks)
                assert not any(re.fullmatch(r"[-+.\d\s\N{MINUS SIGN}]+", t) for t in ticks)


def assert_legends_clear_of_data(fig) -> None:
    """No legend overlaps any panel's data area, and every legend is inside the figure."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    areas = [ax.get_window_extent(renderer) for ax in fig.axes if ax.get_visible()]
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    legends += fig.legends
    for legend in legends:
        box = legend.get_window_extent(renderer)
        assert not any(box.overlaps(area) for area in areas), [t.get_text() for t in legend.texts]
        assert fig.bbox.x0 - 1 <= box.x0
        assert box.x1 <= fig.bbox.x1 + 1
        assert fig.bbox.y0 - 1 <= box.y0
        assert box.y1 <= fig.bbox.y1 + 1


def assert_legible(fig) -> None:
    """Every text is at least 9 pt as shown on the site (saved at the reports' resolution,
    scaled down to the content column when wider)."""
    scale = min(SAVED_DPI, SHOWN_WIDTH_PX / fig.get_figwidth()) / 96.0  # CSS px per inch
    small = [
        (t.get_text(), t.get_fontsize())
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and t.get_fontsize() * scale < 9.0
    ]
    assert small == []


def test_every_label_has_its_own_colour_and_keeps_it():
    colours = plot.controller_colours(list(VARIANTS))
    assert len(set(colours.values())) == len(VARIANTS)
    for label in VARIANTS:  # alone or first, a label has the colour its name gives it
        alone = plot.controller_colours([label])[label]
        assert plot.controller_colours([label, *VARIANTS])[label] == alone
    assert (
        colours["fine_motion_sliding"]
        == plot.controller_colours(["fine_motion_sliding"])["fine_motion_sliding"]
    )
    # A controller's name however written has its colour; twice in one figure, two colours.
    assert plot.controller_colours(["Slotine-Li"]) == {"Slotine-Li": "#ff7f0e"}
    assert plot.controller_colours(["computed torque"])["computed torque"] == "#d62728"
    assert len(set(plot.controller_colours(["slotine_li", "Slotine-Li"]).values())) == 2
    many = [f"run {k}" for k in range(60)]  # beyond the named colours: still all different
    assert len(set(plot.controller_colours(many).values())) == 60
    # None is black or the band's grey, which mark the object and the band.
    assert not {"#000000", "#7f7f7f", "#808080"} & set(plot.controller_colours(many).values())


def test_run_plots_have_distinct_colours_units_and_legends_off_the_data(runs):
    r = runs["fine_motion_baumgarte"]
    relabelled = dict.fromkeys(VARIANTS, r)
    figures = []
    for draw in (
        plot.plot_clearance,
        plot.plot_tracking_error,
        plot.plot_torques,
        plot.plot_joint_errors,
        plot.plot_multiplier,
        plot.plot_lyapunov,
        plot.plot_condition,
    ):
        figures.append(draw(relabelled).figure)
    figures.append(plot.plot_parameters(r, paper_arm().parameters).figure)
    for fig in figures:
        assert_distinct_colours(fig)
        assert_units(fig)
        assert_legends_clear_of_data(fig)
        assert_legible(fig)
    parameters = figures[-1].axes[0]
    assert len({to_hex(line.get_color()) for line in drawn(parameters.get_lines())}) == len(
        drawn(parameters.get_lines())
    )
    plt.close("all")


def test_the_reports_figures_are_readable(runs):
    """The figures of ``finemotion reproduce`` (drawn from stand-in runs)."""
    from finemotion.studies import paper

    r = runs["fine_motion_baumgarte"]
    stand_ins = {label: r for label in paper._KEPT.values()}
    for name, _, draw in paper._FIGURES:
        fig = draw(plt, runs=stand_ins)
        assert_distinct_colours(fig)
        assert_units(fig)
        assert_legends_clear_of_data(fig)
        assert_legible(fig)
        assert fig.get_figwidth() * 96.0 <= SHOWN_WIDTH_PX + 100, name  # shown >= 87 % of size
        plt.close(fig)
    captions = paper._captions(paper.paper_study(quick=True))
    assert set(captions) == {name for name, _, _ in paper._FIGURES} | {"animation.png"}


@pytest.mark.parametrize(
    ("campaign", "figure"),
    [
        ("paper_claim", "outcomes.png"),
        ("paper_claim", "success_rates.png"),
        ("paper_claim", "band_error.png"),
        ("paper_claim_realistic", "sweeps.png"),
        ("paper_claim_realistic", "success_rates.png"),
        ("paper_claim_realistic", "band_error.png"),
    ],
)
def test_campaign_figures_are_readable(campaign, figure):
    from finemotion.studies.report import _campaign_figures

    result = stored(campaign)
    (draw,) = [d for name, d in _campaign_figures(result) if name == figure]
    fig = draw(plt)
    assert_units(fig)
    assert_legends_clear_of_data(fig)
    assert_legible(fig)
    assert fig.get_figwidth() * 96.0 <= SHOWN_WIDTH_PX + 100  # shown at least 87 % of size
    for ax in fig.axes:
        lines = drawn(ax.get_lines())
        colours = [to_hex(line.get_color()) for line in lines]
        assert len(set(colours)) == len(colours)
    names = list(result.study.controllers)
    if figure in ("outcomes.png", "sweeps.png"):
        (legend,) = fig.legends
        assert [t.get_text() for t in legend.texts] == names
        assert all(t.get_fontsize() >= 10 for t in legend.texts)
        panels = [ax for ax in fig.axes if ax.get_visible()]
        assert all(ax.get_ylim() == (-4.0, 104.0) for ax in panels)  # rates in %, 0 to 100
    plt.close(fig)


def test_the_outcomes_figure_has_one_panel_per_parameter_and_the_rows_rates():
    from finemotion.studies.figures import plot_outcomes
    from finemotion.studies.report import _numeric_parameters

    result = stored("paper_claim")
    parameters = _numeric_parameters(result)
    fig = plot_outcomes(result, parameters)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    # q_guess's two entries are one choice of two postures: one panel.
    assert len(panels) == len(parameters) - 1
    labels = [ax.get_xlabel() for ax in panels]
    assert "robot.q_guess [rad]" in labels
    assert "control_period [ms]" in labels
    assert "truth.payload_mass [kg]" in labels
    # The control-period panel: each controller's rate at 1 and 2 ms is the rows'.
    (period,) = [ax for ax in panels if ax.get_xlabel() == "control_period [ms]"]
    table = result.table
    for line in drawn(period.get_lines()):
        mine = table[table["controller"] == line.get_label()]
        expected = [
            100 * mine.loc[mine["control_period"] == p, "success"].mean() for p in (1e-3, 2e-3)
        ]
        np.testing.assert_allclose(line.get_ydata(), expected, rtol=0, atol=1e-9)
    plt.close(fig)
