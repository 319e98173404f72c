"""Driving a real arm: a fine-motion run on a [`Driver`][finemotion.drivers.Driver], guarded,
timed, and recorded as a simulated run is.

Theory and the commands: the page "Run on a Franka". A drive, [`drive`][finemotion.drive.drive]:

1. **Checks, before the arm moves.** The controller has a spec that states the arm
   (its period is the driver's; [`check_spec`][finemotion.drive.check_spec]), and a compiled
   form: the step that runs each tick is the extension's ``Realtime``, whose buffers are all
   allocated before the first tick (the law, its front end, the guard and the envelope, one
   call per tick, no Python object made).
2. **The move to the start.** From wherever the arm is, a computed-torque controller (its
   gains designed from the same spec) tracks a minimum-jerk joint motion to a posture
   ``approach`` above the start along the surface's normal, then down to the start, at a
   joint speed of at most ``move_speed``; it holds there for ``hold`` seconds.
3. **The run**: the fine-motion controller from the start, for the scenario's duration.
4. **The stop.** After the last tick, or as soon as a check fails: a brake
   (``tau = -M_ii dq_i / brake_time`` per joint, within the rate limit) until the arm is at
   rest, the command brought to zero within the rate limit, and the motion finished on it.

At every tick, before a command leaves (in the compiled step):

- **the envelope**: the reading is finite; no joint is faster than ``max_joint_speed``;
  ``|phi(q)|`` is within the scenario's band plus ``band_margin``; the tool is within
  ``tracking_bound`` of its point. A breach stops the run cleanly (status ``"stopped"``,
  the check named);
- **the law's command is finite** (else a clean stop);
- **gravity**: an arm that compensates its own gravity (the Franka) is sent the law's torque
  minus the model's gravity;
- **the arm's limits**: what leaves is clipped to 99 % of the spec's torque limits and of its
  rate limit (`GUARD_SHARE`; the front end shapes the law's torque to 90 % of them first;
  each tick the guard had to clip is counted). The first command of a motion is within one
  rate step of zero, as a Franka requires.

A reflex of the arm ends the run with status ``"reflex"`` and the reflex's name; the arm is
left for a recovery the user asks for. The result of the run is a
[`SimulationResult`][finemotion.SimulationResult] built from what the arm reported (its
joint positions and velocities, its measured torques), so its outcome, report, plots and
animation are those of a simulated run. Each tick's timing (from the reading's arrival to
the command's departure) is logged, with the ticks the arm counted late.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.drivers.base import ArmState, Driver, DriverHealth
from finemotion.errors import ArmError, ArmReflexError, ConfigError, SpecMismatchError
from finemotion.kinematics import solve_newton
from finemotion.plants.free import FreePlant
from finemotion.results import SimulationResult
from finemotion.trajectory.joint import SampledJointTrajectory

if TYPE_CHECKING:
    from finemotion.constraint import Constraint
    from finemotion.controllers.controller import Controller
    from finemotion.robot import Robot
    from finemotion.spec import ArmSpec

__all__ = [
    "GUARD_SHARE",
    "STOPS",
    "ArmRun",
    "Envelope",
    "TickTiming",
    "check_spec",
    "drive",
    "move_trajectory",
    "realtime_step",
]

STOPS = (
    "running",
    "non_finite_reading",
    "non_finite_command",
    "band",
    "tracking",
    "joint_speed",
    "law",
    "end",
)
"""Why a tick of the compiled step stopped, by its code (0: it did not)."""

GUARD_SHARE = 0.99
"""The share of the spec's torque and rate limits the guard lets out: the last 1 % is left to
the rounding of the arm's own check (a Franka's state travels as 32-bit floats); the front end
shapes the law's torque to 90 % first."""

_STOP_WORDS = {
    "non_finite_reading": "the arm's reading is not finite",
    "non_finite_command": "the law's torque is not finite",
    "band": "the tool left the band by more than the envelope's margin: |phi| = {value:.4g} m",
    "tracking": "the tool is {value:.4g} m from its point, beyond the envelope's bound",
    "joint_speed": "a joint moves at {value:.4g} rad/s, beyond the envelope's bound",
    "law": "the law stopped ({law})",
    "end": "past the last tick",
}


@immutable
@dataclass(frozen=True, kw_only=True)
class Envelope:
    """The safety envelope of a drive, and its move to the start (see the module).

    Attributes:
        band_margin: how far beyond the scenario's band ``|phi|`` may go before the stop
            [m] (``None``: half the gap between the band and the clearance, so that the
            stop comes before the object).
        tracking_bound: the largest distance of the tool from its point [m] (``None``: the
            scenario's tracking bound, else a quarter of the path's length, at least 5 mm).
        max_joint_speed: the largest joint speed [rad/s] the arm may report on
            ``speed_ticks`` ticks in a row (a single tick over it is the velocity estimate's
            noise, or a stick-slip release of a light wrist).
        speed_ticks: how many ticks in a row over ``max_joint_speed`` stop the run.
        approach: the move comes down to the start from this far along the surface's
            normal [m].
        move_speed: the move's largest joint speed [rad/s].
        move_poles: the move's computed-torque poles [1/s]: slow, and with no front end, so
            that the move holds on a model whose inertias are wrong by a factor of several
            (the front end's disturbance rejection needs the model's inertia within a
            factor of about two; a Menagerie FR3, with its rotor inertias, is not).
        hold: how long the arm holds the start before the run [s].
        brake_time: the brake's time constant [s].
        rest_speed: at rest below this joint speed [rad/s].
    """

    band_margin: float | None = None
    tracking_bound: float | None = None
    max_joint_speed: float = 1.0
    speed_ticks: int = 3
    approach: float = 0.03
    move_speed: float = 0.25
    move_poles: tuple[float, float] = (-30.0, -35.0)
    hold: float = 0.3
    brake_time: float = 0.1
    rest_speed: float = 0.01

    def __post_init__(self) -> None:
        for name in ("band_margin", "tracking_bound"):
            value = getattr(self, name)
            if value is not None:
                check.positive(value, name)
        check.positive(self.max_joint_speed, "max_joint_speed")
        if not (isinstance(self.speed_ticks, int) and self.speed_ticks >= 1):
            raise ConfigError(
                f"speed_ticks must be a whole number >= 1, got {self.speed_ticks!r}",
                name="speed_ticks",
                value=self.speed_ticks,
            )
        check.positive(self.approach, "approach", allow_zero=True)
        check.positive(self.move_speed, "move_speed")
        if len(self.move_poles) != 2 or not all(p < 0 for p in self.move_poles):
            raise ConfigError(
                f"move_poles must be two negative reals, got {self.move_poles!r}",
                name="move_poles",
                value=self.move_poles,
            )
        check.positive(self.hold, "hold", allow_zero=True)
        check.positive(self.brake_time, "brake_time")
        check.positive(self.rest_speed, "rest_speed")


@dataclass
class TickTiming:
    """When each tick's reading arrived and its command left (``time.perf_counter`` [s]),
    and the arm's own clock."""

    period: float
    read: list[float] = field(default_factory=list)
    stepped: list[float] = field(default_factory=list)
    sent: list[float] = field(default_factory=list)

    def stats(self) -> dict[str, Any]:
        """``step_s`` (the control step: p50, p99, max), ``compute_s`` (the reading's
        arrival to the command's departure, the step and the driver's send), ``period_s``
        (between readings), ``missed`` (readings more than 1.5 periods apart), ``ticks``."""
        read, stepped, sent = np.array(self.read), np.array(self.stepped), np.array(self.sent)
        n = min(read.size, stepped.size, sent.size)
        compute = sent[:n] - read[:n]
        step = stepped[:n] - read[:n]
        gaps = np.diff(read)

        def spread(values: FloatArray) -> dict[str, float | None]:
            if values.size == 0:
                return {"p50": None, "p99": None, "max": None}
            return {
                "p50": float(np.percentile(values, 50)),
                "p99": float(np.percentile(values, 99)),
                "max": float(values.max()),
            }

        return {
            "ticks": int(n),
            "step_s": spread(step),
            "compute_s": spread(compute),
            "period_s": spread(gaps),
            "missed": int(np.count_nonzero(gaps > 1.5 * self.period)),
        }


@dataclass
class ArmRun:
    """What a drive did: the run as a result, how it ended, its timing and the arm's health.

    Attributes:
        result: the run from the start, from what the arm reported (``None``: no tick of it
            ran).
        status: ``"completed"``, ``"stopped"`` (the envelope or the guard), ``"reflex"``
            (the arm), or ``"failed"`` (the driver).
        message: why it ended so.
        phase: where it ended: ``"move"``, ``"run"`` or ``"brake"``.
        timing: [`TickTiming.stats`][finemotion.drive.TickTiming.stats] of every tick.
        health: the driver's count at the end.
        guard_clips: the ticks at which the guard clipped what left.
        reflexes: the reflexes' names, if one fired.
        move_ticks: the ticks of the move and the hold.
        measured_torque: the arm's measured joint torques over the run, (rows, nv).
        sent: what left for the arm at each tick of the run (without gravity on an arm that
            adds its own), (rows, nv).
    """

    result: SimulationResult | None
    status: str
    message: str
    phase: str
    timing: dict[str, Any]
    health: DriverHealth | None
    guard_clips: int
    reflexes: tuple[str, ...] = ()
    move_ticks: int = 0
    measured_torque: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    sent: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    def describe(self) -> dict[str, Any]:
        """Plain values (for ``drive.json``)."""
        health = self.health
        return {
            "status": self.status,
            "message": self.message,
            "phase": self.phase,
            "timing": self.timing,
            "guard_clips": self.guard_clips,
            "reflexes": list(self.reflexes),
            "move_ticks": self.move_ticks,
            "health": None
            if health is None
            else {
                "ticks": health.ticks,
                "late": health.late,
                "late_share": health.late_share,
                "errors": list(health.errors),
                "detail": health.detail,
            },
        }


# ---------------------------------------------------------------------- the checks


def check_spec(driver: Driver, spec: ArmSpec | None) -> ArmSpec:
    """The spec, if it states the driver's arm: a spec is given, its control period is the
    driver's, and the driver's own check (``driver.check_spec``, e.g. the Franka's limits)
    passes.

    Raises:
        SpecMismatchError: no spec, or a figure that is not the arm's (named, with the arm's).
    """
    if spec is None:
        raise SpecMismatchError(
            f"driving the {driver.name} arm needs a spec that states it: give the controller "
            "spec= (a study file: a [spec] section, e.g. arm = 'fr3')",
            figure="spec",
        )
    if not math.isclose(spec.control_period, driver.period, rel_tol=1e-9):
        raise SpecMismatchError(
            f"the spec's control_period is {spec.control_period:g} s, the {driver.name} arm "
            f"runs at {driver.period:g} s",
            figure="control_period",
            value=spec.control_period,
            arm_value=driver.period,
        )
    own = getattr(driver, "check_spec", None)
    if own is not None:
        own(spec)
    return spec


def _require_step() -> Any:
    """The extension, or a ConfigError that says why it is not built here."""
    if STEP is None:
        from finemotion._extension import WHY

        raise ConfigError(
            f"driving an arm needs the compiled step, and it is not built here: {WHY}",
            name="backend",
        )
    return STEP


def realtime_step(
    controller: Controller,
    ticks: int,
    *,
    guard: Any,
    q_start: FloatArray | None = None,
) -> Any:
    """The compiled step of ``controller`` for ``ticks`` ticks at its spec's period (its
    desired motion sampled once, before the first tick), with ``guard`` (the extension's
    ``Guard``).

    Raises:
        ConfigError: no compiled form (the extension is not built, or the controller, its
            surface, its stabilizer or its front end has none: named).
    """
    from finemotion._compiled import _why_not

    step = _require_step()
    law = controller.compiled()
    front = controller.front_end
    front_form = None if front is None else front.compiled()
    if law is None or (front is not None and front_form is None):
        why = (
            "the front end has no compiled form on an arm with continuous joints"
            if law is not None
            else _why_not(FreePlant(controller.model), controller)
        )
        raise ConfigError(f"driving an arm needs the compiled step: {why}", name="controller")
    spec = controller.spec
    period = spec.control_period if spec is not None else controller.control_period
    if period is None:
        raise ConfigError("the controller has no control period", name="controller")
    times = np.arange(ticks) * period
    samples = controller.trajectory.sample(times)
    kinematics = controller.model.tool_kinematics()
    x_desired = np.array([kinematics.position(q) for q in samples.q]).reshape(ticks, 3)
    return step.Realtime(
        controller.model.model,
        law,
        front_form,
        guard,
        controller.init(),
        float(period),
        samples.q,
        samples.v,
        samples.a,
        x_desired,
    )


def _guard(
    driver: Driver,
    spec: ArmSpec,
    model: Robot,
    *,
    initial: FloatArray,
    task: Constraint | None,
    band: float,
    tracking: float,
    speed: float,
    speed_ticks: int,
) -> Any:
    """The extension's ``Guard``: `GUARD_SHARE` of the spec's limits, the arm's gravity, the
    envelope."""
    levels = spec.joint_levels(model.nv, model.torque_limits)
    limits, rate = levels["torque_limits"], levels["torque_rate_limit"]
    guard = _require_step().Guard()
    share = GUARD_SHARE
    guard.limits = np.zeros(0) if limits is None else share * np.asarray(limits, dtype=float)
    guard.rate_step = (
        np.zeros(0) if rate is None else share * np.asarray(rate, dtype=float) * driver.period
    )
    guard.initial = np.asarray(initial, dtype=float)
    guard.gravity = bool(driver.compensates_gravity)
    guard.band = band
    guard.tracking = tracking
    guard.speed = speed
    guard.speed_ticks = speed_ticks
    if task is not None:
        surface = task.surface.compiled()
        if surface is None:
            raise ConfigError(
                f"the envelope needs the surface's compiled form; {type(task.surface).__name__} "
                "has none",
                name="surface",
            )
        guard.surface = surface
        guard.delta = task.delta
        guard.frame = model.tool_kinematics().frame_id
    return guard


# ---------------------------------------------------------------------- the move to the start


def move_trajectory(
    model: Robot,
    q_from: FloatArray,
    q_start: FloatArray,
    task: Constraint | None,
    envelope: Envelope,
) -> SampledJointTrajectory:
    """Minimum-jerk joint motions from ``q_from`` to the posture ``approach`` above the start
    (along the surface's normal there), then to the start, at most ``move_speed``; then the
    hold."""
    via = q_start
    if task is not None and envelope.approach > 0.0:
        kinematics = model.tool_kinematics()
        x0 = kinematics.position(q_start)
        _, gradient, _ = task.surface.evaluate(x0)
        normal = np.asarray(gradient, dtype=float).reshape(-1, 3)[0]
        target = x0 + envelope.approach * normal / np.linalg.norm(normal)

        def residual(q: FloatArray) -> tuple[FloatArray, FloatArray]:
            x, J = kinematics.jacobian(q)
            return target - x, J

        solved = solve_newton(
            residual, q_start, kinematics.integrate, tolerance=1e-9, max_iterations=100
        )
        if not solved.converged:
            raise ConfigError(
                f"the posture {envelope.approach:g} m above the start cannot be reached (left "
                f"{solved.error:.3g} m away): give a smaller approach",
                name="approach",
                value=envelope.approach,
            )
        via = solved.q
    legs = [(q_from, via), (via, q_start)] if via is not q_start else [(q_from, q_start)]
    times: list[float] = []
    rows: list[FloatArray] = []
    clock = 0.0
    for a, b in legs:
        step = model.difference(a, b)
        length = float(np.abs(step).max())
        # Minimum jerk: the peak speed is 15/8 of the mean.
        duration = max(1.875 * length / envelope.move_speed, 0.2)
        for s in np.linspace(0.0, 1.0, 41)[(1 if times else 0) :]:
            shape = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
            times.append(clock + s * duration)
            rows.append(model.integrate(a, shape * step))
        clock += duration
    hold = max(envelope.hold, 0.05)
    for s in np.linspace(0.0, 1.0, 11)[1:]:
        times.append(clock + s * hold)
        rows.append(q_start.copy())
    return SampledJointTrajectory(model, np.array(times), np.array(rows))


# ---------------------------------------------------------------------- the drive


def drive(
    driver: Driver,
    controller: Controller,
    *,
    duration: float,
    task: Constraint | None = None,
    band: float | None = None,
    tracking_bound: float | None = None,
    envelope: Envelope | None = None,
) -> ArmRun:
    """Move ``driver``'s arm to the start of ``controller``'s trajectory, run the controller
    for ``duration`` seconds, and stop the arm cleanly (see the module).

    Args:
        driver: the arm.
        controller: the fine-motion (or any) controller, with the spec of the arm.
        duration: the run's length [s], a whole number of periods.
        task: the growth surface the envelope measures (``None``: the controller's constraint).
        band: the band's half-width [m] (``None``: the clearance).
        tracking_bound: the scenario's tracking bound [m], the envelope's default.
        envelope: the safety envelope (``None``: the defaults).

    Returns:
        The [`ArmRun`][finemotion.drive.ArmRun]. It never raises for what happens on the
        arm once it moves: a reflex, a breach, a lost connection end the run with a status,
        and everything logged before is kept.

    Raises:
        SpecMismatchError: the controller's spec does not state the arm.
        ConfigError: no compiled step, or a bad duration or envelope; before the arm moves.
    """
    from finemotion.controllers.computed_torque import ComputedTorqueController

    envelope = Envelope() if envelope is None else envelope
    spec = check_spec(driver, controller.spec)
    period = driver.period
    ticks = check.whole_multiple(check.positive(duration, "duration"), period)
    if ticks is None:
        raise ConfigError(
            f"duration ({duration} s) must be a whole number of periods ({period} s)",
            name="duration",
            value=duration,
        )
    ticks += 1  # the last sample, at the duration
    model = controller.model
    task = task if task is not None else controller.constraint
    delta = 0.0 if task is None else float(task.delta)
    band = delta if band is None else float(band)
    margin = envelope.band_margin
    if margin is None:
        margin = max(0.5 * (delta - band), 0.25 * delta) if task is not None else math.inf
    path = controller.trajectory.sample(np.linspace(0.0, duration, 101))
    kinematics = model.tool_kinematics()
    points = np.array([kinematics.position(q) for q in path.q])
    length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
    tracking = envelope.tracking_bound or tracking_bound or max(0.25 * length, 5e-3)
    q_start = controller.trajectory.sample([0.0]).q[0]

    first = driver.connect()
    move = move_trajectory(model, np.asarray(first.q, dtype=float), q_start, task, envelope)
    mover = ComputedTorqueController(
        model, move, poles=list(envelope.move_poles), control_period=period
    )
    move_ticks = math.floor(move.duration / period) + 1
    zero = np.zeros(model.nv)
    speed = envelope.max_joint_speed
    move_guard = _guard(
        driver,
        spec,
        model,
        initial=zero,
        task=None,
        band=math.inf,
        tracking=max(tracking, 5e-3),
        speed=speed,
        speed_ticks=envelope.speed_ticks,
    )
    move_step = realtime_step(mover, move_ticks, guard=move_guard)
    run_guard = _guard(
        driver,
        spec,
        model,
        initial=zero,
        task=task,
        band=band + margin,
        tracking=tracking,
        speed=speed,
        speed_ticks=envelope.speed_ticks,
    )
    run_step = realtime_step(controller, ticks, guard=run_guard)
    timing = TickTiming(period)
    measured = np.full((ticks, model.nv), np.nan)
    status, message, phase = "completed", "", "move"
    reflexes: tuple[str, ...] = ()
    last = zero
    try:
        state = driver.start()
        code, state = _ticks(driver, move_step, move_ticks, state, timing, None)
        last = np.array(move_step.command)
        pending: ArmState | None = state if code else None
        if code:
            status, message = "stopped", _stop_message(code, move_step, "the move to the start")
        else:
            phase = "run"
            run_step.start_from(last)  # the rate limit goes on from the move's last command
            code, state = _ticks(driver, run_step, ticks, driver.read(), timing, measured)
            last = np.array(run_step.command) if run_step.ticks else last
            if code:
                pending = state
                status, message = "stopped", _stop_message(code, run_step, "the run")
        phase = "brake" if status == "completed" else phase
        _brake(driver, model, spec, last, envelope, pending)
    except ArmReflexError as e:
        status, message, reflexes = "reflex", str(e), e.reflexes
    except ArmError as e:
        status, message = "failed", f"{type(e).__name__}: {e}"
    finally:
        driver.close()
    clips = move_step.clips + run_step.clips
    result = None
    if run_step.ticks:
        result = _result(run_step, controller, task, status, message, measured, spec, driver)
    return ArmRun(
        result=result,
        status=status,
        message=message,
        phase=phase,
        timing=timing.stats(),
        health=driver.health(),
        guard_clips=int(clips),
        reflexes=tuple(reflexes),
        move_ticks=move_ticks,
        measured_torque=measured[: run_step.ticks],
        sent=run_step.logs()["sent"],
    )


def _ticks(
    driver: Driver,
    step: Any,
    ticks: int,
    state: ArmState,
    timing: TickTiming,
    measured: FloatArray | None,
) -> tuple[int, ArmState]:
    """``ticks`` ticks of ``step`` from the state just read: 0, or the stop's code, and the
    last state read (the tick that stopped is not answered: the brake answers it)."""
    clock = time.perf_counter
    reads, steps, sents = timing.read, timing.stepped, timing.sent
    tick, send, read, copy = step.tick, driver.send, driver.read, np.copyto
    command, q_in, v_in = step.command, step.q_in, step.v_in
    for k in range(ticks):
        if k:
            state = read()
        reads.append(clock())
        copy(q_in, state.q)
        copy(v_in, state.dq)
        code = tick()
        steps.append(clock())
        if code:
            return int(code), state
        send(command)
        sents.append(clock())
        if measured is not None:
            measured[k] = state.tau
    return 0, state


def _stop_message(code: int, step: Any, where: str) -> str:
    name = STOPS[code]
    words = _STOP_WORDS[name].format(value=step.stop_value, law=step.law_error)
    return f"{name}: {words}, at tick {step.ticks} of {where}; the arm was braked to rest"


def _brake(
    driver: Driver,
    model: Robot,
    spec: ArmSpec,
    last: FloatArray,
    envelope: Envelope,
    pending: ArmState | None,
) -> None:
    """Brake to rest, bring the command to zero (to the gravity torque on an arm that does
    not carry its own), and finish the motion; every command within the spec's limits and
    rate limit."""
    levels = spec.joint_levels(model.nv, model.torque_limits)
    limits, rate = levels["torque_limits"], levels["torque_rate_limit"]
    step = np.full(model.nv, np.inf) if rate is None else 0.9 * rate * driver.period
    bound = np.full(model.nv, np.inf) if limits is None else 0.9 * limits
    braking = round(envelope.brake_time * 10.0 / driver.period)  # ten time constants
    longest = braking + math.ceil(float(np.max(2.0 * bound / step))) + 2
    command = np.array(last, dtype=float)
    rest = 0
    for k in range(longest):
        state = pending if pending is not None and k == 0 else driver.read()
        q, dq = np.asarray(state.q, dtype=float), np.asarray(state.dq, dtype=float)
        gravity = np.zeros(model.nv) if driver.compensates_gravity else model.gravity(q)
        rest = rest + 1 if float(np.abs(dq).max()) < envelope.rest_speed else 0
        if k < braking and rest * driver.period < 0.05:
            damping = np.diag(model.mass_matrix(q)) / envelope.brake_time
            wanted = gravity - damping * dq
        else:
            braking = min(braking, k)  # at rest (or out of time): the command to zero
            wanted = gravity
        command = np.clip(np.clip(wanted, command - step, command + step), -bound, bound)
        if (k >= braking and np.array_equal(command, wanted)) or k == longest - 1:
            driver.finish(command)
            return
        driver.send(command)


def _result(
    step: Any,
    controller: Controller,
    task: Constraint | None,
    status: str,
    message: str,
    measured: FloatArray,
    spec: ArmSpec,
    driver: Driver,
) -> SimulationResult:
    """The run's ticks as a result: the state is what the arm reported."""
    import dataclasses

    from finemotion.simulation import _measure

    logs = step.logs()
    n = logs["t"].size
    logs["plant_lam"] = np.zeros((n, 0))
    logs["contact"] = np.zeros((n, 3))
    model = controller.model
    config = {
        "plant": {"name": "arm", "driver": driver.name},
        "controller": controller.describe(),
        "robot": model.name,
        "duration": float(logs["t"][-1]) if n else 0.0,
        "dt": driver.period,
        "control_period": driver.period,
        "integrator": "arm",
        "q0": logs["q"][0].tolist() if n else [],
        "v0": logs["v"][0].tolist() if n else [],
        "task": None if task is None else repr(task),
        "backend": "compiled",
        "spec": spec.describe(),
    }
    plant = FreePlant(model)
    result = _measure(logs, plant, controller, task, status, message, config)
    return dataclasses.replace(
        result,
        q_measured=logs["q"],
        v_measured=logs["v"],
        tau_applied=measured[:n],
        hardware_events={"guard_clips": int(step.clips)},
    )
