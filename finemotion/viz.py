"""Meshcat animations of runs, written offline to one self-contained HTML file (extra ``viz``).

No server and no socket: the scene is built in-process by giving ``meshcat.Visualizer`` a
window of ours that records the commands, and the HTML carries meshcat's bundled three.js
viewer and the commands themselves, so opening it loads nothing from any network.
:func:`render_frames` and :func:`render_video` turn such a file into PNG frames and an
MP4 through headless Chromium (Debian's ``chromium``, driven by Playwright).
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import warnings
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, FinemotionError, MissingDependencyError
from finemotion.results import SimulationResult
from finemotion.robot import Robot, paper_arm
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
    "render_frames",
    "render_video",
]

_INSTALL = "pip install 'finemotion[viz]'"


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


class _RecordingWindow:
    """A meshcat window that records the scene commands instead of sending them anywhere."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def _robot_for(result: SimulationResult, robot: Robot | None) -> Robot:
    if robot is not None:
        return robot
    name = str(result.config.get("robot", ""))
    if name == "planar_2dof":
        return paper_arm()
    try:
        return Robot.from_example(name)
    except FinemotionError as e:
        raise ConfigError(
            f"cannot tell which robot result for '{name}' is: pass robot=...",
            name="robot",
            value=name,
        ) from e


def _geometry(robot: Robot) -> tuple[pin.Model, pin.GeometryModel]:
    """The visual geometry of the robot, with the same joints as its model."""
    urdf = str(robot.urdf_path)
    full = pin.buildModelFromUrdf(urdf)
    geometry = pin.buildGeomFromUrdf(
        full, urdf, pin.GeometryType.VISUAL, package_dirs=list(robot.package_dirs)
    )
    locked = robot.locked_joints
    if not locked:
        return full, geometry
    q_ref = pin.neutral(full)
    ids = []
    for name, value in locked.items():
        jid = full.getJointId(name)
        q_ref[full.joints[jid].idx_q] = value
        ids.append(jid)
    model, (reduced,) = pin.buildReducedModel(full, [geometry], ids, q_ref)
    return model, reduced


def _surface_objects(
    surface: Surface, delta: float, around: FloatArray, extent: float
) -> list[tuple[str, Any, FloatArray, int, float]]:
    """(name, geometry, transform, colour, opacity) for the object and the growth surface."""
    mg = _meshcat().geometry
    tf = _meshcat().transformations
    out = []
    if isinstance(surface, IntersectionSurface):
        for k, member in enumerate(surface.surfaces):
            out += [
                (f"{n}_{k}", *rest) for n, *rest in _surface_objects(member, delta, around, extent)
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

    Args:
        results: one result, or ``{label: result}``.
        path: the HTML file to write.
        robot: the arm to draw; default found from the result (the paper arm or an
            example-robot-data name).
        surface: the object's surface; default none drawn (results keep no surface).
        fps: animation frames per second of simulated time.
        title: the page title.

    Returns:
        The path written. In the page, ``window.finemotion.seek(t)`` shows time ``t`` and
        ``window.finemotion.duration`` is the run's length.
    """
    meshcat = _meshcat()
    mg, tf = meshcat.geometry, meshcat.transformations
    from pinocchio.visualize import MeshcatVisualizer

    runs = {"run": results} if isinstance(results, SimulationResult) else dict(results)
    if not runs:
        raise ConfigError("give at least one result to animate", name="results")
    first = next(iter(runs.values()))
    arm = _robot_for(first, robot)
    model, geometry = _geometry(arm)
    if model.nq != first.q.shape[1]:
        raise ConfigError(
            f"the robot has nq = {model.nq} but the result has {first.q.shape[1]} joints",
            name="robot",
        )
    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
    vis["/Background"].set_property("bottom_color", [0.85, 0.88, 0.92])
    colours = [0x1F77B4, 0xD62728, 0xFF7F0E, 0x9467BD, 0x2CA02C]
    visualizers = []
    for k, (label, _) in enumerate(runs.items()):
        viz = MeshcatVisualizer(model, geometry, geometry)
        viz.initViewer(viewer=vis)
        rgba = None if k == 0 else [*(np.array(_rgb(colours[k % 5])) / 255.0), 0.35]
        viz.loadViewerModel(rootNodeName=f"robots/{_safe(label)}", visual_color=rgba)
        visualizers.append(viz)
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
        contact = r.first_contact_time()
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
    for viz in visualizers:
        viz.viewer = vis
        viz.display(next(iter(runs.values())).q[0] if viz is visualizers[0] else None)
    vis.set_animation(animation, play=True, repetitions=1)
    # Camera: across the workspace, looking at the tool path (meshcat's camera is Y-up).
    distance = 1.3 * max(extent, float(np.linalg.norm(around)) + 0.6)
    vis["/Cameras/default"].set_transform(tf.translation_matrix(around * [1.0, 1.0, 0.5]))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [0.35 * distance, 0.25 * distance, distance]
    )
    return _write_html(
        Path(path), window.commands, duration=duration, title=title, labels=list(runs)
    )


def _safe(label: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in label)


def _rgb(colour: int) -> tuple[int, int, int]:
    return (colour >> 16) & 255, (colour >> 8) & 255, colour & 255


def _write_html(
    path: Path, commands: Sequence[bytes], *, duration: float, title: str, labels: list[str]
) -> Path:
    meshcat = _meshcat()
    viewer_js = (resources.files(meshcat) / "viewer" / "dist" / "main.min.js").read_text()
    encoded = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    html = f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 8px; top: 8px; font: 13px sans-serif;
  background: #fffc; padding: 4px 8px; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="legend">{" · ".join(labels)}</div>
<script>{viewer_js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = {encoded};
for (var i = 0; i < commands.length; i++) {{
  var raw = atob(commands[i]);
  var bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) bytes[j] = raw.charCodeAt(j);
  viewer.handle_command_bytearray(bytes);
}}
window.finemotion = {{
  duration: {duration!r},
  commands: commands.length,
  seek: function (t) {{
    viewer.animator.pause();
    viewer.animator.actions.forEach(function (a) {{ a.paused = true; }});
    viewer.animator.seek(t);
    viewer.render();
    return t;
  }},
  ready: true
}};
</script>
</body>
</html>
"""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html)
    return path


def inline(html: str | os.PathLike[str], *, height: int = 480) -> Any:
    """Show an :func:`animate` file inside a Jupyter notebook (an iframe of the same HTML).

    Returns an ``IPython.display.HTML`` object; the page is embedded whole (``srcdoc``),
    so the notebook needs no server and no file next to it.
    """
    from html import escape

    from IPython.display import HTML

    page = Path(html).read_text()
    return HTML(
        f'<div class="finemotion-animation"><iframe srcdoc="{escape(page, quote=True)}" '
        f'width="100%" height="{int(height)}" style="border: 0"></iframe></div>'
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
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def render_frames(
    html: str | os.PathLike[str],
    times: Sequence[float],
    *,
    out_dir: str | os.PathLike[str],
    width: int = 960,
    height: int = 640,
    executable: str | None = None,
    requests: list[str] | None = None,
) -> list[Path]:
    """PNG screenshots of an :func:`animate` file at the given times, in headless Chromium.

    Args:
        html: the file written by :func:`animate`.
        times: simulated times to show [s].
        out_dir: where the PNG files go (``frame_0000.png``, ...).
        width: the viewport's width [px].
        height: the viewport's height [px].
        executable: the browser; default :func:`find_chromium`.
        requests: if given, every URL the page requested is appended to it.

    Raises:
        BrowserNotFoundError: no Chromium.
        FinemotionError: Playwright is missing, or the page did not load.
    """
    try:
        from playwright.sync_api import sync_playwright
    except ImportError as e:
        raise MissingDependencyError("playwright is needed to render", install=_INSTALL) from e
    browser_path = executable or find_chromium()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    url = Path(html).resolve().as_uri()
    written = []
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=browser_path, args=_CHROMIUM_ARGS, headless=True
        )
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            if requests is not None:
                page.on("request", lambda request: requests.append(request.url))
            page.goto(url)
            page.wait_for_function("window.finemotion && window.finemotion.ready", timeout=60_000)
            for k, t in enumerate(times):
                page.evaluate(f"window.finemotion.seek({float(t)!r})")
                page.wait_for_timeout(50)
                target = out / f"frame_{k:04d}.png"
                page.screenshot(path=str(target))
                written.append(target)
        finally:
            browser.close()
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
    """An MP4 of an :func:`animate` file: frames rendered by :func:`render_frames`.

    Encoded with the ``ffmpeg`` that ``imageio-ffmpeg`` ships.
    """
    import tempfile

    try:
        import imageio_ffmpeg
    except ImportError as e:  # pragma: no cover - the viz extra is installed in CI
        raise MissingDependencyError("imageio-ffmpeg is needed for videos", install=_INSTALL) from e
    from matplotlib.image import imread

    if duration is None:
        text = Path(html).read_text()
        start = text.index("duration: ") + len("duration: ")
        duration = float(text[start : text.index(",", start)])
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
