"""The base of the plants: the true arm that a controller drives (DESIGN §7)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.robot import Robot

__all__ = ["Plant"]

_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


class Plant(ABC):
    """The true arm: joint accelerations from joint torques.

    A plant owns its robot (the truth, with its own ``pin.Model`` and ``pin.Data``),
    separate from any controller's belief.
    """

    multiplier_size: int = 0
    """Size of the physical multiplier the plant reports (``m`` for the ideal plant)."""

    steps_held_torque: bool = False
    """Whether the plant advances itself under a held torque (:meth:`advance`): then the
    simulation hands it each step of sampled control instead of integrating
    :meth:`acceleration` itself."""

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

    def contact_force(self) -> FloatArray:
        """The force the real object exerts on the tool, world frame, shape (3,) [N].

        At the state of the last :meth:`acceleration` or :meth:`advance` call; zero for
        plants without an object.
        """
        return _NO_FORCE

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> tuple[FloatArray, FloatArray]:
        """The state ``(q, v)`` after ``h`` seconds under the held torque ``tau``.

        Only for plants with :attr:`steps_held_torque`; the others are integrated by the
        simulation from :meth:`acceleration`.
        """
        raise NotImplementedError(f"{type(self).__name__} does not step itself")

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The plant's kind and options, for result files."""
