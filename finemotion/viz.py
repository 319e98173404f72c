"""Meshcat animations of runs, written offline to one self-contained HTML file (extra ``viz``).

No server and no socket: the scene is built in-process by giving ``meshcat.Visualizer`` a
window of ours that records the commands, and the HTML carries meshcat's bundled three.js
viewer and the commands themselves, so opening it loads nothing from any network.

Each result carries what its arm was built from ([`RobotSource`][finemotion.RobotSource]: the
URDF's text, locked joints, tool), so [`animate`][finemotion.viz.animate] draws any arm without
being given
it. Mesh files are stored once per file, gzip-compressed: a command that would carry a
mesh (or any payload over a few kB) carries a reference into a table of assets instead,
which the page inflates (``DecompressionStream``) before it replays the commands. Ghosted
runs are the same commands under another path, so three runs of an arm cost one arm's
meshes; the page tints the ghosts itself. A URDF whose meshes are missing is drawn with
its collision geometry, or else with cylinders between the joint origins
([`MissingMeshWarning`][finemotion.MissingMeshWarning]).

[`render_frames`][finemotion.viz.render_frames] and [`render_video`][finemotion.viz.render_video]
turn such a file into PNG frames and an
MP4 through headless Chromium (Debian's ``chromium``, driven by Playwright).
"""

from __future__ import annotations

import asyncio
import base64
import concurrent.futures
import contextlib
import gzip
import hashlib
import html as _html
import json
import logging
import math
import os
import re
import shutil
import tempfile
import uuid
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from importlib import resources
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
    RenderError,
    RenderTimeoutError,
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

__all__ = [
    "BrowserNotFoundError",
    "animate",
    "find_chromium",
    "inline",
    "poster",
    "render_frames",
    "render_video",
]

_INSTALL = "pip install 'finemotion[viz]'"

log = logging.getLogger(__name__)


class BrowserNotFoundError(MissingDependencyError):
    """No Chromium to render with."""


def _meshcat() -> Any:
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


_ASSET_MIN_BYTES = 2048
"""Payloads of a scene command (mesh files, vertex arrays) at least this large are stored
once in the page's asset table; the command holds a reference to it."""

_ASSET_KEY = "__finemotion_asset__"

_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


class _RecordingWindow:
    """A meshcat window that records the scene commands instead of sending them anywhere.

    Large payloads are taken out of the commands into ``assets`` (one entry per distinct
    content, gzip-compressed) and replaced by ``{"__finemotion_asset__": index}``. The
    time-based UUIDs meshcat gives geometries and materials are renumbered in order of
    appearance, so the same scene always makes the same file.
    """

    def __init__(self) -> None:
        self.commands: list[bytes] = []
        self.assets: list[tuple[str | int, bytes]] = []
        self._index: dict[tuple[str | int, bytes], int] = {}
        self._uuids: dict[str, str] = {}

    def send(self, command: Any) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(self._share(command.lower())))

    def _share(self, value: Any) -> Any:
        import umsgpack

        if isinstance(value, dict):
            return {k: self._share(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [self._share(v) for v in value]
        if isinstance(value, str) and _UUID.fullmatch(value):
            if value not in self._uuids:
                self._uuids[value] = str(uuid.UUID(int=len(self._uuids) + 1))
            return self._uuids[value]
        if isinstance(value, str) and len(value) >= _ASSET_MIN_BYTES:
            return self._asset("text", value.encode("utf-8"))
        if isinstance(value, bytes) and len(value) >= _ASSET_MIN_BYTES:
            return self._asset("bytes", value)
        if isinstance(value, umsgpack.Ext) and len(value.data) >= _ASSET_MIN_BYTES:
            return self._asset(int(value.type), bytes(value.data))
        return value

    def _asset(self, kind: str | int, data: bytes) -> dict[str, int]:
        key = (kind, hashlib.sha256(data).digest())
        if key not in self._index:
            self._index[key] = len(self.assets)
            self.assets.append((kind, gzip.compress(data, compresslevel=6, mtime=0)))
        return {_ASSET_KEY: self._index[key]}


def _sources(runs: Mapping[str, SimulationResult], robot: Robot | None) -> list[RobotSource]:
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


def _geometry(source: RobotSource) -> tuple[pin.Model, pin.GeometryModel]:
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


_SceneObject = tuple[str, Any, FloatArray, int, float]
"""(name, geometry, transform, colour, opacity) of one object of a scene."""


def _surface_objects(
    surface: Surface, delta: float, around: FloatArray, extent: float
) -> list[_SceneObject]:
    """(name, geometry, transform, colour, opacity) for the object and the growth surface."""
    mg = _meshcat().geometry
    tf = _meshcat().transformations
    out: list[_SceneObject] = []
    if isinstance(surface, IntersectionSurface):
        for k, member in enumerate(surface.surfaces):
            out += [
                (f"{name}_{k}", geometry, transform, colour, opacity)
                for name, geometry, transform, colour, opacity in _surface_objects(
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


def animate(
    results: SimulationResult | Mapping[str, SimulationResult],
    *,
    path: str | os.PathLike[str],
    robot: Robot | None = None,
    surface: Surface | None = None,
    fps: float = 30.0,
    title: str = "finemotion",
) -> Path:
    """Write one self-contained HTML file that plays the run(s).

    The first run's robot is drawn opaque; further runs are ghosted over it
    (translucent, in their own colours), so a baseline and the fine-motion controller can
    be compared in place. The object's surface and the growth surface are drawn (plane
    patch, sphere, cylinder; other surfaces as a cloud of their points); each run's
    desired path and executed tool path are traced; a red ball marks each first contact.
    The camera looks at the first run's tool path from the free-space side of the surface
    (along its normal there, turned aside from the path and raised a little, on the side
    where the arm hides the tool least), far enough back to show the arm.

    Each run's arm is drawn from the result's own `robot_source`
    (the URDF it was loaded from, its locked joints and tool); a mesh file stored once
    serves every run that shows it. Mesh files that cannot be found are replaced by the
    collision geometry, or by cylinders between the joint origins, with one
    [`MissingMeshWarning`][finemotion.MissingMeshWarning].

    Args:
        results: one result, or ``{label: result}``.
        path: the HTML file to write.
        robot: the arm to draw for every run; default each result's own robot (results
            saved before they kept it: the paper arm or an example-robot-data arm, by name).
        surface: the object's surface; default none drawn (results keep no surface).
        fps: animation frames per second of simulated time.
        title: the page title.

    Returns:
        The path written. In the page, ``window.finemotion.seek(t)`` shows time ``t`` and
        ``window.finemotion.duration`` is the run's length; ``window.finemotion.ready``
        becomes true once the scene is built.

    Raises:
        ConfigError: no result, a robot whose joints do not match a result's, or an old
            result whose robot cannot be told (pass ``robot=``).
        URDFNotFoundError: the result keeps no URDF text and its file is gone.
        URDFParseError: the URDF is not valid XML.

    Warns:
        MissingMeshWarning: meshes the URDF names were not found (drawn with a fallback).

    Examples:
        >>> import tempfile, pathlib
        >>> import finemotion as fm
        >>> from finemotion import viz
        >>> result = fm.studies.run_one(fm.studies.load_study("paper_mirror"), "fine_motion")
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     html = viz.animate(result, path=pathlib.Path(folder) / "mirror.html")
        ...     print(html.name, html.stat().st_size > 100_000)
        mirror.html True
    """
    meshcat = _meshcat()
    mg, tf = meshcat.geometry, meshcat.transformations
    from pinocchio.visualize import MeshcatVisualizer

    runs = {"run": results} if isinstance(results, SimulationResult) else dict(results)
    if not runs:
        raise ConfigError("give at least one result to animate", name="results")
    first = next(iter(runs.values()))
    built: dict[str, tuple[pin.Model, pin.GeometryModel]] = {}
    arms = []
    for (label, r), source in zip(runs.items(), _sources(runs, robot), strict=True):
        key = json.dumps(source.as_dict(), sort_keys=True)
        if key not in built:
            built[key] = _geometry(source)
        model, geometry = built[key]
        if model.nq != r.q.shape[1]:
            raise ConfigError(
                f"the robot '{source.name}' has nq = {model.nq} but the result '{label}' has "
                f"{r.q.shape[1]} joints: pass the robot the run was simulated with",
                name="robot",
                value=source.name,
            )
        arms.append((model, geometry))
    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.85, 0.88, 0.92])
    colours = [0x1F77B4, 0xD62728, 0xFF7F0E, 0x9467BD, 0x2CA02C]
    visualizers = []
    ghosts = []
    for k, ((label, _), (model, geometry)) in enumerate(zip(runs.items(), arms, strict=True)):
        viz = MeshcatVisualizer(model, None, geometry)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=f"robots/{_safe(label)}")
        visualizers.append(viz)
        if k > 0:
            node = vis[f"robots/{_safe(label)}"].path.lower()
            ghosts.append({"path": node.strip("/").split("/"), "color": colours[k % 5]})
    tool = np.vstack([r.x for r in runs.values()])
    around = tool.mean(axis=0)
    extent = max(0.3, 2.5 * float(np.ptp(tool, axis=0).max()))
    if surface is not None:
        delta = float(first.delta) if np.isfinite(first.delta) else 0.0
        for name, geom, T, colour, opacity in _surface_objects(surface, delta, around, extent):
            node = vis[f"surfaces/{name}"]
            if isinstance(geom, tuple):
                node.set_object(geom[1], mg.PointsMaterial(size=0.004))
            else:
                node.set_object(
                    geom,
                    mg.MeshLambertMaterial(color=colour, opacity=opacity, transparent=opacity < 1),
                )
                node.set_transform(T)
    for k, (label, r) in enumerate(runs.items()):
        colour = colours[k % 5]
        vis[f"paths/{_safe(label)}/desired"].set_object(
            mg.Line(mg.PointsGeometry(r.x_desired.T), mg.LineBasicMaterial(color=0x555555))
        )
        vis[f"paths/{_safe(label)}/executed"].set_object(
            mg.Line(mg.PointsGeometry(r.x.T), mg.LineBasicMaterial(color=colour, linewidth=2))
        )
        contact = r.first_contact_time() if r.measured else None
        if contact is not None:
            i = int(np.searchsorted(r.t, contact))
            vis[f"contacts/{_safe(label)}"].set_object(
                mg.Sphere(0.012), mg.MeshLambertMaterial(color=0xFF0000)
            )
            vis[f"contacts/{_safe(label)}"].set_transform(
                tf.translation_matrix(r.x[min(i, r.t.size - 1)])
            )
    duration = max(float(r.t[-1]) for r in runs.values())
    frames = max(2, round(duration * fps) + 1)
    animation = meshcat.animation.Animation(default_framerate=fps)
    for f in range(frames):
        t = f / fps
        for viz, r in zip(visualizers, runs.values(), strict=True):
            i = min(int(np.searchsorted(r.t, t)), r.t.size - 1)
            with animation.at_frame(vis, f) as frame:
                viz.viewer = frame
                viz.display(r.q[i])
    for viz, r in zip(visualizers, runs.values(), strict=True):
        viz.viewer = vis
        viz.display(r.q[0])
    vis.set_animation(animation, play=True, repetitions=1)
    # Camera: from the free-space side, looking at the tool's path. three.js is Y-up: its
    # (x, y, z) is our (x, z, -y), and so are the camera's position and its orbit controls'
    # target (which the page sets) while /Cameras/default stays where it is.
    model, data = arms[0][0], arms[0][0].createData()
    pin.forwardKinematics(model, data, first.q[len(first.t) // 2])
    joints = np.array([data.oMi[j].translation for j in range(1, model.njoints)])
    target, eye = _camera(surface, first.x, joints)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])]
    )
    return _write_html(
        Path(path),
        window,
        duration=duration,
        title=title,
        labels=[(label, colours[k % 5]) for k, label in enumerate(runs)],
        ghosts=ghosts,
        camera=(target, eye),
    )


_FIELD_OF_VIEW = 75.0
"""The vertical field of view of meshcat's default camera [deg]."""


def _camera(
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


def _safe(label: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in label)


def _rgb(colour: int) -> tuple[int, int, int]:
    return (colour >> 16) & 255, (colour >> 8) & 255, colour & 255


def _write_html(
    path: Path,
    window: _RecordingWindow,
    *,
    duration: float,
    title: str,
    labels: list[tuple[str, int]],
    ghosts: list[dict[str, Any]],
    camera: tuple[FloatArray, FloatArray],
) -> Path:
    meshcat = _meshcat()
    viewer_js = (resources.files(meshcat) / "viewer" / "dist" / "main.min.js").read_text()
    commands = json.dumps([base64.b64encode(c).decode("ascii") for c in window.commands])
    assets = json.dumps(
        [[kind, base64.b64encode(data).decode("ascii")] for kind, data in window.assets]
    )
    legend = " · ".join(
        f'<span style="color: #{colour:06x}">{_html.escape(label)}</span>'
        for label, colour in labels
    )
    html = f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{_html.escape(title)}</title>
<style>body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 8px; top: 8px; font: 13px sans-serif;
  background: #fffc; padding: 4px 8px; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="legend">{legend}</div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = {commands};
// Mesh files and other large payloads, once each, gzip-compressed: [kind, base64].
// kind "text" is UTF-8 text, "bytes" raw bytes, a number the msgpack extension code of
// a typed array. A command holds {{"{_ASSET_KEY}": index}} where the payload was.
var assets = {assets};
var ghosts = {json.dumps(ghosts)};
window.finemotion = {{
  duration: {duration!r},
  camera: {json.dumps({"target": camera[0].tolist(), "position": camera[1].tolist()})},
  commands: commands.length,
  assets: assets.length,
  seek: function (t) {{
    viewer.animator.pause();
    viewer.animator.actions.forEach(function (a) {{ a.paused = true; }});
    viewer.animator.seek(t);
    viewer.render();
    return t;
  }},
  error: null,
  ready: false
}};
(function () {{
  var ARRAYS = {{17: Int8Array, 18: Uint8Array, 19: Int16Array, 20: Uint16Array,
    21: Int32Array, 22: Uint32Array, 23: Float32Array, 24: Float64Array}};
  function bytes(b64) {{
    var raw = atob(b64);
    var out = new Uint8Array(raw.length);
    for (var j = 0; j < raw.length; j++) out[j] = raw.charCodeAt(j);
    return out;
  }}
  function inflate(asset) {{
    var stream = new Blob([bytes(asset[1])]).stream()
      .pipeThrough(new DecompressionStream("gzip"));
    return new Response(stream).arrayBuffer().then(function (buffer) {{
      if (asset[0] === "text") return new TextDecoder().decode(buffer);
      if (asset[0] === "bytes") return new Uint8Array(buffer);
      return new ARRAYS[asset[0]](buffer);
    }});
  }}
  function resolve(node, table) {{
    if (Array.isArray(node)) {{
      for (var i = 0; i < node.length; i++) node[i] = resolve(node[i], table);
    }} else if (node !== null && typeof node === "object" && node.constructor === Object) {{
      if (Object.prototype.hasOwnProperty.call(node, "{_ASSET_KEY}")) {{
        return table[node["{_ASSET_KEY}"]];
      }}
      for (var key in node) node[key] = resolve(node[key], table);
    }}
    return node;
  }}
  function tinted(m, ghost) {{
    // A mesh's material, or a list of them (nested when a COLLADA node has several).
    if (Array.isArray(m)) return m.map(function (x) {{ return tinted(x, ghost); }});
    if (!m || typeof m.clone !== "function") return m;
    var c = m.clone();
    if (c.color) c.color.setHex(ghost.color);
    c.map = null;
    c.vertexColors = false;
    c.transparent = true;
    c.opacity = 0.35;
    return c;
  }}
  function tint(ghost) {{
    viewer.scene_tree.find(ghost.path).object.traverse(function (o) {{
      if (o.material) o.material = tinted(o.material, ghost);
    }});
  }}
  Promise.all(assets.map(inflate)).then(function (table) {{
    var handle = viewer.handle_command.bind(viewer);
    viewer.handle_command = function (cmd) {{ handle(resolve(cmd, table)); }};
    for (var i = 0; i < commands.length; i++) {{
      viewer.handle_command_bytearray(bytes(commands[i]));
    }}
    ghosts.forEach(tint);
    var target = window.finemotion.camera.target;  // three.js is Y-up
    viewer.controls.target.set(target[0], target[2], -target[1]);
    viewer.controls.update();
    viewer.render();
    window.finemotion.ready = true;
  }}).catch(function (e) {{
    window.finemotion.error = String(e);
    document.getElementById("legend").textContent = "finemotion: the scene failed: " + e;
  }});
}})();
</script>
</body>
</html>
"""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html)
    return path


def inline(html: str | os.PathLike[str], *, height: int = 480) -> Any:
    """Show an [`animate`][finemotion.viz.animate] file inside a Jupyter notebook (an iframe of
    the same HTML).

    Returns an ``IPython.display.HTML`` object; the page is embedded whole (``srcdoc``),
    so the notebook needs no server and no file next to it.
    """
    from html import escape

    from IPython.display import HTML

    page = Path(html).read_text()
    return HTML(
        f'<div class="finemotion-animation"><iframe srcdoc="{escape(page, quote=True)}" '
        f'width="100%" height="{int(height)}" style="border: 0"></iframe></div>',
        # Which file the output shows, so that a tool can swap it for a poster.
        metadata={"finemotion": {"animation": os.fspath(html)}},
    )


# ---------------------------------------------------------------------- rendering


def find_chromium() -> str:
    """The path of a Chromium executable (Debian's ``chromium``).

    Raises:
        BrowserNotFoundError: none found; the message says how to install one.
    """
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    raise BrowserNotFoundError(
        "no Chromium found on PATH (looked for chromium, chromium-browser, google-chrome)",
        install="apt-get install chromium",
    )


_CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    # Offline: no background requests, updates, crash reports, sync or first-run pages,
    # and no host name resolved at all (the pages are local files; localhost stays local).
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-component-extensions-with-background-pages",
    "--disable-extensions",
    "--disable-default-apps",
    "--disable-sync",
    "--disable-breakpad",
    "--disable-crash-reporter",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--metrics-recording-only",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-quic",
    "--host-resolver-rules=MAP * ~NOTFOUND , EXCLUDE localhost , EXCLUDE 127.0.0.1",
]
"""Chromium's switches for rendering (Playwright adds its own, among them a list of
``--disable-features`` that a second such switch would replace, so none is given here)."""


def _browser_env(scratch: Path, executable: str) -> dict[str, str]:
    """The browser's whole environment, none of it taken from this process's: a ``PATH`` of
    the system's default folders and the browser's own (Debian's ``chromium`` is a shell
    script), and its home, XDG and temporary folders in ``scratch`` (Chromium writes
    crash-report settings there, GLib its dconf data), GSettings in memory."""
    env = {
        "PATH": os.pathsep.join([str(Path(executable).resolve().parent), os.defpath]),
        "LANG": "C.UTF-8",
        "GSETTINGS_BACKEND": "memory",
    }
    for name, folder in (
        ("HOME", "home"),
        ("XDG_CONFIG_HOME", "config"),
        ("XDG_CACHE_HOME", "cache"),
        ("XDG_DATA_HOME", "data"),
        ("XDG_STATE_HOME", "state"),
        ("XDG_RUNTIME_DIR", "run"),
        ("TMPDIR", "t"),
    ):
        path = scratch / folder
        path.mkdir(mode=0o700)
        env[name] = str(path)
    return env


@contextlib.contextmanager
def _offline_page(playwright: Any, executable: str, width: int, height: int) -> Iterator[Any]:
    """A page of headless Chromium that stays offline (`_CHROMIUM_ARGS`) and leaves no trace:
    its profile, home, caches and temporary files live in a temporary folder removed when
    the block ends."""
    # A short name: Chromium's singleton socket, in the browser's TMPDIR, must fit in 108 bytes.
    with tempfile.TemporaryDirectory(prefix="fm-chromium-") as scratch:
        context = playwright.chromium.launch_persistent_context(
            user_data_dir=str(Path(scratch) / "profile"),
            executable_path=executable,
            args=_CHROMIUM_ARGS,
            headless=True,
            env=_browser_env(Path(scratch), executable),
            viewport={"width": width, "height": height},
        )
        try:
            yield context.pages[0] if context.pages else context.new_page()
        finally:
            context.close()


def _event_loop_running() -> bool:
    try:
        asyncio.get_running_loop()
    except RuntimeError:
        return False
    return True


def _duration(html: str | os.PathLike[str]) -> float:
    """The simulated time an [`animate`][finemotion.viz.animate] file spans [s]."""
    text = Path(html).read_text()
    start = text.index("duration: ", text.index("window.finemotion = {")) + len("duration: ")
    return float(text[start : text.index(",", start)])


def render_frames(
    html: str | os.PathLike[str],
    times: Sequence[float],
    *,
    out_dir: str | os.PathLike[str],
    width: int = 960,
    height: int = 640,
    executable: str | None = None,
    requests: list[str] | None = None,
    timeout: float = 60.0,
) -> list[Path]:
    """PNG screenshots of an [`animate`][finemotion.viz.animate] file at the given times, in
    headless Chromium.

    The browser stays offline (no background networking, component updates, crash
    reports, sync or first-run behaviour, and no host name resolved) and leaves no trace: its
    profile, and the home and XDG folders it sees, are a temporary folder, removed with the
    browser, which is closed before this returns or raises. Called where an asyncio event loop
    runs (a Jupyter kernel's), which Playwright's synchronous API refuses, it drives the
    browser from a thread of its own.

    Args:
        html: the file written by [`animate`][finemotion.viz.animate].
        times: simulated times to show [s].
        out_dir: where the PNG files go (``frame_0000.png``, ...).
        width: the viewport's width [px].
        height: the viewport's height [px].
        executable: the browser; default [`find_chromium`][finemotion.viz.find_chromium].
        requests: if given, every URL the page requested is appended to it.
        timeout: the longest wait for the page to build its scene, and for each frame [s].

    Raises:
        BrowserNotFoundError: no Chromium.
        MissingDependencyError: Playwright is missing.
        ConfigError: ``timeout`` is not a positive number.
        RenderTimeoutError: the page did not finish loading within ``timeout``.
        RenderError: the browser failed otherwise (it crashed, the scene raised).
    """
    if not (isinstance(timeout, int | float) and math.isfinite(timeout) and timeout > 0):
        raise ConfigError(
            f"timeout must be a positive number of seconds, got {timeout!r}",
            name="timeout",
            value=timeout,
        )
    if _event_loop_running():
        with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
            return pool.submit(
                render_frames,
                html,
                times,
                out_dir=out_dir,
                width=width,
                height=height,
                executable=executable,
                requests=requests,
                timeout=timeout,
            ).result()
    try:
        from playwright.sync_api import Error as PlaywrightError
        from playwright.sync_api import TimeoutError as PlaywrightTimeoutError
        from playwright.sync_api import sync_playwright
    except ImportError as e:
        raise MissingDependencyError("playwright is needed to render", install=_INSTALL) from e
    browser_path = executable or find_chromium()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    url = Path(html).resolve().as_uri()
    written = []
    with sync_playwright() as p:
        try:
            with _offline_page(p, browser_path, width, height) as page:
                page.set_default_timeout(1000.0 * timeout)
                if requests is not None:
                    page.on("request", lambda request: requests.append(request.url))
                page.goto(url)
                page.wait_for_function(
                    "window.finemotion && (window.finemotion.ready || window.finemotion.error)"
                )
                failure = page.evaluate("window.finemotion.error")
                if failure:
                    raise RenderError(f"the scene of {url} failed: {failure}", page=url)
                for k, t in enumerate(times):
                    page.evaluate(f"window.finemotion.seek({float(t)!r})")
                    page.wait_for_timeout(50)
                    target = out / f"frame_{k:04d}.png"
                    page.screenshot(path=str(target))
                    written.append(target)
        except PlaywrightTimeoutError as e:
            raise RenderTimeoutError(page=url, timeout=float(timeout)) from e
        except PlaywrightError as e:
            raise RenderError(f"the browser failed on {url}: {e}", page=url) from e
    return written


def render_video(
    html: str | os.PathLike[str],
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    duration: float | None = None,
    width: int = 960,
    height: int = 640,
    executable: str | None = None,
) -> Path:
    """An MP4 of an [`animate`][finemotion.viz.animate] file: frames rendered by
    [`render_frames`][finemotion.viz.render_frames].

    Encoded with the ``ffmpeg`` that ``imageio-ffmpeg`` ships.
    """
    import tempfile

    try:
        import imageio_ffmpeg
    except ImportError as e:  # pragma: no cover - the viz extra is installed in CI
        raise MissingDependencyError("imageio-ffmpeg is needed for videos", install=_INSTALL) from e
    from matplotlib.image import imread

    if duration is None:
        duration = _duration(html)
    times = [float(t) for t in np.arange(0.0, duration + 1e-9, 1.0 / fps)]
    with tempfile.TemporaryDirectory() as scratch:
        frames = render_frames(
            html, times, out_dir=scratch, width=width, height=height, executable=executable
        )
        writer = imageio_ffmpeg.write_frames(
            str(path), (width, height), fps=fps, macro_block_size=1
        )
        writer.send(None)
        try:
            for frame in frames:
                pixels = imread(frame)[..., :3]
                writer.send((255 * pixels).astype(np.uint8).tobytes())
        finally:
            writer.close()
    return Path(path)


def poster(
    html: str | os.PathLike[str],
    *,
    time: float | None = None,
    link: str | bool = True,
    caption: str | None = None,
    width: int = 960,
    height: int = 640,
    executable: str | None = None,
    timeout: float = 60.0,
) -> Any:
    """A still of an [`animate`][finemotion.viz.animate] file for a notebook: one frame as a
    PNG, linked to the file.

    Where [`inline`][finemotion.viz.inline] embeds the whole scene (the meshes and every
    frame, megabytes), a poster is one frame rendered by
    [`render_frames`][finemotion.viz.render_frames], tens of kB, so a notebook stored with
    its outputs, or a web page made of it, stays small.

    Args:
        html: the file written by [`animate`][finemotion.viz.animate].
        time: the simulated time shown [s]; default the middle of the animation.
        link: where a click on the image goes: ``True`` for the file's name (the file next
            to the notebook), an address (relative to the page that shows the poster), or
            ``False`` for no link.
        caption: a line of text under the image; default none.
        width: the image's width [px].
        height: the image's height [px].
        executable: the browser; default [`find_chromium`][finemotion.viz.find_chromium].
        timeout: the longest wait for the page to build its scene [s].

    Returns:
        An ``IPython.display.HTML`` object: a ``<figure>`` holding the PNG inline (base64),
        inside a link if ``link`` is not ``False``, and the caption.

    Raises:
        BrowserNotFoundError: no Chromium.
        MissingDependencyError: Playwright or IPython is missing.
        RenderTimeoutError: the page did not finish loading within ``timeout``.
        RenderError: the browser failed otherwise.
    """
    import tempfile

    try:
        from IPython.display import HTML
    except ImportError as e:
        raise MissingDependencyError(
            "IPython is needed to display a poster", install="pip install 'finemotion[notebooks]'"
        ) from e
    shown = 0.5 * _duration(html) if time is None else float(time)
    with tempfile.TemporaryDirectory() as scratch:
        (frame,) = render_frames(
            html,
            [shown],
            out_dir=scratch,
            width=width,
            height=height,
            executable=executable,
            timeout=timeout,
        )
        png = base64.b64encode(frame.read_bytes()).decode("ascii")
    name = Path(html).name
    image = (
        f'<img src="data:image/png;base64,{png}" width="{int(width)}" height="{int(height)}" '
        f'alt="{_html.escape(name)} at t = {shown:.2f} s" style="max-width: 100%; height: auto">'
    )
    if link is not False:
        href = name if link is True else str(link)
        image = f'<a href="{_html.escape(href)}">{image}</a>'
    text = "" if caption is None else f"<figcaption>{_html.escape(caption)}</figcaption>"
    return HTML(f'<figure class="finemotion-poster">{image}{text}</figure>')
