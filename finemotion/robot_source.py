"""What a run's arm was built from, kept in its result so the run can be drawn on its own.

A [`RobotSource`][finemotion.RobotSource] holds the URDF itself (its text, so that a saved result
does not
depend on the file still being where it was), where it came from (to resolve the mesh
paths it names), the joints locked in the model, the tool, and the payloads merged into
the dynamics. [`finemotion.viz.animate`][finemotion.viz.animate] rebuilds the arm's visual model
from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from finemotion.errors import ConfigError

if TYPE_CHECKING:
    from finemotion.robot import Robot

__all__ = ["RobotSource"]


@dataclass(frozen=True, kw_only=True)
class RobotSource:
    """The description of an arm that a [`SimulationResult`][finemotion.SimulationResult] carries.

    Attributes:
        name: the robot's name (example-robot-data name or the URDF's robot name).
        urdf_path: the URDF file the arm was loaded from (absolute); relative mesh paths
            of the URDF are resolved against its folder.
        urdf: the URDF's text, or ``None`` when it could not be read.
        package_dirs: absolute folders that resolve the URDF's ``package://`` paths.
        locked_joints: joints of the URDF fixed in the model, name -> position [rad or m].
        tool_frame: the frame that carries the tool.
        tool_offset: the tool centre point in ``tool_frame``, (x, y, z) [m].
        payloads: the bodies merged into the dynamics, each ``{"name", "frame",
            "mass" [kg], "com" [m] (in ``frame``), "inertia" [kg m^2] (3 x 3, about the
            centre of mass)}``.
    """

    name: str
    urdf_path: str
    urdf: str | None
    package_dirs: tuple[str, ...] = ()
    locked_joints: Mapping[str, float] = field(default_factory=dict)
    tool_frame: str
    tool_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payloads: tuple[Mapping[str, Any], ...] = ()

    @classmethod
    def of(cls, robot: Robot) -> RobotSource:
        """The source of ``robot``, with the text of its URDF (``None`` if unreadable)."""
        path = Path(robot.urdf_path).resolve()
        try:
            text: str | None = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = None
        payloads = tuple(
            {
                "name": p.name,
                "frame": p.frame,
                "mass": float(p.inertia.mass),
                "com": [float(c) for c in p.inertia.lever],
                "inertia": [[float(c) for c in row] for row in p.inertia.inertia],
            }
            for p in robot.payloads
        )
        x, y, z = (float(c) for c in robot.tool_offset)
        return cls(
            name=robot.name,
            urdf_path=str(path),
            urdf=text,
            package_dirs=tuple(str(Path(d).resolve()) for d in robot.package_dirs),
            locked_joints={k: float(v) for k, v in robot.locked_joints.items()},
            tool_frame=robot.tool_frame,
            tool_offset=(x, y, z),
            payloads=payloads,
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON values (what [`SimulationResult.save`][finemotion.SimulationResult.save]
        writes)."""
        return {
            "name": self.name,
            "urdf_path": self.urdf_path,
            "urdf": self.urdf,
            "package_dirs": list(self.package_dirs),
            "locked_joints": dict(self.locked_joints),
            "tool_frame": self.tool_frame,
            "tool_offset": list(self.tool_offset),
            "payloads": [dict(p) for p in self.payloads],
        }

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> RobotSource:
        """The inverse of [`as_dict`][finemotion.RobotSource.as_dict].

        Raises:
            ConfigError: a key is missing or a value has the wrong type.
        """
        try:
            offset = [float(c) for c in values.get("tool_offset", (0.0, 0.0, 0.0))]
            if len(offset) != 3 or not all(math.isfinite(c) for c in offset):
                raise ValueError(f"tool_offset must be 3 finite numbers, got {offset}")
            urdf = values["urdf"]
            return cls(
                name=str(values["name"]),
                urdf_path=str(values["urdf_path"]),
                urdf=None if urdf is None else str(urdf),
                package_dirs=tuple(str(d) for d in values.get("package_dirs", ())),
                locked_joints={
                    str(k): float(v) for k, v in dict(values.get("locked_joints", {})).items()
                },
                tool_frame=str(values["tool_frame"]),
                tool_offset=(offset[0], offset[1], offset[2]),
                payloads=tuple(dict(p) for p in values.get("payloads", ())),
            )
        except (KeyError, TypeError, ValueError) as e:
            keys = "name, urdf_path, urdf, package_dirs, locked_joints, tool_frame, ..."
            raise ConfigError(
                f"not a robot source ({type(e).__name__}: {e}); it needs the keys {keys}",
                name="robot_source",
                value=dict(values),
            ) from e
