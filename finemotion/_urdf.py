"""Writing an arm back to URDF through yourdfpy (private).

This module knows nothing of [`Robot`][finemotion.Robot]: it works on anything that says
what the URDF needs (``ArmDescription``), so that the dependency runs one way, from
``robot`` to here.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
import pinocchio as pin
import yourdfpy

from finemotion._loading import resolve_frame
from finemotion.errors import ConfigError, URDFParseError


class AttachedBody(Protocol):
    """A rigid body attached to a frame of the arm (a [`Payload`][finemotion.Payload])."""

    @property
    def name(self) -> str:
        """The body's name (its URDF link is called so)."""
        ...

    @property
    def frame(self) -> str:
        """The frame it is attached to."""
        ...

    @property
    def inertia(self) -> pin.Inertia:
        """Its spatial inertia expressed in ``frame``."""
        ...


class ArmDescription(Protocol):
    """What writing an arm as URDF reads (a [`Robot`][finemotion.Robot] has all of it)."""

    @property
    def urdf_path(self) -> Path:
        """The URDF file the arm was loaded from."""
        ...

    @property
    def model(self) -> pin.Model:
        """The arm's model: its inertias (payloads merged in) and damping."""
        ...

    @property
    def locked_joints(self) -> Mapping[str, float]:
        """Joints of the URDF held fixed, by name: position [rad or m]."""
        ...

    @property
    def payloads(self) -> Sequence[AttachedBody]:
        """The bodies merged into the model's inertias."""
        ...


def _transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def _inertial(inertia: pin.Inertia) -> yourdfpy.Inertial:
    return yourdfpy.Inertial(
        origin=_transform(np.eye(3), np.array(inertia.lever)),
        mass=float(inertia.mass),
        inertia=np.array(inertia.inertia),
    )


def _lock(joint: yourdfpy.Joint, position: float) -> None:
    """Turn a 1-DOF joint into a fixed joint at ``position``."""
    origin = np.eye(4) if joint.origin is None else np.array(joint.origin)
    axis = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
    if joint.type == "prismatic":
        motion = _transform(np.eye(3), axis * position)
    else:
        motion = _transform(pin.exp3(axis / np.linalg.norm(axis) * position), np.zeros(3))
    joint.origin = origin @ motion
    joint.type = "fixed"
    joint.axis = None
    joint.limit = None
    joint.dynamics = None
    joint.mimic = None


def write_urdf(robot: ArmDescription, path: Path, *, geometry: bool = True) -> Path:
    """Write ``robot`` to ``path`` as URDF; see [`Robot.to_urdf`][finemotion.Robot.to_urdf].

    With ``geometry=False`` the links keep their inertials only (no visual or collision
    elements), for engines that would try to open the meshes.
    """
    source = robot.urdf_path
    try:
        urdf = yourdfpy.URDF.load(
            str(source),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
            filename_handler=yourdfpy.filename_handler_null,
        )
    except Exception as e:  # yourdfpy raises several unrelated types
        raise URDFParseError(str(source), f"yourdfpy: {e}") from e
    description = urdf.robot
    links = {link.name: link for link in description.links}
    joints = {joint.name: joint for joint in description.joints}

    # Mesh paths relative to the source file would break in another directory.
    for link in description.links:
        if not geometry:
            link.visuals.clear()
            link.collisions.clear()
        for element in (*link.visuals, *link.collisions):
            mesh = element.geometry.mesh if element.geometry is not None else None
            if (
                mesh is not None
                and "://" not in mesh.filename
                and not Path(mesh.filename).is_absolute()
            ):
                mesh.filename = str((source.parent / mesh.filename).resolve())

    for name, position in robot.locked_joints.items():
        _lock(joints[name], position)

    model = robot.model
    by_joint: dict[int, np.ndarray] = {}
    for payload in robot.payloads:
        frame = model.frames[resolve_frame(model, payload.frame)]
        params = frame.placement.act(payload.inertia).toDynamicParameters()
        by_joint[frame.parentJoint] = by_joint.get(frame.parentJoint, 0.0) + params

    children: dict[str, list[yourdfpy.Joint]] = {}
    for joint in description.joints:
        children.setdefault(joint.parent, []).append(joint)

    for j in range(1, model.njoints):
        joint = joints[model.names[j]]
        params = model.inertias[j].toDynamicParameters() - by_joint.get(j, 0.0)
        if not params[0] > 0.0:
            raise ConfigError(
                f"body of joint '{model.names[j]}' has mass {params[0]} without its payloads; "
                "a URDF link needs a positive mass",
                name="theta",
                value=params[0],
            )
        # The child link carries the whole body; links fixed to it carry nothing.
        links[joint.child].inertial = _inertial(pin.Inertia.FromDynamicParameters(params))
        pending = deque(children.get(joint.child, []))
        while pending:
            fixed = pending.popleft()
            if fixed.type == "fixed":
                links[fixed.child].inertial = None
                pending.extend(children.get(fixed.child, []))
        joint.dynamics = yourdfpy.Dynamics(
            damping=float(model.damping[model.joints[j].idx_v]),
            friction=None if joint.dynamics is None else joint.dynamics.friction,
        )

    for payload in robot.payloads:
        frame = model.frames[resolve_frame(model, payload.frame)]
        parent_link = joints[model.names[frame.parentJoint]].child
        description.links.append(
            yourdfpy.Link(name=payload.name, inertial=_inertial(payload.inertia))
        )
        description.joints.append(
            yourdfpy.Joint(
                name=f"{payload.name}_joint",
                type="fixed",
                parent=parent_link,
                child=payload.name,
                origin=_transform(frame.placement.rotation, frame.placement.translation),
            )
        )

    path.parent.mkdir(parents=True, exist_ok=True)
    yourdfpy.URDF(
        robot=description,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    ).write_xml_file(str(path))
    return path
