"""Micro-benchmarks: finemotion's hot calls beside the bare Pinocchio calls they need, and
the control and plant steps of each arm's fine-motion task, on both backends."""

from __future__ import annotations

import itertools
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion._compiled import step_backend
from finemotion._validation import FloatArray
from finemotion.bench.arms import BENCH_HARDWARE, BENCH_ROBOTS, STEP_STUDIES, load_bench_robot
from finemotion.bench.timing import time_pair
from finemotion.dynamics import slotine_li_regressor
from finemotion.hardware import hardware_preset
from finemotion.robot import Robot

__all__ = ["format_table", "run_benchmarks"]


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
    control at dt = 0.25 ms is timed too. The same sampled run through the arm's hardware
    preset (`BENCH_HARDWARE`) is timed on both paths, with its cost against the run without.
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

    def timed(backend: str, **kwargs: Any) -> tuple[float, str]:
        """The real-time factor of a 3 s run (the best of two), and the run's status."""
        duration = 3.0
        best = float("inf")
        for _ in range(2):
            start = time.perf_counter()
            result = simulate(
                plant, controller, duration=duration, q0=setup.q0, backend=backend, **kwargs
            )
            best = min(best, time.perf_counter() - start)
        return duration / best, result.status

    def real_time_factor(backend: str, **kwargs: Any) -> float:
        return timed(backend, **kwargs)[0]

    preset, changes = BENCH_HARDWARE[name]
    hardware = {"hardware": hardware_preset(preset, **changes)[1]}

    def with_hardware(backend: str, ideal: float) -> dict[str, Any]:
        """The run through the preset's hardware; its cost is None when it ended early (a
        shorter run is no measure of a step's cost)."""
        factor, status = timed(backend, **sampled, **hardware)
        cost = ideal / factor if status == "completed" else None
        return {"preset": preset, "status": status, "real_time_factor": factor, "cost": cost}

    sampled = {"dt": 1e-3, "control_period": 1e-3}
    out: dict[str, Any] = {
        "control_step": control,
        "plant_step": plant_step,
        "step_us": step_us,
        "pinocchio_floor_us": floor_us,
        "step_ratio": step_us / floor_us,
        "real_time_factor": real_time_factor("python", **sampled),
    }
    out["hardware"] = with_hardware("python", out["real_time_factor"])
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
    out["compiled"]["hardware"] = with_hardware("compiled", out["compiled"]["real_time_factor"])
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
                hardware = entry["hardware"]
                cost = (
                    f"{hardware['cost']:.2f} x the run without"
                    if hardware["cost"] is not None
                    else f"the run {hardware['status']} early: no cost measured"
                )
                steps.append(
                    f"{robot:<10} {backend:<8} through the {hardware['preset']!r} preset's "
                    f"hardware: real-time factor {hardware['real_time_factor']:6.1f}, {cost}"
                )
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
        "per control step and per plant step here; none per step in a whole run). "
        "through the preset's hardware: the same run through Hardware (sensing, actuation, "
        "friction), the cost the ratio of the two run times."
    )
    return "\n".join(lines)
