"""A scenario's ``[hardware]`` section as a [`Hardware`][finemotion.Hardware]: the preset, the
keys the file gives over it, then the scales. No arm is loaded, but for torque limits taken
from the URDF that a scale multiplies (given by a callback)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from finemotion.errors import ConfigError
from finemotion.hardware import Hardware, hardware_preset

__all__ = ["SCALES", "given_keys", "section_hardware"]

SCALES = ("preset", "friction_scale", "torque_limit_scale", "torque_rate_scale")
"""The ``[hardware]`` keys that are not a field of [`Hardware`][finemotion.Hardware]."""


def given_keys(raw: Mapping[str, Any]) -> set[str]:
    """The ``[hardware]`` fields a raw scenario mapping gives (over a preset's)."""
    table = raw.get("hardware", {})
    return {k for k in table if k not in SCALES} if isinstance(table, dict) else set()


def section_hardware(
    values: Mapping[str, Any],
    given: Iterable[str],
    urdf_limits: Callable[[], Any] | None,
) -> Hardware | None:
    """The ``[hardware]`` section's effects, or ``None`` when it turns none on.

    With ``preset``, the preset's fields, then the ``given`` keys; ``friction_scale`` then
    multiplies the friction levels, ``torque_limit_scale`` the torque limits and
    ``torque_rate_scale`` the torque-rate limit.

    Args:
        values: the section's checked values.
        given: the fields the file gives (over the preset's).
        urdf_limits: the arm's torque limits, for ``torque_limits = "urdf"`` under a
            ``torque_limit_scale``; ``None``: leave them as ``"urdf"`` (a check that loads no
            arm).

    Raises:
        ConfigError: a preset or a field that [`Hardware`][finemotion.Hardware] refuses, or a
            scale on limits that are not there.
    """
    fields = dict(values)
    preset = fields.pop("preset")
    friction_scale = fields.pop("friction_scale")
    limit_scale = fields.pop("torque_limit_scale")
    rate_scale = fields.pop("torque_rate_scale")
    if preset is not None:
        _, hardware = hardware_preset(preset, **{k: fields[k] for k in given})
    else:
        hardware = Hardware(**fields)
    changes: dict[str, Any] = {}
    if friction_scale != 1.0:
        for name in ("coulomb_friction", "viscous_friction", "stribeck_friction"):
            level = getattr(hardware, name)
            if level is not None:
                changes[name] = (friction_scale * np.asarray(level, dtype=float)).tolist()
    if limit_scale != 1.0:
        limits = hardware.torque_limits
        if limits is None:
            raise ConfigError(
                "[hardware] torque_limit_scale scales the torque limits, but there are none: "
                "give torque_limits ('urdf' or values) or a preset",
                name="hardware.torque_limit_scale",
                value=limit_scale,
            )
        if isinstance(limits, str) and urdf_limits is not None:
            limits = urdf_limits()
        if not isinstance(limits, str):
            changes["torque_limits"] = (limit_scale * np.asarray(limits, dtype=float)).tolist()
    if rate_scale != 1.0:
        if hardware.torque_rate_limit is None:
            raise ConfigError(
                "[hardware] torque_rate_scale scales the torque-rate limit, but there is none: "
                "give torque_rate_limit or a preset",
                name="hardware.torque_rate_scale",
                value=rate_scale,
            )
        rate = rate_scale * np.asarray(hardware.torque_rate_limit, dtype=float)
        changes["torque_rate_limit"] = rate.tolist()
    if changes:
        hardware = replace(hardware, **changes)
    return hardware if hardware.active else None
