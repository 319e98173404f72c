"""Desired joint trajectories q_d(t), v_d(t), a_d(t) and the jerk, with consistent derivatives."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import make_interp_spline

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, InvalidArrayError
from finemotion.robot import Robot

if TYPE_CHECKING:
    from finemotion.constraint import Constraint

__all__ = [
    "JointSample",
    "JointSamples",
    "JointTrajectory",
    "SampledJointTrajectory",
    "SinusoidalJointTrajectory",
    "excitation_family",
]


@dataclass(frozen=True)
class JointSample:
    """The desired joint state at one time.

    Attributes:
        t: time [s]; q: positions (nq,); v: velocities (nv,); a: accelerations (nv,);
        jerk: (nv,).
    """

    t: float
    q: FloatArray
    v: FloatArray
    a: FloatArray
    jerk: FloatArray


@dataclass(frozen=True)
class JointSamples:
    """The desired joint states at many times, time first: ``t (T,)``, ``q (T, nq)``, ..."""

    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    jerk: FloatArray


class JointTrajectory(ABC):
    """A desired joint trajectory of a robot, C^2 at least, with its jerk.

    Positions live on the configuration space: ``q_d(t) = q_ref (+) delta(t)`` with a
    smooth tangent-space curve ``delta(t)``, so that continuous joints (``nq != nv``)
    work; ``v_d = d delta/dt`` and so on.
    """

    def __init__(self, robot: Robot) -> None:
        if not isinstance(robot, Robot):
            raise ConfigError(f"robot must be a finemotion.Robot, got {robot!r}", name="robot")
        self._robot = robot
        self._nq, self._nv = robot.nq, robot.nv

    @property
    def robot(self) -> Robot:
        """The robot whose joints the trajectory drives."""
        return self._robot

    @property
    def task(self) -> Constraint | None:
        """The growth surface the trajectory was planned on, or ``None`` (a trajectory
        that is not on a surface, e.g. an excitation run)."""
        return None

    @property
    @abstractmethod
    def duration(self) -> float:
        """The end time [s] (trajectories start at ``t = 0``)."""

    @abstractmethod
    def _tangent(self, t: float) -> tuple[FloatArray, FloatArray]:
        """``q_ref`` and the 4 x nv stack ``(delta, v, a, jerk)`` at ``t``."""

    def evaluate(self, t: float) -> JointSample:
        """``q_d, v_d, a_d`` and the jerk at time ``t`` [s]."""
        q_ref, d = self._tangent(float(t))
        q = q_ref + d[0] if self._nq == self._nv else self._robot.integrate(q_ref, d[0])
        return JointSample(t=float(t), q=q, v=d[1], a=d[2], jerk=d[3])

    @abstractmethod
    def _tangent_many(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``q_ref`` and the (4, T, nv) stack ``(delta, v, a, jerk)`` at the times ``ts``."""

    def sample(self, times: ArrayLike) -> JointSamples:
        """The trajectory at many times, time first (vectorized)."""
        ts = np.asarray(times, dtype=float).reshape(-1)
        q_ref, d = self._tangent_many(ts)
        if self._nq == self._nv:
            q = q_ref + d[0]
        else:
            q = np.array([self._robot.integrate(q_ref, row) for row in d[0]]).reshape(
                ts.size, self._nq
            )
        return JointSamples(t=ts, q=q, v=d[1].copy(), a=d[2].copy(), jerk=d[3].copy())


_DEGREE = 5
_POWERS = np.array([[max(_DEGREE - j - d, 0) for j in range(_DEGREE + 1)] for d in range(4)])
_FACTORS = np.array(
    [
        [
            math.factorial(_DEGREE - j) / math.factorial(_DEGREE - j - d)
            if _DEGREE - j >= d
            else 0.0
            for j in range(_DEGREE + 1)
        ]
        for d in range(4)
    ]
)


class SampledJointTrajectory(JointTrajectory):
    """The quintic interpolating spline through joint samples (e.g. inverse-kinematics solutions).

    Position, velocity, acceleration and jerk are the derivatives of one C^4 piecewise
    quintic (not-a-knot ends), so they are mutually consistent; the samples are
    reproduced exactly. Outside the samples the end pieces extrapolate.

    Args:
        robot: the robot.
        times: strictly increasing sample times, shape (T,), T >= 6 [s].
        positions: joint positions at those times, shape (T, nq).
        end_time: the trajectory's `duration` when the samples go beyond it
            (default: the last sample time).
        task: the constraint the samples lie on ([`plan_on_surface`][finemotion.plan_on_surface]
            sets it), so that a simulation of any controller tracking this trajectory is
            measured against that growth surface.
    """

    def __init__(
        self,
        robot: Robot,
        times: ArrayLike,
        positions: ArrayLike,
        *,
        end_time: float | None = None,
        task: Constraint | None = None,
    ) -> None:
        super().__init__(robot)
        self._task = task
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.size < _DEGREE + 1 or not np.all(np.diff(t) > 0) or not np.isfinite(t).all():
            raise ConfigError(
                f"times must be >= {_DEGREE + 1} finite, strictly increasing values, got {t.size} "
                f"values from {t[:3].tolist()}...",
                name="times",
                value=times,
            )
        q = np.asarray(positions, dtype=float)
        if q.shape != (t.size, self._nq) or not np.isfinite(q).all():
            raise InvalidArrayError(
                f"positions must be finite with shape ({t.size}, {self._nq}), got {q.shape}",
                name="positions",
                value=positions,
                expected_shape=(t.size, self._nq),
            )
        self._times = t
        self._end = float(t[-1]) if end_time is None else float(end_time)
        self._positions = q.copy()
        self._q_ref = q[0].copy()
        steps = [robot.difference(q[k - 1], q[k]) for k in range(1, t.size)]
        deltas = np.vstack([np.zeros(self._nv), np.cumsum(steps, axis=0)])
        spline = make_interp_spline(t, deltas, k=_DEGREE)
        # Piecewise-polynomial coefficients per sample interval, highest power first.
        left = t[:-1]
        self._coefficients = np.stack(
            [spline(left, nu=_DEGREE - j) / math.factorial(_DEGREE - j) for j in range(_DEGREE + 1)]
        )  # (6, T - 1, nv)

    @property
    def duration(self) -> float:
        return self._end

    @property
    def task(self) -> Constraint | None:
        return self._task

    @property
    def sample_times(self) -> FloatArray:
        """The times of the samples, shape (T,) [s]."""
        return self._times.copy()

    @property
    def sample_positions(self) -> FloatArray:
        """The samples, shape (T, nq)."""
        return self._positions.copy()

    def _tangent(self, t: float) -> tuple[FloatArray, FloatArray]:
        times = self._times
        i = int(np.searchsorted(times, t, side="right")) - 1
        i = min(max(i, 0), times.size - 2)
        tau = t - times[i]
        weights = _FACTORS * tau**_POWERS
        return self._q_ref, weights @ self._coefficients[:, i, :]

    def _tangent_many(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        knots = self._times
        i = np.clip(np.searchsorted(knots, ts, side="right") - 1, 0, knots.size - 2)
        tau = ts - knots[i]
        weights = _FACTORS[:, :, None] * tau[None, None, :] ** _POWERS[:, :, None]  # (4, 6, T)
        return self._q_ref, np.einsum("djt,jtn->dtn", weights, self._coefficients[:, i, :])


class SinusoidalJointTrajectory(JointTrajectory):
    """``q_d(t) = q0 (+) sum_k a_k sin(w_k t + p_k)``: the excitation family of Remark 3.

    Args:
        robot: the robot.
        q0: the centre configuration, shape (nq,).
        amplitudes: shape (K, nv) (or (nv,) for one term) [rad].
        frequencies: shape (K,) [rad/s].
        phases: shape (K,) [rad]; default zeros.
        duration: the length of the run [s].
    """

    def __init__(
        self,
        robot: Robot,
        q0: ArrayLike,
        amplitudes: ArrayLike,
        frequencies: ArrayLike,
        *,
        phases: ArrayLike | None = None,
        duration: float,
    ) -> None:
        super().__init__(robot)
        self._q0 = check.vector(q0, self._nq, "q0").copy()
        A = np.atleast_2d(np.asarray(amplitudes, dtype=float))
        K = A.shape[0]
        if A.shape != (K, self._nv) or not np.isfinite(A).all():
            raise InvalidArrayError(
                f"amplitudes must be finite with shape (K, {self._nv}), got {A.shape}",
                name="amplitudes",
                value=amplitudes,
                expected_shape=(K, self._nv),
            )
        w = check.vector(np.atleast_1d(np.asarray(frequencies, dtype=float)), K, "frequencies")
        p = np.zeros(K) if phases is None else check.vector(np.atleast_1d(phases), K, "phases")
        self._A, self._w, self._p = A, w, p
        self._duration = check.positive(duration, "duration")

    @property
    def duration(self) -> float:
        return self._duration

    def _tangent(self, t: float) -> tuple[FloatArray, FloatArray]:
        phase = self._w * t + self._p
        s, c = np.sin(phase), np.cos(phase)
        w = self._w
        stack = np.stack([s, w * c, -(w**2) * s, -(w**3) * c])  # (4, K)
        return self._q0, stack @ self._A

    def _tangent_many(self, ts: FloatArray) -> tuple[FloatArray, FloatArray]:
        w = self._w
        phase = np.outer(ts, w) + self._p  # (T, K)
        s, c = np.sin(phase), np.cos(phase)
        stack = np.stack([s, w * c, -(w**2) * s, -(w**3) * c])  # (4, T, K)
        return self._q0, stack @ self._A


def excitation_family(
    robot: Robot,
    q0: ArrayLike,
    amplitudes: Sequence[float | ArrayLike],
    frequencies: Sequence[float],
    *,
    duration: float,
) -> list[SinusoidalJointTrajectory]:
    """One ``a sin(w t)`` trajectory per (amplitude, frequency) pair (paper Remark 3).

    Args:
        amplitudes: scalars (the same for every joint) or per-joint vectors [rad].
        frequencies: [rad/s].
    """
    family = []
    for a, w in product(amplitudes, frequencies):
        amplitude = np.broadcast_to(np.asarray(a, dtype=float), (robot.nv,))
        family.append(SinusoidalJointTrajectory(robot, q0, amplitude, [w], duration=duration))
    return family
