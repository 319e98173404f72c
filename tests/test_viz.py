"""Animations: an offline HTML file, opened by a real headless Chromium.

These tests need Debian's ``chromium``; ``tests/install-browser`` (the README's test
command) installs it. Without it they fail with the message that says so, never skip.
"""

from __future__ import annotations

import asyncio
import base64
import gzip
import io
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import psutil
import pytest
import umsgpack
from helpers import PAPER_URDF, study
from matplotlib.image import imread

import finemotion as fm
from finemotion import viz
from finemotion._loading import example_urdf
from finemotion.viz.browser import _offline_page

MIRROR = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])


def _ours(pid: int) -> bool:
    """Whether a process is this test process's descendant, or an orphan (its parent gone,
    so a leftover): with the suite on several processes (pytest -n), another worker's
    browser is neither."""
    try:
        process = psutil.Process(pid)
        if process.ppid() == 1:
            return True
        return any(parent.pid == os.getpid() for parent in process.parents())
    except psutil.Error:
        return False


def chromium_processes() -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            if b"chrom" in command and b"--headless" in command and _ours(int(entry.name)):
                found.add(int(entry.name))
    return found


def browser_children() -> list[psutil.Process]:
    """Browser processes started by this test process (Playwright's driver's children)."""
    found = []
    for child in psutil.Process().children(recursive=True):
        try:
            if "chrom" in child.name():
                found.append(child)
        except psutil.NoSuchProcess:
            continue
    return found


def scene(html: Path) -> tuple[list[dict], list[tuple[object, bytes]]]:
    """The decoded scene commands of an animation and its assets (kind, inflated bytes)."""
    text = html.read_text()
    commands = json.loads(re.search(r"var commands = (\[.*?\]);", text, re.S).group(1))
    assets = json.loads(re.search(r"var assets = (\[.*?\]);", text, re.S).group(1))
    return (
        [umsgpack.unpackb(base64.b64decode(c)) for c in commands],
        [(kind, gzip.decompress(base64.b64decode(data))) for kind, data in assets],
    )


def short_runs(arm: fm.Robot, amplitudes=(0.2,), duration=0.2) -> dict[str, fm.SimulationResult]:
    """Computed-torque runs of ``arm`` around its reference posture (no surface)."""
    runs = {}
    for k, amplitude in enumerate(amplitudes):
        desired = fm.SinusoidalJointTrajectory(
            arm,
            arm.reference_configuration,
            amplitude * np.ones(arm.nv),
            [3.0],
            duration=duration,
        )
        controller = fm.ComputedTorqueController(arm, desired, poles=[-20.0, -25.0])
        runs[f"run{k}"] = fm.simulate(
            fm.FreePlant(arm),
            controller,
            duration=duration,
            dt=2e-3,
            q0=arm.reference_configuration,
            task=None,
        )
    return runs


def listening_sockets() -> set[str]:
    """The listening TCP sockets of this process, its descendants and orphans (see
    `_ours`), as ``address:port (pid)``."""
    return {
        f"{c.laddr.ip}:{c.laddr.port} ({c.pid})"
        for c in psutil.net_connections(kind="tcp")
        if c.status == psutil.CONN_LISTEN
        and c.pid is not None
        and (c.pid == os.getpid() or _ours(c.pid))
    }


@pytest.fixture(scope="module")
def runs():
    paper = study("paper_study", duration=1.0, dt=1e-3)
    return {
        "fine_motion": fm.studies.run_one(paper, "fine_motion_baumgarte"),
        "computed_torque": fm.studies.run_one(paper, "computed_torque"),
    }


@pytest.fixture(scope="module")
def html(runs, tmp_path_factory):
    return viz.animate(runs, path=tmp_path_factory.mktemp("anim") / "paper.html", surface=MIRROR)


def test_chromium_is_installed():
    path = viz.find_chromium()  # raises BrowserNotFoundError with the install command
    assert Path(path).exists()


def test_html_holds_the_scene_and_references_nothing_remote(html):
    text = html.read_text()
    assert "MeshCat.Viewer" in text
    match = re.search(r"var commands = (\[.*?\]);", text, re.S)
    assert match is not None
    commands = json.loads(match.group(1))
    # Two robots' visuals, the surfaces, the paths, the contact marker, the animation.
    assert len(commands) > 20
    decoded = [base64.b64decode(c) for c in commands]
    assert any(b"set_animation" in c for c in decoded)
    assert any(b"robots/computed_torque" in c for c in decoded)
    assert any(b"contacts/computed_torque" in c for c in decoded)  # computed torque touches
    assert not any(b"contacts/fine_motion" in c for c in decoded)
    # Every script is inline: no src=, no href= to anything.
    assert re.search(r"<script[^>]+src=", text) is None
    assert re.search(r"<link[^>]+href=", text) is None


def test_the_same_runs_make_the_same_file(runs, html, tmp_path):
    """meshcat's time-based UUIDs are renumbered, so a file shipped with docs is stable."""
    again = viz.animate(runs, path=tmp_path / "paper.html", surface=MIRROR)
    assert again.read_bytes() == html.read_bytes()


def test_a_real_browser_shows_the_robot_moving_and_loads_nothing_remote(html, tmp_path):
    before_processes = chromium_processes()
    before_sockets = listening_sockets()
    requests: list[str] = []
    frames = viz.render_frames(
        html, [0.0, 0.9], out_dir=tmp_path, width=800, height=600, requests=requests
    )
    assert [f.name for f in frames] == ["frame_0000.png", "frame_0001.png"]
    assert requests, "the browser recorded no request at all"
    remote = [u for u in requests if u.startswith(("http:", "https:", "ws:", "wss:"))]
    assert remote == []
    first, second = (imread(f)[..., :3] for f in frames)
    assert first.shape == (600, 800, 3)
    # The links are orange and blue: count strongly orange pixels (link 1).
    orange = (
        (first[..., 0] > 0.6)
        & (first[..., 1] > 0.25)
        & (first[..., 1] < 0.75)
        & (first[..., 2] < 0.35)
    )
    assert orange.sum() > 200
    background = np.median(first.reshape(-1, 3), axis=0)
    assert (np.abs(first - background).sum(axis=2) > 0.3).sum() > 2000
    changed = (np.abs(first - second).sum(axis=2) > 0.1).sum()
    assert changed > 200  # the arm moved between t = 0 and t = 0.9 s
    # Nothing left running, no new listening port.
    assert chromium_processes() - before_processes == set()
    assert listening_sockets() - before_sockets == set()


@pytest.mark.slow
def test_render_video(html, tmp_path):
    video = viz.render_video(html, tmp_path / "run.mp4", fps=5, duration=1.0, width=320, height=240)
    data = video.read_bytes()
    assert len(data) > 1000
    assert b"ftyp" in data[:64]
    probe = subprocess.run(
        [__import__("imageio_ffmpeg").get_ffmpeg_exe(), "-i", str(video)],
        capture_output=True,
        text=True,
    )
    assert "320x240" in probe.stderr


def test_animation_errors(runs, tmp_path, monkeypatch):
    with pytest.raises(fm.ConfigError, match="at least one result"):
        viz.animate({}, path=tmp_path / "x.html")
    with pytest.raises(fm.ConfigError, match="nq = 6"):
        viz.animate(
            runs["fine_motion"], path=tmp_path / "x.html", robot=fm.Robot.from_example("ur5")
        )
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(viz.BrowserNotFoundError, match="apt-get install chromium"):
        viz.find_chromium()


def test_other_surfaces_are_drawn(runs, tmp_path):
    for surface in (
        fm.SphereSurface([1.4, 0.0, 0.0], 0.2),
        fm.CylinderSurface([1.4, 0.0, 0.0], [0, 0, 1], 0.2),
        fm.IntersectionSurface(MIRROR, fm.PlaneSurface([0, 0, -1.0], [0, 0, 1])),
    ):
        path = viz.animate(runs["fine_motion"], path=tmp_path / "s.html", surface=surface)
        assert path.stat().st_size > 500_000


def test_inline_embeds_the_same_page(html):
    shown = viz.inline(html, height=300)
    assert '<iframe srcdoc="' in shown.data
    assert 'height="300"' in shown.data
    assert "MeshCat.Viewer" in shown.data
    assert shown.metadata == {"finemotion": {"animation": str(html)}}


def poster_png(shown) -> np.ndarray:
    """The pixels of a poster's inline PNG."""
    match = re.search(r'<img src="data:image/png;base64,([^"]+)"', shown.data)
    assert match is not None
    return imread(io.BytesIO(base64.b64decode(match.group(1))), format="png")[..., :3]


def test_a_poster_is_one_frame_linked_to_the_animation(html):
    shown = viz.poster(html, width=320, height=240)
    assert shown.data.startswith('<figure class="finemotion-poster"><a href="paper.html"><img ')
    assert 'alt="paper.html at t = 0.50 s"' in shown.data  # the middle of the 1 s runs
    assert "<figcaption>" not in shown.data
    assert "<iframe" not in shown.data
    assert len(shown.data) < 100_000  # the page itself is megabytes
    pixels = poster_png(shown)
    assert pixels.shape == (240, 320, 3)
    background = np.median(pixels.reshape(-1, 3), axis=0)
    assert (np.abs(pixels - background).sum(axis=2) > 0.3).sum() > 500  # the scene is drawn


def test_a_poster_renders_inside_a_running_event_loop(html):
    """As in a Jupyter kernel, where Playwright's synchronous API refuses to run."""

    async def in_a_kernel():
        return viz.poster(html, time=0.0, link=False, caption="a < b", width=320, height=240)

    shown = asyncio.run(in_a_kernel())
    assert "<a href" not in shown.data
    assert 'alt="paper.html at t = 0.00 s"' in shown.data
    assert shown.data.endswith("<figcaption>a &lt; b</figcaption></figure>")
    assert poster_png(shown).shape == (240, 320, 3)


def test_a_poster_without_a_browser_or_playwright_says_what_to_install(html, tmp_path, monkeypatch):
    with monkeypatch.context() as patched:
        patched.setitem(sys.modules, "playwright.sync_api", None)
        with pytest.raises(fm.MissingDependencyError, match=r"pip install 'finemotion\[viz\]'"):
            viz.poster(html)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(viz.BrowserNotFoundError, match="apt-get install chromium"):
        viz.poster(html, link="elsewhere.html")


# ---------------------------------------------------------------- any arm


UR_SHARE = Path(example_urdf("ur5").package_dirs[0])
UR5_URDF = example_urdf("ur5").urdf


def ur5_copy(folder: Path, missing: dict[str, str]) -> fm.Robot:
    """A copy of the UR5's URDF in ``folder`` with some mesh paths replaced."""
    text = UR5_URDF.read_text()
    for old, new in missing.items():
        assert old in text
        text = text.replace(old, new)
    path = folder / "my_ur5.urdf"
    path.write_text(text)
    return fm.Robot.from_urdf(path, "tool0", package_dirs=[UR_SHARE])


def test_a_missing_visual_mesh_falls_back_to_the_collision_geometry(tmp_path):
    arm = ur5_copy(
        tmp_path,
        {"meshes/ur5/visual/wrist2.dae": "meshes/ur5/visual/no_such_wrist2.dae"},
    )
    runs = short_runs(arm)
    with pytest.warns(fm.MissingMeshWarning) as caught:
        html = viz.animate(runs, path=tmp_path / "out" / "ur5.html")  # no robot given
    warned = [w.message for w in caught if isinstance(w.message, fm.MissingMeshWarning)]
    assert len(warned) == 1
    (warning,) = warned
    assert warning.missing == (
        "package://example-robot-data/robots/ur_description/meshes/ur5/visual/no_such_wrist2.dae",
    )
    assert warning.fallback == "its collision geometry"
    assert "no_such_wrist2.dae" in str(warning)
    assert "its collision geometry" in str(warning)
    commands, assets = scene(html)
    # The 7 collision STL files (uint8 arrays, msgpack extension 0x12), no COLLADA file.
    assert [kind for kind, _ in assets].count(0x12) == 7
    assert not any(b"COLLADA" in data for _, data in assets)
    shown = {
        c["path"].rsplit("/visuals/", 1)[-1]
        for c in commands
        if c["type"] == "set_object" and "/robots/run0/visuals/" in c["path"]
    }
    # The URDF's 8 collision elements: the 7 meshes and the 1 cm box of ee_link.
    assert len(shown) == 8
    assert "ee_link_0" in shown
    assert sorted(os.listdir(tmp_path / "out")) == ["ur5.html"]


def test_missing_meshes_without_collision_geometry_fall_back_to_primitives(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        PAPER_URDF.read_text().replace(
            '<geometry><box size="1.0 0.05 0.05"/></geometry>',
            '<geometry><mesh filename="package://nowhere/x.stl"/></geometry>',
        )
    )
    arm = fm.Robot.from_urdf(urdf, "tool", tool_offset=(0.05, 0.0, 0.0))
    with pytest.warns(fm.MissingMeshWarning, match="primitives between the joint frames") as w:
        html = viz.animate(short_runs(arm), path=tmp_path / "arm.html")
    assert w[0].message.missing == ("package://nowhere/x.stl",)
    assert "package://nowhere/x.stl" in str(w[0].message)
    assert "package_dirs=[DIR, ...]" in str(w[0].message)  # says how to resolve it
    commands, _ = scene(html)
    objects = {
        c["path"].rsplit("/", 1)[-1]: c["object"]
        for c in commands
        if c["type"] == "set_object" and "/robots/run0/visuals/" in c["path"]
    }
    # Link 1 (joint1 to joint2, 1 m), link 2 (joint2 to the tool point, 0.8 + 0.05 m),
    # a sphere at each joint, a smaller one at the tool.
    assert sorted(objects) == ["joint_1", "joint_2", "link_1_0", "link_2_0", "tool"]
    height = {k: objects[k]["geometries"][0]["height"] for k in ("link_1_0", "link_2_0")}
    assert height == {"link_1_0": pytest.approx(1.0), "link_2_0": pytest.approx(0.85)}
    radius = objects["link_1_0"]["geometries"][0]["radiusTop"]
    assert radius == pytest.approx(0.025 * 1.85)
    assert objects["tool"]["geometries"][0]["radius"] == pytest.approx(0.8 * radius)


def test_a_saved_result_animates_its_own_arm_after_the_urdf_is_gone(tmp_path):
    folder = tmp_path / "arm"
    folder.mkdir()
    shutil.copy(PAPER_URDF, folder / "planar.urdf")
    arm = fm.Robot.from_urdf(folder / "planar.urdf", "tool").with_payload(0.5, com=[0.01, 0.0, 0.0])
    (run,) = short_runs(arm).values()
    source = run.robot_source
    assert source.name == "planar_2dof"
    assert source.urdf == PAPER_URDF.read_text()
    assert source.tool_frame == "tool"
    assert source.payloads[0]["mass"] == pytest.approx(0.5)
    assert source.payloads[0]["com"] == pytest.approx([0.01, 0.0, 0.0])
    assert fm.SimulationResult(**run.as_dict()).robot_source == source
    saved = run.save(tmp_path / "run.npz")
    shutil.rmtree(folder)  # the file carries the URDF itself
    loaded = fm.SimulationResult.load(saved)
    assert loaded.robot_source == source
    html = viz.animate(loaded, path=tmp_path / "alone.html")
    commands, _ = scene(html)
    boxes = [
        c["object"]["geometries"][0]
        for c in commands
        if c["type"] == "set_object" and "/robots/run/visuals/" in c["path"]
    ]
    kinds = sorted(g["type"] for g in boxes)
    assert kinds == ["BoxGeometry", "BoxGeometry", "CylinderGeometry", "SphereGeometry"]
    assert sorted(g["width"] for g in boxes if g["type"] == "BoxGeometry") == [0.8, 1.0]


def test_results_saved_without_their_robot(tmp_path, runs):
    def strip(result, name):
        path = result.save(tmp_path / f"{name}.npz")
        with np.load(path) as archive:
            arrays = {k: archive[k] for k in archive.files}
        meta = json.loads(str(arrays.pop("_meta")))
        del meta["robot_source"]
        np.savez_compressed(path, _meta=np.array(json.dumps(meta)), **arrays)
        return fm.SimulationResult.load(path)

    old = strip(runs["fine_motion"], "old")
    assert old.robot_source is None
    # The paper arm (and example robots) are still found by name.
    html = viz.animate(old, path=tmp_path / "old.html")
    assert "MeshCat.Viewer" in html.read_text()
    other = strip(short_runs(fm.Robot.from_urdf(PAPER_URDF, "tool"))["run0"], "other")
    other.config["robot"] = "my_arm"
    with pytest.raises(fm.ConfigError, match="robot 'my_arm' is neither") as e:
        viz.animate({"mine": other}, path=tmp_path / "x.html")
    assert "pass robot=" in str(e.value)
    assert e.value.value == "my_arm"
    assert not (tmp_path / "x.html").exists()


def test_ghosted_runs_share_one_copy_of_each_mesh(tmp_path):
    arm = fm.Robot.from_example("ur5")
    runs = short_runs(arm, amplitudes=(0.3, 0.6, 0.9), duration=0.4)
    html = viz.animate(runs, path=tmp_path / "ur5.html")
    commands, assets = scene(html)
    meshes = sorted((UR5_URDF.parents[1] / "meshes" / "ur5" / "visual").glob("*.dae"))
    raw = sum(m.stat().st_size for m in meshes)
    colladas = [data for kind, data in assets if kind == "text" and b"COLLADA" in data]
    assert sorted(colladas) == sorted(m.read_bytes() for m in meshes)  # each once, intact
    references = [c for c in commands if c["type"] == "set_object" and "/robots/" in c["path"]]
    assert len(references) == 3 * len(meshes)  # every run draws every mesh, by reference
    size = html.stat().st_size
    assert size < 10_000_000
    assert size < raw  # less than one uncompressed copy of the meshes
    # In a real browser: the ghosts are drawn in their colours (red and orange), translucent.
    before = set(browser_children())
    (frame,) = viz.render_frames(html, [0.3], out_dir=tmp_path / "frames", width=640, height=480)
    pixels = imread(frame)[..., :3]
    red = (pixels[..., 0] > 0.7) & (pixels[..., 1] < 0.55) & (pixels[..., 2] < 0.55)
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    orange = (r > 0.8) & (np.abs(g - 0.65) < 0.15) & (b < 0.5)
    assert red.sum() > 100
    assert orange.sum() > 100
    assert set(browser_children()) - before == set()


def test_render_frames_raises_its_own_timeout_error(tmp_path):
    page = tmp_path / "never.html"
    page.write_text("<!DOCTYPE html><html><body>never ready</body></html>")
    before = set(browser_children())
    before_processes = chromium_processes()
    with pytest.raises(fm.RenderTimeoutError, match=r"within timeout = 0\.5 s") as e:
        viz.render_frames(page, [0.0], out_dir=tmp_path / "frames", timeout=0.5)
    assert e.value.timeout == 0.5
    assert e.value.page == page.resolve().as_uri()
    assert page.resolve().as_uri() in str(e.value)
    assert isinstance(e.value, TimeoutError)
    assert list((tmp_path / "frames").iterdir()) == []
    assert set(browser_children()) - before == set()
    assert chromium_processes() - before_processes == set()
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(fm.ConfigError, match="timeout must be a positive number"):
            viz.render_frames(page, [0.0], out_dir=tmp_path / "frames", timeout=bad)


# ---------------------------------------------------------------------- the camera

FIELD_OF_VIEW = 75.0
"""meshcat's camera: vertical field of view [deg] (its three.js PerspectiveCamera)."""


def camera_of(html: Path) -> tuple[np.ndarray, np.ndarray]:
    """The default camera's target and position [m] (world frame), as the page states them;
    the scene's own camera command must put it there."""
    text = html.read_text()
    assert f"PerspectiveCamera({FIELD_OF_VIEW:g}," in text  # the field of view assumed here
    stated = json.loads(re.search(r"camera: (\{.*?\}),\n", text).group(1))
    commands, _ = scene(html)
    cameras = [c for c in commands if c.get("path", "").startswith("/Cameras")]
    # Only the position: a moved /Cameras/default would orbit one point and look at another.
    assert [(c["type"], c["path"], c.get("property")) for c in cameras] == [
        ("set_property", "/Cameras/default/rotated/<object>", "position")
    ]
    x, y, z = cameras[0]["value"]  # three.js is Y-up
    np.testing.assert_allclose([x, -z, y], stated["position"], rtol=0, atol=1e-12)
    return np.array(stated["target"]), np.array(stated["position"])


def assert_the_camera_shows_the_tool(html: Path, surface: fm.Surface, path: np.ndarray) -> None:
    """From free space, every tool position in the field of view, no object in between."""
    target, eye = camera_of(html)
    assert np.all(surface.value(eye) > 0.0)
    assert np.all(path.min(axis=0) - 1e-9 <= target)
    assert np.all(target <= path.max(axis=0) + 1e-9)
    look = (target - eye) / np.linalg.norm(target - eye)
    for tool in path[:: max(1, len(path) // 50)]:
        to_tool = tool - eye
        angle = np.degrees(np.arccos(to_tool @ look / np.linalg.norm(to_tool)))
        assert angle < FIELD_OF_VIEW / 2  # the vertical half-angle; the horizontal is wider
        sight = eye + np.linspace(0.0, 0.98, 60)[:, None] * to_tool
        assert min(surface.value(p).min() for p in sight) > 0.0


def test_the_camera_looks_at_the_tool_from_the_free_side_of_the_mirror(runs, html):
    first = runs["fine_motion"]
    assert np.all(MIRROR.value(first.x[0]) > 0.0)
    assert_the_camera_shows_the_tool(html, MIRROR, first.x)
    target, eye = camera_of(html)
    assert eye[0] < 1.2 - 0.3  # well in front of the mirror (normal -x), not behind it
    # The arm (in the X-Z plane) is seen across its plane, not edge-on.
    assert abs(eye[1] - target[1]) > 0.5 * np.linalg.norm(eye - target)


def browser_camera(html: Path) -> tuple[np.ndarray, np.ndarray]:
    """Where the page's camera stands and the way it looks once the scene is built [m]."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, _offline_page(p, viz.find_chromium(), 640, 480) as page:
        page.goto(html.resolve().as_uri())
        page.wait_for_function("window.finemotion && window.finemotion.ready")
        seen = page.evaluate(
            """() => {
              const c = viewer.camera;
              c.updateMatrixWorld();
              const eye = c.position.clone(), look = c.position.clone();
              c.getWorldPosition(eye);
              c.getWorldDirection(look);
              return {eye: eye.toArray(), look: look.toArray()};
            }"""
        )
    # three.js is Y-up: its (x, y, z) is the scene's (x, -z, y).
    return tuple(np.array([v[0], -v[2], v[1]]) for v in (seen["eye"], seen["look"]))


def test_the_browser_camera_is_the_stated_one_and_the_frame_shows_the_tool(runs, html, tmp_path):
    target, eye = camera_of(html)
    seen_eye, seen_look = browser_camera(html)
    np.testing.assert_allclose(seen_eye, eye, rtol=0, atol=1e-9)
    look = (target - eye) / np.linalg.norm(target - eye)
    np.testing.assert_allclose(seen_look, look, rtol=0, atol=1e-9)
    # Project the tool at t = 0.5 s into a frame: the blue link that holds it is drawn there.
    width, height = 640, 480
    (frame,) = viz.render_frames(html, [0.5], out_dir=tmp_path, width=width, height=height)
    pixels = imread(frame)[..., :3]
    r = runs["fine_motion"]
    tool = r.x[np.searchsorted(r.t, 0.5)]
    right = np.cross(look, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, look)
    depth = (tool - eye) @ look
    half = np.tan(np.radians(FIELD_OF_VIEW / 2))
    u = width / 2 * (1 + (tool - eye) @ right / depth / (half * width / height))
    v = height / 2 * (1 - (tool - eye) @ up / depth / half)
    assert 0 < u < width
    assert 0 < v < height
    near = pixels[int(v) - 12 : int(v) + 13, int(u) - 12 : int(u) + 13]
    blue = (near[..., 2] > 0.8) & (near[..., 0] < 0.35) & (near[..., 1] < 0.6)
    assert blue.sum() > 10, "the tool's link is not where the camera should show it"


def test_the_camera_shows_a_ur5_tool_over_a_sphere_a_table_and_inside_a_pipe(tmp_path):
    ur5 = fm.Robot.from_example("ur5")
    moving = short_runs(ur5)
    path = moving["run0"].x
    centre = path.mean(axis=0) - np.array([0.0, 0.0, 0.3])
    dome = fm.SphereSurface(centre, float(np.linalg.norm(path - centre, axis=1).min()) - 0.02)
    table = fm.PlaneSurface(path.min(axis=0) - np.array([0.0, 0.0, 0.02]), [0.0, 0.0, 1.0])
    # Inside a pipe along the path's main direction: free space is the pipe's inside.
    middle = path.mean(axis=0)
    axis = np.linalg.svd(path - middle)[2][0]
    radius = 0.03 + float(np.linalg.norm(np.cross(path - middle, axis), axis=1).max())

    def off_axis(x):
        d = x - middle
        return d - axis * (axis @ d)

    def hessian(x):
        w = off_axis(x)
        u = w / np.linalg.norm(w)
        return -(np.eye(3) - np.outer(axis, axis) - np.outer(u, u)) / np.linalg.norm(w)

    pipe = fm.ImplicitSurface(
        lambda x: radius - np.linalg.norm(off_axis(x)),
        gradient=lambda x: -off_axis(x) / np.linalg.norm(off_axis(x)),
        hessian=hessian,
        name="pipe",
    )
    for name, surface in (("dome", dome), ("table", table), ("pipe", pipe)):
        assert min(surface.value(x).min() for x in path) > 0.0, name
        html = viz.animate(moving, path=tmp_path / f"{name}.html", surface=surface)
        assert_the_camera_shows_the_tool(html, surface, path)


def test_the_default_camera_is_deterministic(runs, html, tmp_path):
    again = viz.animate(runs, path=tmp_path / "again.html", surface=MIRROR)
    np.testing.assert_array_equal(camera_of(again)[1], camera_of(html)[1])
