"""The sampled control loop: one loop for simulation, the real-time benchmark and a real arm.

At each control instant ``t_k`` the loop waits for the period's release, reads the arm,
steps the controller on what it reads, sends the command, moves ``z`` (the controller's
state) one Euler step on, then steps the arm under the held command for the period::

    for each period k:                                    t_i = times[i], i = k * substeps
        clock.wait(k)
        q_m, v_m = hardware.measure(q, v)
        command, z_dot = step(t_i, q_m, v_m, z)
        target = hardware.command(command.tau)
        z_next = z + (substeps h) z_dot
        clock.controlled(k)
        for each of the period's substeps plant steps:
            tau = hardware.apply(t_i, q, v, target, h)
            q, v, multiplier, contact_force = arm.advance(t_i, q, v, tau, h)
            |v| <= max_velocity, else SimulationDivergedError
        z = z_next
        clock.ended(k)

and, at the last instant, the last sample (its command, multiplier and contact force).
Everything is written into a [`RunLog`][finemotion.loop.RunLog], arrays sized before the
loop, one row per plant step. The loop has three parts, each a small protocol:

- the **arm** ([`Arm`][finemotion.loop.Arm]): ``advance(t, q, v, tau, h) -> PlantStep`` and
  ``acceleration(t, q, v, tau) -> PlantAcceleration``. Any [`Plant`][finemotion.Plant] is
  one; [`KernelArm`][finemotion.loop.KernelArm] is the compiled step's plant
  (``CompiledRun.kernel.advance``);
- the **hardware** ([`Interface`][finemotion.loop.Interface]): ``measure(q, v)``,
  ``command(tau)``, ``apply(t, q, v, target, h)`` and ``reading()`` (what to log of the
  sensing). [`DIRECT`][finemotion.loop.DIRECT] is the identity: the controller reads the
  true state and its torque reaches the arm exactly;
  [`SimulatedHardware`][finemotion.loop.SimulatedHardware] runs a
  [`HardwareLoop`][finemotion.hardware.HardwareLoop] (sensing, actuation, and the friction
  of the true arm);
- the **clock** ([`Clock`][finemotion.loop.Clock]): ``wait(k)``, ``controlled(k)``,
  ``ended(k)``. [`SIMULATED`][finemotion.loop.SIMULATED] never waits;
  [`WallClock`][finemotion.loop.WallClock] sleeps until each period's release, then spins,
  and records when each period was released, started, finished its control step and ended.

[`simulate`][finemotion.simulate] runs it with a plant, ``DIRECT`` or a
``SimulatedHardware``, and ``SIMULATED``; ``finemotion bench --realtime``
(``finemotion.bench.realtime_loop``) with a ``WallClock``. The compiled step's
``CompiledRun.run`` (``src/step.cpp``) is this loop's compiled form for a simulated clock,
``DIRECT`` or a ``SimulatedHardware`` (``src/hardware.cpp``): the tests hold the two equal.

**A real arm.** A driver that reads the arm's state and sends it torques (e.g. at 1 kHz) is
an ``Arm``: its ``advance(t, q, v, tau, h)`` sends ``tau`` for the period and returns the
state the arm reports at the next tick, as a ``PlantStep`` (an empty multiplier, and the
contact force from a force-torque sensor, or zeros); its ``acceleration`` gives what it
knows at the last sample (zeros, or the arm's own estimate), which only the last row of the
log uses. The loop runs with ``substeps = 1`` and ``h`` the period. Its hardware is
``DIRECT`` (the sensors and the actuators are real), or an ``Interface`` that puts a
velocity filter or an observer between the encoder and the controller. Its clock is a
``WallClock``; when the driver's read blocks until the arm's tick (the arm paces the loop),
a ``Clock`` whose ``wait`` only notes the time. The divergence check stays on as a
safety stop; the log, the ``SimulationResult`` and the verdict are the same as in simulation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from finemotion._validation import FloatArray
from finemotion.controllers.controller import Command
from finemotion.errors import FinemotionError, SimulationDivergedError
from finemotion.plants.plant import NO_CONTACT, PlantAcceleration, PlantStep

if TYPE_CHECKING:
    from finemotion.controllers.controller import Controller
    from finemotion.hardware import HardwareLoop
    from finemotion.plants.plant import Plant

__all__ = [
    "DIRECT",
    "SIMULATED",
    "Arm",
    "Clock",
    "ControlStep",
    "DirectHardware",
    "Interface",
    "KernelArm",
    "RunLog",
    "SimulatedClock",
    "SimulatedHardware",
    "WallClock",
    "kernel_step",
    "run_sampled",
]

ControlStep = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[Command, FloatArray]]
"""``step(t, q, v, z) -> (command, z_dot)``: a controller's step
([`Controller.step`][finemotion.Controller.step]) or the compiled one
([`kernel_step`][finemotion.loop.kernel_step])."""


# ---------------------------------------------------------------------- the parts


class Arm(Protocol):
    """What the loop steps: a [`Plant`][finemotion.Plant], the compiled plant step, or a real
    arm's driver."""

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> PlantStep:
        """The state ``h`` seconds on under the held torque ``tau``, with the multiplier and
        the contact force at the step's start."""
        ...

    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> PlantAcceleration:
        """The acceleration, multiplier and contact force at ``(t, q, v)`` under ``tau``."""
        ...


class Interface(Protocol):
    """What lies between the controller and the arm: the sensing and the actuation."""

    def measure(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """What the controller sees at this control instant, ``(q_m, v_m)``."""
        ...

    def command(self, tau: FloatArray) -> FloatArray:
        """The torque the actuators aim at for this period, from the controller's ``tau``."""
        ...

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, target: FloatArray, h: float
    ) -> FloatArray:
        """The torque on the arm over the plant step of length ``h`` from ``(t, q, v)``
        (``h = 0``: at the last sample, which no step follows)."""
        ...

    def reading(self) -> tuple[FloatArray, FloatArray] | None:
        """What the sensing read last, before any delay, for the log (``None``: nothing to
        log, the controller read the true state)."""
        ...


class Clock(Protocol):
    """When each period runs: ``wait`` for its release, then note its control step's end
    and its end."""

    def wait(self, k: int) -> None:
        """Return when period ``k`` may start."""
        ...

    def controlled(self, k: int) -> None:
        """Period ``k``'s control step (and its state update) is done."""
        ...

    def ended(self, k: int) -> None:
        """Period ``k``'s work (control and plant) is done."""
        ...


class DirectHardware:
    """No hardware: the controller reads the true state, its torque reaches the arm exactly."""

    def measure(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        return q, v

    def command(self, tau: FloatArray) -> FloatArray:
        return tau

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, target: FloatArray, h: float
    ) -> FloatArray:
        return target

    def reading(self) -> None:
        return None


DIRECT = DirectHardware()
"""The identity [`Interface`][finemotion.loop.Interface]."""


class SimulatedHardware:
    """A [`HardwareLoop`][finemotion.hardware.HardwareLoop] between the controller and a
    simulated arm: its sensing and actuation, and the friction of the true arm (held over
    each plant step, from the plant's acceleration without it; none at the last sample).

    Args:
        devices: the run's chain of effects.
        plant: the true arm (its acceleration drives the stick-slip friction).
    """

    def __init__(self, devices: HardwareLoop, plant: Plant) -> None:
        self.devices = devices
        self.plant = plant
        self._friction = devices.has_friction

    def measure(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        q_m, v_m = self.devices.measure(q, v)
        return q_m, v_m

    def command(self, tau: FloatArray) -> FloatArray:
        return self.devices.command(tau)

    def apply(
        self, t: float, q: FloatArray, v: FloatArray, target: FloatArray, h: float
    ) -> FloatArray:
        devices = self.devices
        tau = devices.apply(target, h)
        if self._friction and h > 0.0:
            a_free = self.plant.acceleration(t, q, v, tau).a
            tau = tau + devices.friction(q, v, a_free, h)
        return tau

    def reading(self) -> tuple[FloatArray, FloatArray]:
        q_m, v_m = self.devices.measured[-1]
        return q_m, v_m


class SimulatedClock:
    """A clock that never waits: simulated time."""

    def wait(self, k: int) -> None:
        pass

    def controlled(self, k: int) -> None:
        pass

    def ended(self, k: int) -> None:
        pass


SIMULATED = SimulatedClock()
"""The [`Clock`][finemotion.loop.Clock] of a simulation."""


class WallClock:
    """The wall clock (``time.perf_counter``): period ``k`` is released ``k`` periods after
    the first release, one period after the first `wait`; the clock sleeps until
    ``busy_wait`` before each release, then spins. A late period does not shift the later
    releases.

    Times are seconds from the first release, one entry per period.

    Args:
        periods: how many periods may run.
        period: the control period [s].
        busy_wait: how long before each release the clock stops sleeping and spins [s].

    Attributes:
        release: when each period was due to start, ``k period``, (periods,) [s].
        start: when it started (after the wait), (periods,) [s] (NaN: did not run).
        control_end: when its control step and state update were done, (periods,) [s].
        end: when its work was done, (periods,) [s].
        done: how many periods ended.
    """

    def __init__(self, periods: int, period: float, busy_wait: float) -> None:
        self.period = period
        self.busy_wait = busy_wait
        self.release = np.arange(periods) * period
        self.start = np.full(periods, np.nan)
        self.control_end = np.full(periods, np.nan)
        self.end = np.full(periods, np.nan)
        self.done = 0
        self._origin = math.nan
        self._due = math.nan

    def wait(self, k: int) -> None:
        if k == 0:
            self._origin = time.perf_counter() + self.period  # the first release
        due = self._origin + k * self.period
        wait_until(due, self.busy_wait)
        began = time.perf_counter()
        self._due = due
        self.start[k] = began - self._origin

    def controlled(self, k: int) -> None:
        self.control_end[k] = time.perf_counter() - self._origin

    def ended(self, k: int) -> None:
        self.end[k] = time.perf_counter() - self._origin
        self.release[k] = self._due - self._origin  # rounded as the others: start >= release
        self.done = k + 1


def wait_until(deadline: float, busy_wait: float) -> None:
    """Sleep until ``busy_wait`` before ``deadline`` (``time.perf_counter`` time), then spin."""
    remaining = deadline - time.perf_counter()
    if remaining > busy_wait:
        time.sleep(remaining - busy_wait)
    while time.perf_counter() < deadline:
        pass


class KernelArm:
    """The compiled plant step (``CompiledRun.kernel.advance``) as an
    [`Arm`][finemotion.loop.Arm]; the plant's own ``acceleration`` for the last sample.
    It gives no multiplier and no contact force: the compiled step covers the
    [`FreePlant`][finemotion.FreePlant] only.

    Args:
        kernel: the compiled run (``CompiledRun.kernel``).
        plant: the plant it compiles.
    """

    def __init__(self, kernel: Any, plant: Plant) -> None:
        self.kernel = kernel
        self.plant = plant
        self._no_multiplier = np.zeros(plant.multiplier_size)

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> PlantStep:
        q_next, v_next = self.kernel.advance(t, q, v, tau, h)
        return PlantStep(q_next, v_next, self._no_multiplier, NO_CONTACT)

    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> PlantAcceleration:
        return self.plant.acceleration(t, q, v, tau)


def kernel_step(kernel: Any, controller: Controller, instants: FloatArray) -> ControlStep:
    """The compiled control step (``CompiledRun.kernel.step``) as a
    [`ControlStep`][finemotion.loop.ControlStep] at the sampling ``instants`` [s], with the
    controller's desired states there sampled once, before the loop."""
    samples = controller.trajectory.sample(instants)
    desired = {float(t): (samples.q[i], samples.v[i], samples.a[i]) for i, t in enumerate(instants)}

    def step(t: float, q: FloatArray, v: FloatArray, z: FloatArray) -> tuple[Command, FloatArray]:
        tau, lambda_hat, u_cs, S, error, condition, z_dot = kernel.step(q, v, z, *desired[t])
        return Command(tau, lambda_hat, u_cs, S, error, condition), z_dot

    return step


# ---------------------------------------------------------------------- the log


class RunLog:
    """What a run computes, one row per logged sample, in arrays sized before the run.

    Row ``i`` is the sample at ``t_i``: the state, ``z``, the command held there, and the
    plant's multiplier and contact force at the step's start. Under sampled control ``z`` is
    the one the controller stepped on at a sampling instant, and the one it moved on to at
    the period's other steps. With hardware (``hardware=True``) a row also keeps what the
    sensing read (before the delay) and the torque the arm received.

    Args:
        controller: the run's controller (the widths of its command and state).
        plant: the run's plant (the width of its multiplier).
        rows: the most rows the run logs (``len(times)``).
        hardware: whether to keep the hardware columns.
    """

    def __init__(self, controller: Controller, plant: Plant, rows: int, *, hardware: bool) -> None:
        robot = plant.robot
        nq, nv = robot.nq, robot.nv
        constraint = controller.constraint
        m = constraint.dim if constraint is not None else 0
        k = constraint.robot.nv - m if constraint is not None else nv
        self.num_parameters = controller.num_parameters
        self.theta_hat = controller.theta_hat
        self.count = 0
        self.t = np.empty(rows)
        self.q = np.empty((rows, nq))
        self.v = np.empty((rows, nv))
        self.z = np.empty((rows, controller.init().size))
        self.tau = np.empty((rows, nv))
        self.S = np.empty((rows, nv))
        self.e = np.empty((rows, k))
        self.lam = np.empty((rows, m))
        self.u = np.empty((rows, m))
        self.cond = np.empty(rows)
        self.plant_lam = np.empty((rows, plant.multiplier_size))
        self.contact = np.empty((rows, 3))
        self.keeps_sensing = hardware
        kept = rows if hardware else 0  # NaN in a row whose interface read nothing
        self.q_measured = np.full((kept, nq), np.nan)
        self.v_measured = np.full((kept, nv), np.nan)
        self.tau_applied = np.full((kept, nv), np.nan)

    def held(self, i: int, count: int, z: FloatArray, z_next: FloatArray, cmd: Command) -> None:
        """The command held over rows ``i .. i + count - 1``: ``z`` at row ``i``, ``z_next`` at
        the others."""
        end = i + count
        self.z[i] = z
        self.z[i + 1 : end] = z_next
        tau, lambda_hat, u_cs, S, tracking_error, condition = cmd
        self.tau[i:end] = tau
        self.lam[i:end] = lambda_hat
        self.u[i:end] = u_cs
        self.S[i:end] = S
        self.e[i:end] = tracking_error
        self.cond[i:end] = condition

    def state(self, i: int, t: float, q: FloatArray, v: FloatArray) -> None:
        """Row ``i``'s time and state."""
        self.t[i] = t
        self.q[i] = q
        self.v[i] = v

    def sensed(self, i: int, reading: tuple[FloatArray, FloatArray], tau: FloatArray) -> None:
        """Row ``i``'s hardware columns: what the sensing read, the torque the arm received
        (nothing without them)."""
        if not self.keeps_sensing:
            return
        self.q_measured[i] = reading[0]
        self.v_measured[i] = reading[1]
        self.tau_applied[i] = tau

    def stepped(self, i: int, multiplier: FloatArray, contact_force: FloatArray) -> None:
        """Row ``i``'s multiplier and contact force; row ``i`` is logged."""
        self.plant_lam[i] = multiplier
        self.contact[i] = contact_force
        self.count = i + 1

    def write(
        self,
        t: float,
        q: FloatArray,
        v: FloatArray,
        z: FloatArray,
        cmd: Command,
        multiplier: FloatArray,
        contact_force: FloatArray,
    ) -> None:
        """One more row (the continuous and adaptive paths)."""
        i = self.count
        self.state(i, t, q, v)
        self.held(i, 1, z, z, cmd)
        self.stepped(i, multiplier, contact_force)

    def drop_last(self) -> None:
        """Forget the last row."""
        self.count -= 1

    def stack(self) -> dict[str, FloatArray]:
        """The logged rows, time first: ``t, q, v, theta, z, tau, S, e, lam, u, cond,
        plant_lam, contact``."""
        n = self.count
        z = self.z[:n]
        return {
            "t": self.t[:n],
            "q": self.q[:n],
            "v": self.v[:n],
            "theta": np.array(self.theta_hat(z), dtype=float).reshape(n, self.num_parameters),
            "z": z,
            "tau": self.tau[:n],
            "S": self.S[:n],
            "e": self.e[:n],
            "lam": self.lam[:n],
            "u": self.u[:n],
            "cond": self.cond[:n],
            "plant_lam": self.plant_lam[:n],
            "contact": self.contact[:n],
        }

    def sensing(self) -> dict[str, FloatArray]:
        """The hardware columns of the logged rows: ``q_measured``, ``v_measured``,
        ``tau_applied``."""
        n = self.count
        return {
            "q_measured": self.q_measured[:n],
            "v_measured": self.v_measured[:n],
            "tau_applied": self.tau_applied[:n],
        }


# ---------------------------------------------------------------------- the loop


def run_sampled(
    times: FloatArray,
    q: FloatArray,
    v: FloatArray,
    z: FloatArray,
    *,
    h: float,
    substeps: int,
    step: ControlStep,
    arm: Arm,
    log: RunLog,
    max_velocity: float,
    hardware: Interface = DIRECT,
    clock: Clock = SIMULATED,
    bar: Any = None,
) -> None:
    """Sampled control from ``(q, v, z)`` at ``times[0]``: the command of each sampling
    instant (every ``substeps`` plant steps) held over the period, ``z`` one Euler step per
    period; every sample written into ``log`` (see the module).

    Args:
        times: the plant steps' times ``i h``, shape (n + 1,) [s].
        q: the arm's joint positions at ``times[0]``, shape (nq,).
        v: its joint velocities there, shape (nv,).
        z: the controller's state there.
        h: the plant step [s].
        substeps: plant steps per control period.
        step: the control step.
        arm: the plant step.
        log: where the samples go (``len(times)`` rows).
        max_velocity: a joint speed beyond this ends the run [rad/s].
        hardware: the sensing and actuation (the identity by default).
        clock: when each period runs (simulated time by default).
        bar: a tqdm bar to advance every 100 plant steps, or ``None``.

    Raises:
        SimulationDivergedError: a joint speed beyond ``max_velocity``, or the arm's step
            failed; the samples before (and the failed step's start) are logged.
        FinemotionError: what the controller or the arm raised; the samples before are
            logged.
    """
    stamps = times.tolist()
    n = len(stamps) - 1
    held = substeps * h
    no_multiplier = np.zeros(log.plant_lam.shape[1])
    measure, send, apply, reading = (
        hardware.measure,
        hardware.command,
        hardware.apply,
        hardware.reading,
    )
    advance = arm.advance
    i = k = 0
    cmd: Command | None = None
    target: FloatArray = np.zeros(0)
    while i < n:
        clock.wait(k)
        t = stamps[i]
        q_m, v_m = measure(q, v)
        cmd, z_dot = step(t, q_m, v_m, z)
        target = send(cmd.tau)
        z_next = z + held * z_dot
        clock.controlled(k)
        count = min(substeps, n - i)
        log.held(i, count, z, z_next, cmd)
        for _ in range(count):
            t = stamps[i]
            tau = apply(t, q, v, target, h)
            log.state(i, t, q, v)
            seen = reading()
            if seen is not None:
                log.sensed(i, seen, tau)
            try:
                stepped = advance(t, q, v, tau, h)
            except SimulationDivergedError:
                log.stepped(i, no_multiplier, _start_contact(arm, t, q, v, tau))
                raise
            log.stepped(i, stepped.multiplier, stepped.contact_force)
            q, v = stepped.q, stepped.v
            speed = float(np.abs(v).max())
            if not speed <= max_velocity:
                raise SimulationDivergedError.joint_speed(stamps[i + 1], speed, max_velocity)
            i += 1
            if bar is not None and i % 100 == 0:
                bar.update(100)
        z = z_next
        clock.ended(k)
        k += 1
    t = stamps[n]
    if cmd is None or n % substeps == 0:
        q_m, v_m = measure(q, v)
        cmd, _ = step(t, q_m, v_m, z)
        target = send(cmd.tau)
    tau = apply(t, q, v, target, 0.0)
    log.state(n, t, q, v)
    log.held(n, 1, z, z, cmd)
    seen = reading()
    if seen is not None:
        log.sensed(n, seen, tau)
    last = arm.acceleration(t, q, v, tau)
    log.stepped(n, last.multiplier, last.contact_force)


def _start_contact(arm: Arm, t: float, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
    """The contact force at a failed step's start (zero if the arm cannot tell)."""
    try:
        return arm.acceleration(t, q, v, tau).contact_force
    except (FinemotionError, np.linalg.LinAlgError):
        return NO_CONTACT
