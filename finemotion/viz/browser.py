"""Headless Chromium, offline: PNG frames, MP4 videos and notebook posters of animations.

[`render_frames`][finemotion.viz.render_frames] opens an [`animate`][finemotion.viz.animate]
file in Debian's ``chromium``, driven by Playwright, with no network and a temporary profile;
[`render_video`][finemotion.viz.render_video] encodes its frames as an MP4 and
[`poster`][finemotion.viz.poster] shows one of them in a notebook. The page is driven through
the ``window.finemotion`` object it defines (``ready``, ``error``, ``seek(t)``, ``duration``).
"""

from __future__ import annotations

import asyncio
import base64
import concurrent.futures
import contextlib
import html as _html
import math
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from finemotion.errors import (
    ConfigError,
    MissingDependencyError,
    RenderError,
    RenderTimeoutError,
)

__all__ = [
    "BrowserNotFoundError",
    "find_chromium",
    "poster",
    "render_frames",
    "render_video",
]

_INSTALL = "pip install 'finemotion[viz]'"


class BrowserNotFoundError(MissingDependencyError):
    """No Chromium to render with."""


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
