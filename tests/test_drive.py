"""Driving an arm (finemotion.drive, finemotion.drivers): the compiled real-time step against
the Python step, its guard and envelope, the simulated driver's reflexes, and whole drives
against the simulated driver (the tests against the Franka protocol simulator are in
test_franka.py).
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest
from helpers import REPO

import finemotion as fm
from finemotion._extension import STEP
from finemotion.drive import STOPS, Envelope, check_spec, drive, realtime_step
from finemotion.drivers import SimulatedDriver
from finemotion.drivers.franka import FRANKA_ARMS
from finemotion.studies import load_study
from finemotion.studies.build import build_controller, build_plant, build_setup

STEP_TOLERANCE = 1e-12
"""One step from the same state, relative to the largest entry: the compiled step's contract
(test_compiled.py). Measured here: 4e-15 on the torque, 7e-13 on the front end's rates
(differences divided by the 1 ms period)."""

HOME = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
"""The FR3's home posture, where franka-sim starts it."""


@pytest.fixture(scope="module")
def fr3():
    """The fr3_table_slide scenario: its study, setup and fine-motion controller."""
    study = load_study("fr3_table_slide")
    setup = build_setup(study.scenario)
    return study, setup, build_controller("fine_motion", study.scenario, setup)


def _guard(nv: int, **fields):
    guard = STEP.Guard()
    guard.initial = np.zeros(nv)
    for name, value in fields.items():
        setattr(guard, name, value)
    return guard


def _readings(controller, ticks: int, seed: int = 0, period: float = 1e-3):
    """Readings near the plan: the desired state plus noise (1e-4 rad, 1e-3 rad/s)."""
    rng = np.random.default_rng(seed)
    s = controller.trajectory.sample(np.arange(ticks) * period)
    nv = controller.model.nv
    return [
        (s.q[k] + 1e-4 * rng.standard_normal(nv), s.v[k] + 1e-3 * rng.standard_normal(nv))
        for k in range(ticks)
    ]


def _franka_plant(study, setup):
    """The scenario's true arm as a simulated Franka: with its rotors (FRANKA_ARMS)."""
    arm = setup.true_arm.with_rotor_inertia(FRANKA_ARMS["fr3"]["rotor_inertia"])
    return build_plant(study.scenario, dataclasses.replace(setup, true_arm=arm))


def _controllers(setup, spec):
    """The three controllers on the FR3 with its spec (their front ends, designed gains)."""
    return {
        "fine_motion": fm.FineMotionController(
            setup.model, setup.task, setup.trajectory, spec=spec
        ),
        "slotine_li": fm.SlotineLiController(setup.model, setup.trajectory, spec=spec),
        "computed_torque": fm.ComputedTorqueController(setup.model, setup.trajectory, spec=spec),
    }


@pytest.mark.parametrize("kind", ["fine_motion", "slotine_li", "computed_torque"])
def test_the_realtime_step_is_the_python_step(fr3, kind):
    """Tick by tick from the compiled step's own state, the compiled law and front end give
    the Python step's torque and rates (FR3 spec: observer, prediction, shaping, rejection)."""
    _, setup, _ = fr3
    controller = _controllers(setup, fm.ArmSpec.preset("fr3"))[kind]
    assert controller.front_end is not None
    assert controller.front_end.observe
    ticks = 300
    step = realtime_step(controller, ticks, guard=_guard(setup.model.nv))
    T = controller.spec.control_period
    shaped = 0
    for k, (q, v) in enumerate(_readings(controller, ticks)):
        z = np.array(step.state)
        command, z_dot = controller.step(k * T, q, v, z)
        assert step.step(q, v) == 0
        scale = max(1.0, float(np.abs(command.tau).max()))
        np.testing.assert_allclose(step.command, command.tau, rtol=0, atol=STEP_TOLERANCE * scale)
        expected = z + T * z_dot
        scale = max(1.0, float(np.abs(expected).max()))
        np.testing.assert_allclose(step.state, expected, rtol=0, atol=STEP_TOLERANCE * scale)
        shaped += bool(np.any(np.abs(command.tau) >= 0.9 * 12.0 - 1e-9))
    logs = step.logs()
    assert logs["t"].size == ticks
    assert np.allclose(logs["t"], np.arange(ticks) * T)


def test_the_realtime_step_allocates_nothing(fr3):
    """A tick on the reading written into the step's own buffers makes no Python object: the
    traced memory never rises above where it was (tracemalloc, tick by tick), where a step
    through Python arrays rises by their size."""
    _, _, controller = fr3
    step = realtime_step(controller, 400, guard=_guard(controller.model.nv))
    readings = _readings(controller, 400)
    q_in, v_in, tick = step.q_in, step.v_in, step.tick
    for q, v in readings[:50]:
        np.copyto(q_in, q)
        np.copyto(v_in, v)
        assert tick() == 0

    def rises(work) -> set[int]:
        above = set()
        reset, traced = tracemalloc.reset_peak, tracemalloc.get_traced_memory
        tracemalloc.start()
        try:
            for q, v in readings[50:250]:
                reset()
                work(q, v)
                current, peak = traced()
                above.add(peak - current)
        finally:
            tracemalloc.stop()
        return above

    def compiled(q, v):
        np.copyto(q_in, q)
        np.copyto(v_in, v)
        tick()

    z = controller.init()
    assert rises(compiled) == {0}
    # The same measure sees the Python step's arrays, and one 7-vector.
    assert min(rises(lambda q, v: controller.step(0.0, q, v, z))) > 1000
    assert min(rises(lambda q, v: q + v)) >= 7 * 8


def test_the_guard_takes_gravity_out_and_keeps_the_limits(fr3):
    """With the arm compensating its gravity, what leaves is the law's torque minus the
    model's gravity; clipped to the limits and the rate from the last command, each clip
    counted."""
    _, setup, _ = fr3
    model = setup.model
    law = fm.ComputedTorqueController(
        model, setup.trajectory, poles=[-20.0, -25.0], control_period=1e-3
    )
    readings = _readings(law, 5)
    free = realtime_step(law, 5, guard=_guard(model.nv, gravity=True))
    q, v = readings[0]
    assert free.step(q, v) == 0
    command, _ = law.step(0.0, q, v, law.init())
    np.testing.assert_allclose(free.command, command.tau - model.gravity(q), atol=1e-12)
    assert np.abs(model.gravity(q)).max() > 1.0  # the effect is not a rounding
    # 0.1 rad off the plan (the law asks for tens of N m), limits of 1 N m and a rate step of
    # 0.5 N m from zero: every entry within both.
    readings = [(q + 0.1, v) for q, v in readings]
    limited = realtime_step(
        law,
        5,
        guard=_guard(model.nv, gravity=True, limits=np.ones(7), rate_step=np.full(7, 0.5)),
    )
    sent = []
    for q, v in readings:
        assert limited.step(q, v) == 0
        sent.append(np.array(limited.command))
    sent = np.array(sent)
    assert np.abs(sent).max() <= 1.0
    assert np.abs(np.diff(sent, axis=0)).max() <= 0.5 + 1e-15
    assert np.abs(sent[0]).max() == 0.5  # the rate step from zero held the first tick
    assert limited.clips == len(readings)


def test_the_envelope_stops_the_tick_and_says_why(fr3):
    """A non-finite reading, a joint too fast (only after speed_ticks ticks in a row), a tool
    outside the band or far from its point: the tick returns the stop's code, sends
    nothing new, and keeps the value."""
    _, setup, controller = fr3
    nv = controller.model.nv
    (q, v), *_ = _readings(controller, 1)

    def first_code(guard, q_, v_, times=1):
        step = realtime_step(controller, 20, guard=guard)
        codes = [step.step(q_, v_) for _ in range(times)]
        return codes, step

    codes, step = first_code(_guard(nv), np.full(7, np.nan), v)
    assert STOPS[codes[0]] == "non_finite_reading"
    assert step.ticks == 0
    fast = v.copy()
    fast[6] = 1.5
    codes, step = first_code(_guard(nv, speed=1.0, speed_ticks=3), q, fast, times=3)
    assert [STOPS[c] for c in codes] == ["running", "running", "joint_speed"]
    assert step.stop_value == pytest.approx(1.5)
    assert step.ticks == 2
    surface = setup.task.surface.compiled()
    frame = controller.model.tool_kinematics().frame_id
    guard = _guard(nv, band=1e-4, surface=surface, delta=setup.task.delta, frame=frame)
    raised = q + np.r_[0.0, -0.01, np.zeros(5)]  # the shoulder 10 mrad back: the flange moves
    phi = setup.task.phi(raised)[0]
    codes, step = first_code(guard, raised, v)
    assert abs(phi) > 1e-3
    assert STOPS[codes[0]] == "band"
    assert step.stop_value == pytest.approx(abs(phi), rel=1e-9)
    far = _guard(nv, tracking=1e-9, surface=surface, delta=setup.task.delta, frame=frame)
    codes, step = first_code(far, q, v)
    assert STOPS[codes[0]] == "tracking"
    assert 1e-9 < step.stop_value < 1e-2


@pytest.mark.parametrize(
    ("entry", "stop", "law_error"),
    [("estimate", "law", "indefinite"), ("stabilizer", "non_finite_command", "")],
)
def test_a_law_that_gives_no_number_sends_nothing(fr3, entry, stop, law_error):
    """A NaN in the law's state: in the estimate the model's mass matrix is no longer
    positive definite (the law stops and says why), in the stabilizer's memory the torque is
    NaN (the guard stops it). Either way the tick sends nothing: the command stays zero."""
    _, _, controller = fr3
    (q, v), *_ = _readings(controller, 1)
    z0 = controller.init()
    z0[0 if entry == "estimate" else controller.num_parameters] = np.nan
    s = controller.trajectory.sample([0.0])
    step = STEP.Realtime(
        controller.model.model,
        controller.compiled(),
        controller.front_end.compiled(),
        _guard(controller.model.nv),
        z0,
        1e-3,
        s.q,
        s.v,
        s.a,
        np.atleast_2d(controller.model.tool_position(q)),
    )
    assert STOPS[step.step(q, v)] == stop
    assert step.law_error == law_error
    assert step.ticks == 0
    assert np.all(np.array(step.command) == 0.0)


def test_the_simulated_driver_raises_the_arms_reflexes(fr3):
    """The simulated arm stops as the Franka does, naming the reflex: a 60 N m step, a torque
    beyond the limit, a NaN; it moves again only after recover()."""
    _, setup, _controller = fr3
    plant = build_plant(load_study("fr3_table_slide").scenario, setup)
    spec = fm.ArmSpec.preset("fr3")
    driver = SimulatedDriver(
        plant, HOME, period=1e-3, spec=spec, compensates_gravity=True, paced=False
    )
    driver.connect()
    for command, reflex in [
        (np.r_[60.0, np.zeros(6)], "controller_torque_discontinuity"),
        (np.r_[np.zeros(4), 12.5, 0.0, 0.0], "tau_J_range_violation"),
        (np.r_[np.nan, np.zeros(6)], "non_finite_command"),
    ]:
        driver.start()
        driver.read()
        driver.send(np.zeros(7))
        driver.read()
        if reflex == "tau_J_range_violation":  # reach 12.5 within the rate limit: 1 N m a tick
            for level in np.arange(1.0, 13.0):
                driver.send(np.r_[np.zeros(4), min(level, 12.5), 0.0, 0.0])
                driver.read()
        with pytest.raises(fm.ArmReflexError, match=reflex) as raised:
            driver.send(command)
        assert raised.value.reflexes == (reflex,)
        with pytest.raises(fm.ArmReflexError, match="call recover"):
            driver.start()
        assert driver.health().errors == (reflex,)
        driver.recover()
        assert driver.health().errors == ()


def test_check_spec_refuses_a_spec_that_is_not_the_arm(fr3):
    _, setup, _ = fr3
    driver = SimulatedDriver(fm.FreePlant(setup.true_arm), HOME, period=1e-3)
    with pytest.raises(fm.SpecMismatchError, match="needs a spec"):
        check_spec(driver, None)
    ur = fm.ArmSpec.preset("ur5e")
    with pytest.raises(fm.SpecMismatchError, match=r"control_period is 0\.002 s") as raised:
        check_spec(driver, ur)
    assert raised.value.figure == "control_period"
    assert raised.value.arm_value == 1e-3


def test_a_drive_on_the_simulated_arm_holds_the_band(fr3):
    """From the home posture: the move, the run and the stop, on the FR3's hardware model,
    unpaced (the simulated arm's clock is its ticks): the run completes in the band, the arm
    is left at rest with a zero command, and the result is a simulated run's."""
    study, setup, controller = fr3
    spec = controller.spec
    driver = SimulatedDriver(
        _franka_plant(study, setup),
        HOME,
        period=1e-3,
        spec=spec,
        model=controller.model,
        compensates_gravity=True,
        paced=False,
    )
    run = drive(driver, controller, duration=1.5, task=setup.task, band=study.band)
    assert run.status == "completed", run.message
    assert run.reflexes == ()
    assert run.phase == "brake"
    summary = run.result.summary(settle_time=0.5, band=study.band)
    assert summary["success"]
    assert summary["band_error_m"] < 5e-4
    assert run.result.t.size == 1501
    assert run.result.status == "completed"
    assert run.sent.shape == (1501, 7)
    assert np.isfinite(run.sent).all()
    # What left is within the spec's limits and rate limit (the guard's 99 %).
    limits = np.array(spec.torque_limits)
    assert np.all(np.abs(run.sent) <= limits)
    assert np.abs(np.diff(run.sent, axis=0)).max() <= 0.99 * spec.torque_rate_limit * 1e-3 + 1e-12
    assert np.abs(driver.true_state[1]).max() < 0.05
    assert np.all(driver.last_command == 0.0)


def test_a_breach_of_the_envelope_stops_cleanly(fr3):
    """A joint-speed bound below the plan's: the run stops in the move, names the check,
    brakes the arm to rest, and keeps no run (it never started)."""
    study, setup, controller = fr3
    driver = SimulatedDriver(
        _franka_plant(study, setup),
        HOME,
        period=1e-3,
        spec=controller.spec,
        model=controller.model,
        compensates_gravity=True,
        paced=False,
    )
    run = drive(
        driver,
        controller,
        duration=1.5,
        task=setup.task,
        envelope=Envelope(max_joint_speed=0.05, speed_ticks=1),
    )
    assert run.status == "stopped"
    assert run.phase == "move"
    assert run.message.startswith("joint_speed: a joint moves at")
    assert run.result is None
    assert np.abs(driver.true_state[1]).max() < 0.05
    assert np.all(driver.last_command == 0.0)


@pytest.mark.slow
@pytest.mark.paced
def test_finemotion_drive_on_the_simulated_arm_writes_a_runs_files(tmp_path):
    out = tmp_path / "drive"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "finemotion",
            "drive",
            "fr3_table_slide",
            "--arm",
            "simulated",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    for name in ("summary.json", "report.md", "clearance.png", "animation.html", "drive.json"):
        assert (out / name).stat().st_size > 0, name
    summary = json.loads((out / "summary.json").read_text())
    row = summary["runs"][0]
    assert row["status"] == "completed"
    assert row["success"]
    assert row["band_error_m"] < 5e-4
    arm = json.loads((out / "drive.json").read_text())
    assert arm["ran_on_the_arm"] is False
    assert arm["dry_run"]["status"] == "completed"
    timing = arm["dry_run"]["timing"]
    assert timing["ticks"] > 1501
    assert timing["step_s"]["p50"] > 0
    assert "## On the arm" in (out / "report.md").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["drive"]


def test_finemotion_drive_refuses_before_it_connects(tmp_path):
    def cli(*args):
        return subprocess.run(
            [sys.executable, "-m", "finemotion", "drive", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )

    done = cli("fr3_table_slide", "--arm", "franka", "--out", str(tmp_path / "x"))
    assert done.returncode == 2
    assert "--arm franka needs --host" in done.stderr
    done = cli("panda_table_slide", "--arm", "simulated", "--out", str(tmp_path / "y"))
    assert done.returncode == 2
    assert "has no [spec]" in done.stderr
    done = cli("fr3_table_slide", "--arm", "simulated", "--controller", "slotine_li")
    assert done.returncode == 2
    assert "its controllers are: fine_motion" in done.stderr
    assert list(tmp_path.iterdir()) == []
    assert REPO.is_dir()
