"""What the animations draw (private): each arm's geometry, the surfaces, the camera.

An arm is drawn from its [`RobotSource`][finemotion.RobotSource]: the URDF's visual meshes,
else its collision geometry, else cylinders between the joint origins
([`MissingMeshWarning`][finemotion.MissingMeshWarning]). A surface is drawn as the object and
its growth surface (a plane patch, a sphere, a cylinder, or a cloud of points). The camera
looks at the tool's path from the free-space side of the surface.
"""

from __future__ import annotations

import logging
import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray
from finemotion.errors import (
    ConfigError,
    FinemotionError,
    MissingDependencyError,
    MissingMeshWarning,
    URDFNotFoundError,
    URDFParseError,
)
from finemotion.results import SimulationResult
from finemotion.robot import Robot, paper_arm
from finemotion.robot_source import RobotSource
from finemotion.surfaces import (
    CylinderSurface,
    IntersectionSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
)

log = logging.getLogger(__name__)


def import_meshcat() -> Any:
    """The ``meshcat`` package, with the submodules the scene uses imported."""
    try:
        with warnings.catch_warnings():
            # meshcat 0.3.2 imports pyzmq's deprecated ioloop module; nothing of it runs here.
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            import meshcat.transformations
    except ImportError as e:  # pragma: no cover - meshcat is a base dependency
        raise MissingDependencyError(
            "meshcat is needed for animations", install="pip install finemotion"
        ) from e
    return meshcat


def run_sources(runs: Mapping[str, SimulationResult], robot: Robot | None) -> list[RobotSource]:
    """What each run's arm is drawn from: ``robot`` if given, else the run's own source."""
    if robot is not None:
        return [RobotSource.of(robot)] * len(runs)
    return [
        r.robot_source if r.robot_source is not None else _source_by_name(label, r)
        for label, r in runs.items()
    ]


def _source_by_name(label: str, result: SimulationResult) -> RobotSource:
    """A result saved before results kept their robot: the paper arm or an example robot."""
    name = str(result.config.get("robot", ""))
    if name == "planar_2dof":
        return RobotSource.of(paper_arm())
    try:
        return RobotSource.of(Robot.from_example(name))
    except FinemotionError as e:
        raise ConfigError(
            f"result '{label}' does not say what its robot was built from (it was saved "
            f"before results kept it) and its robot '{name}' is neither the paper arm nor an "
            "example-robot-data arm: pass robot=Robot.from_urdf(...)",
            name="robot",
            value=name,
        ) from e


def _resolve_mesh(filename: str, folder: Path, package_dirs: Sequence[str]) -> Path | None:
    """The file a URDF mesh path names: ``package://NAME/...`` in each of ``package_dirs``,
    ``file://``, absolute, or relative to the URDF's folder (then to ``package_dirs``)."""
    if filename.startswith("package://"):
        rest = filename[len("package://") :]
        candidates = [Path(d) / rest for d in package_dirs]
    elif filename.startswith("file://"):
        candidates = [Path(filename[len("file://") :])]
    elif Path(filename).is_absolute():
        candidates = [Path(filename)]
    else:
        candidates = [folder / filename, *(Path(d) / filename for d in package_dirs)]
    return next((c.resolve() for c in candidates if c.is_file()), None)


def _urdf_with_resolved_meshes(source: RobotSource) -> tuple[str, dict[str, list[str]]]:
    """The URDF's text with every mesh path that exists made absolute, and the mesh paths
    that do not exist, by ``"visual"`` and ``"collision"``."""
    text = source.urdf
    if text is None:
        try:
            text = Path(source.urdf_path).read_text(encoding="utf-8")
        except OSError as e:
            raise URDFNotFoundError(source.urdf_path) from e
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        raise URDFParseError(source.urdf_path, str(e)) from e
    folder = Path(source.urdf_path).parent
    missing: dict[str, list[str]] = {"visual": [], "collision": []}
    for kind, names in missing.items():
        for element in root.iter(kind):
            for mesh in element.iter("mesh"):
                name = mesh.get("filename", "")
                found = _resolve_mesh(name, folder, source.package_dirs)
                if found is None:
                    if name not in names:
                        names.append(name)
                else:
                    mesh.set("filename", str(found))
    return ET.tostring(root, encoding="unicode"), missing


def arm_geometry(source: RobotSource) -> tuple[pin.Model, pin.GeometryModel]:
    """The visual geometry of the arm, with the same joints as its model.

    Falls back on the collision geometry when visual meshes are missing, and on
    primitives between the joint origins when collision meshes are missing too (or the
    URDF has no geometry at all); a missing mesh is said by one
    [`MissingMeshWarning`][finemotion.MissingMeshWarning].
    """
    xml, unresolved = _urdf_with_resolved_meshes(source)
    full = pin.buildModelFromXML(xml)
    missing: list[str] = []
    geometry = None
    fallback = ""
    for kind, label in (
        (pin.GeometryType.VISUAL, ""),
        (pin.GeometryType.COLLISION, "its collision geometry"),
    ):
        name = "visual" if kind == pin.GeometryType.VISUAL else "collision"
        try:
            built = pin.buildGeomFromUrdfString(
                full, xml, kind, package_dirs=list(source.package_dirs)
            )
        except (ValueError, RuntimeError) as e:
            found = re.search(r"Mesh (.+?) could not be found", str(e))
            said = [found.group(1)] if found else [str(e)]
            missing += [m for m in unresolved[name] or said if m not in missing]
            continue
        if built.ngeoms == 0:
            log.info("the URDF of robot '%s' has no %s geometry", source.name, name)
            continue
        geometry, fallback = built, label
        break
    if geometry is None:
        fallback = "primitives between the joint frames"
    if missing:
        warnings.warn(
            MissingMeshWarning(
                robot=source.name,
                urdf=source.urdf_path,
                missing=missing,
                searched=source.package_dirs,
                fallback=fallback,
            ),
            stacklevel=3,
        )
    model = full
    locked = source.locked_joints
    if locked:
        q_ref = pin.neutral(full)
        ids = []
        for joint, value in locked.items():
            jid = full.getJointId(joint)
            q_ref[full.joints[jid].idx_q] = value
            ids.append(jid)
        if geometry is None:
            model = pin.buildReducedModel(full, ids, q_ref)
        else:
            model, (geometry,) = pin.buildReducedModel(full, [geometry], ids, q_ref)
    if geometry is None:
        geometry = _primitives(model, source)
    return model, geometry


_LINK_RGBA = np.array([0.45, 0.52, 0.62, 1.0])
_JOINT_RGBA = np.array([0.25, 0.28, 0.33, 1.0])
_TOOL_RGBA = np.array([0.95, 0.55, 0.1, 1.0])


def _primitives(model: pin.Model, source: RobotSource) -> pin.GeometryModel:
    """Cylinders from each joint origin to its children's (and to the tool point), a
    sphere at each joint and a smaller one at the tool, in a model's joint frames."""
    import coal

    ends: dict[int, list[FloatArray]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        ends[model.parents[j]].append(np.array(model.jointPlacements[j].translation))
    tool: tuple[int, FloatArray] | None = None
    if model.existFrame(source.tool_frame):
        frame = model.frames[model.getFrameId(source.tool_frame)]
        point = frame.placement.act(np.array(source.tool_offset, dtype=float))
        tool = (int(frame.parentJoint), np.array(point))
        ends[tool[0]].append(tool[1])
    for j, points in ends.items():
        if not points and j > 0:  # an end link: reach out to its farthest frame
            fixed = [np.array(f.placement.translation) for f in model.frames if f.parentJoint == j]
            if fixed:
                points.append(max(fixed, key=lambda p: float(np.linalg.norm(p))))
    reach = sum(float(np.linalg.norm(p)) for points in ends.values() for p in points)
    radius = 0.025 * max(reach, 0.4)
    geometry = pin.GeometryModel()

    def add(name: str, joint: int, placement: pin.SE3, shape: Any, rgba: FloatArray) -> None:
        obj = pin.GeometryObject(name, joint, placement, shape)
        obj.meshColor = rgba
        geometry.addGeometryObject(obj)

    z = np.array([0.0, 0.0, 1.0])
    for j, points in ends.items():
        for k, p in enumerate(points):
            length = float(np.linalg.norm(p))
            if length < 1e-6:
                continue
            rotation = pin.Quaternion.FromTwoVectors(z, p / length).matrix()
            add(
                f"link_{j}_{k}",
                j,
                pin.SE3(rotation, p / 2),
                coal.Cylinder(radius, length),
                _LINK_RGBA,
            )
        if j > 0:
            add(f"joint_{j}", j, pin.SE3.Identity(), coal.Sphere(1.3 * radius), _JOINT_RGBA)
    if tool is not None:
        add("tool", tool[0], pin.SE3(np.eye(3), tool[1]), coal.Sphere(0.8 * radius), _TOOL_RGBA)
    return geometry


SceneObject = tuple[str, Any, FloatArray, int, float]
"""(name, geometry, transform, colour, opacity) of one object of a scene."""


def surface_objects(
    surface: Surface, delta: float, around: FloatArray, extent: float
) -> list[SceneObject]:
    """(name, geometry, transform, colour, opacity) for the object and the growth surface."""
    mg = import_meshcat().geometry
    tf = import_meshcat().transformations
    out: list[SceneObject] = []
    if isinstance(surface, IntersectionSurface):
        for k, member in enumerate(surface.surfaces):
            out += [
                (f"{name}_{k}", geometry, transform, colour, opacity)
                for name, geometry, transform, colour, opacity in surface_objects(
                    member, delta, around, extent
                )
            ]
        return out
    for name, offset, colour, opacity in (
        ("object", 0.0, 0x8899AA, 0.9),
        ("growth", delta, 0x33CC66, 0.35),
    ):
        if isinstance(surface, PlaneSurface):
            n = surface.normal
            centre = around - n * (n @ (around - surface.point)) + n * offset
            z = n
            x = np.cross([0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0], z)
            x /= np.linalg.norm(x)
            y = np.cross(z, x)
            T = np.eye(4)
            T[:3, :3] = np.column_stack([x, y, z])
            T[:3, 3] = centre - z * (0.002 if offset == 0.0 else 0.0)
            geometry = mg.Box([extent, extent, 0.004 if offset == 0.0 else 0.0005])
        elif isinstance(surface, SphereSurface):
            geometry = mg.Sphere(surface.radius + offset)
            T = tf.translation_matrix(surface.center)
        elif isinstance(surface, CylinderSurface):
            geometry = mg.Cylinder(extent, surface.radius + offset)
            a = surface.axis
            # meshcat cylinders run along their local Y axis.
            axis = np.cross([0.0, 1.0, 0.0], a)
            angle = float(np.arccos(np.clip(a[1], -1.0, 1.0)))
            R = tf.rotation_matrix(angle, axis) if np.linalg.norm(axis) > 1e-9 else np.eye(4)
            T = R.copy()
            foot = surface.point + a * (a @ (around - surface.point))
            T[:3, 3] = foot
        else:
            # Any other surface: a cloud of its points near the path, projected onto it.
            from finemotion.trajectory.paths import project_onto_surface

            rng = np.random.default_rng(0)
            points = around + (rng.random((1500, 3)) - 0.5) * extent
            cloud = np.array([project_onto_surface(surface, offset, p) for p in points])
            geometry = mg.PointsGeometry(
                cloud.T, color=np.tile([[0.5], [0.6], [0.7]], cloud.shape[0])
            )
            out.append((name, ("points", geometry), np.eye(4), colour, opacity))
            continue
        out.append((name, geometry, T, colour, opacity))
    return out


_FIELD_OF_VIEW = 75.0
"""The vertical field of view of meshcat's default camera [deg]."""


def default_camera(
    surface: Surface | None, path: FloatArray, arm: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Where the default camera looks and where it stands, in the world frame [m].

    It looks at the centre of the tool's path from the free-space side (``Theta > 0``):
    along the surface's normal there, turned aside from the path's main direction (so the
    path runs across the picture) and raised a little, on the side from which the arm
    hides the tool least. It stands far enough back to see the path and the arm's reach.
    Without a surface, the normal is the horizontal direction from the base to the path.

    Args:
        surface: the object's surface, or ``None``.
        path: the tool's positions, shape (T, 3) [m].
        arm: the arm's joint origins from the base outwards, mid-run, shape (K, 3) [m].

    Returns:
        ``(target, position)``, each shape (3,) [m]; ``Theta(position) > 0``.
    """
    up = np.array([0.0, 0.0, 1.0])
    low, high = path.min(axis=0), path.max(axis=0)
    target = 0.5 * (low + high)
    reach = target - arm[0]
    if surface is not None:
        gradient = surface.gradient(target)
        normal = (gradient / np.linalg.norm(gradient, axis=1, keepdims=True)).sum(axis=0)
    else:
        normal = reach - up * (up @ reach)
    if np.linalg.norm(normal) < 1e-9:
        normal = up
    normal = normal / np.linalg.norm(normal)

    def tangent(v: FloatArray) -> FloatArray:
        return v - normal * (normal @ v)

    # The path's main direction in the tangent plane (its first principal axis).
    along = tangent(np.linalg.svd(path - target, full_matrices=False)[2][0])
    for fallback in (up, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        if np.linalg.norm(along) > 1e-6:
            break
        along = tangent(fallback)
    side = np.cross(normal, along / np.linalg.norm(along))
    if side[1] > 0.0 or (side[1] == 0.0 and side[0] > 0.0):
        side = -side  # the first candidate looks from -Y (then -X): a tie goes there
    span = float(np.ptp(path, axis=0).max())
    radius = max(0.6 * span, float(np.linalg.norm(reach)), 0.3)
    distance = 1.1 * radius / math.tan(math.radians(_FIELD_OF_VIEW / 2))
    tool = path[len(path) // 2]
    a, b = arm[:-1], arm[1:]  # the links, but the last one, which holds the tool

    def sight(direction: FloatArray, start: float) -> FloatArray:
        """Points of the line from the tool (mid-run) to the camera [m]."""
        return tool + np.linspace(start, 1.0, 16)[:, None] * (target + distance * direction - tool)

    def unhidden(direction: FloatArray) -> float:
        """How far the links stay from the line of sight to the tool [m]."""
        points = sight(direction, 0.25)[:, None, :]
        u = np.einsum("skj,kj->sk", points - a, b - a)
        u = np.clip(u / np.maximum(np.einsum("kj,kj->k", b - a, b - a), 1e-12), 0.0, 1.0)
        return float(np.linalg.norm(points - (a + u[..., None] * (b - a)), axis=2).min())

    candidates = [0.6 * normal + sign * side + 0.5 * up for sign in (1.0, -1.0)]
    candidates = [c / np.linalg.norm(c) for c in candidates]
    seen = [unhidden(c) for c in candidates] if len(arm) > 1 else [0.0, 0.0]
    direction = candidates[1] if seen[1] > seen[0] + 1e-3 else candidates[0]

    def blocked(direction: FloatArray) -> bool:
        """The camera or its line of sight to the tool is not in free space."""
        return surface is not None and not all(
            np.all(surface.value(p) > 0.0) for p in sight(direction, 0.1)
        )

    # A concave surface can close in on the first choice: then turned towards the normal,
    # then along the path (down a pipe), and at last brought closer.
    options = [direction]
    for _ in range(4):
        options.append((options[-1] + normal) / np.linalg.norm(options[-1] + normal))
    options += [sign * along / np.linalg.norm(along) for sign in (1.0, -1.0)]
    direction = next((o for o in options if not blocked(o)), direction)
    while blocked(direction) and distance > 0.02:
        distance *= 0.7
    return target, target + distance * direction
