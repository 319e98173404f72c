"""The verdict judges the task: an arm that stays in the band but does not follow the path fails.

The tracking error is recomputed here by hand, sample by sample, from the logged tool and
desired positions; the stalled-arm case is the one a hostile user found (a true arm a million
times heavier than the controllers believe: it never moves, never touches, and was judged a
success before the verdict looked at the path).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import finemotion as fm
from finemotion.studies import load_study
from finemotion.studies.runner import StudyResult, execute


def path_result(x_desired: np.ndarray, x: np.ndarray, *, band_phi: float = 0.0005):
    """A completed run along ``x_desired`` with the tool at ``x``, inside the band."""
    n = x.shape[0]
    t = np.linspace(0.0, 1.0, n)
    zeros = np.zeros((n, 2))
    return fm.SimulationResult(
        t=t, q=zeros, v=zeros, tau=np.ones((n, 2)), q_desired=zeros, joint_error=zeros,
        S=zeros, tracking_error=zeros[:, :1], lambda_hat=zeros[:, :1], u_cs=zeros[:, :1],
        plant_multiplier=zeros[:, :0], contact_force=np.zeros((n, 3)),
        theta_hat=zeros[:, :0], controller_state=zeros[:, :0],
        phi=np.full((n, 1), band_phi), phi_dot=np.zeros((n, 1)),
        clearance=np.full((n, 1), 0.001 + band_phi), x=x, x_desired=x_desired,
        cartesian_error=x - x_desired, V=np.full(n, np.nan), condition_number=np.ones(n),
        delta=0.001, status="completed",
    )  # fmt: skip


def by_hand(result: fm.SimulationResult, after: float) -> tuple[float, float]:
    """The largest |x - x_desired| from ``after`` on, and the desired path's length."""
    error = 0.0
    for k in range(result.t.size):
        if result.t[k] >= after:
            error = max(error, math.dist(result.x[k], result.x_desired[k]))
    length = sum(
        math.dist(result.x_desired[k + 1], result.x_desired[k]) for k in range(result.t.size - 1)
    )
    return error, length


def test_a_stalled_tool_in_the_band_fails_on_its_tracking_error():
    # A 0.1 m path along x; the tool stays where it started, 0.5 mm from the growth surface.
    s = np.linspace(0.0, 1.0, 101)
    desired = np.outer(s, [0.1, 0.0, 0.0])
    stalled = path_result(desired, np.zeros_like(desired))
    outcome = stalled.outcome(settle_time=0.5)
    error, length = by_hand(stalled, 0.5)
    assert (error, length) == pytest.approx((0.1, 0.1), rel=1e-12)
    assert outcome.tracking_error_m == pytest.approx(error, rel=1e-12)
    assert outcome.path_length_m == pytest.approx(length, rel=1e-12)
    assert outcome.tracking_bound_m == pytest.approx(fm.TRACKING_FRACTION * length, rel=1e-12)
    assert outcome.band_error_m == pytest.approx(0.0005)  # in the band, never touched
    assert outcome.contact is False
    assert not outcome.success
    assert outcome.reason == (
        "tracking error 100 mm after 0.5 s exceeds 25 mm (25% of the 100 mm path): the tool "
        "did not follow the path"
    )
    assert "tracking error 100 mm" in str(outcome)
    # A stated bound decides instead of the fraction: 0.15 m is more than the 0.1 m lag.
    lenient = stalled.outcome(settle_time=0.5, tracking_bound=0.15)
    assert lenient.success
    assert lenient.tracking_bound_m == 0.15
    strict = stalled.outcome(settle_time=0.5, tracking_bound=0.05)
    assert "exceeds 50 mm (the stated bound)" in strict.reason


def test_a_tool_that_follows_its_path_succeeds_and_the_bound_is_judged_from_the_settle_time():
    s = np.linspace(0.0, 1.0, 101)
    desired = np.outer(s, [0.0, 0.2, 0.0])
    # 80 mm behind in the first half (more than a quarter of the 0.2 m path), 1 mm after.
    lag = np.outer(np.where(s < 0.5, 0.08, 0.001), [0.0, 1.0, 0.0])
    follows = path_result(desired, desired - lag)
    late = follows.outcome(settle_time=0.5)
    assert late.success
    assert late.tracking_error_m == pytest.approx(by_hand(follows, 0.5)[0], rel=1e-12)
    assert late.tracking_error_m == pytest.approx(0.001, rel=1e-12)
    # Judged from 0 s on, the 80 mm start is more than the 50 mm bound.
    early = follows.outcome(settle_time=0.0)
    assert early.tracking_error_m == pytest.approx(0.08, rel=1e-12)
    assert "tracking error 80 mm after 0 s exceeds 50 mm" in early.reason


def test_a_path_of_no_length_needs_a_stated_bound():
    still = np.zeros((11, 3))
    near = path_result(still, still + np.array([0.0006, 0.0, 0.0]))
    unjudged = near.outcome(settle_time=0.0)
    assert unjudged.path_length_m == 0.0
    assert unjudged.tracking_bound_m is None  # not 25 % of nothing
    assert not unjudged.success
    assert unjudged.reason == (
        "no tracking bound to judge against (the desired path has no length: state tracking_bound)"
    )
    assert near.outcome(settle_time=0.0, tracking_bound=0.001).success
    far = path_result(still, still + np.array([0.002, 0.0, 0.0]))
    assert (
        "exceeds 1 mm (the stated bound)"
        in far.outcome(settle_time=0.0, tracking_bound=0.001).reason
    )


def test_a_stall_on_a_path_shorter_than_the_band_fails():
    # 3.5 mm of path, a 5 mm band: the tool that never moves is 3.5 mm behind at the end,
    # more than a quarter of the path (a bound floored at the band would call it a success).
    s = np.linspace(0.0, 1.0, 101)
    desired = np.outer(s, [0.0035, 0.0, 0.0])
    stalled = path_result(desired, np.zeros_like(desired))
    outcome = stalled.outcome(settle_time=0.5, band=0.005)
    assert outcome.band_error_m < outcome.band_m
    assert outcome.tracking_bound_m == pytest.approx(0.25 * 0.0035, rel=1e-12)
    assert not outcome.success
    assert "tracking error 3.5 mm after 0.5 s exceeds 0.875 mm" in outcome.reason


def test_a_tracking_error_not_measured_fails():
    s = np.linspace(0.0, 1.0, 11)
    desired = np.outer(s, [0.1, 0.0, 0.0])
    x = desired.copy()
    x[-1] = np.nan
    outcome = path_result(desired, x).outcome(settle_time=0.5)
    assert outcome.tracking_error_m is None
    assert not outcome.success
    assert outcome.reason == "tracking error after 0.5 s not measured"
    for bad in (0.0, -1.0, float("inf"), True, "0.1"):
        with pytest.raises(fm.ConfigError, match="tracking_bound must be a finite number > 0"):
            path_result(desired, desired).outcome(settle_time=0.5, tracking_bound=bad)


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1e3, 1e6])  # the probe's, and a kin that still creeps
def test_the_stalled_panda_of_the_probe_fails_and_its_row_says_why(scale):
    study = load_study("panda_table_slide").with_changes(
        {"duration": 1.0, "truth.inertia_scale": scale}
    )
    run = next(r for r in study.runs() if r.controller == "fine_motion")
    row, result = execute(run, keep_result=True)
    assert result is not None
    assert result.status == "completed"
    error, length = by_hand(result, study.settle_time)
    # The tool moved less than a quarter of the path: it ends more than 3/4 of it behind.
    assert np.linalg.norm(result.x[-1] - result.x[0]) < 0.25 * length
    assert row["tracking_error_m"] == pytest.approx(error, rel=1e-9)
    assert row["path_length_m"] == pytest.approx(length, rel=1e-9)
    assert row["tracking_error_m"] > 0.75 * row["path_length_m"]
    assert row["band_error_m"] < row["band_m"]  # it stayed in the band: only the path fails
    assert row["contact"] is False
    assert not row["success"]
    assert "tracking error" in row["reason"]
    assert "did not follow the path" in row["reason"]
    rates = StudyResult(study, [row]).rates()
    mine = next(r for r in rates if r["controller"] == "fine_motion")
    assert (mine["successes"], mine["off_path"], mine["contacts"]) == (0, 1, 0)


def test_a_study_states_its_tracking_bound_and_the_fingerprint_holds_it():
    study = load_study("paper_mirror")
    assert study.tracking_bound is None
    bound = study.with_changes({"tracking_bound": 0.002})
    assert bound.tracking_bound == 0.002
    assert bound.definition()["tracking_bound"] == 0.002
    assert bound.fingerprint("x") != study.fingerprint("x")
    for bad in (0.0, -0.1, True, "1 mm"):
        with pytest.raises(fm.ConfigError, match="tracking_bound"):
            study.with_changes({"tracking_bound": bad})


@pytest.mark.slow
def test_a_stated_tracking_bound_reaches_the_row():
    study = load_study("paper_mirror").with_changes({"tracking_bound": 0.002})
    run = next(r for r in study.runs() if r.controller == "fine_motion")
    row, _ = execute(run)
    assert row["tracking_bound_m"] == 0.002
    # The adaptive controller is still 10-30 mm behind at 0.5 s: more than 2 mm.
    assert row["tracking_error_m"] > 0.01
    assert not row["success"]
    assert "exceeds 2 mm (the stated bound)" in row["reason"]
    unchanged = dataclasses.replace(study, scenario=load_study("paper_mirror").scenario)
    assert unchanged.tracking_bound is None


def test_the_rates_count_each_cause_and_the_report_shows_the_errors_and_the_bound():
    from finemotion.studies.report import errors_lines

    study = load_study("paper_mirror")
    base = {"variant": None, "success": False, "contact": False, "status": "completed",
            "band_m": 0.001, "tracking_bound_m": 0.1, "controller": "fine_motion"}  # fmt: skip
    rows = [
        {**base, "condition": 0, "success": True, "band_error_m": 0.0002, "tracking_error_m": 0.02},
        {**base, "condition": 1, "band_error_m": 0.003, "tracking_error_m": 0.03},  # out of band
        {**base, "condition": 2, "band_error_m": 0.0004, "tracking_error_m": 0.3},  # off the path
        {**base, "condition": 3, "contact": True, "band_error_m": 0.004, "tracking_error_m": 0.2},
    ]
    rates = {r["controller"]: r for r in StudyResult(study, rows).rates()}["fine_motion"]
    counts = ("successes", "contacts", "out_of_band", "off_path", "not_completed")
    assert tuple(rates[k] for k in counts) == (1, 1, 1, 2, 0)  # a run may count twice
    table = errors_lines(StudyResult(study, rows))
    # Medians and maxima over the four rows, by hand: band 0.2, 3, 0.4, 4 mm; tracking
    # 20, 30, 300, 200 mm.
    assert "| fine_motion | 1.700, 4.000 | 115.000, 300.000 | 100.000 |" in table
    assert "| slotine_li | - | - | - |" in table  # no rows: nothing measured
