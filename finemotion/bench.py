"""Micro-benchmarks of finemotion's hot calls beside the bare Pinocchio calls they need,
and the fine-motion controller run against the wall clock.

Timing lives here, never in the tests. ``finemotion bench`` prints the table;
``finemotion bench --json`` prints the same numbers as JSON. ``finemotion bench
--realtime`` runs [`realtime_loop`][finemotion.bench.realtime_loop]: step times at p50,
p99 and max, overruns, garbage collections and allocations of a 1 kHz loop.
"""

from __future__ import annotations

import gc
import itertools
import math
import platform
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._compiled import step_backend
from finemotion._validation import FloatArray
from finemotion.controllers.controller import Command, Controller
from finemotion.dynamics import slotine_li_regressor
from finemotion.errors import (
    ConfigError,
    FinemotionError,
)
from finemotion.robot import Robot, paper_arm

if TYPE_CHECKING:
    from finemotion.constraint import Constraint
    from finemotion.plants.plant import Plant, PlantStep
    from finemotion.results import Outcome, SimulationResult
    from finemotion.simulation import _Loop

__all__ = [
    "BENCH_ROBOTS",
    "RealtimeRun",
    "format_realtime_table",
    "load_bench_robot",
    "realtime_loop",
    "run_benchmarks",
    "time_call",
    "time_pair",
]

BENCH_ROBOTS = ("paper_arm", "ur5", "panda")
STEP_STUDIES = {
    "paper_arm": "paper_mirror",
    "ur5": "ur5_dome_camera",
    "panda": "panda_table_slide",
}
"""The shipped scenario whose fine-motion task each robot's step benchmark runs."""


def load_bench_robot(name: str) -> Robot:
    """The robot named in a benchmark table: ``paper_arm`` or an example-robot-data name."""
    return paper_arm() if name == "paper_arm" else Robot.from_example(name)


def _calls_per_repeat(fn: Callable[[], object], min_time: float) -> int:
    number = 1
    while True:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        if time.perf_counter() - start >= min_time:
            return number
        number *= 2


def _per_call(fn: Callable[[], object], number: int) -> float:
    start = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - start) / number


def time_call(fn: Callable[[], object], *, min_time: float = 0.05, repeat: int = 5) -> float:
    """Best-of-``repeat`` time of one call of ``fn`` [us], each repeat lasting >= ``min_time`` s."""
    number = _calls_per_repeat(fn, min_time)
    return min(_per_call(fn, number) for _ in range(repeat)) * 1e6


def time_pair(
    ours: Callable[[], object],
    bare: Callable[[], object],
    *,
    min_time: float = 0.05,
    repeat: int = 7,
) -> dict[str, float]:
    """Time ``ours`` against ``bare``, interleaved so that both see the same machine load.

    Returns:
        ``us`` and ``pinocchio_us`` (best of ``repeat``, per call [us]) and their ``ratio``.
    """
    n_ours = _calls_per_repeat(ours, min_time / 2)
    n_bare = _calls_per_repeat(bare, min_time / 2)
    best_ours = best_bare = float("inf")
    for _ in range(repeat):
        best_ours = min(best_ours, _per_call(ours, n_ours))
        best_bare = min(best_bare, _per_call(bare, n_bare))
    return {"us": best_ours * 1e6, "pinocchio_us": best_bare * 1e6, "ratio": best_ours / best_bare}


def _robot_benchmarks(robot: Robot, rng: np.random.Generator, min_time: float) -> dict[str, Any]:
    model = robot.model
    data = model.createData()
    q = robot.random_configuration(rng)
    v, a, v_r, a_r = (rng.standard_normal(robot.nv) for _ in range(4))
    zero = np.zeros(robot.nv)
    v_plus, v_minus = v + v_r, v - v_r
    regressor = pin.computeJointTorqueRegressor

    def bare_regressor() -> None:
        regressor(model, data, q, v, a)

    def bare_three_regressors() -> None:
        regressor(model, data, q, v_plus, zero)
        regressor(model, data, q, v_minus, zero)
        regressor(model, data, q, zero, a_r)

    def bare_crba() -> None:
        pin.crba(model, data, q)

    return {
        "regressor": time_pair(lambda: robot.regressor(q, v, a), bare_regressor, min_time=min_time),
        "slotine_li_regressor": time_pair(
            lambda: robot.slotine_li_regressor(q, v, v_r, a_r),
            bare_three_regressors,
            min_time=min_time,
        ),
        "slotine_li_regressor_kernel": time_pair(
            lambda: slotine_li_regressor(model, data, q, v, v_r, a_r),
            bare_three_regressors,
            min_time=min_time,
        ),
        "mass_matrix": time_pair(lambda: robot.mass_matrix(q), bare_crba, min_time=min_time),
    }


def _floor_control(controller: Any, q: FloatArray, v: FloatArray) -> Callable[[], None]:
    """Only the Pinocchio calls one fine-motion control step makes, on the same inputs."""
    belief = controller.model
    model = belief.model
    data = model.createData()
    frame = belief.tool_kinematics().frame_id
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    regressor = pin.computeJointTorqueRegressor
    rigid_body = belief.num_parameters - belief.nv
    rows = list(belief.parameters[:rigid_body].reshape(-1, 10))
    inertias = model.inertias
    from_parameters = pin.Inertia.FromDynamicParameters
    v1, v2, a = v * 0.5, v * 0.25, v * 0.1
    tau = np.ones(model.nv)
    J = np.ones((controller.constraint.dim, model.nv))
    drift = np.zeros(controller.constraint.dim)

    def calls() -> None:
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, frame)
        pin.getFrameJacobian(model, data, frame, lwa)
        pin.getFrameJacobianTimeVariation(model, data, frame, lwa)
        regressor(model, data, q, v1, a)
        regressor(model, data, q, v2, a)
        for j, row in enumerate(rows, start=1):
            inertias[j] = from_parameters(row)
        pin.crba(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        pin.forwardDynamics(model, data, tau, J, drift, 0.0)

    return calls


def _step_benchmarks(name: str, min_time: float) -> dict[str, Any]:
    """µs per control step and per plant step, their Pinocchio floors, and real-time factors,
    on the Python path and through the compiled step.

    The task is the robot's shipped scenario (`STEP_STUDIES`), built by the study
    factory, with the paper's sliding-mode stabilizer, sampled at 1 kHz for 3 s. The compiled
    step is timed through the calls the tests compare with the Python step
    (``CompiledRun.step`` and ``CompiledRun.advance``, one Python call each); a whole run
    through it makes no Python call per step. On the paper arm, a 3 s run of continuous
    control at dt = 0.25 ms is timed too.
    """
    from finemotion._compiled import compiled_run
    from finemotion.simulation import simulate
    from finemotion.studies import build_controller, build_plant, build_setup, load_study

    study = load_study(STEP_STUDIES[name]).with_changes(
        {"stabilizer.kind": "sliding_mode", "duration": 3.0, "dt": 1e-3, "control_period": 1e-3}
    )
    scenario = study.scenario
    setup = build_setup(scenario)
    controller = build_controller("fine_motion", scenario, setup)
    plant = build_plant(scenario, setup)
    t = 1.0
    controller.prepare([t])
    s = setup.trajectory.evaluate(t)
    q, v = s.q, s.v + 0.01
    z = controller.init()
    tau = controller.step(t, q, v, z)[0].tau
    true_arm = plant.robot
    model = true_arm.model
    data = model.createData()
    damping = true_arm.damping

    def bare_plant() -> None:
        for _ in range(4):
            pin.aba(model, data, q, v, tau - damping)

    floor_control = _floor_control(controller, q, v)
    control = time_pair(lambda: controller.step(t, q, v, z), floor_control, min_time=min_time)
    plant_step = time_pair(lambda: plant.advance(t, q, v, tau, 1e-3), bare_plant, min_time=min_time)
    step_us = control["us"] + plant_step["us"]
    floor_us = control["pinocchio_us"] + plant_step["pinocchio_us"]

    def real_time_factor(backend: str, **kwargs: Any) -> float:
        duration = 3.0
        best = float("inf")
        for _ in range(2):
            start = time.perf_counter()
            simulate(plant, controller, duration=duration, q0=setup.q0, backend=backend, **kwargs)
            best = min(best, time.perf_counter() - start)
        return duration / best

    sampled = {"dt": 1e-3, "control_period": 1e-3}
    out: dict[str, Any] = {
        "control_step": control,
        "plant_step": plant_step,
        "step_us": step_us,
        "pinocchio_floor_us": floor_us,
        "step_ratio": step_us / floor_us,
        "real_time_factor": real_time_factor("python", **sampled),
    }
    compiled, why = compiled_run(
        plant, controller, integrator="rk4", hardware=None, max_velocity=1e3
    )
    if compiled is None:
        out["compiled"] = None
        out["compiled_unavailable"] = why
        return out
    desired = (s.q, s.v, s.a)
    # Two estimates in turn: the compiled law projects an estimate once and reuses it for the
    # same z, which a run never asks twice in a row.
    other = z.copy()
    other[0] *= 1.0 + 1e-9
    states = itertools.cycle((z, other))
    compiled_control = time_pair(
        lambda: compiled.step(q, v, next(states), desired), floor_control, min_time=min_time
    )
    compiled_plant = time_pair(
        lambda: compiled.advance(t, q, v, tau, 1e-3), bare_plant, min_time=min_time
    )
    compiled_us = compiled_control["us"] + compiled_plant["us"]
    floor_us = compiled_control["pinocchio_us"] + compiled_plant["pinocchio_us"]
    out["compiled"] = {
        "control_step": compiled_control,
        "plant_step": compiled_plant,
        "step_us": compiled_us,
        "pinocchio_floor_us": floor_us,
        "step_ratio": compiled_us / floor_us,
        "real_time_factor": real_time_factor("compiled", **sampled),
    }
    if name == "paper_arm":
        continuous = {"dt": 2.5e-4, "control_period": None}
        out["continuous_real_time_factor"] = real_time_factor("python", **continuous)
        out["compiled"]["continuous_real_time_factor"] = real_time_factor("compiled", **continuous)
    return out


def run_benchmarks(
    robots: tuple[str, ...] = BENCH_ROBOTS,
    *,
    min_time: float = 0.05,
    seed: int = 0,
    steps: bool = True,
) -> dict[str, Any]:
    """Run every benchmark and return the nested dict that ``--json`` prints.

    Each entry holds ``us`` (finemotion's call), ``pinocchio_us`` (the bare Pinocchio
    calls it needs: one ``computeJointTorqueRegressor`` for ``regressor``, three for
    ``slotine_li_regressor`` (the polarization of the Theory page) and one ``crba`` for
    ``mass_matrix``) and their ``ratio``. ``slotine_li_regressor`` is the checked
    ``Robot`` method; ``slotine_li_regressor_kernel`` is
    [`finemotion.slotine_li_regressor`][finemotion.slotine_li_regressor] on a model and data,
    without argument
    checks, as a control loop calls it.
    """
    rng = np.random.default_rng(seed)
    results: dict[str, Any] = {
        "python": platform.python_version(),
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "machine": platform.machine(),
        "step_backend": step_backend(),
        "robots": {},
    }
    for name in robots:
        entry = _robot_benchmarks(load_bench_robot(name), rng, min_time)
        if name in STEP_STUDIES and steps:
            entry.update(_step_benchmarks(name, min_time))
        results["robots"][name] = entry
    return results


def format_table(results: dict[str, Any]) -> str:
    """The benchmark results as a plain-text table."""
    lines = [
        f"python {results['python']}, pinocchio {results['pinocchio']}, numpy {results['numpy']}",
        f"step backend: {results['step_backend']}",
        f"{'robot':<10} {'call':<28} {'finemotion [us]':>16} {'pinocchio [us]':>15} {'ratio':>7}",
    ]
    steps = []
    for robot, calls in results["robots"].items():
        for call, entry in calls.items():
            if not isinstance(entry, dict) or "us" not in entry:
                continue
            lines.append(
                f"{robot:<10} {call:<28} {entry['us']:>16.2f} {entry['pinocchio_us']:>15.2f} "
                f"{entry['ratio']:>7.2f}"
            )
        if "step_us" in calls:
            runs = [("python", calls)]
            if calls.get("compiled"):
                runs.append(("compiled", calls["compiled"]))
            for backend, entry in runs:
                line = (
                    f"{robot:<10} {backend:<8} control+plant step {entry['step_us']:8.2f} us, "
                    f"Pinocchio floor {entry['pinocchio_floor_us']:8.2f} us, ratio "
                    f"{entry['step_ratio']:5.2f}, real-time factor (3 s at 1 kHz sampled) "
                    f"{entry['real_time_factor']:6.1f}"
                )
                if "continuous_real_time_factor" in entry:
                    line += (
                        ", (3 s continuous at dt = 0.25 ms) "
                        f"{entry['continuous_real_time_factor']:6.1f}"
                    )
                steps.append(line)
            if "compiled_unavailable" in calls:
                steps.append(f"{robot:<10} compiled: not run, {calls['compiled_unavailable']}")
    lines.extend(steps)
    lines.append(
        "pinocchio [us]: the bare calls each needs (regressor: 1 computeJointTorqueRegressor; "
        "slotine_li_regressor: the 3 of the plain polarization; mass_matrix: 1 crba). "
        "_kernel: finemotion.slotine_li_regressor(model, data, ...) without argument checks. "
        "control_step: FineMotionController.step (sliding mode, adaptation, multiplier from "
        "theta_hat, the scenario's gains: the paper's on the paper arm, plain gradient law; "
        "designed, with the physically consistent projection, on the others); "
        "plant_step: one RK4 step of FreePlant (4 ABA calls). "
        "python: the reference implementation; compiled: finemotion._step (one Python call "
        "per control step and per plant step here; none per step in a whole run)."
    )
    return "\n".join(lines)


def campaign_throughput(
    *,
    samples: int = 24,
    workers: tuple[int, ...] = (1, 2),
    executors: tuple[str, ...] = ("local", "dask"),
    campaign: str = "paper_claim",
) -> dict[str, Any]:
    """Conditions per minute of a shipped campaign, per executor and number of workers.

    Each executor is started and the ``samples`` conditions are run twice: the first pass
    warms the workers up (they import finemotion and plan each scenario once, the
    steady state of a long campaign), the second is timed. A condition is one run of each
    of the campaign's controllers.
    """
    from finemotion.studies import load_study, open_executor, run_study

    base = load_study(campaign)
    timed = base.with_samples(samples)
    out: dict[str, Any] = {
        "campaign": campaign,
        "samples": samples,
        "controllers": len(base.controllers),
        "rates": {},
    }
    for name in executors:
        for count in workers:
            with open_executor(name, count) as pool:
                started = time.perf_counter()
                run_study(timed, executor=pool, progress=False)
                warm_up = time.perf_counter() - started
                started = time.perf_counter()
                run_study(timed, executor=pool, progress=False)
                elapsed = time.perf_counter() - started
            out["rates"][f"{name}/{count}"] = {
                "conditions_per_minute": 60.0 * samples / elapsed,
                "elapsed_s": elapsed,
                "warm_up_s": warm_up,
            }
    rates = out["rates"]
    for name in executors:
        one, two = rates.get(f"{name}/1"), rates.get(f"{name}/2")
        if one and two:
            out[f"{name}_speedup_1_to_2"] = (
                two["conditions_per_minute"] / one["conditions_per_minute"]
            )
    if "local/2" in rates and "dask/2" in rates:
        out["dask_over_local_2_workers"] = (
            rates["dask/2"]["conditions_per_minute"] / rates["local/2"]["conditions_per_minute"]
        )
    return out


def format_campaign_table(results: dict[str, Any]) -> str:
    """The campaign throughput as a plain-text table."""
    lines = [
        f"campaign {results['campaign']}: {results['samples']} conditions x "
        f"{results['controllers']} controllers per timing",
        f"{'executor/workers':<18} {'conditions/min':>15} {'elapsed [s]':>12} {'warm-up [s]':>12}",
    ]
    for key, entry in results["rates"].items():
        lines.append(
            f"{key:<18} {entry['conditions_per_minute']:>15.1f} {entry['elapsed_s']:>12.2f} "
            f"{entry['warm_up_s']:>12.2f}"
        )
    for key in ("local_speedup_1_to_2", "dask_speedup_1_to_2", "dask_over_local_2_workers"):
        if key in results:
            lines.append(f"{key}: {results[key]:.3f}")
    return "\n".join(lines)


# ---------------------------------------------------------------------- real time

REALTIME_ROBOT = "panda"
"""The arm ``finemotion bench --realtime`` runs by default."""
REALTIME_RATE = 1000.0
"""Its default control rate [Hz]."""
REALTIME_DURATION = 10.0
"""Its default length of wall-clock time [s]."""
BUSY_WAIT = 2e-4
"""The last stretch before each release that the loop spins instead of sleeping [s]."""
ALLOCATION_STEPS = 100
"""Periods replayed under ``tracemalloc`` to measure what a step allocates."""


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
    periods = round(duration * rate)
    if periods < 1 or abs(periods - duration * rate) > 1e-9 * max(1.0, duration * rate):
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


def _wait_until(deadline: float, busy_wait: float) -> None:
    """Sleep until ``busy_wait`` before ``deadline`` (perf_counter time), then spin."""
    remaining = deadline - time.perf_counter()
    if remaining > busy_wait:
        time.sleep(remaining - busy_wait)
    while time.perf_counter() < deadline:
        pass


def realtime_loop(
    robot: str = REALTIME_ROBOT,
    *,
    rate: float = REALTIME_RATE,
    duration: float = REALTIME_DURATION,
    busy_wait: float = BUSY_WAIT,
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
    loop sleeps, then spins the last ``busy_wait`` seconds). Its work is what
    [`simulate`][finemotion.simulate] does in one sampling period, with the same calls on
    the same values: the controller's step on the plant's state, ``z`` one Euler step
    ahead, then the plant's steps under the held torque. The logging writes into arrays
    made before the loop; the [`SimulationResult`][finemotion.SimulationResult] is built
    after it. A period overruns when its work ends after ``(k + 1) / rate``; a late
    period does not shift the later releases.

    Garbage collections during the loop are counted per generation and timed
    (``gc.callbacks``); with ``freeze_gc`` the loop starts after a full collection and
    ``gc.freeze()``, as a real-time process would. What a step allocates is measured
    afterwards under ``tracemalloc`` (too slow to leave on) by replaying
    ``allocation_steps`` periods from the logged states.

    Args:
        robot: one of [`BENCH_ROBOTS`][finemotion.bench.BENCH_ROBOTS].
        rate: the control rate [Hz], > 0.
        duration: the run's wall-clock length [s], > 0, a whole number of periods.
        busy_wait: how long before each release the loop stops sleeping and spins [s].
        freeze_gc: collect and freeze the objects made before the loop.
        allocation_steps: periods replayed under ``tracemalloc`` (0: none).
        backend: the step: ``"compiled"`` (``finemotion._step``, one call for the control
            step and one per plant step, each on the same values as the Python ones),
            ``"python"`` (the reference), or ``"auto"``: compiled when it is built.

    Returns:
        A [`RealtimeRun`][finemotion.bench.RealtimeRun].

    Raises:
        ConfigError: an unknown robot, a non-positive or non-finite rate or duration, a
            duration that is not a whole number of periods, more than
            [`MAX_STEPS`][finemotion.MAX_STEPS] plant steps; raised before anything is built.
    """
    period, periods = _check_realtime(robot, rate, duration)
    busy_wait = check.positive(busy_wait, "busy_wait", allow_zero=True)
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
    from finemotion.simulation import MAX_STEPS, _check_step, _ended_by, _Loop
    from finemotion.studies import build_controller, build_plant, build_setup, load_study

    study = load_study(STEP_STUDIES[robot])
    scenario = study.scenario
    top = scenario.values[""]
    substeps = max(1, math.ceil(period / top["dt"] - 1e-9))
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
    step, advance, used = _realtime_step(controller, plant, times[::substeps], backend)
    loop = _Loop(plant, controller, max_velocity=1e3)
    q = plant.robot.as_configuration(setup.q0, "q0")
    v = np.zeros(plant.robot.nv)
    z = controller.init()
    # Warm-up, outside the clock: the step is a function of (t, q, v, z), so its output
    # is discarded; what it leaves is warm caches.
    warm, _ = step(float(times[0]), q, v, z)
    advance(float(times[0]), q, v, warm.tau, dt)
    logs = _RealtimeLogs(periods, substeps, q, v, z, warm, plant.multiplier_size)
    clock = _PeriodClock(periods, period)
    collections = _Collections()
    status, message = "completed", ""
    if freeze_gc:
        gc.collect()
        gc.freeze()
    gc.callbacks.append(collections)
    try:
        _paced(step, advance, loop, times, q, v, z, logs, clock, busy_wait)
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
        "realtime": {"rate": float(rate), "busy_wait": busy_wait, "freeze_gc": freeze_gc},
        "backend": used,
    }
    result = logs.result(controller, step, plant, times, setup.task, status, message, config)
    allocation = _allocations(step, advance, times, logs, min(allocation_steps, done))
    return RealtimeRun(
        robot=robot,
        scenario=study.name,
        rate=float(rate),
        plant_steps=substeps,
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


_Step = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[Command, FloatArray]]
_Advance = Callable[[float, FloatArray, FloatArray, FloatArray, float], "PlantStep"]


def _realtime_step(
    controller: Controller, plant: Plant, instants: FloatArray, backend: str
) -> tuple[_Step, _Advance, str]:
    """The control step and the plant step the paced loop calls, and which backend they are.

    The compiled ones take the same values and give the same results as
    ``controller.step`` and ``plant.advance`` (tests/test_compiled.py holds them equal).
    """
    from finemotion._compiled import choose_backend
    from finemotion.plants.plant import PlantStep

    compiled = choose_backend(
        backend, plant, controller, integrator="rk4", hardware=None, max_velocity=1e3
    )
    if compiled is None:
        controller.prepare(instants)
        return controller.step, plant.advance, "python"
    samples = controller.trajectory.sample(instants)
    desired = {float(t): (samples.q[i], samples.v[i], samples.a[i]) for i, t in enumerate(instants)}
    kernel = compiled.kernel
    no_multiplier, no_force = np.zeros(plant.multiplier_size), np.zeros(3)

    def step(t: float, q: FloatArray, v: FloatArray, z: FloatArray) -> tuple[Command, FloatArray]:
        tau, lambda_hat, u_cs, S, error, condition, z_dot = kernel.step(q, v, z, *desired[t])
        return Command(tau, lambda_hat, u_cs, S, error, condition), z_dot

    def advance(t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float) -> PlantStep:
        q_next, v_next = kernel.advance(t, q, v, tau, h)
        return PlantStep(q_next, v_next, no_multiplier, no_force)

    return step, advance, "compiled"


class _PeriodClock:
    """Each period's release, start, end of control and end of work [s from the origin]."""

    def __init__(self, periods: int, period: float) -> None:
        self.period = period
        self.release = np.arange(periods) * period
        self.start = np.full(periods, np.nan)
        self.control_end = np.full(periods, np.nan)
        self.end = np.full(periods, np.nan)
        self.done = 0


class _RealtimeLogs:
    """What the paced loop computes, written into arrays made before it starts.

    Per plant step ``i``: ``q``, ``v`` (row ``i + 1`` after the step), the plant's
    multiplier and contact force; per period ``k``: ``z`` at its start (row ``k``) and
    one Euler step on (row ``k + 1``), and the command.
    ``rows`` counts the plant steps [`simulate`][finemotion.simulate] would have logged.
    """

    def __init__(
        self,
        periods: int,
        substeps: int,
        q: FloatArray,
        v: FloatArray,
        z: FloatArray,
        command: Command,
        plant_m: int,
    ) -> None:
        n = periods * substeps
        self.substeps = substeps
        self.q = np.empty((n + 1, q.size))
        self.v = np.empty((n + 1, v.size))
        self.q[0], self.v[0] = q, v
        self.z = np.empty((periods + 1, z.size))
        self.fields = [np.empty((periods, np.size(f))) for f in command[:5]]
        self.condition = np.empty(periods)
        self.multiplier = np.zeros((n, plant_m))
        self.contact = np.zeros((n, 3))
        self.rows = 0

    def command(self, k: int, z: FloatArray, z_next: FloatArray, command: Command) -> None:
        self.z[k], self.z[k + 1] = z, z_next
        tau, lambda_hat, u_cs, S, tracking_error, condition = command
        fields = self.fields
        fields[0][k] = tau
        fields[1][k] = lambda_hat
        fields[2][k] = u_cs
        fields[3][k] = S
        fields[4][k] = tracking_error
        self.condition[k] = condition

    def state(self, i: int, stepped: PlantStep) -> None:
        self.q[i + 1] = stepped.q
        self.v[i + 1] = stepped.v
        self.multiplier[i] = stepped.multiplier
        self.contact[i] = stepped.contact_force

    def result(
        self,
        controller: Controller,
        step: _Step,
        plant: Plant,
        times: FloatArray,
        task: Constraint,
        status: str,
        message: str,
        config: dict[str, Any],
    ) -> SimulationResult:
        """The [`SimulationResult`][finemotion.SimulationResult] ``simulate`` would return:
        the same rows, then (after a completed run) the final sample with its command."""
        from finemotion.simulation import _Log, _measure

        robot = plant.robot
        log = _Log(robot.nq, robot.nv, controller, plant)
        stamps = times.tolist()
        command = None
        for i in range(self.rows):
            k, j = divmod(i, self.substeps)
            if j == 0 or command is None:
                f = self.fields
                command = Command(
                    f[0][k], f[1][k], f[2][k], f[3][k], f[4][k], float(self.condition[k])
                )
            # simulate logs z at a period's first step, z one Euler step on at the others.
            row = (self.q[i], self.v[i], self.z[k if j == 0 else k + 1], command)
            log.write(stamps[i], *row, self.multiplier[i], self.contact[i])
        if status == "completed":
            n = self.rows
            t, q, v, z = stamps[n], self.q[n], self.v[n], self.z[n // self.substeps]
            command, _ = step(t, q, v, z)
            _, multiplier = plant.acceleration(t, q, v, command.tau)
            log.write(t, q, v, z, command, multiplier, plant.contact_force())
        return _measure(log.stack(), plant, controller, task, status, message, config)


def _paced(
    step: _Step,
    advance: _Advance,
    loop: _Loop,
    times: FloatArray,
    q: FloatArray,
    v: FloatArray,
    z: FloatArray,
    logs: _RealtimeLogs,
    clock: _PeriodClock,
    busy_wait: float,
) -> None:
    """The loop against the wall clock, from ``(q, v, z)`` at ``times[0]``.

    Each period does what ``simulate``'s sampled loop does in one: ``step`` at the
    sampling instant, ``z + (substeps dt) z_dot``, then ``substeps`` plant steps under the
    held torque, each followed by the divergence check.
    """
    check_state = loop.check
    now = time.perf_counter
    stamps = times.tolist()
    substeps = logs.substeps
    dt = stamps[1]
    held = substeps * dt
    period = clock.period
    release, start, control_end, end = clock.release, clock.start, clock.control_end, clock.end
    origin = now() + period  # the first release, one period ahead
    for k in range(release.size):
        due = origin + k * period
        _wait_until(due, busy_wait)
        began = now()
        i = k * substeps
        command, z_dot = step(stamps[i], q, v, z)
        z_next = z + held * z_dot
        controlled = now()
        logs.command(k, z, z_next, command)
        tau = command.tau
        for _ in range(substeps):
            logs.rows = i + 1  # simulate logs the sample at t_i once the plant steps from it
            stepped = advance(stamps[i], q, v, tau, dt)
            q, v = stepped.q, stepped.v
            logs.state(i, stepped)
            check_state(stamps[i + 1], q, v)
            i += 1
        z = z_next
        ended = now()
        release[k] = due - origin  # as rounded from the same origin: start >= release
        start[k] = began - origin
        control_end[k] = controlled - origin
        end[k] = ended - origin
        clock.done = k + 1


def _allocations(
    step: _Step, advance: _Advance, times: FloatArray, logs: _RealtimeLogs, steps: int
) -> dict[str, float]:
    """Bytes the controller's step and the period's plant steps allocate, under
    ``tracemalloc``, replaying the first ``steps`` periods from the logged states."""
    if steps == 0:
        return {
            "steps": 0,
            "control_peak_bytes": math.nan,
            "control_peak_bytes_max": math.nan,
            "plant_peak_bytes": math.nan,
        }
    stamps = times.tolist()
    substeps = logs.substeps
    dt = stamps[1]
    held = substeps * dt
    control = np.empty(steps)
    plant_peak = np.empty(steps)
    traced = tracemalloc.get_traced_memory
    already = tracemalloc.is_tracing()  # a caller's tracing (python -X tracemalloc) stays on
    if not already:
        tracemalloc.start()
    try:
        for k in range(steps):
            i = k * substeps
            q, v, z = logs.q[i], logs.v[i], logs.z[k]
            tracemalloc.reset_peak()
            before = traced()[0]
            command, z_dot = step(stamps[i], q, v, z)
            z_next = z + held * z_dot
            control[k] = traced()[1] - before
            tau = command.tau
            del command, z_dot, z_next
            tracemalloc.reset_peak()
            before = traced()[0]
            for j in range(substeps):
                stepped = advance(stamps[i + j], q, v, tau, dt)
                q, v = stepped.q, stepped.v
            plant_peak[k] = traced()[1] - before
    finally:
        if not already:
            tracemalloc.stop()
    return {
        "steps": steps,
        "control_peak_bytes": float(np.median(control)),
        "control_peak_bytes_max": float(control.max()),
        "plant_peak_bytes": float(np.median(plant_peak)),
    }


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
    lines.append(
        f"garbage collections {counts[0]}/{counts[1]}/{counts[2]} (generation 0/1/2), "
        f"{gc_stats['time_ms']:.3f} ms in all, longest {gc_stats['longest_us']:.1f} us"
        + ("; the setup's objects frozen (gc.freeze)" if gc_stats["frozen"] else "")
    )
    if allocation["steps"]:
        lines.append(
            f"allocation (tracemalloc, {allocation['steps']} periods replayed): control step "
            f"peak {allocation['control_peak_bytes'] / 1e3:.1f} kB (median; max "
            f"{allocation['control_peak_bytes_max'] / 1e3:.1f} kB), plant steps "
            f"{allocation['plant_peak_bytes'] / 1e3:.1f} kB"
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
