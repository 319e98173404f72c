"""Micro-benchmarks of finemotion's hot calls beside the bare Pinocchio calls they need.

Timing lives here, never in the tests. ``finemotion bench`` prints the table;
``finemotion bench --json`` prints the same numbers as JSON.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray
from finemotion.dynamics import slotine_li_regressor
from finemotion.robot import Robot, paper_arm

__all__ = ["BENCH_ROBOTS", "load_bench_robot", "run_benchmarks", "time_call", "time_pair"]

BENCH_ROBOTS = ("paper_arm", "ur5", "panda")
STEP_STUDIES = {
    "paper_arm": "paper_mirror",
    "ur5": "ur5_dome_camera",
    "panda": "panda_pillar_nozzle",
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
    """µs per control step and per plant step, their Pinocchio floors, and a real-time factor.

    The task is the robot's shipped scenario (`STEP_STUDIES`), built by the study
    factory, with the paper's sliding-mode stabilizer, sampled at 1 kHz for 3 s.
    """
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

    control = time_pair(
        lambda: controller.step(t, q, v, z), _floor_control(controller, q, v), min_time=min_time
    )
    plant_step = time_pair(lambda: plant.advance(t, q, v, tau, 1e-3), bare_plant, min_time=min_time)
    step_us = control["us"] + plant_step["us"]
    floor_us = control["pinocchio_us"] + plant_step["pinocchio_us"]
    best = float("inf")
    for _ in range(2):
        start = time.perf_counter()
        simulate(plant, controller, duration=3.0, dt=1e-3, q0=setup.q0, control_period=1e-3)
        best = min(best, time.perf_counter() - start)
    return {
        "control_step": control,
        "plant_step": plant_step,
        "step_us": step_us,
        "pinocchio_floor_us": floor_us,
        "step_ratio": step_us / floor_us,
        "real_time_factor": 3.0 / best,
    }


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
            steps.append(
                f"{robot:<10} control+plant step {calls['step_us']:8.2f} us, Pinocchio floor "
                f"{calls['pinocchio_floor_us']:8.2f} us, ratio {calls['step_ratio']:5.2f}, "
                f"real-time factor (3 s at 1 kHz sampled) {calls['real_time_factor']:6.1f}"
            )
    lines.extend(steps)
    lines.append(
        "pinocchio [us]: the bare calls each needs (regressor: 1 computeJointTorqueRegressor; "
        "slotine_li_regressor: the 3 of the plain polarization; mass_matrix: 1 crba). "
        "_kernel: finemotion.slotine_li_regressor(model, data, ...) without argument checks. "
        "control_step: FineMotionController.step (sliding mode, adaptation, multiplier from "
        "theta_hat, the scenario's gains: the paper's on the paper arm, plain gradient law; "
        "designed, with the physically consistent projection, on the others); "
        "plant_step: one RK4 step of FreePlant (4 ABA calls)."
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
