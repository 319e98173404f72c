"""The result of a simulation: time-first arrays, a status, and metrics as methods."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError

__all__ = ["STATUSES", "SimulationResult"]

STATUSES = {
    "completed": "the run reached its duration",
    "diverged": "the state became non-finite or the velocity ran away",
    "singular": "the joint-space decomposition became singular (J2 near singular)",
    "indefinite_model": "the controller's model lost its positive-definite mass matrix",
    "failed": "the controller or the plant raised an error",
}
"""Why a run ended, by status name."""


@dataclass(frozen=True, kw_only=True)
class SimulationResult:
    """Everything a run computed, time first (``T`` logged samples).

    Attributes:
        t: (T,) [s].
        q, q_desired: (T, nq). v, tau, joint_error, S: (T, nv).
        tracking_error: (T, k) the controller's own error (``q1 - q1d`` or ``q - q_d``).
        lambda_hat, u_cs: (T, m) the controller's multiplier and stabilizer output
            (m = 0 for the baselines).
        plant_multiplier: (T, m) the ideal plant's multiplier (m = 0 for a free plant).
        contact_force: (T, 3) the force the real object exerts on the tool, world frame
            [N] (a plant with an obstacle, e.g. :class:`MujocoPlant`; zero otherwise).
        theta_hat: (T, p) the parameter estimate (p = 0 for computed torque).
        controller_state: (T, nz) the controller's whole state ``z`` (``theta_hat``
            followed by any stabilizer state), enough to replay any step.
        phi, phi_dot: (T, m) the growth-surface constraint and its rate [m, m/s].
        clearance: (T, m) signed distance from the tool point to the real object [m].
        x, x_desired, cartesian_error: (T, 3) the tool point, its desired position and
            their difference [m].
        V: (T,) the Lyapunov function of eq. (20) with the true parameters (nan for
            controllers other than the fine-motion controller).
        condition_number: (T,) ``|J_phi| |J2^{-1}|`` (nan for the baselines).
        delta: the clearance of the growth surface [m].
        status: one of :data:`STATUSES`; ``message`` says more.
        config: a plain description of the run (plant, controller, times).
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    tau: FloatArray
    q_desired: FloatArray
    joint_error: FloatArray
    S: FloatArray
    tracking_error: FloatArray
    lambda_hat: FloatArray
    u_cs: FloatArray
    plant_multiplier: FloatArray
    contact_force: FloatArray
    theta_hat: FloatArray
    controller_state: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    clearance: FloatArray
    x: FloatArray
    x_desired: FloatArray
    cartesian_error: FloatArray
    V: FloatArray
    condition_number: FloatArray
    delta: float
    status: str
    message: str = ""
    config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ConfigError(
                f"status must be one of {sorted(STATUSES)}, got {self.status!r}",
                name="status",
                value=self.status,
            )

    # ------------------------------------------------------------------ judging itself

    @property
    def completed(self) -> bool:
        """Whether the run reached its duration."""
        return self.status == "completed"

    @property
    def duration(self) -> float:
        """The simulated time span [s]."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    def _min_clearance(self) -> FloatArray:
        return (
            self.clearance.min(axis=1) if self.clearance.shape[1] else np.full(self.t.size, np.inf)
        )

    def first_contact_time(self) -> float | None:
        """When the tool point first reaches the real object (clearance 0), or ``None``.

        The crossing is located by cubic Hermite interpolation of the clearance between
        the two samples around it, using its rate (``d clearance/dt = phi_dot`` for the
        exact-distance surfaces; the secant elsewhere).
        """
        c = self._min_clearance()
        below = np.flatnonzero(c <= 0.0)
        if below.size == 0:
            return None
        k = int(below[0])
        if k == 0:
            return float(self.t[0])
        t0, t1 = float(self.t[k - 1]), float(self.t[k])
        c0, c1 = float(c[k - 1]), float(c[k])
        h = t1 - t0
        j = int(np.argmin(self.clearance[k - 1])) if self.clearance.shape[1] else 0
        d0 = float(self.phi_dot[k - 1, j]) if self.phi_dot.shape[1] else (c1 - c0) / h
        d1 = float(self.phi_dot[k, j]) if self.phi_dot.shape[1] else (c1 - c0) / h
        return t0 + h * _hermite_root(c0, c1, d0 * h, d1 * h)

    def max_penetration(self) -> float:
        """The deepest the tool point went into the real object [m] (0 if never)."""
        return float(max(0.0, -self._min_clearance().min())) if self.t.size else 0.0

    def max_abs_phi(self) -> float:
        """``max |phi|`` over the run: the largest distance from the growth surface [m]."""
        return float(np.abs(self.phi).max()) if self.phi.size else float("nan")

    def max_band_error(self, after: float = 0.0) -> float:
        """``max |phi|`` over ``t >= after``: how far the tool left the growth surface [m].

        With a band of half-width ``delta`` around the growth surface, a value below
        ``delta`` means the tool stayed within the band and never touched the object.
        """
        mask = self.t >= after - 1e-12
        if not mask.any() or not self.phi.size:
            return float("nan")
        return float(np.abs(self.phi[mask]).max())

    def final_tracking_error(self) -> float:
        """``|x - x_desired|`` at the last sample [m]."""
        return float(np.linalg.norm(self.cartesian_error[-1])) if self.t.size else float("nan")

    def rms_torque(self) -> FloatArray:
        """Root-mean-square torque per joint [N m], shape (nv,)."""
        return np.sqrt(np.mean(self.tau**2, axis=0))

    def max_contact_force(self) -> float:
        """The largest contact force the real object exerted on the tool [N] (0 if none)."""
        if not self.t.size:
            return 0.0
        return float(np.linalg.norm(self.contact_force, axis=1).max())

    def torque_variation(self) -> float:
        """Total variation of the torques, ``sum_k |tau_{k+1} - tau_k|_1`` [N m].

        Small for smooth torques, large for chattering ones; compare runs logged at the
        same period.
        """
        return float(np.abs(np.diff(self.tau, axis=0)).sum()) if self.t.size > 1 else 0.0

    def summary(self) -> dict[str, Any]:
        """The metrics as plain numbers (for JSON reports)."""
        contact = self.first_contact_time()
        return {
            "status": self.status,
            "message": self.message,
            "duration_s": self.duration,
            "first_contact_s": contact,
            "max_penetration_m": self.max_penetration(),
            "max_contact_force_N": self.max_contact_force(),
            "max_abs_phi_m": self.max_abs_phi(),
            "final_tracking_error_m": self.final_tracking_error(),
            "rms_torque_Nm": self.rms_torque().tolist(),
            "torque_variation_Nm": self.torque_variation(),
        }

    # ------------------------------------------------------------------ files

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result to a ``.npz`` file (arrays, status, message, configuration)."""
        path = Path(path)
        if path.suffix != ".npz":
            path = (
                path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
            )
        arrays = {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if isinstance(getattr(self, f.name), np.ndarray)
        }
        meta = {
            "delta": self.delta,
            "status": self.status,
            "message": self.message,
            "config": self.config,
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, _meta=np.array(json.dumps(meta, default=_jsonable)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Read a result written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as archive:
            meta = json.loads(str(archive["_meta"]))
            arrays = {name: archive[name] for name in archive.files if name != "_meta"}
        # Files written before contact forces were recorded.
        arrays.setdefault("contact_force", np.zeros((arrays["t"].size, 3)))
        return cls(**arrays, **meta)

    def as_dict(self) -> dict[str, Any]:
        """All fields (arrays included) as a dict."""
        return asdict(self)


def _jsonable(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def _hermite_root(c0: float, c1: float, m0: float, m1: float) -> float:
    """The first root in [0, 1] of the cubic Hermite through (0, c0, m0), (1, c1, m1)."""
    coefficients = [2 * c0 + m0 - 2 * c1 + m1, -3 * c0 - 2 * m0 + 3 * c1 - m1, m0, c0]
    roots = np.roots(coefficients) if any(abs(a) > 0 for a in coefficients[:3]) else np.zeros(0)
    real = sorted(
        float(r.real) for r in roots if abs(r.imag) < 1e-9 and -1e-9 <= r.real <= 1 + 1e-9
    )
    if real:
        return min(max(real[0], 0.0), 1.0)
    # Fall back on the secant (the cubic can miss when the rate estimates disagree).
    return c0 / (c0 - c1) if c0 != c1 else 0.0
