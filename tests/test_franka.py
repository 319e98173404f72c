"""A Franka driven through pylibfranka, against franka-sim: a MuJoCo FR3 (MuJoCo Menagerie's,
with its rotor inertias and joint friction, which the controller's URDF leaves out) that
speaks the arm's network protocol, with the communication constraints and the motion limits
enforced, so that the arm's reflexes fire as on the real one.

The simulator runs from its own venv (tests/franka_sim/make-venv, offline from PyPI), on
127.0.0.1 only (tests/franka_sim/serve.py binds every socket there; checked here), and is
stopped by its PID when the module ends. Port 1337 is libfranka's and fixed: these tests run
one at a time, in the xdist group ``franka`` (``--dist=loadgroup``), and each has the machine
to itself (``paced``: its loops run against the wall clock).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from franka_sim_server import franka_sim

import finemotion as fm
from finemotion.drive import Envelope, drive
from finemotion.drivers.franka import FrankaDriver
from finemotion.studies import load_study
from finemotion.studies.build import build_controller, build_setup

pytestmark = [
    pytest.mark.franka,
    pytest.mark.paced,
    pytest.mark.xdist_group("franka"),
    pytest.mark.slow,
]

START = np.array([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])
"""Where franka-sim starts its FR3 (its ARM_INITIAL_Q), to float32."""


@pytest.fixture(scope="module")
def sim():
    with franka_sim() as running:
        yield running
        assert running.off_loopback() == []


@pytest.fixture(autouse=True)
def scheduling_restored():
    """libfranka raises the thread that connects to SCHED_FIFO at the highest priority; the
    driver gives it back its own when it closes. Left raised, every process the test
    process started afterwards (a browser in a later test) would run real-time, and one that
    spins would starve the machine (a renderer held both CPUs for 20 minutes)."""
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    yield
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before


def test_the_driver_gives_the_thread_its_scheduling_back(sim):
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    driver = FrankaDriver(sim.host)
    try:
        driver.connect()
        raised = os.sched_getscheduler(0), os.sched_getparam(0)
    finally:
        driver.close()
    # Raised while connected where the system lets libfranka (root, or CAP_SYS_NICE), and in
    # any case back afterwards.
    assert raised == before or raised[0] == os.SCHED_FIFO
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before


def _hold(driver: FrankaDriver, ticks: int, *, stall_at: int | None = None, stall: float = 0.0):
    """``ticks`` ticks of a gravity-free joint PD holding where the arm is (the command
    starts at zero, as a Franka's first command must)."""
    state = driver.start()
    q0 = state.q.copy()
    stiffness = np.array([600.0, 600, 600, 600, 250, 150, 50])
    damping = np.array([50.0, 50, 50, 50, 30, 25, 15])
    for k in range(ticks):
        if k:
            state = driver.read()
        if stall_at is not None and k == stall_at:
            time.sleep(stall)
        driver.send(stiffness * (q0 - state.q) - damping * state.dq)
    return state


def test_the_drive_command_slides_the_fr3_in_the_band(sim, tmp_path):
    """The issue's run: `finemotion drive fr3_table_slide --arm franka --host 127.0.0.1`,
    the FR3 spec and no gains given. The dry run, then the arm: it completes with no reflex,
    in the band (judged from the joint positions the arm reported), with at most 1 % of
    the ticks late by the arm's own count, and the files of a simulated run."""
    out = tmp_path / "drive"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "finemotion",
            "drive",
            "fr3_table_slide",
            "--arm",
            "franka",
            "--host",
            sim.host,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive"]
    for name in ("summary.json", "report.md", "clearance.png", "animation.html", "drive.json"):
        assert (out / name).stat().st_size > 0, name
    arm = json.loads((out / "drive.json").read_text())
    assert arm["ran_on_the_arm"] is True
    assert arm["dry_run"]["status"] == "completed"
    assert arm["dry_run"]["row"]["success"]
    run = arm["run"]
    assert run["status"] == "completed", run["message"]
    assert run["reflexes"] == []
    assert run["health"]["errors"] == []
    assert run["health"]["late_share"] <= 0.01
    assert run["timing"]["ticks"] > 1501
    row = json.loads((out / "summary.json").read_text())["runs"][0]
    assert row["status"] == "completed"
    assert row["success"]
    assert row["band_error_m"] <= 5e-4
    assert row["contact"] is False
    # The band error, recomputed here from the joint positions the arm reported: the URDF's
    # flange on the table's plane, from the settle time on.
    result = fm.SimulationResult.load(out / "run.npz")
    setup = build_setup(load_study("fr3_table_slide").scenario)
    kinematics = setup.model.tool_kinematics()
    after = result.t >= 0.5
    heights = np.array([kinematics.position(q)[2] for q in result.q[after]])
    band = np.abs(heights - 0.40 - setup.task.delta).max()
    assert band == pytest.approx(row["band_error_m"], rel=1e-9)
    assert np.abs(result.v).max() < 1.0
    report = (out / "report.md").read_text()
    assert "## On the arm" in report
    assert "the arm (franka)" in report
    assert sim.off_loopback() == []


def test_a_torque_step_is_a_named_reflex_and_the_arm_recovers(sim):
    """A 60 N m step on joint 1 (bypassing the guard, straight to the driver): libfranka's
    reflex becomes an ArmReflexError naming controller_torque_discontinuity; the arm then
    refuses to start until the recovery asked for, and holds again after it."""
    driver = FrankaDriver(sim.host)
    try:
        driver.connect()
        driver.start()
        driver.send(np.zeros(7))
        driver.read()
        driver.send(np.r_[60.0, np.zeros(6)])  # the arm answers the jump on its next tick
        with pytest.raises(fm.ArmReflexError, match="controller_torque_discontinuity") as raised:
            driver.read()
        assert "controller_torque_discontinuity" in raised.value.reflexes
        with pytest.raises(fm.ArmReflexError, match="recover it first"):
            driver.connect()
        driver.recover()
        driver.connect()
        state = _hold(driver, 300)
        driver.finish(np.zeros(7))
        assert np.abs(state.dq).max() < 1e-2
        assert driver.health().errors == ()
    finally:
        driver.close()


def test_a_nan_never_reaches_the_arm(sim):
    """A NaN command: libfranka refuses it before it leaves (a typed ArmError), and the arm,
    which never saw it, holds on a new motion."""
    driver = FrankaDriver(sim.host)
    try:
        driver.connect()
        driver.start()
        driver.send(np.zeros(7))
        driver.read()
        with pytest.raises(fm.ArmError, match="infinite or NaN"):
            driver.send(np.r_[np.nan, np.zeros(6)])
        driver.close()
        driver.connect()
        state = _hold(driver, 200)
        driver.finish(np.zeros(7))
        assert np.all(np.isfinite(state.q))
    finally:
        driver.close()


def test_a_stall_is_a_communication_reflex_and_the_arm_recovers(sim):
    """50 ms without an answer: communication_constraints_violation, named; recoverable."""
    driver = FrankaDriver(sim.host)
    try:
        driver.connect()
        with pytest.raises(fm.ArmReflexError, match="communication_constraints_violation"):
            _hold(driver, 200, stall_at=100, stall=0.05)
        driver.recover()
        _hold(driver, 200)
        driver.finish(np.zeros(7))
    finally:
        driver.close()


def test_a_speed_beyond_the_envelope_is_a_clean_stop(sim):
    """An envelope below the move's joint speed: the drive stops in the move, names the
    check, brakes the arm to rest and finishes the motion with no reflex; the arm moves
    again on the next drive."""
    study = load_study("fr3_table_slide")
    setup = build_setup(study.scenario)
    controller = build_controller("fine_motion", study.scenario, setup)
    driver = FrankaDriver(sim.host)
    run = drive(
        driver,
        controller,
        duration=1.5,
        task=setup.task,
        band=study.band,
        envelope=Envelope(max_joint_speed=0.05),
    )
    assert run.status == "stopped", run.message
    assert run.phase == "move"
    assert run.message.startswith("joint_speed: a joint moves at")
    assert run.reflexes == ()
    assert run.health.errors == ()
    state = driver.connect()
    assert np.abs(state.dq).max() < 0.02
    _hold(driver, 100)
    driver.finish(np.zeros(7))
    driver.close()
