"""What a driver of a real arm gives the loop: its state at each tick, and a torque sent back.

A [`Driver`][finemotion.drivers.Driver] is one arm behind its vendor's client library (or a
simulation of one, [`SimulatedDriver`][finemotion.drivers.SimulatedDriver]). Its torque
loop is paced by the arm: `start` begins torque control and returns the first state,
`read` blocks until the next tick, `send` answers that tick, `finish` ends the motion with
a last command, `close` lets go of the arm. `health` says how the loop has gone (the
cycles the arm counted as late), `recover` clears a reflex, and only when called.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from finemotion._validation import FloatArray

__all__ = ["ArmState", "Driver", "DriverHealth"]


@dataclass(frozen=True)
class ArmState:
    """What the arm reports at one tick.

    Attributes:
        q: joint positions [rad].
        dq: joint velocities [rad/s] (the arm's own estimate).
        tau: measured joint torques [N m] (with gravity, as the torque sensors read them;
            NaN where the arm has none).
        time: the arm's clock [s] (its own count of ticks).
    """

    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    time: float


@dataclass(frozen=True)
class DriverHealth:
    """How the torque loop has gone, as the arm (or the simulation) counted it.

    Attributes:
        ticks: the ticks answered.
        late: the ticks the arm counted as late or lost (its own count).
        late_share: ``late / ticks`` (``None`` before any tick).
        errors: the arm's active error flags, by name (empty: none).
        detail: anything else the driver reports (e.g. the success rate libfranka gives).
    """

    ticks: int
    late: int
    late_share: float | None
    errors: tuple[str, ...] = ()
    detail: dict[str, object] = field(default_factory=dict)


@runtime_checkable
class Driver(Protocol):
    """One arm's torque interface (see the module).

    Attributes:
        name: the driver's name (``"franka"``, ``"simulated"``).
        period: the arm's control period [s] (1 ms for the Franka's FCI).
        compensates_gravity: whether the arm adds its own gravity torque to the command (the
            Franka does): the loop then sends the law's torque minus the model's gravity.
        nv: the arm's joints.
    """

    name: str
    period: float
    compensates_gravity: bool
    nv: int

    def connect(self) -> ArmState:
        """Reach the arm; its state, read outside any motion."""
        ...

    def start(self) -> ArmState:
        """Begin torque control; the first tick's state."""
        ...

    def read(self) -> ArmState:
        """The next tick's state (blocks until the arm's tick)."""
        ...

    def send(self, tau: FloatArray) -> None:
        """The torque for the tick just read [N m] (without gravity when the arm adds it)."""
        ...

    def finish(self, tau: FloatArray) -> None:
        """End the motion on this last command (the tick just read)."""
        ...

    def close(self) -> None:
        """Let go of the arm (idempotent)."""
        ...

    def health(self) -> DriverHealth:
        """How the loop has gone so far."""
        ...

    def recover(self) -> None:
        """Clear the arm's reflex, so that it can move again."""
        ...
