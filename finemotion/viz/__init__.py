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

Three modules, each depending only on those before it: a private one for what Meshcat
draws (the arms' geometry, the surfaces, the camera); ``animation``, the recorded scene
written as HTML ([`animate`][finemotion.viz.animate], [`inline`][finemotion.viz.inline]);
and ``browser``, headless Chromium ([`render_frames`][finemotion.viz.render_frames],
[`render_video`][finemotion.viz.render_video], [`poster`][finemotion.viz.poster]), which knows
a page only by the ``window.finemotion`` object it defines.
"""

from finemotion.viz.animation import animate, inline
from finemotion.viz.browser import (
    BrowserNotFoundError,
    find_chromium,
    poster,
    render_frames,
    render_video,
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
