"""The simulation loop: a controller driving a plant, continuous or sampled.

The loop owns time and state ``(q, v, z)``, where ``z`` is the controller's state
(``theta_hat`` and any integrator):

- **continuous control**: the controller is evaluated inside the integrator, and ``z``
  is integrated with the plant;
- **sampled control** (``control_period``): the controller runs at the sampling
  instants, its torque is held (zero-order hold) while the plant advances over
  ``control_period / dt`` steps ([`Plant.advance`][finemotion.Plant.advance]), and
  ``z`` advances by one Euler step per period, as a digital controller's would. This is
  the loop of [`finemotion.loop`][finemotion.loop] (with the hardware, if any, between the
  controller and the plant), the one the real-time benchmark runs against the wall clock.

Integrators: ``"rk4"`` (fixed step ``dt``, [`rk4_step`][finemotion.integration.rk4_step]), or
scipy's adaptive ``"rk45"`` and ``"dop853"`` (``rtol``/``atol``), stepped by hand so that
a run that fails keeps what it computed.

Every run is measured against a growth surface: ``task``, by default the controller's
constraint or the one its trajectory was planned on
([`plan_on_surface`][finemotion.plan_on_surface]).
A run with no surface at all (``task=None``, e.g. an excitation run) measures no clearance:
its contact and band metrics are not measured and its outcome is never a success.
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._compiled import CompiledRun, choose_backend
from finemotion._compiled import measure as measure_compiled
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.controllers.controller import Command, Controller
from finemotion.controllers.design import HELD_LOOP_BOUND, RK4_BOUND, damping_loop_gain
from finemotion.errors import (
    ConfigError,
    FinemotionError,
    IndefiniteModelError,
    SimulationDivergedError,
    SingularConstraintError,
    UnstableGainWarning,
)
from finemotion.hardware import Hardware, HardwareLoop
from finemotion.integration import rk4_step
from finemotion.loop import DIRECT, RunLog, SimulatedHardware, run_sampled
from finemotion.plants.plant import Plant
from finemotion.results import SimulationResult
from finemotion.robot_source import RobotSource

__all__ = ["INTEGRATORS", "MAX_STEPS", "simulate"]

INTEGRATORS = ("rk4", "rk45", "dop853")
"""The integrators [`simulate`][finemotion.simulate] accepts."""

MAX_STEPS = 2_000_000
"""The most steps (``duration / dt``) a simulation takes: beyond, a
[`ConfigError`][finemotion.ConfigError] is raised before anything is allocated. The log keeps
every sample (about 2.5 kB a step for a 7-DOF arm with its 77 parameters), so this bound
keeps a run within a few GB."""

AUTO = "auto"
"""``simulate(task=AUTO)``: measure against the controller's or the trajectory's surface."""


def simulate(
    plant: Plant,
    controller: Controller,
    *,
    duration: float,
    dt: float,
    q0: ArrayLike,
    v0: ArrayLike | None = None,
    control_period: float | None = None,
    integrator: str = "rk4",
    progress: bool = False,
    task: Constraint | str | None = AUTO,
    max_velocity: float = 1e3,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    hardware: Hardware | None = None,
    backend: str = "auto",
) -> SimulationResult:
    """Run ``controller`` against ``plant`` from ``(q0, v0)`` for ``duration`` seconds.

    Args:
        plant: the true arm ([`FreePlant`][finemotion.FreePlant],
            [`ConstrainedPlant`][finemotion.ConstrainedPlant], ...).
        controller: the control law (its model is its belief, never the plant's robot).
        duration: the run's length [s], a real number > 0, at most the controller's
            trajectory's ``duration``: a run past the end of its plan is refused (the plan
            beyond it is only its spline's extrapolation), never held or extrapolated.
        dt: the integration step, and the logging period [s].
        q0: initial joint positions, shape (nq,), or one angle per joint, shape (nv,)
            ([`Robot.as_configuration`][finemotion.Robot.as_configuration]; they differ on arms
            with continuous joints).
        v0: initial joint velocities, shape (nv,); default zero.
        control_period: ``None`` for continuous control; else the sampling period of a
            zero-order-hold controller, a multiple of ``dt`` [s].
        integrator: one of [`INTEGRATORS`][finemotion.INTEGRATORS].
        progress: show a tqdm progress bar.
        task: the growth surface to measure ``phi`` and the clearance against.
            ``"auto"`` (the default): the controller's constraint, else the one its
            trajectory was planned on; a run that would know neither is refused.
            ``None``: measure no surface (contact and band metrics are not measured).
        max_velocity: a joint speed beyond this counts as divergence [rad/s].
        rtol: relative tolerance of the adaptive integrators.
        atol: absolute tolerance of the adaptive integrators.
        hardware: sensing, actuation and friction between the controller and the arm
            ([`Hardware`][finemotion.Hardware]); sampled control with RK4 only. ``None`` (or a
            ``Hardware()`` with every effect off): the controller sees the true state and
            its torque is applied exactly.
        backend: one of [`BACKENDS`][finemotion.BACKENDS]. ``"auto"``: the compiled step
            where it covers the run (RK4, a [`FreePlant`][finemotion.FreePlant], the shipped
            controllers, front ends, stabilizers, analytic surfaces and hardware effects),
            else the Python path; ``"python"``: the Python path, the
            reference; ``"compiled"``: the compiled step, or a
            [`ConfigError`][finemotion.ConfigError] that says why it does not apply. Both give
            the same run (the tests hold them equal); ``result.config["backend"]`` says which
            ran.

    Returns:
        A [`SimulationResult`][finemotion.SimulationResult]. A run that diverges, meets a singular
        decomposition
        or an indefinite model ends with that status and keeps every sample computed
        before.

    Raises:
        ConfigError: bad arguments (sizes, a time or a period that is a bool or a string, a
            control period that is not a whole multiple of ``dt``, more than
            [`MAX_STEPS`][finemotion.MAX_STEPS] steps, a duration past the end of the
            controller's trajectory, an unknown integrator, a plant and a controller for
            different arms, no surface to measure against).

    Examples:
        >>> import finemotion as fm
        >>> setup = fm.studies.build_setup(fm.studies.load_study("paper_mirror").scenario)
        >>> controller = fm.FineMotionController(setup.model, setup.task, setup.trajectory,
        ...                                      control_period=1e-3)
        >>> result = fm.simulate(fm.FreePlant(setup.true_arm), controller, duration=1.0, dt=5e-4,
        ...                      q0=setup.q0, control_period=1e-3)
        >>> result.status, round(1e3 * result.max_abs_phi(), 4)    # max |phi| [mm]
        ('completed', 0.0133)
    """
    if not isinstance(plant, Plant):
        raise ConfigError(f"plant must be a finemotion Plant, got {plant!r}", name="plant")
    if not isinstance(controller, Controller):
        raise ConfigError(
            f"controller must be a finemotion Controller, got {controller!r}", name="controller"
        )
    robot = plant.robot
    if controller.model.nq != robot.nq or controller.model.nv != robot.nv:
        raise ConfigError(
            f"the controller's model has nq = {controller.model.nq} but the plant's arm has "
            f"nq = {robot.nq}",
            name="controller",
        )
    if integrator not in INTEGRATORS:
        raise ConfigError(
            f"integrator must be one of {INTEGRATORS}, got {integrator!r}",
            name="integrator",
            value=integrator,
        )
    duration = check.positive(duration, "duration")
    dt = check.positive(dt, "dt")
    if not duration / dt <= MAX_STEPS:
        raise ConfigError(
            f"duration / dt = {duration / dt:.3g} steps exceeds the bound of {MAX_STEPS:,}: "
            f"shorten the duration ({duration:g} s) or lengthen dt ({dt:g} s)",
            name="dt",
            value=dt,
        )
    n_steps = check.whole_multiple(duration, dt)
    if n_steps is None:
        raise ConfigError(
            f"duration ({duration} s) must be a whole number of steps dt ({dt} s)",
            name="dt",
            value=dt,
        )
    end = controller.trajectory.duration
    if duration > end * (1.0 + 1e-9):
        raise ConfigError(
            f"duration ({duration:g} s) runs past the end of the controller's trajectory "
            f"({end:g} s), where the plan is only an extrapolation: plan the trajectory for the "
            f"run's duration (e.g. plan_on_surface(..., duration={duration:g})), or run for at "
            f"most {end:g} s",
            name="duration",
            value=duration,
        )
    substeps = 1
    if control_period is not None:
        period = check.positive(control_period, "control_period")
        held = check.whole_multiple(period, dt)
        if held is None:
            raise ConfigError(
                f"control_period ({period} s) must be a whole multiple of dt ({dt} s)",
                name="control_period",
                value=period,
            )
        substeps = held
        if n_steps % substeps:
            raise ConfigError(
                f"duration ({duration} s) must be a whole number of control periods ({period} s)",
                name="control_period",
                value=period,
            )
    if hardware is not None and not isinstance(hardware, Hardware):
        raise ConfigError(
            f"hardware must be a finemotion.Hardware or None, got {hardware!r}", name="hardware"
        )
    if hardware is not None and not hardware.active:
        hardware = None
    if hardware is not None and (control_period is None or integrator != "rk4"):
        raise ConfigError(
            "hardware (sensing and actuation) needs sampled control integrated by RK4: give "
            f"control_period and integrator='rk4' (got control_period={control_period!r}, "
            f"integrator={integrator!r})",
            name="hardware",
        )
    max_velocity = check.positive(max_velocity, "max_velocity")
    devices = None
    if hardware is not None and control_period is not None:  # checked above: both or neither
        devices = HardwareLoop(hardware, robot, float(control_period), model=controller.model)
    compiled = choose_backend(
        backend,
        plant,
        controller,
        integrator=integrator,
        hardware=devices,
        max_velocity=max_velocity,
    )
    q = robot.as_configuration(q0, "q0")
    v = np.zeros(robot.nv) if v0 is None else check.vector(v0, robot.nv, "v0").copy()
    measured = _measured_task(task, controller)
    _check_step(controller, plant, dt, control_period, integrator)

    times = np.arange(n_steps + 1) * dt
    sampled = control_period is not None
    if integrator == "rk4" and compiled is None:
        stage_times = times if sampled else np.concatenate([times, times[:-1] + 0.5 * dt])
        controller.prepare(stage_times[::substeps] if sampled else stage_times)
    z = controller.init()
    rows = times.size if compiled is None else 0  # the compiled loop logs by itself
    log = RunLog(controller, plant, rows, hardware=devices is not None)
    status, message = "completed", ""
    bar = _progress(progress, n_steps)
    logs: dict[str, FloatArray] | None = None
    try:
        if compiled is not None:
            logs, ended = compiled.run(times, q, v, z, dt, substeps, sampled)
            if bar is not None:  # the loop ran in one call: the bar fills at its end
                bar.update(logs["t"].size - 1)
            if ended is not None:
                raise ended
        elif integrator == "rk4" and sampled:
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
                max_velocity=max_velocity,
                hardware=DIRECT if devices is None else SimulatedHardware(devices, plant),
                bar=bar,
            )
        else:
            loop = _Loop(plant, controller, max_velocity)
            if integrator == "rk4":
                loop.run_continuous(times, q, v, z, dt, log, bar)
            else:
                loop.run_adaptive(
                    times, q, v, z, substeps if sampled else 0, integrator, rtol, atol, log, bar
                )
    except (FinemotionError, np.linalg.LinAlgError) as e:
        status, message = _ended_by(e)
    finally:
        if bar is not None:
            bar.close()
    config = {
        "plant": plant.describe(),
        "controller": controller.describe(),
        "robot": robot.name,
        "duration": duration,
        "dt": dt,
        "control_period": control_period,
        "integrator": integrator,
        "q0": robot.as_configuration(q0, "q0").tolist(),
        "v0": None if v0 is None else np.asarray(v0, dtype=float).tolist(),
        "task": None if measured is None else repr(measured),
        "backend": "python" if compiled is None else "compiled",
    }
    if hardware is not None:
        config["hardware"] = hardware.describe()
    if logs is None:
        logs = log.stack()
    result = _measure(logs, plant, controller, measured, status, message, config, compiled)
    if devices is None:
        return result
    if compiled is None:
        sensing = log.sensing()
        events = {"saturation": devices.saturation_events, "rate_limit": devices.rate_limit_events}
    else:
        sensing = {key: logs[key] for key in ("q_measured", "v_measured", "tau_applied")}
        events = {key: int(logs[f"{key}_events"]) for key in ("saturation", "rate_limit")}
    return dataclasses.replace(
        result,
        q_measured=sensing["q_measured"],
        v_measured=sensing["v_measured"],
        tau_applied=sensing["tau_applied"],
        hardware_events=events,
    )


def _ended_by(error: Exception) -> tuple[str, str]:
    """The status and message of a run that an error ended: ``"diverged"``,
    ``"singular"``, ``"indefinite_model"``, or ``"failed"`` for any other finemotion or
    linear-algebra error (its type named in the message)."""
    if isinstance(error, SimulationDivergedError):
        return "diverged", str(error)
    if isinstance(error, SingularConstraintError):
        return "singular", str(error)
    if isinstance(error, IndefiniteModelError):
        return "indefinite_model", str(error)
    return "failed", f"{type(error).__name__}: {error}"


def _check_step(
    controller: Controller,
    plant: Plant,
    dt: float,
    control_period: float | None,
    integrator: str,
) -> None:
    """Warn when a loop of the law, or the true arm's damping, is beyond this run's step.

    Sampled control holds the command for ``T``: a first-order loop of rate ``mu`` is
    stable when ``T mu < 2`` (the stabilizer's loop is left out: a saturated law is
    bounded, and its chatter under sampling is measured, not warned about). Continuous
    control integrated by RK4 at ``dt`` is stable when ``dt mu < 2.785``. The true arm's
    viscous damping ``M^-1 B0`` is integrated by RK4 at ``dt`` in both cases. The adaptive
    integrators choose their own step.
    """
    checks: list[tuple[str, float, float, str, dict[str, float]]] = []
    if integrator == "rk4":
        checks.append(
            (
                "RK4 step dt",
                dt,
                RK4_BOUND,
                "dt",
                {"the true arm's damping": plant_rate(plant, controller)},
            )
        )
    if control_period is not None:
        rates = controller.loop_rates()
        rates.pop("stabilizer", None)
        checks.append(("control period", control_period, HELD_LOOP_BOUND, "control_period", rates))
    elif integrator == "rk4":
        checks.append(("RK4 step dt", dt, RK4_BOUND, "dt", controller.loop_rates()))
    for what, step, bound, name, rates in checks:
        if not rates:
            continue
        gain, rate = max(rates.items(), key=lambda item: item[1])
        if step * rate < bound:
            continue
        warnings.warn(
            UnstableGainWarning(
                f"the {what} {step:g} s is beyond the stable step of the fastest loop "
                f"({gain}, {rate:.4g} 1/s): {name} x rate = {step * rate:.3g} >= {bound:g}, "
                f"so the run will chatter or diverge; use {name} < {bound / rate:.3g} s",
                gain=name,
                rho=step * rate,
                largest_stable=bound / rate,
            ),
            stacklevel=3,
        )


def plant_rate(plant: Plant, controller: Controller) -> float:
    """``max eig(M^-1 B0)`` of the true arm over the trajectory's postures [1/s] (0 when
    the arm has no viscous damping)."""
    robot = plant.robot
    if not np.any(robot.damping > 0.0):
        return 0.0
    return damping_loop_gain(robot, robot.damping, 1.0, controller.trajectory_postures())


def _measured_task(task: Constraint | str | None, controller: Controller) -> Constraint | None:
    """The surface a run is measured against (see [`simulate`][finemotion.simulate]'s ``task``)."""
    if isinstance(task, Constraint) or task is None:
        return task
    if task != AUTO:
        raise ConfigError(
            f"task must be a finemotion.Constraint, None or {AUTO!r}, got {task!r}", name="task"
        )
    found = controller.constraint or controller.trajectory.task
    if found is None:
        raise ConfigError(
            "this run knows no surface to measure the clearance against: the controller has "
            "no constraint and its trajectory was not planned on one. Give task=<Constraint> "
            "(the growth surface), or task=None to measure none (no contact or band metric)",
            name="task",
        )
    return found


# ---------------------------------------------------------------------- stepping


class _Loop:
    """The stepping of a run under continuous control, or by an adaptive integrator: the
    controller and the plant, with the divergence check (sampled control by RK4 is
    [`run_sampled`][finemotion.loop.run_sampled])."""

    def __init__(self, plant: Plant, controller: Controller, max_velocity: float) -> None:
        self.plant = plant
        self.controller = controller
        model = plant.robot.model
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.max_velocity = check.positive(max_velocity, "max_velocity")

    def integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        return q + dq if self.nq == self.nv else pin.integrate(self.model, q, dq)

    def add(self, y: FloatArray, dy: FloatArray) -> FloatArray:
        """``(q, v, z) (+) (dq, dv, dz)`` on the stacked state."""
        nq, nv = self.nq, self.nv
        if nq == nv:
            return y + dy
        return np.concatenate((pin.integrate(self.model, y[:nq], dy[:nv]), y[nq:] + dy[nv:]))

    def check(self, t: float, q: FloatArray, v: FloatArray) -> None:
        speed = float(np.abs(v).max())
        if not speed <= self.max_velocity:
            raise SimulationDivergedError.joint_speed(t, speed, self.max_velocity)

    def run_continuous(
        self,
        times: FloatArray,
        q: FloatArray,
        v: FloatArray,
        z: FloatArray,
        h: float,
        log: RunLog,
        bar: Any,
    ) -> None:
        """The controller inside RK4: ``(q, v, z)`` integrated together."""
        step, accel = self.controller.step, self.plant.acceleration
        nq, nv = self.nq, self.nv
        qv = nq + nv

        def rate(t: float, y: FloatArray) -> FloatArray:
            q_k, v_k, z_k = y[:nq], y[nq:qv], y[qv:]
            command, z_rate = step(t, q_k, v_k, z_k)
            a = accel(t, q_k, v_k, command.tau).a
            return np.concatenate((v_k, a, z_rate))

        n = times.size - 1
        cmd, z_dot = step(float(times[0]), q, v, z)
        for k in range(n):
            t = float(times[k])
            if k:
                cmd, z_dot = step(t, q, v, z)
            a1, lam, contact = accel(t, q, v, cmd.tau)
            log.write(t, q, v, z, cmd, lam, contact)
            y = rk4_step(
                rate,
                t,
                np.concatenate((q, v, z)),
                h,
                self.add,
                k1=np.concatenate((v, a1, z_dot)),
                t_next=float(times[k + 1]),
            )
            q, v, z = y[:nq], y[nq:qv], y[qv:]
            self.check(float(times[k + 1]), q, v)
            if bar is not None and (k + 1) % 100 == 0:
                bar.update(100)
        t = float(times[n])
        cmd, _ = step(t, q, v, z)
        _, lam, contact = accel(t, q, v, cmd.tau)
        log.write(t, q, v, z, cmd, lam, contact)

    def run_adaptive(
        self,
        times: FloatArray,
        q0: FloatArray,
        v0: FloatArray,
        z0: FloatArray,
        substeps: int,
        method: str,
        rtol: float,
        atol: float,
        log: RunLog,
        bar: Any,
    ) -> None:
        from scipy.integrate import DOP853, RK45

        solver_class = {"rk45": RK45, "dop853": DOP853}[method]
        nv, nz = v0.size, z0.size
        step, accel = self.controller.step, self.plant.acceleration

        def unpack(y: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            return self.integrate(q0, y[:nv]), y[nv : 2 * nv], y[2 * nv :]

        y = np.concatenate([np.zeros(nv), v0, z0])
        held: Command | None = None

        def rhs(t: float, y: FloatArray) -> FloatArray:
            q, v, z = unpack(y)
            if held is None:
                cmd, z_dot = step(t, q, v, z)
            else:
                cmd, z_dot = held, np.zeros(nz)
            a = accel(t, q, v, cmd.tau).a
            return np.concatenate([v, a, z_dot])

        def record(t: float, y: FloatArray) -> None:
            q, v, z = unpack(y)
            cmd = held if held is not None else step(t, q, v, z)[0]
            _, lam, contact = accel(t, q, v, cmd.tau)
            self.check(t, q, v)
            log.write(t, q, v, z, cmd, lam, contact)

        h = float(times[1] - times[0])
        chunks = (
            [(0, times.size - 1)]
            if not substeps
            else [(i, i + substeps) for i in range(0, times.size - 1, substeps)]
        )
        record(float(times[0]), y)
        for first, last in chunks:
            if substeps:
                q, v, z = unpack(y)
                held, z_dot = step(float(times[first]), q, v, z)
                y = y.copy()
                y[2 * nv :] = z + substeps * h * z_dot
                # The log entry at the sampling instant shows the command just computed.
                log.drop_last()
                record(float(times[first]), y)
            solver = solver_class(
                rhs,
                float(times[first]),
                y,
                float(times[last]),
                rtol=rtol,
                atol=atol,
                max_step=h * max(1, substeps),
            )
            k = first + 1
            while k <= last:
                message = solver.step()
                if solver.status == "failed":
                    raise SimulationDivergedError(
                        f"the adaptive integrator failed at t = {solver.t:.6g} s: {message}",
                        time=float(solver.t),
                        reason="integrator failure",
                    )
                dense = solver.dense_output()
                while k <= last and times[k] <= solver.t + 1e-12:
                    record(float(times[k]), dense(float(times[k])))
                    if bar is not None and k % 100 == 0:
                        bar.update(100)
                    k += 1
            y = solver.y


def _progress(enabled: bool, total: int) -> Any:
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="step", desc="simulate")


# ---------------------------------------------------------------------- measuring


def _measure(
    logs: dict[str, FloatArray],
    plant: Plant,
    controller: Controller,
    task: Constraint | None,
    status: str,
    message: str,
    config: dict[str, Any],
    compiled: CompiledRun | None = None,
) -> SimulationResult:
    """Turn the logs into a result: desired states, constraint, clearance, V (the tool
    point and the surface by the extension when the run was compiled)."""
    n = logs["t"].size
    robot = plant.robot
    t, q, v = logs["t"], logs["q"], logs["v"]
    kinematics = robot.tool_kinematics()
    desired = controller.trajectory.sample(t)
    q_desired = desired.q
    joint_error: FloatArray
    if robot.nq == robot.nv:
        joint_error = q - q_desired
    else:
        joint_error = np.array(
            [kinematics.difference(a, b) for a, b in zip(q_desired, q, strict=True)]
        ).reshape(n, robot.nv)
    along = None if compiled is None else measure_compiled(plant, task, q, v, q_desired)
    if along is not None:
        x, xdot, x_desired = along["x"], along["xdot"], along["x_desired"]
    else:
        x = np.zeros((n, 3))
        xdot = np.zeros((n, 3))
        x_desired = np.zeros((n, 3))
        for i in range(n):
            x_desired[i] = kinematics.position(q_desired[i])
            x[i], xdot[i] = kinematics.velocity(q[i], v[i])
    m = task.dim if task is not None else 0
    phi = np.zeros((n, m))
    phi_dot = np.zeros((n, m))
    clearance = np.zeros((n, m))
    if task is not None:
        # The surface per sample (value and gradient); the rest on the whole run at once.
        if along is not None:
            theta, G = along["theta"], along["G"]
        else:
            theta = np.zeros((n, m))
            G = np.zeros((n, m, 3))
            evaluate = task.surface.evaluate
            for i in range(n):
                theta[i], G[i], _ = evaluate(x[i])
        phi = np.asarray(theta - task.delta, dtype=float)
        phi_dot = (G @ xdot[:, :, None])[:, :, 0]
        clearance = theta / np.sqrt(np.einsum("tij,tij->ti", G, G))
    V = controller.lyapunov(robot, q, logs["S"], logs["e"], logs["theta"])
    return SimulationResult(
        t=t,
        q=q,
        v=v,
        tau=logs["tau"],
        q_desired=q_desired,
        joint_error=joint_error,
        S=logs["S"],
        tracking_error=logs["e"],
        lambda_hat=logs["lam"],
        u_cs=logs["u"],
        plant_multiplier=logs["plant_lam"],
        contact_force=logs["contact"],
        theta_hat=logs["theta"],
        controller_state=logs["z"],
        phi=phi,
        phi_dot=phi_dot,
        clearance=clearance,
        x=x,
        x_desired=x_desired,
        cartesian_error=x - x_desired,
        V=np.full(n, np.nan) if V is None else V,
        condition_number=logs["cond"],
        delta=float(task.delta) if task is not None else float("nan"),
        status=status,
        message=message,
        config=config,
        robot_source=RobotSource.of(robot),
    )
