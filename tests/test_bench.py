"""``finemotion.bench``'s real-time loop and ``finemotion bench --realtime``.

Timing is measured here, never judged: the machine may be loaded, so the tests check the
loop's bookkeeping (periods, deadlines, overruns recomputed from the per-period times),
its run (the same values as ``simulate``, the tool within the band) and its errors.
"""

from __future__ import annotations

import json
import math
import os
import re
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import assert_bitwise_replay

import finemotion as fm
from finemotion.bench import RealtimeRun, format_realtime_table, realtime_loop
from finemotion.bench.process import ProcessSettings, process_settings, realtime_process
from finemotion.bench.ticked import TickedControl
from finemotion.cli import main
from finemotion.controllers import FineMotionController
from finemotion.errors import (
    ConfigError,
    IndefiniteModelError,
    SimulationDivergedError,
    SingularConstraintError,
)
from finemotion.simulation import _ended_by
from finemotion.studies import build_controller, build_plant, build_setup, load_study

RATE = 1000.0
DURATION = 0.2


@pytest.fixture(scope="module")
def run() -> RealtimeRun:
    return realtime_loop("panda", rate=RATE, duration=DURATION, allocation_steps=20)


def simulated(run: RealtimeRun) -> fm.SimulationResult:
    """``simulate`` on the scenario, step, period and backend the real-time run used."""
    config = run.result.config
    scenario = load_study(run.scenario).scenario
    scenario = scenario.with_changes(
        {
            **{key: config[key] for key in ("duration", "dt", "control_period")},
            "settle_time": run.settle_time,
        }
    )
    setup = build_setup(scenario)
    return fm.simulate(
        build_plant(scenario, setup),
        build_controller("fine_motion", scenario, setup),
        duration=config["duration"],
        dt=config["dt"],
        q0=setup.q0,
        control_period=config["control_period"],
        task=setup.task,
        backend=config["backend"],
    )


def test_every_period_runs_once_in_order_after_its_release(run):
    periods = round(DURATION * RATE)
    assert run.periods == periods
    assert run.scenario == "panda_table_slide"
    assert run.period == 1.0 / RATE
    for times in (run.release, run.start, run.control_end, run.end):
        assert times.shape == (periods,)
        assert np.all(np.isfinite(times))
    np.testing.assert_allclose(run.release, np.arange(periods) / RATE, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(run.deadline, run.release + 1.0 / RATE)
    assert np.all(run.start >= run.release)
    assert np.all(run.control_end > run.start)
    assert np.all(run.end > run.control_end)
    assert np.all(run.start[1:] >= run.end[:-1])  # one period's work at a time
    assert run.result.t.size == periods * run.plant_steps + 1
    assert run.result.config["control_period"] == 1.0 / RATE


def test_overruns_and_missed_periods_are_those_of_the_recorded_times(run):
    deadline = run.release + run.period
    assert run.overruns() == int(np.count_nonzero(run.end > deadline))
    assert run.missed() == int(np.count_nonzero(run.start > deadline))
    assert run.missed() <= run.overruns()  # a period that starts late ends late
    summary = run.summary()
    assert summary["overruns"] == run.overruns()
    assert summary["missed"] == run.missed()
    assert summary["periods"] == run.periods
    assert summary["duration_s"] == pytest.approx(DURATION)


def test_step_times_are_positive_and_ordered(run):
    summary = run.summary()
    for key, times in (("control_us", run.control_us()), ("work_us", run.work_us())):
        spread = summary[key]
        assert 0.0 < spread["p50"] <= spread["p99"] <= spread["max"]
        assert spread["max"] == times.max()
        assert spread["p50"] == pytest.approx(np.median(times))
    assert np.all(run.work_us() > run.control_us())
    latency = summary["wake_latency_us"]
    assert 0.0 <= latency["p50"] <= latency["p99"] <= latency["max"]


def test_collections_and_allocations_are_reported(run):
    assert len(run.gc_collections) == 3
    assert all(isinstance(n, int) and n >= 0 for n in run.gc_collections)
    assert 0.0 <= run.gc_longest <= run.gc_time
    assert (run.gc_time == 0.0) == (sum(run.gc_collections) == 0)
    assert run.gc_frozen
    allocation = run.allocation
    assert allocation["steps"] == 20
    # The compiled tick on its own buffers: not one byte, at any of the replayed periods.
    assert allocation["control_peak_bytes"] == allocation["control_peak_bytes_max"] == 0.0
    assert allocation["plant_peak_bytes"] > 0.0
    assert "control step peak 0 B (median; max 0 B)" in format_realtime_table(run.summary())


def test_the_same_measure_sees_what_the_python_step_allocates():
    run = realtime_loop("panda", rate=RATE, duration=0.02, allocation_steps=10, backend="python")
    allocation = run.allocation
    assert allocation["steps"] == 10
    # Its command's arrays alone: six of them, the 7-vectors at 56 B of data each.
    assert allocation["control_peak_bytes"] >= 6 * 7 * 8


def test_the_process_settings_are_applied_and_noted(run):
    assert run.busy_wait == math.inf
    assert run.summary()["busy_wait_s"] == "period"
    process = run.summary()["process"]
    assert set(process) == {"cpu", "mlock", "scheduler"}
    assert run.result.config["realtime"]["process"] == process
    assert process["scheduler"] == "SCHED_OTHER"
    assert process["mlock"] == "locked" or process["mlock"].startswith(("refused: ", "not "))
    assert process["cpu"] == "not pinned"
    table = format_realtime_table(run.summary())
    assert "the loop spins the whole period before each release" in table


def test_the_tool_stays_in_the_band(run):
    outcome = run.outcome()
    assert outcome.success, outcome.reason
    assert run.result.status == "completed"
    assert run.settle_time == 0.0  # the run is shorter than the scenario's settle time
    assert run.band == run.result.delta
    assert run.result.max_abs_phi() < run.band
    assert run.summary()["outcome"]["max_abs_phi_m"] == run.result.max_abs_phi()


def test_the_loop_computes_what_simulate_computes(run):
    assert run.result.config["backend"] == "compiled"
    reference = simulated(run)
    for name in ("t", "q", "v", "tau", "controller_state", "lambda_hat", "u_cs", "S", "phi"):
        assert_bitwise_replay(getattr(run.result, name), getattr(reference, name), name)


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (SimulationDivergedError("boom", time=0.05, reason="test"), "diverged"),
        (
            SingularConstraintError(
                "boom", q=None, condition_number=math.inf, threshold=1e6, partition=None
            ),
            "singular",
        ),
        (IndefiniteModelError("boom", q=None, pivots=None), "indefinite_model"),
        (ConfigError("boom"), "failed"),
    ],
)
def test_a_run_that_fails_ends_there_and_says_so(monkeypatch, error, status):
    step = FineMotionController.step

    def failing(self, t, q, v, z):
        if t >= 0.05 - 1e-12:
            raise error
        return step(self, t, q, v, z)

    monkeypatch.setattr(FineMotionController, "step", failing)
    # The Python step, the one the patch makes fail.
    run = realtime_loop("panda", rate=RATE, duration=DURATION, allocation_steps=5, backend="python")
    assert run.result.config["backend"] == "python"
    assert run.periods == 50
    assert run.result.status == status
    assert "boom" in run.result.message
    assert not run.outcome().success
    assert "FAIL (the run did not complete" in format_realtime_table(run.summary())
    reference = simulated(run)
    assert reference.status == status
    assert_bitwise_replay(run.result.q, reference.q)
    assert_bitwise_replay(run.result.controller_state, reference.controller_state)


def test_a_run_out_of_the_band_says_so(run):
    summary = run.summary()
    summary["outcome"] = {
        **summary["outcome"],
        "success": False,
        "reason": "band error 12 mm after 0 s exceeds 10 mm",
        "band_error_m": 0.012,
    }
    assert "outcome FAIL (band error 12 mm after 0 s exceeds 10 mm)" in format_realtime_table(
        summary
    )


def test_command_prints_the_table_and_the_json(capsys):
    assert main(["bench", "--realtime", "--duration", str(DURATION)]) == 0
    table = capsys.readouterr().out
    for label in ("control step", "control + plant", "wake-up latency"):
        row = next(line for line in table.splitlines() if line.startswith(label))
        p50, p99, largest = (float(x) for x in row.split()[-3:])
        assert 0.0 <= p50 <= p99 <= largest
    overruns = re.search(r"^overruns (\d+) of (\d+) periods", table, re.MULTILINE)
    assert overruns is not None
    assert int(overruns[1]) <= int(overruns[2]) == round(DURATION * RATE)
    assert "outcome success" in table
    assert main(["bench", "--realtime", "--duration", str(DURATION), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["robot"] == "panda"
    assert summary["rate_hz"] == RATE
    assert summary["periods"] == round(DURATION * RATE)
    assert 0 <= summary["missed"] <= summary["overruns"] <= summary["periods"]
    assert summary["outcome"]["success"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--rate", "0"], "rate must be finite and > 0, got 0.0"),
        (["--rate", "-1000"], "rate must be finite and > 0"),
        (["--rate", "inf"], "rate must be finite and > 0"),
        (["--duration", "0"], "duration must be finite and > 0, got 0.0"),
        (["--duration", "-3"], "duration must be finite and > 0"),
        (["--duration", "nan"], "duration must be finite and > 0"),
        (["--duration", "0.0015"], "a whole number of periods >= 1"),
        (["--duration", "1e4"], "exceeds the bound"),
        (["--robot", "kuka"], "robot must be one of paper_arm, ur5, panda"),
        (["--busy-wait", "-1"], "busy_wait must be a number of seconds >= 0"),
        (["--busy-wait", "nan"], "busy_wait must be a number of seconds >= 0"),
        (["--pin", "4096"], "pin must be a CPU this process may run on"),
        (["--pin", "first"], "--pin must be a CPU's number, 'last' or 'none', got 'first'"),
        (["--fifo", "0"], "fifo must be a SCHED_FIFO priority from 1 to 99"),
        (["--fifo", "10"], "fifo needs a busy_wait of at most 0.5 of the period (0.0005 s)"),
        (["--campaign"], "--realtime and --campaign are different benchmarks"),
        (["--robots", "ur5"], "--realtime and --robots are different benchmarks"),
    ],
)
def test_command_refuses_bad_values_before_any_work(monkeypatch, capsys, argv, message):
    def built(*args, **kwargs):
        raise AssertionError("the scenario was built before the arguments were checked")

    monkeypatch.setattr("finemotion.studies.load_study", built)
    assert main(["bench", "--realtime", *argv]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    "option",
    [
        ["--robot", "panda"],
        ["--duration", "3"],
        ["--rate", "500"],
        ["--busy-wait", "0"],
        ["--pin", "0"],
        ["--mlock"],
        ["--fifo", "1"],
    ],
)
def test_realtime_options_need_realtime(capsys, option):
    assert main(["bench", *option]) == 2
    assert f"{option[0]} is an option of `finemotion bench --realtime`" in capsys.readouterr().err


def test_no_mlock_needs_realtime_too(capsys):
    assert main(["bench", "--no-mlock"]) == 2
    assert "--mlock is an option of `finemotion bench --realtime`" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"robot": "kuka"}, "robot"),
        ({"rate": 0.0}, "rate"),
        ({"rate": "fast"}, "rate"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 0.0004}, "duration"),
        ({"rate": 5e-4, "duration": 2000.0}, "duration"),  # 4e6 plant steps in one period
        ({"busy_wait": -1e-4}, "busy_wait"),
        ({"busy_wait": math.nan}, "busy_wait"),
        ({"busy_wait": "long"}, "busy_wait"),
        ({"busy_wait": True}, "busy_wait"),
        ({"pin": 4096}, "pin"),
        ({"pin": -1}, "pin"),
        ({"pin": "first"}, "pin"),
        ({"pin": True}, "pin"),
        ({"mlock": "yes"}, "mlock"),
        ({"fifo": 0}, "fifo"),
        ({"fifo": 100}, "fifo"),
        ({"fifo": 1.5}, "fifo"),
        ({"fifo": 10}, "busy_wait"),  # spinning the whole period
        ({"fifo": 10, "busy_wait": 6e-4}, "busy_wait"),
        ({"allocation_steps": -1}, "allocation_steps"),
        ({"allocation_steps": 1.5}, "allocation_steps"),
        ({"allocation_steps": True}, "allocation_steps"),
    ],
)
def test_realtime_loop_errors(options, name):
    with pytest.raises(ConfigError) as caught:
        realtime_loop(**{"duration": DURATION, **options})
    assert caught.value.name == name


def test_a_loop_that_sleeps_unlocked_keeps_its_books():
    run = realtime_loop("panda", rate=RATE, duration=0.05, busy_wait=0.0, mlock=False)
    assert run.periods == 50
    assert run.busy_wait == 0.0
    assert run.process == {"cpu": "not pinned", "mlock": "off", "scheduler": "SCHED_OTHER"}
    assert run.allocation["control_peak_bytes_max"] == 0.0
    assert np.all(run.start >= run.release)
    assert run.result.status == "completed"
    assert "the loop spins the last 0 ms before each release" in format_realtime_table(
        run.summary()
    )


def _locked_kb() -> int:
    """The process's locked memory [kB] (``VmLck`` in ``/proc/self/status``)."""
    with open("/proc/self/status") as status:
        line = next(line for line in status if line.startswith("VmLck:"))
    return int(line.split()[1])


def test_the_process_settings_are_undone_even_on_error():
    before = os.sched_getaffinity(0)
    locked = _locked_kb()
    cpu = max(before)
    settings = process_settings(pin=cpu, mlock=True, fifo=None)
    assert settings == ProcessSettings(cpu=cpu, mlock=True, fifo=None)
    seen = {}

    def inside() -> None:
        with realtime_process(settings) as notes:
            seen.update(notes, affinity=os.sched_getaffinity(0), locked=_locked_kb())
            raise RuntimeError("inside")

    with pytest.raises(RuntimeError, match="inside"):
        inside()
    assert seen["affinity"] == {cpu}
    assert seen["cpu"] == str(cpu)
    if seen["mlock"] == "locked":
        assert seen["locked"] > locked
    else:
        assert re.fullmatch(r"refused: E[A-Z]+ \(.+\)", seen["mlock"])
    assert os.sched_getaffinity(0) == before
    assert _locked_kb() == locked


def test_a_fifo_class_is_undone_even_on_error():
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    settings = process_settings(pin=None, mlock=False, fifo=1)
    seen = {}

    def inside() -> None:
        with realtime_process(settings) as notes:
            seen.update(notes, policy=os.sched_getscheduler(0))
            raise RuntimeError("inside")

    with pytest.raises(RuntimeError, match="inside"):
        inside()
    if seen["scheduler"] == "SCHED_FIFO 1":
        assert seen["policy"] == os.SCHED_FIFO
    else:  # the system refused it: said, and nothing changed
        assert re.fullmatch(r"SCHED_FIFO refused: E[A-Z]+ \(.+\)", seen["scheduler"])
    assert (os.sched_getscheduler(0), os.sched_getparam(0)) == before


def test_a_loop_that_fails_leaves_the_process_as_it_was(monkeypatch):
    before = os.sched_getaffinity(0)
    locked = _locked_kb()

    def failing(*args, **kwargs):
        assert os.sched_getaffinity(0) == {max(before)}
        raise RuntimeError("not a finemotion error")

    monkeypatch.setattr("finemotion.bench.realtime.run_ticked", failing)
    with pytest.raises(RuntimeError, match="not a finemotion error"):
        realtime_loop("panda", rate=RATE, duration=0.01, pin="last", backend="compiled")
    assert os.sched_getaffinity(0) == before
    assert _locked_kb() == locked


@pytest.mark.parametrize(
    ("code", "law_error", "error", "words"),
    [
        (6, "singular", SingularConstraintError, "J2 is near singular"),
        # The Python step's message, with the tick's value as the smallest pivot.
        (
            6,
            "indefinite",
            IndefiniteModelError,
            "not positive definite (smallest LDL^T pivot 1e+09)",
        ),
        (6, "surface", SimulationDivergedError, "the law stopped (surface)"),
        (1, "", SimulationDivergedError, "non-finite state"),
        (2, "", SimulationDivergedError, "non-finite torque"),
        (7, "", SimulationDivergedError, "past the last tick"),
    ],
)
def test_a_tick_that_stops_is_the_error_the_python_step_raises(run, code, law_error, error, words):
    control = TickedControl.__new__(TickedControl)
    scenario = load_study(run.scenario).scenario
    setup = build_setup(scenario)
    control.controller = build_controller("fine_motion", scenario, setup)
    control.realtime = SimpleNamespace(stop_value=1e9, law_error=law_error)
    found = control.stopped(code, 0.25, setup.q0)
    assert isinstance(found, error)
    assert words in str(found)
    assert _ended_by(found)[0] != "completed"
