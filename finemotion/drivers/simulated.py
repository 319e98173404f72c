"""A simulated arm behind the driver interface, on the wall clock: the dry run of a real one.

[`SimulatedDriver`][finemotion.drivers.SimulatedDriver] steps a plant (the true arm) and a
hardware model (its sensing and actuation, [`Hardware`][finemotion.Hardware]) one period per
tick, and paces the ticks on the wall clock as an arm does. It also stands for the arm's
reflexes: given the limits of an [`ArmSpec`][finemotion.ArmSpec], a command beyond the
torque limits, a jump beyond the torque-rate limit, a joint beyond its velocity limit, or a
tick answered more than ``stall_periods`` late stops it with an
[`ArmReflexError`][finemotion.ArmReflexError] that names the reflex as the Franka names it.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.drivers.base import ArmState, DriverHealth
from finemotion.errors import ArmError, ArmReflexError, ConfigError
from finemotion.hardware import Hardware, HardwareLoop
from finemotion.loop import SimulatedHardware, wait_until

if TYPE_CHECKING:
    from finemotion.plants.plant import Plant
    from finemotion.robot import Robot
    from finemotion.spec import ArmSpec

__all__ = ["SimulatedDriver"]

BUSY_WAIT = 2e-4
"""How long before each tick the paced driver stops sleeping and spins [s]."""


class SimulatedDriver:
    """A plant and a hardware model behind the [`Driver`][finemotion.drivers.Driver]
    interface (see the module).

    Args:
        plant: the true arm.
        q0: where it is when the driver connects, (nq,).
        period: the control period [s].
        spec: the arm's statement: its limits for the reflexes, and (unless ``hardware`` is
            given) its hardware, ``spec.hardware()``, between the commands and the plant
            (``None``: neither).
        hardware: the hardware between the commands and the plant, instead of the spec's.
        model: the controller's model (the hardware model's velocity observer uses it).
        compensates_gravity: the arm adds the true arm's gravity torque to each command.
        paced: pace the ticks on the wall clock (``False``: as fast as it computes).
        substeps: plant steps per period (RK4).
        stall_periods: a tick answered later than this many periods is a
            ``communication_constraints_violation`` (paced only).
    """

    name = "simulated"

    def __init__(
        self,
        plant: Plant,
        q0: FloatArray,
        *,
        period: float,
        spec: ArmSpec | None = None,
        hardware: Hardware | None = None,
        model: Robot | None = None,
        compensates_gravity: bool = False,
        paced: bool = True,
        substeps: int = 1,
        stall_periods: int = 20,
    ) -> None:
        robot = plant.robot
        self.plant = plant
        self.robot = robot
        self.period = check.positive(period, "period")
        self.nv = robot.nv
        self.compensates_gravity = bool(compensates_gravity)
        self.paced = bool(paced)
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ConfigError(
                f"substeps must be a whole number >= 1, got {substeps!r}",
                name="substeps",
                value=substeps,
            )
        self.substeps = substeps
        self.stall_periods = stall_periods
        self._q0 = robot.as_configuration(q0, "q0")
        if hardware is None:
            hardware = spec.hardware() if spec is not None else Hardware()
        self.hardware = hardware
        self._devices = (
            HardwareLoop(hardware, robot, self.period, model=model or robot)
            if hardware.active
            else None
        )
        self._interface = None if self._devices is None else SimulatedHardware(self._devices, plant)
        self._limits: FloatArray | None = None
        self._rate: FloatArray | None = None
        if spec is not None:
            levels = spec.joint_levels(robot.nv, robot.torque_limits)
            self._limits = levels["torque_limits"]
            rate = levels["torque_rate_limit"]
            self._rate = None if rate is None else rate * self.period
        self._speed_limits = robot.velocity_limits
        self._reset()

    def _reset(self) -> None:
        self._q = self._q0.copy()
        self._v = np.zeros(self.nv)
        self._k = 0
        self._origin = float("nan")
        self._last: FloatArray | None = None
        self._applied = np.zeros(self.nv)
        self._late = 0
        self._active = False
        self._stopped: str | None = None

    @property
    def rotor_inertia(self) -> FloatArray:
        """The simulated arm's rotor inertia (its model's armature), (nv,) [kg m^2]."""
        return np.array(self.robot.model.armature, dtype=float)

    @property
    def true_state(self) -> tuple[FloatArray, FloatArray]:
        """The simulated arm's true ``(q, v)`` now (copies)."""
        return self._q.copy(), self._v.copy()

    @property
    def last_command(self) -> FloatArray | None:
        """The last command it received (``None``: none since `start`)."""
        return None if self._last is None else self._last.copy()

    # ------------------------------------------------------------------ the interface

    def connect(self) -> ArmState:
        return self._state()

    def start(self) -> ArmState:
        if self._stopped is not None:
            raise ArmReflexError(
                f"the simulated arm is stopped by its reflex {self._stopped}: call recover()",
                arm=self.name,
                reflexes=(self._stopped,),
                detail=self._stopped,
            )
        self._k = 0
        self._active = True
        self._last = None
        self._origin = time.perf_counter()
        return self._state()

    def read(self) -> ArmState:
        self._require_active()
        if self.paced:
            wait_until(self._origin + self._k * self.period, BUSY_WAIT)
        return self._state()

    def send(self, tau: FloatArray) -> None:
        self._require_active()
        command = np.asarray(tau, dtype=float)
        if command.shape != (self.nv,) or not np.all(np.isfinite(command)):
            self._reflex("non_finite_command", "the command is not finite or not (nv,)")
        if self.paced:
            late = time.perf_counter() - (self._origin + self._k * self.period)
            if late > self.period:
                self._late += 1
            if late > self.stall_periods * self.period:
                self._reflex(
                    "communication_constraints_violation",
                    f"the tick was answered {1e3 * late:.1f} ms late",
                )
        self._check_limits(command)
        self._last = command.copy()
        self._advance(command)
        self._k += 1

    def finish(self, tau: FloatArray) -> None:
        self.send(tau)
        self._active = False

    def close(self) -> None:
        self._active = False

    def health(self) -> DriverHealth:
        ticks = self._k
        errors = () if self._stopped is None else (self._stopped,)
        return DriverHealth(
            ticks=ticks,
            late=self._late,
            late_share=self._late / ticks if ticks else None,
            errors=errors,
        )

    def recover(self) -> None:
        self._stopped = None
        self._active = False

    # ------------------------------------------------------------------ the arm

    def _state(self) -> ArmState:
        q: FloatArray = self._q
        v: FloatArray = self._v
        if self._interface is not None:
            q, v = self._interface.measure(q, v)
        return ArmState(
            q=np.array(q, dtype=float),
            dq=np.array(v, dtype=float),
            tau=self._applied.copy(),
            time=self._k * self.period,
        )

    def _advance(self, command: FloatArray) -> None:
        q: FloatArray = self._q
        v: FloatArray = self._v
        torque = command + self.robot.gravity(q) if self.compensates_gravity else command
        h = self.period / self.substeps
        t = self._k * self.period
        target = torque if self._interface is None else self._interface.command(torque)
        for j in range(self.substeps):
            applied = (
                target
                if self._interface is None
                else self._interface.apply(t + j * h, q, v, target, h)
            )
            stepped = self.plant.advance(t + j * h, q, v, applied, h)
            q, v = stepped.q, stepped.v
            self._applied = np.array(applied, dtype=float)
        self._q, self._v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        over = np.abs(self._v) > self._speed_limits
        if np.any(over):
            joint = int(np.argmax(over))
            self._reflex(
                "joint_velocity_violation",
                f"joint {joint} at {self._v[joint]:.3g} rad/s, limit {self._speed_limits[joint]:g}",
            )

    def _check_limits(self, command: FloatArray) -> None:
        if self._limits is not None and np.any(np.abs(command) > self._limits):
            joint = int(np.argmax(np.abs(command) - self._limits))
            self._reflex(
                "tau_J_range_violation",
                f"joint {joint}: {command[joint]:.4g} N m, limit {self._limits[joint]:g}",
            )
        if self._rate is not None and self._last is not None:
            jump = np.abs(command - self._last)
            if np.any(jump > self._rate):
                joint = int(np.argmax(jump - self._rate))
                self._reflex(
                    "controller_torque_discontinuity",
                    f"joint {joint} jumped {jump[joint]:.4g} N m in one tick, limit "
                    f"{self._rate[joint]:g}",
                )

    def _reflex(self, name: str, why: str) -> None:
        self._stopped = name
        self._active = False
        raise ArmReflexError(
            f"the simulated arm stopped: {name} ({why})",
            arm=self.name,
            reflexes=(name,),
            detail=why,
        )

    def _require_active(self) -> None:
        if not self._active:
            raise ArmError(
                "the simulated arm is not under torque control: call start() first"
                + ("" if self._stopped is None else f" (stopped by {self._stopped})"),
                arm=self.name,
            )
