"""The arm of a scenario's ``[robot]`` section, loaded once per process.

Reading a study file never loads its arm; building a scenario does
([`finemotion.studies.build`][finemotion.studies.build]), and so does drawing a condition
that draws one value per moving body (``size = "links"``), which needs their number.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.robot import Robot, paper_arm
from finemotion.studies.files import resolve_path

if TYPE_CHECKING:
    from finemotion.studies.scenario import Scenario

__all__ = ["build_robot", "moving_bodies"]

_LOADING_KEYS = (
    "example",
    "urdf",
    "tool_frame",
    "tool_offset",
    "paper_arm",
    "locked_joints",
    "package_dirs",
    "reference_posture",
)
"""The ``[robot]`` keys that decide the arm (``q_guess`` only seeds the planner)."""


def build_robot(values: dict[str, dict[str, Any]], source: Path | None) -> Robot:
    """The nominal arm of a scenario (URDF parameters).

    ``[robot]`` gives ``example``, ``urdf`` (relative to the study file) or
    ``paper_arm``; with ``urdf``, ``package_dirs`` (relative to the study file too);
    with ``example`` or ``urdf``, ``locked_joints`` (a table name -> position, or a list
    of names locked at the reference posture; for an example it replaces the default
    gripper locks) and ``reference_posture`` (shape (nq,) or one angle per joint, (nv,)).
    The arm is cached per process, by the keys that decide it.

    Raises:
        ConfigError, ModelLoadError: the arm cannot be loaded as the section says.
    """
    robot = values["robot"]
    loading = {k: robot[k] for k in _LOADING_KEYS}
    return _robot(json.dumps(loading, sort_keys=True), str(source or ""))


def moving_bodies(scenario: Scenario) -> int:
    """The number of moving bodies of a scenario's arm (one ``link_scales`` entry each)."""
    return build_robot(scenario.values, scenario.source).model.njoints - 1


@lru_cache(maxsize=16)
def _robot(robot_json: str, source: str) -> Robot:
    r = json.loads(robot_json)
    try:
        return _load_robot(r, Path(source) if source else None)
    except ConfigError as e:
        if e.name != "reference_configuration":
            raise
        raise ConfigError(
            f"[robot] 'reference_posture': {e}", name="reference_posture", value=e.value
        ) from e


def _load_robot(r: dict[str, Any], study: Path | None) -> Robot:
    if r["paper_arm"]:
        return paper_arm()
    locked = r["locked_joints"]
    if isinstance(locked, list):
        locked = dict.fromkeys(locked, math.nan)
    if r["example"] is not None:
        return Robot.from_example(
            r["example"],
            tool_frame=r["tool_frame"],
            tool_offset=r["tool_offset"],
            locked_joints=locked,
            reference_configuration=_posture(r["reference_posture"]),
        )
    return Robot.from_urdf(
        resolve_path(r["urdf"], study),
        r["tool_frame"],
        tool_offset=r["tool_offset"],
        package_dirs=[str(resolve_path(p, study)) for p in r["package_dirs"] or ()],
        locked_joints=locked,
        reference_configuration=_posture(r["reference_posture"]),
    )


def _posture(value: list[float] | None) -> FloatArray | None:
    return None if value is None else np.array(value, dtype=float)
