"""The fine-motion controller run against the wall clock, as a real controller would.

[`realtime_loop`][finemotion.bench.realtime_loop] runs the sampled loop of
[`finemotion.loop`][finemotion.loop] with a [`WallClock`][finemotion.loop.WallClock] (on the
compiled step, its allocation-free form: [`finemotion.bench.ticked`][finemotion.bench.ticked]),
spinning to each release, its memory locked
([`finemotion.bench.process`][finemotion.bench.process]): step
times at p50, p99 and max, overruns, garbage collections and allocations of a 1 kHz loop.
"""

from __future__ import annotations

import contextlib
import gc
import math
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.bench.allocations import step_allocations, tick_allocations
from finemotion.bench.arms import STEP_STUDIES
from finemotion.bench.process import process_settings, realtime_process
from finemotion.bench.ticked import Advance, TickedControl, TickedRows, run_ticked
from finemotion.errors import ConfigError, FinemotionError
from finemotion.loop import RunLog, WallClock, run_sampled

if TYPE_CHECKING:
    from finemotion.controllers.controller import Controller
    from finemotion.plants.plant import Plant
    from finemotion.results import Outcome, SimulationResult

__all__ = [
    "ALLOCATION_STEPS",
    "BUSY_WAIT",
    "FIFO_SPIN",
    "REALTIME_DURATION",
    "REALTIME_RATE",
    "REALTIME_ROBOT",
    "RealtimeRun",
    "format_realtime_table",
    "realtime_loop",
]

REALTIME_ROBOT = "panda"
"""The arm ``finemotion bench --realtime`` runs by default."""
REALTIME_RATE = 1000.0
"""Its default control rate [Hz]."""
REALTIME_DURATION = 10.0
"""Its default length of wall-clock time [s]."""
BUSY_WAIT = math.inf
"""The last stretch before each release that the loop spins instead of sleeping [s]: all of
it (a thread that sleeps wakes on cold caches; ``docs/real_hardware.md`` has the numbers)."""
FIFO_SPIN = 0.5
"""Under ``SCHED_FIFO`` the loop may spin at most this share of the period."""
ALLOCATION_STEPS = 100
"""Periods replayed under ``tracemalloc`` to measure what a step allocates."""
MAX_VELOCITY = 1e3
"""A joint speed beyond this ends the run [rad/s] (``simulate``'s default)."""


class _Collections:
    """A ``gc.callbacks`` hook: collections per generation and the time they took."""

    def __init__(self) -> None:
        self.counts = [0, 0, 0]
        self.total = 0.0
        self.longest = 0.0
        self._began = 0.0

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        now = time.perf_counter()
        if phase == "start":
            self._began = now
            return
        took = now - self._began
        self.counts[info["generation"]] += 1
        self.total += took
        self.longest = max(self.longest, took)


@dataclass(frozen=True, eq=False)
class RealtimeRun:
    """One [`realtime_loop`][finemotion.bench.realtime_loop]: its wall-clock times, its
    garbage collections, what a step allocates, and the run itself.

    Times are seconds from the loop's start, one entry per control period (``N`` periods).

    Attributes:
        robot: the arm's name in [`BENCH_ROBOTS`][finemotion.bench.BENCH_ROBOTS].
        scenario: the shipped scenario whose task ran.
        rate: the control rate [Hz]; the period is ``1 / rate``.
        plant_steps: RK4 steps of the plant per period.
        busy_wait: how long before each release the loop spun [s] (``inf``: all the time).
        process: what the loop ran under, in words: ``cpu``, ``mlock``, ``scheduler``
            ([`realtime_process`][finemotion.bench.process.realtime_process]).
        release: when each period's work was due to start, ``k / rate``, shape (N,) [s].
        start: when it started (after the wait), (N,) [s].
        control_end: when the controller's step and its state update were done, (N,) [s].
        end: when the whole period's work (control and plant) was done, (N,) [s].
        gc_collections: collections during the loop per generation (0, 1, 2).
        gc_time: their total time [s].
        gc_longest: the longest one [s].
        gc_frozen: whether the objects made before the loop were moved out of the
            collector's reach (``gc.freeze``).
        allocation: bytes a step allocates, measured under ``tracemalloc`` on
            [`ALLOCATION_STEPS`][finemotion.bench.ALLOCATION_STEPS] replayed periods:
            ``control_peak_bytes`` (the most the controller's step held at once beyond what
            existed before it, median over the steps), ``control_peak_bytes_max``,
            ``plant_peak_bytes`` (the same for the period's plant steps), ``steps``.
        result: the run as [`simulate`][finemotion.simulate] logs it, with the same values
            as ``simulate`` under sampled control would compute.
        settle_time: from when the band is judged [s] (the scenario's, or 0 when the run is
            shorter).
        band: the band's half-width [m] (the scenario's).
    """

    robot: str
    scenario: str
    rate: float
    plant_steps: int
    busy_wait: float
    process: dict[str, str]
    release: FloatArray
    start: FloatArray
    control_end: FloatArray
    end: FloatArray
    gc_collections: tuple[int, int, int]
    gc_time: float
    gc_longest: float
    gc_frozen: bool
    allocation: dict[str, float]
    result: SimulationResult
    settle_time: float
    band: float

    @property
    def period(self) -> float:
        """The control period ``1 / rate`` [s]."""
        return 1.0 / self.rate

    @property
    def periods(self) -> int:
        """How many periods ran."""
        return int(self.release.size)

    @property
    def deadline(self) -> FloatArray:
        """When each period's work had to be done, ``release + period``, (N,) [s]."""
        return self.release + self.period

    def control_us(self) -> FloatArray:
        """The controller's step and state update, per period, (N,) [us]."""
        return 1e6 * (self.control_end - self.start)

    def work_us(self) -> FloatArray:
        """The whole period's work (control and plant), per period, (N,) [us]."""
        return 1e6 * (self.end - self.start)

    def wake_latency_us(self) -> FloatArray:
        """How late each period's work started after its release, (N,) [us]."""
        return 1e6 * (self.start - self.release)

    def overruns(self) -> int:
        """Periods whose work ended after their deadline."""
        return int(np.count_nonzero(self.end > self.deadline))

    def missed(self) -> int:
        """Periods whose work started after their deadline (the previous ones ran over)."""
        return int(np.count_nonzero(self.start > self.deadline))

    def outcome(self) -> Outcome:
        """The run's verdict ([`SimulationResult.outcome`][finemotion.SimulationResult.outcome])."""
        return self.result.outcome(settle_time=self.settle_time, band=self.band)

    def summary(self) -> dict[str, Any]:
        """The numbers ``finemotion bench --realtime --json`` prints."""
        outcome = self.outcome()
        return {
            "python": platform.python_version(),
            "pinocchio": pin.__version__,
            "numpy": np.__version__,
            "machine": platform.machine(),
            "robot": self.robot,
            "scenario": self.scenario,
            "backend": self.result.config["backend"],
            "rate_hz": self.rate,
            "period_us": 1e6 * self.period,
            "duration_s": self.periods * self.period,
            "periods": self.periods,
            "plant_steps_per_period": self.plant_steps,
            "busy_wait_s": self.busy_wait if math.isfinite(self.busy_wait) else "period",
            "process": dict(self.process),
            "control_us": _spread(self.control_us()),
            "work_us": _spread(self.work_us()),
            "wake_latency_us": _spread(self.wake_latency_us()),
            "overruns": self.overruns(),
            "missed": self.missed(),
            "gc": {
                "collections": list(self.gc_collections),
                "time_ms": 1e3 * self.gc_time,
                "longest_us": 1e6 * self.gc_longest,
                "frozen": self.gc_frozen,
            },
            "allocation": dict(self.allocation),
            "outcome": {**outcome.as_dict(), "max_abs_phi_m": self.result.max_abs_phi()},
        }


def _spread(us: FloatArray) -> dict[str, float]:
    """p50, p99 and max of per-period times [us]."""
    if not us.size:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan}
    p50, p99 = np.percentile(us, [50.0, 99.0])
    return {"p50": float(p50), "p99": float(p99), "max": float(us.max())}


def _check_realtime(robot: str, rate: float, duration: float) -> tuple[float, int]:
    """The period [s] and the number of periods, or a ConfigError naming what is allowed."""
    from finemotion.simulation import MAX_STEPS

    if robot not in STEP_STUDIES:
        raise ConfigError(
            f"robot must be one of {', '.join(STEP_STUDIES)} (the arms with a shipped "
            f"scenario), got {robot!r}",
            name="robot",
            value=robot,
        )
    rate = check.positive(rate, "rate")
    duration = check.positive(duration, "duration")
    whole = check.whole_multiple(duration * rate, 1.0)
    periods = 0 if whole is None else whole
    if whole is None:
        raise ConfigError(
            f"duration x rate must be a whole number of periods >= 1, got {duration:g} s x "
            f"{rate:g} Hz = {duration * rate:g}",
            name="duration",
            value=duration,
        )
    if periods > MAX_STEPS:
        raise ConfigError(
            f"duration x rate = {periods:,} periods exceeds the bound of {MAX_STEPS:,}: "
            f"shorten the duration ({duration:g} s)",
            name="duration",
            value=duration,
        )
    return 1.0 / rate, periods


def realtime_loop(
    robot: str = REALTIME_ROBOT,
    *,
    rate: float = REALTIME_RATE,
    duration: float = REALTIME_DURATION,
    busy_wait: float = BUSY_WAIT,
    pin: int | str | None = None,
    mlock: bool = True,
    fifo: int | None = None,
    freeze_gc: bool = True,
    allocation_steps: int = ALLOCATION_STEPS,
    backend: str = "auto",
) -> RealtimeRun:
    """Run the fine-motion controller against the wall clock, as a real controller would.

    The task is the robot's shipped scenario (`STEP_STUDIES`), built by the study
    factory, with the controller sampled at ``rate`` (its designed gains and its
    designed stabilizer at that period) and the scenario's true arm as the plant, whose
    step is the scenario's ``dt`` or shorter, a whole fraction of the period. The path
    keeps its shipped length: a run longer than the scenario moves along it slower.

    Each period ``k`` is released at ``k / rate`` seconds after the loop's start (the
    loop sleeps, then spins the last ``busy_wait`` seconds; by default it spins the whole
    period). Its work is what [`simulate`][finemotion.simulate] does in one sampling period,
    with the same calls on the same values: the controller's step on the plant's state,
    ``z`` one Euler step ahead, then the plant's steps under the held torque. The compiled
    control step is the extension's real-time step
    ([`TickedControl`][finemotion.bench.ticked.TickedControl]): the plant's state copied into
    its buffers, one call, the command a view of its output, nothing allocated. The logging
    writes into arrays made before the loop; the
    [`SimulationResult`][finemotion.SimulationResult] is built after it. A period overruns
    when its work ends after ``(k + 1) / rate``; a late period does not shift the later
    releases.

    For the loop, and only for it, the process's memory is locked in RAM and, if asked, the
    thread is pinned to one CPU and runs under ``SCHED_FIFO``
    ([`realtime_process`][finemotion.bench.process.realtime_process]); what the system
    refuses is noted in the summary. Garbage collections during the loop are counted per
    generation and timed (``gc.callbacks``); with ``freeze_gc`` the loop starts after a full
    collection and ``gc.freeze()``, as a real-time process would. What a step allocates is
    measured afterwards under ``tracemalloc`` (too slow to leave on) by replaying
    ``allocation_steps`` periods from the logged states.

    Args:
        robot: one of [`BENCH_ROBOTS`][finemotion.bench.BENCH_ROBOTS].
        rate: the control rate [Hz], > 0.
        duration: the run's wall-clock length [s], > 0, a whole number of periods.
        busy_wait: how long before each release the loop stops sleeping and spins [s], >= 0
            (``inf``, the default, or a period or more: it never sleeps).
        pin: the CPU the loop's thread runs on: one the process may run on, ``"last"`` (the
            last of them) or ``None`` (the default: not pinned; on a loaded machine a pinned
            thread waits for its CPU where an unpinned one moves to the idle one).
        mlock: lock the process's memory (``mlockall``) during the loop.
        fifo: run the loop's thread under ``SCHED_FIFO`` at this priority (1 to 99 on Linux),
            or ``None`` (the default time-sharing class); with a ``busy_wait`` of at most
            `FIFO_SPIN` of the period, as the kernel throttles a real-time thread that spins.
        freeze_gc: collect and freeze the objects made before the loop.
        allocation_steps: periods replayed under ``tracemalloc`` (0: none).
        backend: the step: ``"compiled"`` (``finemotion._step``: the real-time step for the
            controller, one call per plant step, each on the same values as the Python ones),
            ``"python"`` (the reference), or ``"auto"``: compiled when it is built.

    Returns:
        A [`RealtimeRun`][finemotion.bench.RealtimeRun].

    Raises:
        ConfigError: an unknown robot, a non-positive or non-finite rate or duration, a
            duration that is not a whole number of periods, more than
            [`MAX_STEPS`][finemotion.MAX_STEPS] plant steps, a negative busy wait, a CPU the
            process may not run on, a priority out of range or a priority with a busy wait
            beyond `FIFO_SPIN` of the period; raised before anything is built.
    """
    period, periods = _check_realtime(robot, rate, duration)
    busy_wait = _check_busy_wait(busy_wait)
    settings = process_settings(pin=pin, mlock=mlock, fifo=fifo)
    if fifo is not None and busy_wait > FIFO_SPIN * period:
        raise ConfigError(
            f"fifo needs a busy_wait of at most {FIFO_SPIN:g} of the period "
            f"({FIFO_SPIN * period:g} s), got {busy_wait:g} s: the kernel throttles a SCHED_FIFO "
            "thread that keeps its CPU (sched_rt_runtime_us, 50 ms of each second); give "
            "busy_wait=2e-4",
            name="busy_wait",
            value=busy_wait,
        )
    if isinstance(allocation_steps, bool) or not isinstance(allocation_steps, int):
        raise ConfigError(
            f"allocation_steps must be an integer >= 0, got {allocation_steps!r}",
            name="allocation_steps",
            value=allocation_steps,
        )
    if allocation_steps < 0:
        raise ConfigError(
            f"allocation_steps must be >= 0, got {allocation_steps}",
            name="allocation_steps",
            value=allocation_steps,
        )
    from finemotion._compiled import choose_backend
    from finemotion.simulation import MAX_STEPS, _check_step, _ended_by, _measure
    from finemotion.studies import build_controller, build_plant, build_setup, load_study

    study = load_study(STEP_STUDIES[robot])
    scenario = study.scenario
    top = scenario.values[""]
    substeps = check.steps_of(period, top["dt"])
    if periods * substeps > MAX_STEPS:
        raise ConfigError(
            f"{periods:,} periods of {substeps:,} plant steps (dt = {top['dt']:g} s) exceed the "
            f"bound of {MAX_STEPS:,} steps: shorten the duration ({duration:g} s) or raise the "
            f"rate ({rate:g} Hz)",
            name="duration",
            value=duration,
        )
    dt = period / substeps
    run_time = periods * period
    speed = scenario.values["path"]["speed"] * min(1.0, top["duration"] / run_time)
    settle = top["settle_time"] if top["settle_time"] < run_time else 0.0
    scenario = scenario.with_changes(
        {
            "duration": run_time,
            "dt": dt,
            "control_period": period,
            "path.speed": speed,
            "settle_time": settle,  # a short paced run is judged from its start
        }
    )
    setup = build_setup(scenario)
    controller = build_controller("fine_motion", scenario, setup)
    plant = build_plant(scenario, setup)
    _check_step(controller, plant, dt, period, "rk4")
    times = np.arange(periods * substeps + 1) * dt
    compiled = choose_backend(
        backend, plant, controller, integrator="rk4", hardware=None, max_velocity=MAX_VELOCITY
    )
    q = plant.robot.as_configuration(setup.q0, "q0")
    v = np.zeros(plant.robot.nv)
    clock = WallClock(periods, period, busy_wait)
    collections = _Collections()
    status, message = "completed", ""
    with realtime_process(settings) as process:
        if compiled is None:
            paced = _python_loop(controller, plant, times, substeps, q, v, clock)
        else:
            paced = _ticked_loop(controller, compiled.kernel.advance, times, substeps, q, v, clock)
        if freeze_gc:
            gc.collect()
            gc.freeze()
        gc.callbacks.append(collections)
        try:
            paced.run()
        except (FinemotionError, np.linalg.LinAlgError) as e:
            status, message = _ended_by(e)
        finally:
            gc.callbacks.remove(collections)
            if freeze_gc:
                gc.unfreeze()
    done = clock.done
    config = {
        "plant": plant.describe(),
        "controller": controller.describe(),
        "robot": plant.robot.name,
        "duration": run_time,
        "dt": dt,
        "control_period": period,
        "integrator": "rk4",
        "q0": setup.q0.tolist(),
        "v0": None,
        "task": repr(setup.task),
        "realtime": {
            "rate": float(rate),
            "busy_wait": busy_wait,
            "freeze_gc": freeze_gc,
            "process": dict(process),
        },
        "backend": "python" if compiled is None else "compiled",
    }
    logs = paced.stack()
    result = _measure(logs, plant, controller, setup.task, status, message, config)
    allocation = paced.allocations(logs, min(allocation_steps, done))
    return RealtimeRun(
        robot=robot,
        scenario=study.name,
        rate=float(rate),
        plant_steps=substeps,
        busy_wait=busy_wait,
        process=dict(process),
        release=clock.release[:done],
        start=clock.start[:done],
        control_end=clock.control_end[:done],
        end=clock.end[:done],
        gc_collections=(collections.counts[0], collections.counts[1], collections.counts[2]),
        gc_time=collections.total,
        gc_longest=collections.longest,
        gc_frozen=freeze_gc,
        allocation=allocation,
        result=result,
        settle_time=scenario.settle_time,
        band=scenario.band,
    )


def _check_busy_wait(busy_wait: float) -> float:
    """``busy_wait`` as a float >= 0 (``inf`` allowed), or a ConfigError naming the range."""
    value = math.nan
    if not isinstance(busy_wait, bool):
        with contextlib.suppress(TypeError, ValueError):
            value = float(busy_wait)
    if not value >= 0.0:
        raise ConfigError(
            f"busy_wait must be a number of seconds >= 0 (inf: spin the whole period), got "
            f"{busy_wait!r}",
            name="busy_wait",
            value=busy_wait,
        )
    return value


@dataclass
class _Paced:
    """One backend's paced loop: ``run`` it, then ``stack`` its rows and measure its
    ``allocations``."""

    run: Callable[[], None]
    stack: Callable[[], dict[str, FloatArray]]
    allocations: Callable[[dict[str, FloatArray], int], dict[str, float]]


def _python_loop(
    controller: Controller,
    plant: Plant,
    times: FloatArray,
    substeps: int,
    q: FloatArray,
    v: FloatArray,
    clock: WallClock,
) -> _Paced:
    """The reference: [`run_sampled`][finemotion.loop.run_sampled] on ``controller.step``
    and ``plant.advance``, warmed up."""
    controller.prepare(times[::substeps])
    dt = float(times[1])
    z = controller.init()
    # Warm-up, outside the clock: the step is a function of (t, q, v, z), so its output
    # is discarded; what it leaves is warm caches.
    warm, _ = controller.step(float(times[0]), q, v, z)
    plant.advance(float(times[0]), q, v, warm.tau, dt)
    log = RunLog(controller, plant, times.size, hardware=False)

    def run() -> None:
        run_sampled(
            times,
            q,
            v,
            z,
            h=dt,
            substeps=substeps,
            step=controller.step,
            arm=plant,
            log=log,
            max_velocity=MAX_VELOCITY,
            clock=clock,
        )

    def allocations(logs: dict[str, FloatArray], steps: int) -> dict[str, float]:
        return step_allocations(controller.step, plant, times, logs, substeps, steps)

    return _Paced(run, log.stack, allocations)


def _ticked_loop(
    controller: Controller,
    advance: Advance,
    times: FloatArray,
    substeps: int,
    q: FloatArray,
    v: FloatArray,
    clock: WallClock,
) -> _Paced:
    """The compiled loop: [`run_ticked`][finemotion.bench.ticked.run_ticked] on the
    extension's real-time step and the compiled plant step, warmed up."""
    from finemotion._extension import STEP

    instants = times[::substeps]
    dt = float(times[1])
    held = substeps * dt  # simulate's Euler step of z
    control = TickedControl(STEP, controller, instants, held)
    # Warm-up, outside the clock, on a step of its own (a tick moves the step on).
    warm = TickedControl(STEP, controller, instants[:1], held)
    np.copyto(warm.q_in, q)
    np.copyto(warm.v_in, v)
    warm.realtime.tick()
    advance(float(times[0]), q, v, warm.command, dt)
    rows = TickedRows(times, q.size, v.size)

    def run() -> None:
        run_ticked(
            control,
            q,
            v,
            substeps=substeps,
            h=dt,
            advance=advance,
            rows=rows,
            max_velocity=MAX_VELOCITY,
            clock=clock,
        )

    def stack() -> dict[str, FloatArray]:
        return rows.stack(control, substeps, 0)

    def allocations(logs: dict[str, FloatArray], steps: int) -> dict[str, float]:
        replay = TickedControl(STEP, controller, instants[: max(steps, 1)], held)
        warm = TickedControl(STEP, controller, instants[:1], held)
        return tick_allocations(replay, warm, advance, times, logs, substeps, steps)

    return _Paced(run, stack, allocations)


def format_realtime_table(summary: dict[str, Any]) -> str:
    """A [`RealtimeRun.summary`][finemotion.bench.RealtimeRun.summary] as a plain-text table."""
    gc_stats = summary["gc"]
    allocation = summary["allocation"]
    outcome = summary["outcome"]
    counts = gc_stats["collections"]
    lines = [
        f"python {summary['python']}, pinocchio {summary['pinocchio']}, numpy {summary['numpy']}",
        f"{summary['robot']} ({summary['scenario']}), fine-motion controller against the wall "
        f"clock at {summary['rate_hz']:g} Hz for {summary['duration_s']:g} s: "
        f"{summary['periods']} periods of {summary['period_us']:g} us, "
        f"{summary['plant_steps_per_period']} plant steps each, {summary['backend']} step",
        f"{'':<24} {'p50 [us]':>10} {'p99 [us]':>10} {'max [us]':>10}",
    ]
    for key, label in (
        ("control_us", "control step"),
        ("work_us", "control + plant"),
        ("wake_latency_us", "wake-up latency"),
    ):
        spread = summary[key]
        lines.append(
            f"{label:<24} {spread['p50']:>10.1f} {spread['p99']:>10.1f} {spread['max']:>10.1f}"
        )
    lines.append(
        f"overruns {summary['overruns']} of {summary['periods']} periods (work ended after the "
        f"deadline), missed {summary['missed']} (work started after it)"
    )
    process = summary["process"]
    busy = summary["busy_wait_s"]
    waits = "spins the whole period" if busy == "period" else f"spins the last {1e3 * busy:g} ms"
    cpu = process["cpu"]
    lines.append(
        f"process: {'CPU ' + cpu if cpu.isdigit() else cpu}, memory {process['mlock']} "
        f"(mlockall), scheduler {process['scheduler']}; the loop {waits} before each release"
    )
    lines.append(
        f"garbage collections {counts[0]}/{counts[1]}/{counts[2]} (generation 0/1/2), "
        f"{gc_stats['time_ms']:.3f} ms in all, longest {gc_stats['longest_us']:.1f} us"
        + ("; the setup's objects frozen (gc.freeze)" if gc_stats["frozen"] else "")
    )
    if allocation["steps"]:
        lines.append(
            f"allocation (tracemalloc, {allocation['steps']} periods replayed): control step "
            f"peak {allocation['control_peak_bytes']:.0f} B (median; max "
            f"{allocation['control_peak_bytes_max']:.0f} B), plant steps "
            f"{allocation['plant_peak_bytes']:.0f} B"
        )
    verdict = "success" if outcome["success"] else f"FAIL ({outcome['reason']})"
    band = "-" if outcome["band_error_m"] is None else f"{1e3 * outcome['band_error_m']:.3g} mm"
    tracking = (
        "-"
        if outcome["tracking_error_m"] is None
        else f"{1e3 * outcome['tracking_error_m']:.3g} mm"
    )
    lines.append(
        f"outcome {verdict}: {outcome['status']}, band error {band} after "
        f"{outcome['settle_time_s']:g} s (band {1e3 * outcome['band_m']:.3g} mm), max |phi| "
        f"{1e3 * outcome['max_abs_phi_m']:.3g} mm over the run, tracking error {tracking}"
    )
    return "\n".join(lines)
