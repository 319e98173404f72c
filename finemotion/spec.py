"""What a real arm is, stated once: the figures a controller designs for.

An [`ArmSpec`][finemotion.ArmSpec] is the controller's side of a real arm: how often it
is controlled, what its actuators allow, how late and how finely it reports its state. A
controller built with ``spec=`` designs its gains for it
([`design_gains`][finemotion.design_gains]) and turns on the front end it needs
([`FrontEnd`][finemotion.FrontEnd]). A [`Hardware`][finemotion.Hardware] is the other side,
the simulation's model of what the arm does; `ArmSpec.hardware` gives the one that
simulates the arm a spec states, and `ArmSpec.from_hardware` states the arm a ``Hardware``
simulates.

The words are [`Hardware`][finemotion.Hardware]'s: ``control_period``, ``torque_limits``,
``torque_rate_limit``, ``delay_periods``, ``counts_per_revolution``, ``velocity`` (what the
arm reports: ``'exact'``, ``'difference'`` or ``'filtered'``), ``velocity_cutoff``, and
``actuator_lag``; ``coulomb_friction`` and ``viscous_friction`` are an identified friction
model the front end may compensate (none by default).

Presets (`ArmSpec.preset`): ``panda`` and ``fr3`` (Franka, torque control through FCI at
1 kHz), ``ur3e``, ``ur5e`` and ``ur10e`` (Universal Robots e-Series, ``direct_torque`` at
500 Hz). Each figure's source, or the word "assumed", is in `PRESET_SOURCES` and on the
docs' "On real hardware" page.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from finemotion import _validation as check
from finemotion._frozen import immutable
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.hardware import PRESETS, Hardware, _per_joint

__all__ = ["PRESET_SOURCES", "REPORTED_VELOCITIES", "ArmSpec"]

REPORTED_VELOCITIES = ("exact", "difference", "filtered")
"""What velocity an arm may report."""

SPEC_FIELDS = (
    "torque_limits",
    "torque_rate_limit",
    "delay_periods",
    "counts_per_revolution",
    "velocity",
    "velocity_cutoff",
    "actuator_lag",
    "coulomb_friction",
    "viscous_friction",
)
"""The fields an [`ArmSpec`][finemotion.ArmSpec] shares with a
[`Hardware`][finemotion.Hardware] (besides the period)."""

_FRANKA = {
    "control_period": "published: FCI torque control at 1 kHz",
    "torque_limits": "published: Franka's robot and interface specifications (87, 12 N m)",
    "torque_rate_limit": "published: Franka's limits, 1000 N m/s",
    "actuator_lag": "published: libfranka's default 100 Hz command low-pass (1.6 ms)",
    "counts_per_revolution": "assumed (20 bits; Franka publishes no resolution)",
    "delay_periods": "assumed (one period: the state of the last tick)",
    "velocity": "assumed (a 100 Hz filtered difference; libfranka reports dq)",
    "coulomb_friction": "not stated (Gaz et al. 2019 identified it; the Hardware preset uses it)",
}
_UR = {
    "control_period": "published: the e-Series controller at 500 Hz (direct_torque)",
    "torque_limits": "published: UR's max. joint torques (docs: Presets, [U1], [U3])",
    "torque_rate_limit": "assumed (1000 N m/s; UR publishes none)",
    "actuator_lag": "assumed (none)",
    "counts_per_revolution": "assumed (20 bits)",
    "delay_periods": "assumed (one period)",
    "velocity": "assumed (a 50 Hz filtered difference)",
    "coulomb_friction": "not stated (UR compensates its own friction)",
}
_UR_SIZES = "published: UR's max. joint torques, {} (docs: Presets, [U1], [U4])"
PRESET_SOURCES: dict[str, dict[str, str]] = {
    "panda": _FRANKA,
    "fr3": _FRANKA | {"torque_limits": "published: the same limits as the Panda's (Franka's)"},
    "ur3e": _UR | {"torque_limits": _UR_SIZES.format("56, 56, 28, 12, 12, 12 N m")},
    "ur5e": _UR,
    "ur10e": _UR | {"torque_limits": _UR_SIZES.format("330, 330, 150, 56, 56, 56 N m")},
}
"""Preset -> figure -> where the figure comes from, or "assumed"."""


@immutable
@dataclass(frozen=True, kw_only=True)
class ArmSpec:
    """A real arm's figures, as its controller knows them.

    Frozen (a field never changes; ``dataclasses.replace`` builds another). Per-joint values
    given as lists or arrays are kept as tuples.

    Attributes:
        control_period: the control period ``T`` [s], > 0.
        torque_limits: ``None`` (none known), ``'urdf'`` (the URDF's effort limits), a
            scalar or (nv,) [N m].
        torque_rate_limit: ``None``, a scalar or (nv,) [N m/s].
        delay_periods: how many whole periods old the state the arm reports is, >= 0.
        counts_per_revolution: encoder counts per revolution (``None``: exact positions).
        velocity: what velocity the arm reports: ``'exact'``, ``'difference'`` or
            ``'filtered'``.
        velocity_cutoff: the reported velocity's filter cutoff [Hz] (``'filtered'``).
        actuator_lag: the actuators' time constant [s] (0: none).
        coulomb_friction: an identified Coulomb friction, scalar or (nv,) [N m] (0: none
            known).
        viscous_friction: an identified viscous friction, scalar or (nv,) [N m s/rad].
        name: the preset it came from (``None``: by hand).

    Examples:
        >>> import finemotion as fm
        >>> panda = fm.ArmSpec.preset("panda")
        >>> panda.control_period, panda.torque_rate_limit, panda.delay_periods
        (0.001, 1000.0, 1)
        >>> by_hand = fm.ArmSpec(control_period=2e-3, torque_limits=[150.0] * 6,
        ...                      delay_periods=1, counts_per_revolution=2**18)
    """

    control_period: float
    torque_limits: Any = None
    torque_rate_limit: Any = None
    delay_periods: int = 0
    counts_per_revolution: int | None = None
    velocity: str = "exact"
    velocity_cutoff: float | None = None
    actuator_lag: float = 0.0
    coulomb_friction: Any = 0.0
    viscous_friction: Any = 0.0
    name: str | None = None

    def __post_init__(self) -> None:
        for name in ("torque_limits", "torque_rate_limit", "coulomb_friction", "viscous_friction"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.ndim == 1:
                object.__setattr__(self, name, tuple(value.tolist()))
            elif isinstance(value, list | tuple):
                object.__setattr__(self, name, tuple(value))
        check.positive(self.control_period, "control_period")
        if self.velocity not in REPORTED_VELOCITIES:
            raise ConfigError(
                f"velocity (what the arm reports) must be one of {REPORTED_VELOCITIES}, got "
                f"{self.velocity!r}",
                name="velocity",
                value=self.velocity,
            )
        # The rest of the checks are Hardware's: one set of rules for the same words.
        self._stated()

    def _stated(self) -> Hardware:
        """A [`Hardware`][finemotion.Hardware] of the spec's own figures (no preset's noise
        or friction)."""
        return Hardware(**{name: getattr(self, name) for name in SPEC_FIELDS})

    @classmethod
    def preset(cls, name: str, **changes: Any) -> ArmSpec:
        """A vendor's arm (`PRESET_SOURCES`), with ``changes`` to its fields.

        Raises:
            ConfigError: an unknown preset (the presets listed), or a bad change.
        """
        if name not in PRESETS:
            raise ConfigError(
                f"unknown arm preset {name!r}; presets: {', '.join(PRESETS)}",
                name="preset",
                value=name,
            )
        period, fields = PRESETS[name]
        stated = {k: v for k, v in fields.items() if k in SPEC_FIELDS}
        # A preset states no friction: the Hardware preset's is what the true arm does.
        stated["coulomb_friction"] = stated["viscous_friction"] = 0.0
        return cls(control_period=period, name=name, **{**stated, **changes})

    @classmethod
    def from_hardware(cls, hardware: Hardware, control_period: float) -> ArmSpec:
        """The arm a [`Hardware`][finemotion.Hardware] simulates, as its controller would
        know it: its period, limits, delay, encoders, reported velocity and lag (an
        observer the ``Hardware`` runs, ``velocity = 'observer'``, is the controller's own
        business: the spec says the arm reports the difference). No friction is stated."""
        velocity = "difference" if hardware.velocity == "observer" else hardware.velocity
        return cls(
            control_period=control_period,
            torque_limits=hardware.torque_limits,
            torque_rate_limit=hardware.torque_rate_limit,
            delay_periods=hardware.delay_periods,
            counts_per_revolution=hardware.counts_per_revolution,
            velocity=velocity,
            velocity_cutoff=hardware.velocity_cutoff if velocity == "filtered" else None,
            actuator_lag=hardware.actuator_lag,
        )

    def hardware(self, **changes: Any) -> Hardware:
        """The [`Hardware`][finemotion.Hardware] that simulates the arm this spec states: a
        preset's full figures (its torque noise and friction too), or the spec's own, with
        ``changes``."""
        fields = {name: getattr(self, name) for name in SPEC_FIELDS}
        if self.name is not None:
            preset = PRESETS[self.name][1]
            friction = ("coulomb_friction", "viscous_friction")
            if not any(np.any(np.asarray(fields[k]) != 0.0) for k in friction):
                fields.update({k: preset.get(k, 0.0) for k in friction})
            fields = {**preset, **fields}
        return Hardware(**{**fields, **changes})

    def joint_levels(self, nv: int, effort: FloatArray) -> dict[str, FloatArray | None]:
        """The per-joint figures on an arm of ``nv`` joints: ``torque_limits`` (``'urdf'``:
        ``effort``, the arm's), ``torque_rate_limit``, ``coulomb_friction`` and
        ``viscous_friction``, each (nv,) or ``None`` when not stated."""
        levels = self._stated().joint_levels(nv)
        limits = levels["torque_limits"]
        if isinstance(self.torque_limits, str):
            limits = _per_joint(effort, nv, "torque_limits", allow_zero=False)
        return {
            "torque_limits": limits,
            "torque_rate_limit": levels["torque_rate_limit"],
            "coulomb_friction": levels["coulomb_friction"],
            "viscous_friction": levels["viscous_friction"],
        }

    @property
    def encoder_step(self) -> float:
        """One encoder count of a revolute joint [rad] (0: exact positions)."""
        counts = self.counts_per_revolution
        return 0.0 if counts is None else 2.0 * np.pi / counts

    def describe(self) -> dict[str, Any]:
        """The figures as plain values (for result files): per-joint values as lists."""
        return {
            f.name: (list(v) if isinstance(v, tuple) else v)
            for f in dataclasses.fields(self)
            for v in [getattr(self, f.name)]
        }
