"""Drivers of real arms, behind one interface ([`Driver`][finemotion.drivers.Driver]).

- [`SimulatedDriver`][finemotion.drivers.SimulatedDriver]: a plant and a hardware model on
  the wall clock, for dry runs;
- [`FrankaDriver`][finemotion.drivers.franka.FrankaDriver]: a Franka (FR3, Panda) through
  libfranka's Python bindings, ``pylibfranka``, in torque control at 1 kHz.

[`finemotion.drive`][finemotion.drive] runs a controller on any of them.
"""

from __future__ import annotations

from finemotion.drivers.base import ArmState, Driver, DriverHealth
from finemotion.drivers.simulated import SimulatedDriver

__all__ = ["ArmState", "Driver", "DriverHealth", "FrankaDriver", "SimulatedDriver"]


def __getattr__(name: str) -> object:
    # The Franka driver imports pylibfranka only when it is asked for.
    if name == "FrankaDriver":
        from finemotion.drivers.franka import FrankaDriver

        return FrankaDriver
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
