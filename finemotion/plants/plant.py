"""The base of the plants: the true arm that a controller drives."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.integration import rk4_step_second_order
from finemotion.robot import Robot

__all__ = ["Plant", "PlantAcceleration", "PlantStep"]

NO_CONTACT = np.zeros(3)
"""The contact force of a plant without an object [N] (read-only)."""
NO_CONTACT.flags.writeable = False


class PlantAcceleration(NamedTuple):
    """A plant's dynamics at one state under one torque.

    Attributes:
        a: the joint accelerations ``qdd``, shape (nv,) [rad/s^2 or m/s^2].
        multiplier: the plant's physical multiplier, shape (``multiplier_size``,).
        contact_force: the force the real object exerts on the tool, world frame, shape (3,)
            [N]; zero for plants without an object.
    """

    a: FloatArray
    multiplier: FloatArray
    contact_force: FloatArray


class PlantStep(NamedTuple):
    """One step of a plant under a held torque.

    Attributes:
        q, v: the state at the step's end.
        multiplier: the plant's physical multiplier at the step's start,
            shape (``multiplier_size``,).
        contact_force: the force the real object exerts on the tool at the step's start,
            world frame, shape (3,) [N].
    """

    q: FloatArray
    v: FloatArray
    multiplier: FloatArray
    contact_force: FloatArray


class Plant(ABC):
    """The true arm: joint accelerations from joint torques, and steps under a held torque.

    A plant owns its robot (the truth, with its own ``pin.Model`` and ``pin.Data``),
    separate from any controller's belief. Concrete plants give
    [`acceleration`][finemotion.Plant.acceleration], which returns everything the plant knows
    at that state (no state is kept between calls to be read afterwards);
    [`advance`][finemotion.Plant.advance] integrates it by RK4 unless a plant steps itself (MuJoCo).
    """

    multiplier_size: int = 0
    """Size of the physical multiplier the plant reports (``m`` for the ideal plant)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = cls.__dict__
        if ("acceleration" in own or "advance" in own) and "compiled" not in own:
            cls.compiled = Plant.compiled  # type: ignore[method-assign]

    def compiled(self) -> Any:
        """The plant's compiled form, a struct of the extension ``finemotion._step``, or
        ``None`` when it has none (a subclass that changes the dynamics but not this has
        none, so that the compiled step never runs dynamics it does not know)."""
        return None

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError(f"robot must be a finemotion.Robot, got {robot!r}", name="robot")
        self._robot = robot
        self._model = robot.model
        self._data = self._model.createData()
        self._damping = np.array(self._model.damping)
        self._nq, self._nv = self._model.nq, self._model.nv

    @property
    def robot(self) -> Robot:
        """The true arm."""
        return self._robot

    @abstractmethod
    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> PlantAcceleration:
        """``qdd`` (nv,) under ``tau`` at ``(t, q, v)``, with the plant's multiplier and the
        contact force there ([`PlantAcceleration`][finemotion.PlantAcceleration])."""

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> PlantStep:
        """The state after ``h`` seconds under the held torque ``tau``: one RK4 step of
        [`acceleration`][finemotion.Plant.acceleration]
        ([`rk4_step_second_order`][finemotion.integration.rk4_step_second_order]), with the
        multiplier and contact force at the step's start."""
        accel = self.acceleration
        a1, multiplier, contact = accel(t, q, v, tau)

        def acceleration(time: float, q_k: FloatArray, v_k: FloatArray) -> FloatArray:
            return accel(time, q_k, v_k, tau)[0]

        q_next, v_next = rk4_step_second_order(acceleration, t, q, v, h, self._integrate, a1=a1)
        return PlantStep(q_next, v_next, multiplier, contact)

    def _integrate(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """``q (+) dq``: ``pin.integrate`` on the positions of continuous joints."""
        return q + dq if self._nq == self._nv else pin.integrate(self._model, q, dq)

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The plant's kind and options, for result files."""
