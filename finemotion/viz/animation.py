"""Animations of runs as one self-contained HTML file, and their display in a notebook.

No server and no socket: the scene is built in-process by giving ``meshcat.Visualizer`` a
window of ours that records the commands, and the HTML carries meshcat's bundled three.js
viewer and the commands themselves, so opening it loads nothing from any network. A
command that would carry a mesh (or any payload over a few kB) carries a reference into a
table of gzip-compressed assets instead, which the page inflates before it replays the
commands.
"""

from __future__ import annotations

import base64
import gzip
import hashlib
import html as _html
import json
import os
import re
import uuid
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray
from finemotion.errors import ConfigError
from finemotion.results import SimulationResult
from finemotion.robot import Robot
from finemotion.surfaces import Surface
from finemotion.viz._scene import (
    arm_geometry,
    default_camera,
    import_meshcat,
    run_sources,
    surface_objects,
)

__all__ = ["animate", "inline"]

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
    meshcat = import_meshcat()
    mg, tf = meshcat.geometry, meshcat.transformations
    from pinocchio.visualize import MeshcatVisualizer

    runs = {"run": results} if isinstance(results, SimulationResult) else dict(results)
    if not runs:
        raise ConfigError("give at least one result to animate", name="results")
    first = next(iter(runs.values()))
    built: dict[str, tuple[pin.Model, pin.GeometryModel]] = {}
    arms = []
    for (label, r), source in zip(runs.items(), run_sources(runs, robot), strict=True):
        key = json.dumps(source.as_dict(), sort_keys=True)
        if key not in built:
            built[key] = arm_geometry(source)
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
        for name, geom, T, colour, opacity in surface_objects(surface, delta, around, extent):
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
    target, eye = default_camera(surface, first.x, joints)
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


def _safe(label: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in label)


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
    meshcat = import_meshcat()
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
