"""The result of a simulation: time-first arrays, a status, metrics as methods, and the one
verdict every report uses ([`SimulationResult.outcome`][finemotion.SimulationResult.outcome])."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._strict_json import dumps
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, MetricNotMeasuredError
from finemotion.robot_source import RobotSource

__all__ = ["STATUSES", "TRACKING_FRACTION", "Outcome", "SimulationResult", "finite_or_none"]

STATUSES = {
    "completed": "the run reached its duration",
    "diverged": "the state became non-finite or the velocity ran away",
    "singular": "the joint-space decomposition became singular (J2 near singular)",
    "indefinite_model": "the controller's model lost its positive-definite mass matrix",
    "failed": "the controller or the plant raised an error",
    "stopped": "on an arm: the safety envelope or the guard stopped it, cleanly, before the end",
    "reflex": "on an arm: one of the arm's own reflexes stopped it",
}
"""Why a run ended, by status name."""

TRACKING_FRACTION = 0.25
"""The default tracking bound, as a fraction of the desired path's length: a run follows its
path when, from the settle time on, the tool stays within a quarter of the path's length of
where it should be. A path of no length (holding a point) has no default: state the bound."""


def finite_or_none(value: float | None) -> float | None:
    """``value`` as a float, or ``None`` when it is ``None``, NaN or infinite (not measured).

    Reports and JSON files hold ``None`` (``null``) for what was not measured, never NaN.
    """
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True, kw_only=True)
class Outcome:
    """The verdict on one run: did it do the fine-motion task?
    ([`SimulationResult.outcome`][finemotion.SimulationResult.outcome])

    Attributes:
        success: the run completed, the tool never touched the object, ``|phi|`` stayed
            within ``band`` and the tool within ``tracking_bound`` of its desired position
            from ``settle_time`` on. Anything not measured fails.
        reason: why not, in words (``""`` on success).
        status: the run's status ([`STATUSES`][finemotion.STATUSES]).
        completed: ``status == "completed"``.
        contact: whether the tool point reached the object; ``None`` when no surface was
            measured.
        first_contact_s: when it first did [s], or ``None``.
        band_error_m: ``max |phi|`` over ``t >= settle_time`` [m]; ``None`` when not
            measured (no surface, or no sample after ``settle_time``).
        settle_time_s: from when the band is judged [s].
        band_m: the band's half-width [m] (the clearance by default).
        tracking_error_m: ``max |x - x_desired|`` over ``t >= settle_time`` [m]: how far
            the tool was from where the path wanted it (behind, ahead or aside); ``None``
            when not measured.
        tracking_bound_m: the most ``tracking_error_m`` may be [m]
            (``TRACKING_FRACTION * path_length_m`` by default); ``None`` when there is none
            (a path of no length, and no stated bound), which fails.
        path_length_m: the length of the desired tool path over the run [m]
            (``sum |x_desired[k+1] - x_desired[k]|``).
    """

    success: bool
    reason: str
    status: str
    completed: bool
    contact: bool | None
    first_contact_s: float | None
    band_error_m: float | None
    settle_time_s: float
    band_m: float | None
    tracking_error_m: float | None
    tracking_bound_m: float | None
    path_length_m: float | None

    def as_dict(self) -> dict[str, Any]:
        """The verdict as plain JSON values (``None`` for what was not measured)."""
        return asdict(self)

    def __str__(self) -> str:
        if self.contact is None:
            touched = "contact not measured"
        elif self.contact:
            touched = f"touched the object at {self.first_contact_s:.4g} s"
        else:
            touched = "no contact"
        band = "-" if self.band_error_m is None else f"{1e3 * self.band_error_m:.3g} mm"
        tracking = "-" if self.tracking_error_m is None else f"{1e3 * self.tracking_error_m:.3g} mm"
        verdict = "success" if self.success else f"fail ({self.reason})"
        return f"{verdict}: {self.status}, {touched}, band error {band}, tracking error {tracking}"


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
            [N] (a plant with an obstacle, e.g. [`MujocoPlant`][finemotion.MujocoPlant]; zero
            otherwise).
        theta_hat: (T, p) the parameter estimate (p = 0 for computed torque).
        controller_state: (T, nz) the controller's whole state ``z`` (``theta_hat``
            followed by any stabilizer state, then a front end's), enough to replay any step.
        phi, phi_dot: (T, m) the growth-surface constraint and its rate [m, m/s].
        clearance: (T, m) signed distance from the tool point to the real object [m].
        x, x_desired, cartesian_error: (T, 3) the tool point, its desired position and
            their difference [m].
        V: (T,) the Lyapunov function of eq. (20) with the true parameters (nan for
            controllers other than the fine-motion controller).
        condition_number: (T,) ``|J_phi| |J2^{-1}|`` (nan for the baselines).
        delta: the clearance of the growth surface [m] (NaN when no surface was measured).
        status: one of [`STATUSES`][finemotion.STATUSES]; ``message`` says more.
        config: a plain description of the run (plant, controller, times).
        robot_source: what the true arm was built from (its URDF text, locked joints,
            tool, payloads), enough for [`finemotion.viz.animate`][finemotion.viz.animate] to draw
            it;
            ``None`` for results saved before it was kept.
        q_measured, v_measured, tau_applied: with a [`Hardware`][finemotion.Hardware], (T, nq),
            (T, nv), (T, nv): what the controller saw (before the delay) and the torque the
            arm received; empty without one.
        hardware_events: with a ``Hardware``, the control instants at which saturation
            (``'saturation'``) or the rate limit (``'rate_limit'``) changed the command.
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
    robot_source: RobotSource | None = None
    q_measured: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    v_measured: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    tau_applied: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    hardware_events: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.robot_source, Mapping):  # from a file, or from as_dict()
            object.__setattr__(self, "robot_source", RobotSource.from_dict(self.robot_source))
        if self.status not in STATUSES:
            raise ConfigError(
                f"status must be one of {sorted(STATUSES)}, got {self.status!r}",
                name="status",
                value=self.status,
            )

    # ------------------------------------------------------------------ judging itself

    @property
    def completed(self) -> bool:
        """Whether the run reached its duration (which says nothing of contact: see
        [`outcome`][finemotion.SimulationResult.outcome])."""
        return self.status == "completed"

    def __repr__(self) -> str:
        # Never just "completed": whether the tool entered the object is part of it.
        if not self.measured:
            touched = "contact not measured"
        elif (first := self.first_contact_time()) is None:
            touched = "no contact"
        else:
            touched = (
                f"touched the object at {first:.4g} s, {1e3 * self.max_penetration():.3g} mm deep"
            )
        name = self.config.get("controller", {}).get("name", "?")
        return (
            f"<SimulationResult {self.status}, {touched}; {self.duration:g} s of "
            f"{name} on {self.config.get('robot', '?')}>"
        )

    @property
    def measured(self) -> bool:
        """Whether the run was measured against a growth surface (``phi`` has columns)."""
        return bool(self.phi.shape[1])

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

        Raises:
            MetricNotMeasuredError: the run was measured against no surface, so "no
                contact" cannot be told from "not measured".
        """
        self._require_surface("first_contact_time")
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
        """The deepest the tool point went into the real object [m] (0 if never).

        Raises:
            MetricNotMeasuredError: the run was measured against no surface.
        """
        self._require_surface("max_penetration")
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

    def max_tracking_error(self, after: float = 0.0) -> float:
        """``max |x - x_desired|`` over ``t >= after`` [m]: how far the tool was from where
        the path wanted it (NaN without a sample after ``after``)."""
        mask = self.t >= after - 1e-12
        if not mask.any():
            return float("nan")
        return float(np.linalg.norm(self.cartesian_error[mask], axis=1).max())

    def path_length(self) -> float:
        """The length of the desired tool path over the run [m]:
        ``sum |x_desired[k+1] - x_desired[k]|`` (0 without two samples)."""
        if self.t.size < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.x_desired, axis=0), axis=1).sum())

    def final_tracking_error(self) -> float:
        """``|x - x_desired|`` at the last sample [m]."""
        return float(np.linalg.norm(self.cartesian_error[-1])) if self.t.size else float("nan")

    @property
    def joint_torque(self) -> FloatArray:
        """The torque the arm received (T, nv): ``tau_applied`` through a hardware model,
        else the controller's ``tau``."""
        return self.tau_applied if self.tau_applied.size else self.tau

    def rms_torque(self) -> FloatArray:
        """Root-mean-square torque the arm received, per joint [N m], shape (nv,) (NaN
        without samples); through a hardware model, the applied torque, not the command."""
        if not self.t.size:
            return np.full(self.tau.shape[1], np.nan)
        return np.sqrt(np.mean(self.joint_torque**2, axis=0))

    def max_contact_force(self) -> float:
        """The largest contact force the real object exerted on the tool [N] (0 if none)."""
        if not self.t.size:
            return 0.0
        return float(np.linalg.norm(self.contact_force, axis=1).max())

    def torque_variation(self) -> float:
        """Total variation of the torques, ``sum_k |tau_{k+1} - tau_k|_1`` [N m].

        Small for smooth torques, large for chattering ones; compare runs logged at the
        same period. Through a hardware model, of the applied torque.
        """
        if self.t.size <= 1:
            return 0.0
        return float(np.abs(np.diff(self.joint_torque, axis=0)).sum())

    def _require_surface(self, metric: str) -> None:
        if not self.measured:
            raise MetricNotMeasuredError(
                f"{metric}: this run was measured against no surface (simulate(..., "
                "task=None)); give simulate a task to measure contact",
                metric=metric,
            )

    def outcome(
        self,
        *,
        settle_time: float,
        band: float | None = None,
        tracking_bound: float | None = None,
    ) -> Outcome:
        """The one verdict on this run, used by every report, table and campaign row.

        A success needs all of:

        - the run completed (a run that diverged, became singular or lost its model is
          never a success, whatever its samples say);
        - the tool never reached the object;
        - ``|phi| <= band`` at every sample from ``settle_time`` on (it stayed in the band);
        - ``|x - x_desired| <= tracking_bound`` at every sample from ``settle_time`` on (it
          followed the path: an arm that stalls stays in the band, and fails here).

        A metric that was not measured (no surface, no sample after ``settle_time``, a
        non-finite value) is ``None`` and fails.

        Args:
            settle_time: from when the band and the tracking are judged [s], >= 0.
            band: the band's half-width [m]; default the clearance ``delta`` (within
                ``delta`` of the growth surface: between the object and twice the
                clearance).
            tracking_bound: the largest tracking error allowed [m]; default
                ``TRACKING_FRACTION * path_length``, a quarter of the desired path's length
                ([`TRACKING_FRACTION`][finemotion.TRACKING_FRACTION]). A path of no length
                (a task that holds a point) has no default bound: give one, or the run
                fails.

        Raises:
            ConfigError: a negative or non-finite settle time, a non-positive band or
                tracking bound.

        Examples:
            >>> import finemotion as fm
            >>> study = fm.studies.load_study("paper_mirror")
            >>> result = fm.studies.run_one(study, "fine_motion")
            >>> print(result.outcome(settle_time=0.5))
            success: completed, no contact, band error 0.00426 mm, tracking error 25.3 mm
        """
        if not (isinstance(settle_time, (int, float)) and math.isfinite(settle_time)):
            raise ConfigError(
                f"settle_time must be a finite number >= 0, got {settle_time!r}",
                name="settle_time",
                value=settle_time,
            )
        if settle_time < 0:
            raise ConfigError(
                f"settle_time must be >= 0, got {settle_time!r}",
                name="settle_time",
                value=settle_time,
            )
        for name, value in (("band", band), ("tracking_bound", tracking_bound)):
            if value is not None and not (
                isinstance(value, (int, float))
                and not isinstance(value, bool)
                and math.isfinite(value)
                and value > 0
            ):
                raise ConfigError(
                    f"{name} must be a finite number > 0 [m] (or None), got {value!r}",
                    name=name,
                    value=value,
                )
        width = finite_or_none(self.delta) if band is None else float(band)
        completed = self.completed
        contact: bool | None = None
        first: float | None = None
        band_error: float | None = None
        has_samples = bool(self.t.size) and float(self.t[-1]) >= settle_time - 1e-12
        tracking = (
            finite_or_none(self.max_tracking_error(after=settle_time)) if has_samples else None
        )
        length = finite_or_none(self.path_length())
        # The bound, and in words where it comes from (for the reason of a failure).
        bound: float | None
        if tracking_bound is not None:
            bound, origin = float(tracking_bound), "the stated bound"
        elif length is None or length <= 0.0:
            bound, origin = None, ""
        else:
            bound = TRACKING_FRACTION * length
            origin = f"{TRACKING_FRACTION:.0%} of the {1e3 * length:.3g} mm path"
        if self.measured:
            first = self.first_contact_time()
            contact = first is not None
            band_error = (
                finite_or_none(self.max_band_error(after=settle_time)) if has_samples else None
            )
        reasons = []
        if not completed:
            reasons.append(f"the run did not complete ({self.status})")
        if contact is None:
            reasons.append("contact not measured (no surface)")
        elif contact:
            reasons.append(f"the tool touched the object at {first:.4g} s")
        if band_error is None:
            reasons.append(f"band error after {settle_time:g} s not measured")
        elif width is None:
            reasons.append("no band to judge against (no clearance)")
        elif band_error > width:
            reasons.append(
                f"band error {1e3 * band_error:.3g} mm after {settle_time:g} s exceeds "
                f"{1e3 * width:.3g} mm"
            )
        if tracking is None:
            reasons.append(f"tracking error after {settle_time:g} s not measured")
        elif bound is None:
            reasons.append(
                "no tracking bound to judge against (the desired path has no length: state "
                "tracking_bound)"
            )
        elif tracking > bound:
            reasons.append(
                f"tracking error {1e3 * tracking:.3g} mm after {settle_time:g} s exceeds "
                f"{1e3 * bound:.3g} mm ({origin}): the tool did not follow the path"
            )
        return Outcome(
            success=not reasons,
            reason="; ".join(reasons),
            status=self.status,
            completed=completed,
            contact=contact,
            first_contact_s=first,
            band_error_m=band_error,
            settle_time_s=float(settle_time),
            band_m=width,
            tracking_error_m=tracking,
            tracking_bound_m=bound,
            path_length_m=length,
        )

    def summary(
        self,
        *,
        settle_time: float = 0.0,
        band: float | None = None,
        tracking_bound: float | None = None,
    ) -> dict[str, Any]:
        """The outcome ([`outcome`][finemotion.SimulationResult.outcome]) and the metrics as plain
        JSON values: ``None``
        (``null``) for what was not measured, never NaN."""
        outcome = self.outcome(settle_time=settle_time, band=band, tracking_bound=tracking_bound)
        measured = self.measured
        return {
            **outcome.as_dict(),
            "message": self.message,
            "duration_s": self.duration,
            "max_penetration_m": self.max_penetration() if measured else None,
            "max_abs_phi_m": finite_or_none(self.max_abs_phi()),
            "max_contact_force_N": self.max_contact_force(),
            "final_tracking_error_m": finite_or_none(self.final_tracking_error()),
            "rms_torque_Nm": finite_or_none(float(np.linalg.norm(self.rms_torque()))),
            "torque_variation_Nm": finite_or_none(self.torque_variation()),
            # Through a hardware model: the control instants saturation and the rate limit
            # changed the command (None without one).
            "saturation_events": self.hardware_events.get("saturation"),
            "rate_limit_events": self.hardware_events.get("rate_limit"),
        }

    # ------------------------------------------------------------------ files

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result to a ``.npz`` file (arrays, status, message, configuration,
        the robot's source)."""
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
            "robot_source": None if self.robot_source is None else self.robot_source.as_dict(),
            "hardware_events": self.hardware_events,
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, _meta=np.array(dumps(meta, default=_jsonable)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SimulationResult:
        """Read a result written by [`save`][finemotion.SimulationResult.save]."""
        with np.load(Path(path), allow_pickle=False) as archive:
            meta = json.loads(str(archive["_meta"]))
            arrays = {name: archive[name] for name in archive.files if name != "_meta"}
        if meta["delta"] is None:  # no surface was measured (strict JSON has no NaN)
            meta["delta"] = math.nan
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
