"""Animations: an offline HTML file, opened by a real headless Chromium.

These tests need Debian's ``chromium``; ``.ci/run`` installs it. Without it they fail
with the message that says so, never skip.
"""

from __future__ import annotations

import base64
import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers import study
from matplotlib.image import imread

import finemotion as fm
from finemotion import viz

MIRROR = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])


def chromium_processes() -> set[int]:
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
            except OSError:
                continue
            if b"chrom" in command and b"--headless" in command:
                found.add(int(entry.name))
    return found


def listening_sockets() -> set[str]:
    sockets = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A":  # LISTEN
                sockets.add(f"{table}:{fields[1]}")
    return sockets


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
