"""The base of the plants: the true arm that a controller drives (DESIGN §7)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.robot import Robot

__all__ = ["Plant"]


class Plant(ABC):
    """The true arm: joint accelerations from joint torques.

    A plant owns its robot (the truth, with its own ``pin.Model`` and ``pin.Data``),
    separate from any controller's belief.
    """

    multiplier_size: int = 0
    """Size of the physical multiplier the plant reports (``m`` for the ideal plant)."""

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError(f"robot must be a finemotion.Robot, got {robot!r}", name="robot")
        self._robot = robot
        self._model = robot.model
        self._data = self._model.createData()
        self._damping = np.array(self._model.damping)

    @property
    def robot(self) -> Robot:
        """The true arm."""
        return self._robot

    @abstractmethod
    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``qdd`` (nv,) under ``tau``, and the plant's multiplier (``multiplier_size``,)."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The plant's kind and options, for result files."""
