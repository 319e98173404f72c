"""Plots draw the results' own numbers, with one colour per controller (Agg backend)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from helpers import study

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
