"""A Franka arm (FR3, Panda) in torque control at 1 kHz, through libfranka's Python bindings.

[`FrankaDriver`][finemotion.drivers.franka.FrankaDriver] talks to the arm's Franka Control
Interface with ``pylibfranka`` (libfranka 0.21, bundled in its wheel; ``pip install
'finemotion[franka]'``). What it relies on, as libfranka gives it:

- torque control: ``Robot.start_torque_control()``, then one ``readOnce()`` (which blocks
  until the arm's next 1 ms tick) and one ``writeOnce(Torques)`` per tick; the motion ends
  on a command whose ``motion_finished`` is set;
- **the arm compensates its own gravity**: the command must not contain it, so the loop
  sends the law's torque minus the model's gravity (``compensates_gravity``);
- the arm's **reflexes** (a torque discontinuity beyond 1000 N m/s, a torque beyond its
  limits, a joint beyond its speed limit, a communication gap of some 20 ms, ...) abort the
  motion: libfranka raises a ``ControlException`` that names them, which becomes an
  [`ArmReflexError`][finemotion.ArmReflexError] with the names. The arm then stays stopped
  until ``automatic_error_recovery()``, which the driver calls only when asked
  (`recover`, or ``FrankaDriver(host, recover=True)`` for a reflex found at connection);
- the **late ticks**: the arm's clock (``RobotState.time``) advances by one period per
  packet; a tick on which it advanced by more counts the packets the arm did not get in
  time, and ``control_command_success_rate`` is its share of the last commands that arrived.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import re
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.drivers.base import ArmState, DriverHealth
from finemotion.errors import (
    ArmConnectionError,
    ArmError,
    ArmReflexError,
    MissingDependencyError,
    SpecMismatchError,
)

if TYPE_CHECKING:
    from finemotion.spec import ArmSpec

__all__ = ["FRANKA_ARMS", "FrankaDriver"]

_ROTORS = (0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074)

FRANKA_ARMS: dict[str, dict[str, Any]] = {
    "fr3": {
        "torque_limits": (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
        "torque_rate_limit": 1000.0,
        "rotor_inertia": _ROTORS,
    },
    "panda": {
        "torque_limits": (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
        "torque_rate_limit": 1000.0,
        "rotor_inertia": _ROTORS,
    },
}
"""The arms the driver knows: their published joint-torque limits [N m] and torque-rate limit
[N m/s] (Franka's robot specifications; a spec may state these or less), and the motors'
inertia as the joints see it [kg m^2], which Franka does not publish: these are MuJoCo
Menagerie's FR3 (its joints' ``armature``), given to the dry run's arm
([`Robot.with_rotor_inertia`][finemotion.Robot.with_rotor_inertia]). The URDF leaves it out;
without it the FR3's last link (1.2e-4 kg m^2) turns the hardware model's torque noise and
stick-slip into wrist speeds of several rad/s that no real wrist reaches."""

INSTALL = "python3 -m pip install 'finemotion[franka]'  (pylibfranka, libfranka's bindings)"

_NAMES = re.compile(r'"([A-Za-z0-9_]+)"')


def _library() -> Any:
    try:
        import pylibfranka
    except ImportError as e:
        raise MissingDependencyError(
            f"driving a Franka needs pylibfranka ({type(e).__name__}: {e})", install=INSTALL
        ) from None
    return pylibfranka


class FrankaDriver:
    """A Franka through pylibfranka (see the module).

    Args:
        host: the arm's (or its controller's) address.
        recover: when the arm is found stopped by a reflex at `connect`, clear it
            (``automatic_error_recovery``) instead of refusing.
        arm: which Franka: ``"fr3"`` or ``"panda"`` (its published limits bound the spec).
    """

    name = "franka"
    period = 1e-3
    compensates_gravity = True
    nv = 7

    @property
    def rotor_inertia(self) -> tuple[float, ...]:
        """The motors' inertia as the joints see it (`FRANKA_ARMS`), for the dry run's arm."""
        return tuple(FRANKA_ARMS[self.arm]["rotor_inertia"])

    def __init__(self, host: str, *, recover: bool = False, arm: str = "fr3") -> None:
        if arm not in FRANKA_ARMS:
            raise SpecMismatchError(
                f"unknown Franka {arm!r}; known: {', '.join(FRANKA_ARMS)}", figure="arm", value=arm
            )
        self.host = str(host)
        self.arm = arm
        self.recover_at_connect = bool(recover)
        self._lib = _library()
        self._robot: Any = None
        self._control: Any = None
        self._scheduling: tuple[int, Any] | None = None  # the thread's, before libfranka's
        self._ticks = 0
        self._late = 0
        self._last_time: float | None = None
        self._lowest_rate: float | None = None
        self._errors: tuple[str, ...] = ()

    # ------------------------------------------------------------------ the spec

    def check_spec(self, spec: ArmSpec) -> None:
        """The spec states this arm: its torque limits and rate limit are stated and at most
        the arm's published ones.

        Raises:
            SpecMismatchError: the figure that does not match, with the arm's.
        """
        published = FRANKA_ARMS[self.arm]
        limits = spec.torque_limits
        if limits is None or isinstance(limits, str):
            raise SpecMismatchError(
                f"the spec must state the {self.arm}'s torque limits (e.g. ArmSpec.preset("
                f"'{self.arm}')), got {limits!r}: the guard clips what leaves to them",
                figure="torque_limits",
                value=limits,
                arm_value=published["torque_limits"],
            )
        stated = np.broadcast_to(np.asarray(limits, dtype=float), (self.nv,))
        arm_limits = np.array(published["torque_limits"])
        if np.any(stated > arm_limits):
            joint = int(np.argmax(stated - arm_limits))
            raise SpecMismatchError(
                f"the spec's torque limit of joint {joint + 1} is {stated[joint]:g} N m, the "
                f"{self.arm}'s is {arm_limits[joint]:g} N m",
                figure="torque_limits",
                value=limits,
                arm_value=published["torque_limits"],
            )
        rate = spec.torque_rate_limit
        arm_rate = published["torque_rate_limit"]
        worst = None if rate is None else float(np.max(rate))
        if worst is None or worst > arm_rate:
            raise SpecMismatchError(
                f"the spec's torque_rate_limit is {rate!r} N m/s; the {self.arm}'s reflex stops "
                f"it beyond {arm_rate:g} N m/s: state at most that",
                figure="torque_rate_limit",
                value=rate,
                arm_value=arm_rate,
            )

    # ------------------------------------------------------------------ the interface

    def connect(self) -> ArmState:
        state = self._read_once()
        found = _errors(state.current_errors)
        if found:
            if not self.recover_at_connect:
                raise ArmReflexError(
                    f"the Franka at {self.host} is stopped by its reflex {', '.join(found)}: "
                    "recover it first (finemotion drive --recover, or FrankaDriver(..., "
                    "recover=True))",
                    arm=self.name,
                    reflexes=found,
                    detail=str(state.current_errors),
                )
            self.recover()
            state = self._read_once()
        return _state(state)

    def start(self) -> ArmState:
        robot = self._require_robot()
        self._ticks = self._late = 0
        self._last_time = None
        self._lowest_rate = None
        try:
            self._control = robot.start_torque_control()
        except Exception as e:
            raise self._translated(e, "starting torque control") from None
        del robot
        return self.read()

    def read(self) -> ArmState:
        # No local name holds the control object: a traceback kept by the caller would keep
        # it alive, and libfranka would refuse the next motion ("another control or read
        # operation is running").
        if self._control is None:
            raise ArmError("the Franka is not under torque control: call start()", arm=self.name)
        try:
            state, _ = self._control.readOnce()
        except Exception as e:
            self._end_control()
            raise self._translated(e, "reading the arm") from None
        now = state.time.to_sec()
        if self._last_time is not None:
            skipped = round((now - self._last_time) / self.period) - 1
            self._late += max(0, int(skipped))
        self._last_time = now
        rate = float(state.control_command_success_rate)
        if self._ticks > 100:  # the rate is over the last 100 commands
            self._lowest_rate = rate if self._lowest_rate is None else min(self._lowest_rate, rate)
        return _state(state)

    def send(self, tau: FloatArray) -> None:
        self._write(tau, finished=False)

    def finish(self, tau: FloatArray) -> None:
        self._write(tau, finished=True)
        self._end_control()

    def close(self) -> None:
        """Stop a motion still running, drop the connection (libfranka keeps it open while
        any of its objects lives, and a second connection to the arm hangs), and give the
        thread back the scheduling it had before the connection (libfranka raises it to
        ``SCHED_FIFO`` at the highest priority, which every process the thread starts later
        would inherit)."""
        if self._control is not None and self._robot is not None:
            # Already stopped by a reflex, or the connection is gone: nothing to stop.
            with contextlib.suppress(Exception):
                self._robot.stop()
        self._control = None
        self._robot = None
        gc.collect()
        if self._scheduling is not None:
            _set_scheduling(self._scheduling)
            self._scheduling = None

    def health(self) -> DriverHealth:
        ticks = self._ticks
        return DriverHealth(
            ticks=ticks,
            late=self._late,
            late_share=self._late / ticks if ticks else None,
            errors=self._errors,
            detail={"lowest_command_success_rate": self._lowest_rate, "host": self.host},
        )

    def recover(self) -> None:
        robot = self._require_robot()
        try:
            robot.automatic_error_recovery()
        except Exception as e:
            raise self._translated(e, "recovering") from None
        self._errors = ()

    # ------------------------------------------------------------------ the details

    def _write(self, tau: FloatArray, *, finished: bool) -> None:
        if self._control is None:
            raise ArmError("the Franka is not under torque control: call start()", arm=self.name)
        command = self._lib.Torques(np.asarray(tau, dtype=float).tolist())
        if finished:
            command.motion_finished = True
        try:
            self._control.writeOnce(command)
        except Exception as e:
            self._end_control()
            raise self._translated(e, "sending the command") from None
        self._ticks += 1

    def _end_control(self) -> None:
        """Forget the motion's control object (libfranka ends the motion with it)."""
        self._control = None
        gc.collect()

    def _read_once(self) -> Any:
        try:
            return self._require_robot().read_once()
        except Exception as e:
            raise self._translated(e, "reading the arm's state") from None

    def _require_robot(self) -> Any:
        """The connection, made on first use."""
        if self._robot is None:
            lib = self._lib
            if self._scheduling is None:
                self._scheduling = _scheduling()
            try:
                self._robot = lib.Robot(self.host, lib.RealtimeConfig.kIgnore)
            except Exception as e:  # libfranka's NetworkException, IncompatibleVersionException
                raise ArmConnectionError(
                    f"cannot reach the Franka at {self.host}: {type(e).__name__}: {e}",
                    arm=self.name,
                    host=self.host,
                ) from None
        return self._robot

    def _translated(self, error: Exception, doing: str) -> ArmError:
        """libfranka's exception as finemotion's: a reflex (its names), a refused command,
        or a lost connection."""
        text = str(error)
        kind = type(error).__name__
        if kind == "ControlException" and "reflex" in text:
            names = tuple(_NAMES.findall(text)) or ("unknown",)
            self._errors = names
            return ArmReflexError(
                f"the Franka stopped while {doing}: reflex {', '.join(names)} (libfranka: "
                f"{text}); the arm stays stopped until a recovery is asked for",
                arm=self.name,
                reflexes=names,
                detail=text,
            )
        if kind == "NetworkException":
            return ArmConnectionError(
                f"lost the Franka at {self.host} while {doing}: {text}",
                arm=self.name,
                host=self.host,
            )
        return ArmError(f"libfranka refused while {doing}: {kind}: {text}", arm=self.name)


def _scheduling() -> tuple[int, Any] | None:
    """The calling thread's scheduling policy and parameters (``None`` where the system has
    no such call)."""
    if not hasattr(os, "sched_getscheduler"):
        return None
    return os.sched_getscheduler(0), os.sched_getparam(0)


def _set_scheduling(scheduling: tuple[int, Any]) -> None:
    """Give the calling thread ``scheduling`` back (lowering a thread's class is always
    allowed)."""
    policy, param = scheduling
    if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
        os.sched_setscheduler(0, policy, param)


def _errors(errors: Any) -> tuple[str, ...]:
    """The active error flags' names (libfranka's ``Errors`` prints them as a list)."""
    return tuple(_NAMES.findall(str(errors)))


def _state(state: Any) -> ArmState:
    time = state.time.to_sec()
    return ArmState(
        q=np.array(state.q, dtype=float),
        dq=np.array(state.dq, dtype=float),
        tau=np.array(state.tau_J, dtype=float),
        time=float(time) if math.isfinite(time) else math.nan,
    )
