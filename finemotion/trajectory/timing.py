"""Time laws ``s(t)``: how far along a path the desired point is at time ``t``.

Each law returns ``(s, sd, sdd, sddd)`` [m, m/s, m/s^2, m/s^3]. Both laws below are C^3
in time, so a path built on them gives a C^3 desired trajectory (Theorem 1 asks for
``q_d`` in C^3).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from finemotion import _validation as check

__all__ = ["RampedSpeed", "RestToRest", "TimeLaw"]


class TimeLaw(ABC):
    """A scalar time law ``s(t)`` with three derivatives."""

    @abstractmethod
    def evaluate(self, t: float) -> tuple[float, float, float, float]:
        """``(s, sd, sdd, sddd)`` at time ``t`` [s]."""

    @property
    @abstractmethod
    def duration(self) -> float | None:
        """When the motion ends [s], or ``None`` if it goes on."""


class RampedSpeed(TimeLaw):
    """At rest until ``t = 0``, then a smooth speed-up to ``speed`` over ``ramp_time``, held after.

    The speed follows the quintic smoothstep ``S(u) = 6u^5 - 15u^4 + 10u^3``,
    ``u = t / ramp_time``: acceleration and jerk are zero at both ends of the ramp, so
    ``s(t)`` is C^3. The ramp covers ``speed * ramp_time / 2``.

    Args:
        speed: the cruise speed, > 0 [m/s].
        ramp_time: the speed-up time, >= 0 [s] (0: constant speed from ``t = 0``).
    """

    def __init__(self, speed: float, ramp_time: float = 0.0) -> None:
        self.speed = check.positive(speed, "speed")
        self.ramp_time = check.positive(ramp_time, "ramp_time", allow_zero=True)

    @property
    def duration(self) -> float | None:
        return None

    def evaluate(self, t: float) -> tuple[float, float, float, float]:
        V, T = self.speed, self.ramp_time
        if t <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if t >= T:
            return V * (0.5 * T + (t - T)), V, 0.0, 0.0
        u = t / T
        s = V * T * u**4 * (u * u - 3.0 * u + 2.5)
        sd = V * u**3 * (6.0 * u * u - 15.0 * u + 10.0)
        sdd = V / T * 30.0 * u * u * (u - 1.0) ** 2
        sddd = V / (T * T) * 60.0 * u * (2.0 * u - 1.0) * (u - 1.0)
        return s, sd, sdd, sddd

    def __repr__(self) -> str:
        return f"RampedSpeed(speed={self.speed}, ramp_time={self.ramp_time})"


class RestToRest(TimeLaw):
    """From rest at ``s = 0`` to rest at ``s = length`` in ``duration`` (septic polynomial).

    ``s = L (35u^4 - 84u^5 + 70u^6 - 20u^7)``: velocity, acceleration and jerk vanish at
    both ends; the peak speed is ``35/16 L / duration``.

    Args:
        length: the distance, > 0 [m].
        duration: the time, > 0 [s].
    """

    PEAK_SPEED_FACTOR = 35.0 / 16.0

    def __init__(self, length: float, duration: float) -> None:
        self.length = check.positive(length, "length")
        self._duration = check.positive(duration, "duration")

    @classmethod
    def with_peak_speed(cls, length: float, speed: float) -> RestToRest:
        """The rest-to-rest law over ``length`` whose peak speed is ``speed``."""
        speed = check.positive(speed, "speed")
        return cls(length, cls.PEAK_SPEED_FACTOR * check.positive(length, "length") / speed)

    @property
    def duration(self) -> float:
        return self._duration

    def evaluate(self, t: float) -> tuple[float, float, float, float]:
        L, T = self.length, self._duration
        if t <= 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if t >= T:
            return L, 0.0, 0.0, 0.0
        u = t / T
        s = L * u**4 * (35.0 - 84.0 * u + 70.0 * u * u - 20.0 * u**3)
        sd = L / T * 140.0 * u**3 * (1.0 - u) ** 3
        sdd = L / (T * T) * 420.0 * u * u * (1.0 - u) ** 2 * (1.0 - 2.0 * u)
        sddd = L / (T * T * T) * 840.0 * u * (1.0 - u) * (5.0 * u * u - 5.0 * u + 1.0)
        return s, sd, sdd, sddd

    def __repr__(self) -> str:
        return f"RestToRest(length={self.length}, duration={self._duration})"
