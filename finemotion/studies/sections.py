"""The section tables of study files: every section's keys, their checks and defaults, and the
kinds of the sections whose keys depend on a kind.

Plain data, read by the parser ([`finemotion.studies.scenario`][finemotion.studies.scenario]);
each check is named here and defined in the type language of values
([`finemotion.studies.values`][finemotion.studies.values]).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from finemotion.stabilizers import KINDS as STABILIZER_CLASSES

__all__ = [
    "CONTROLLER_KINDS",
    "PATH_KEYS",
    "PATH_KINDS",
    "PLANT_KINDS",
    "PUSH_KEYS",
    "STABILIZER_KEYS",
    "STABILIZER_KINDS",
    "SURFACE_KEYS",
    "SURFACE_KINDS",
    "stabilizer_keys",
]

CONTROLLER_KINDS = ("fine_motion", "slotine_li", "computed_torque")
"""The controllers a study can run, by kind."""

SURFACE_KINDS = ("plane", "sphere", "cylinder", "wave")
PATH_KINDS = {
    "plane": ("slide", "raster"),
    "sphere": ("arc", "arcs"),
    "cylinder": ("helix",),
    "wave": ("slide",),
}
"""The paths each surface kind offers."""

PLANT_KINDS = ("pinocchio", "mujoco")

SURFACE_KEYS: dict[str, tuple[str, ...]] = {
    "plane": ("point", "normal"),
    "sphere": ("center", "radius"),
    "cylinder": ("point", "axis", "radius"),
    "wave": ("amplitude", "wavelength_x", "wavelength_y", "height"),
}
"""The ``[surface]`` keys of each kind, beside ``kind`` and ``clearance``; any other is
refused."""

PATH_KEYS: dict[str, tuple[str, ...]] = {
    "slide": ("start", "direction", "ramp_time"),
    "raster": ("origin", "along", "across", "length", "width", "lines"),
    "arc": ("directions", "ramp_time"),
    "arcs": ("directions",),
    "helix": ("start_angle", "start_height", "pitch", "reference", "ramp_time"),
}
"""The ``[path]`` keys of each kind, beside ``kind`` and ``speed``; any other is refused
(a raster and the legs of ``arcs`` go rest to rest: they take no ``ramp_time``)."""

PUSH_KEYS = ("push.magnitude", "push.direction", "push.duration")
"""Derived keys: ``truth.push = magnitude * direction`` [N] and
``truth.push_end = truth.push_start + duration`` [s]."""

# ---------------------------------------------------------------------- the stabilizer
# Its kinds, its keys by kind, its section's checks and defaults, and the one key that
# depends on the control period, together.

DESIGNED_STABILIZER = "sampled_sliding_mode"
"""The kind of the designed stabilizer (a ``[stabilizer]`` table without ``kind``)."""

STABILIZER_KINDS = (
    DESIGNED_STABILIZER,
    *(kind for kind in STABILIZER_CLASSES if kind != DESIGNED_STABILIZER),
)
"""The kinds of [`finemotion.stabilizers.KINDS`][finemotion.stabilizers.KINDS], the
designed one first."""

STABILIZER_KEYS: dict[str | None, tuple[str, ...]] = {
    None: ("delay_periods", "compensation"),
    **{kind: tuple(STABILIZER_CLASSES[kind].study_keys) for kind in STABILIZER_KINDS},
}
"""The ``[stabilizer]`` keys of each kind, beside ``kind`` (each class's ``study_keys``); any
other is refused. No kind (``None``) is the designed stabilizer (the sampled sliding mode, its
gains designed from the control period), which takes only its two options; ``period`` is the
sampled sliding mode's period under continuous control only (under sampled control it runs
at the control period)."""

# No kind: the designed stabilizer (the sampled sliding mode at the period). A key that
# several kinds share takes its check and default from the first kind that has it.
_STABILIZER_SECTION: dict[str, tuple[str, bool, Any]] = {"kind": ("stabilizer_kind", False, None)}
for _kind in STABILIZER_KINDS:
    for _key, (_check, _default) in STABILIZER_CLASSES[_kind].study_keys.items():
        _STABILIZER_SECTION.setdefault(_key, (_check, False, _default))

SAMPLED_PERIOD_IGNORED = (
    "[stabilizer] 'period' is the sampled sliding mode's period under continuous "
    "control; under sampled control (control_period = {period} s) it runs at the control "
    "period, so 'period' would be ignored: remove it"
)
"""Why a ``period`` given to the sampled sliding mode under sampled control is refused
(``{period}``: the control period, written)."""


def stabilizer_keys(kind: str | None, sampled: bool) -> tuple[str, ...]:
    """The ``[stabilizer]`` keys of ``kind`` (beside ``kind``): `STABILIZER_KEYS`, without
    the sampled sliding mode's ``period`` under sampled control (``sampled``), where it runs
    at the control period."""
    own = STABILIZER_KEYS[kind]
    if kind == "sampled_sliding_mode" and sampled:
        return tuple(k for k in own if k != "period")
    return own


# ---------------------------------------------------------------------- the sections

# section -> key -> (check, required, default); the keys of [surface], [path] and
# [stabilizer] apply by kind (SURFACE_KEYS, PATH_KEYS, STABILIZER_KEYS), and a required
# key of a kind is one whose default is None.
SECTIONS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "": {
        "name": ("str", True, None),
        "description": ("text", False, ""),
        "duration": ("duration", True, None),
        "dt": ("positive", False, 5e-4),
        "control_period": ("period", False, None),
        "controllers": ("controllers", False, list(CONTROLLER_KINDS)),
        "plant": ("plant", False, "pinocchio"),
        "settle_time": ("time", False, 0.5),
        "band": ("length", False, None),
        # The verdict's tracking bound [m]; None: a quarter of the path's length, see
        # SimulationResult.outcome.
        "tracking_bound": ("length", False, None),
    },
    "robot": {
        "example": ("str", False, None),
        "urdf": ("str", False, None),
        "tool_frame": ("str", False, None),
        "tool_offset": ("position", False, [0.0, 0.0, 0.0]),
        "q_guess": ("vector_any", False, None),
        "paper_arm": ("bool", False, False),
        "locked_joints": ("locked_joints", False, None),
        "package_dirs": ("paths", False, None),
        "reference_posture": ("vector_any", False, None),
    },
    "model": {
        "mass_scale": ("scale", False, 1.0),
        "inertia_scale": ("scale", False, 1.0),
    },
    "surface": {
        "kind": ("surface_kind", True, None),
        "clearance": ("length", True, None),
        "point": ("position", False, None),
        "normal": ("direction", False, None),
        "center": ("position", False, None),
        "radius": ("length", False, None),
        "axis": ("direction", False, None),
        "height": ("signed_length", False, 0.0),
        "amplitude": ("signed_length", False, None),
        "wavelength_x": ("length", False, None),
        "wavelength_y": ("length", False, None),
    },
    "path": {
        "kind": ("path_kind", True, None),
        "start": ("position", False, None),
        "direction": ("direction", False, None),
        "speed": ("speed", True, None),
        "ramp_time": ("time", False, 0.0),
        "origin": ("position", False, None),
        "along": ("direction", False, None),
        "across": ("direction", False, None),
        "length": ("length", False, None),
        "width": ("length", False, None),
        "lines": ("lines", False, None),
        "directions": ("directions", False, None),
        "start_angle": ("number", False, 0.0),
        "start_height": ("signed_length", False, 0.0),
        "pitch": ("signed_length", False, 0.0),
        "reference": ("direction", False, [1.0, 0.0, 0.0]),
    },
    # A gain left out (None) is designed from the model, the trajectory and the period.
    "gains": {
        "Kd": ("gain", False, None),
        "Gamma": ("gain0", False, None),
        "alpha": ("gain", False, None),
        "lambda_d": ("number", False, None),
        "multiplier": ("multiplier", False, "estimate"),
        "physically_consistent": ("bool", False, True),
        "dead_zone": ("non_negative", False, 0.0),
        "leakage": ("non_negative", False, 0.0),
        "leakage_kind": ("leakage_kind", False, "sigma"),
        "Lambda": ("gain", False, None),
        "poles": ("poles", False, None),
    },
    "stabilizer": _STABILIZER_SECTION,
    "truth": {
        "mass_scale": ("scale", False, 1.0),
        "inertia_scale": ("scale", False, 1.0),
        "payload_mass": ("mass", False, 0.0),
        "payload_com": ("position", False, [0.0, 0.0, 0.0]),
        "link_scales": ("scales", False, None),
        "push": ("force", False, [0.0, 0.0, 0.0]),
        "push_start": ("time", False, 1.0),
        "push_end": ("time", False, 1.5),
    },
    # Sensing, actuation and unmodelled friction (finemotion.Hardware); all off by default.
    "hardware": {
        "preset": ("hardware_preset", False, None),
        "counts_per_revolution": ("count", False, None),
        "position_noise": ("non_negative", False, 0.0),
        "velocity": ("velocity_kind", False, "exact"),
        "velocity_cutoff": ("positive", False, None),
        "delay_periods": ("periods", False, 0),
        "torque_noise": ("gain0", False, 0.0),
        "torque_limits": ("torque_limits", False, None),
        "torque_rate_limit": ("gain", False, None),
        "actuator_lag": ("non_negative", False, 0.0),
        "coulomb_friction": ("gain0", False, 0.0),
        "viscous_friction": ("gain0", False, 0.0),
        "stribeck_friction": ("gain0", False, None),
        "stribeck_velocity": ("positive", False, 0.01),
        "seed": ("integer", False, 0),
        # Scales on the levels above (or the preset's), for campaigns that vary them.
        "friction_scale": ("non_negative", False, 1.0),
        "torque_limit_scale": ("scale", False, 1.0),
        "torque_rate_scale": ("scale", False, 1.0),
    },
    # What the real arm is, as its controller knows it (finemotion.ArmSpec): a preset, or
    # the arm the [hardware] section simulates; the keys beside it replace the figures.
    "spec": {
        "arm": ("spec_arm", False, None),
        "designed": ("bool", False, False),
        "torque_limits": ("torque_limits", False, None),
        "torque_rate_limit": ("gain", False, None),
        "delay_periods": ("periods", False, None),
        "counts_per_revolution": ("count", False, None),
        "velocity": ("reported_velocity", False, None),
        "velocity_cutoff": ("positive", False, None),
        "actuator_lag": ("non_negative", False, None),
    },
    "start": {
        "offset": ("vector_any", False, None),
        "along": ("signed_length", False, 0.0),
        "off": ("signed_length", False, 0.0),
    },
    "outputs": {
        "figures": ("bool", False, True),
        "animation": ("bool", False, True),
    },
}
REQUIRED_SECTIONS = ("robot", "surface", "path")
KIND_SECTIONS: dict[str, Mapping[Any, tuple[str, ...]]] = {
    "surface": SURFACE_KEYS,
    "path": PATH_KEYS,
    "stabilizer": STABILIZER_KEYS,
}
EVERY_KIND = {"surface": ("kind", "clearance"), "path": ("kind", "speed"), "stabilizer": ("kind",)}
"""The keys of a kind section that every kind takes."""
OPTIONAL = ("kind", "across")  # left out: the designed stabilizer, the raster's own across
DERIVED_CHECKS = {
    "push.magnitude": "push_magnitude",
    "push.direction": "direction",
    "push.duration": "duration",
}
"""The check of each derived key ([`PUSH_KEYS`][finemotion.studies.sections.PUSH_KEYS])."""
