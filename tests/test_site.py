"""The documentation site, built from a copy of the checkout with the one documented command
(``mkdocs build --strict``), then read page by page in a real headless Chromium.

The browser test needs Debian's ``chromium`` and Playwright (``tests/install-browser``
installs the first, the ``dev`` extra the second). The site is served on 127.0.0.1 only, by a
server this module starts and stops.
"""

from __future__ import annotations

import functools
import http.server
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from helpers import REPO

from finemotion import viz

pytestmark = pytest.mark.slow

# LaTeX a reader must never see: a control word (\hat, \frac{...}), or math still in its
# delimiters ($...$, \( ... \), \[ ... \]).
RAW_LATEX = re.compile(r"\\[a-zA-Z]{2,}\b|\\[()\[\]]|\$[^$\s][^$]*\$")


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built by ``mkdocs build --strict`` in a copy of the checkout's docs."""
    root = tmp_path_factory.mktemp("site")
    source = root / "checkout"
    source.mkdir()
    shutil.copytree(REPO / "docs", source / "docs", symlinks=False)
    for name in ("mkdocs.yml", "docs_hooks.py"):
        shutil.copy(REPO / name, source / name)
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict"],
        cwd=source,
        capture_output=True,
        text=True,
        env={
            "NO_MKDOCS_2_WARNING": "1",
            "PATH": f"{Path(sys.executable).parent}:/usr/bin:/bin",
            "HOME": str(root),
        },
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-4000:]
    # The one command wrote only the site, mkdocs-jupyter's cache and the hook's bytecode
    # (the last two ignored by git) into the checkout.
    assert sorted(p.name for p in source.iterdir()) == [
        ".cache",
        "__pycache__",
        "docs",
        "docs_hooks.py",
        "mkdocs.yml",
        "site",
    ]
    return source / "site"


def test_a_fresh_checkout_builds_the_site_with_one_command(site):
    assert (site / "index.html").is_file()
    # The report page was written by the build hook's own quick run.
    report = (site / "report" / "report" / "index.html").read_text()
    assert "fine_motion" in report
    assert (site / "report" / "clearance.png").stat().st_size > 10_000
    # The API is split by topic and its cross-references resolved: no Sphinx role is left.
    api = sorted(p.parent.name for p in (site / "api").glob("*/index.html"))
    assert len(api) >= 10
    for page in (site / "api").rglob("index.html"):
        text = page.read_text()
        assert not re.search(r":(class|meth|func|attr|mod|data|exc):`", text), page
        assert "][finemotion." not in text, page
    controllers = (site / "api" / "controllers" / "index.html").read_text()
    assert 'href="../robot/#finemotion.Robot"' in controllers
    # Highlighted code, with a copy button (mkdocs-material's clipboard feature).
    assert '<div class="highlight">' in controllers
    index = (site / "index.html").read_text()
    assert "content.code.copy" in index
    # The wider grid, so that 100-column examples show whole, is the site's own stylesheet.
    assert 'href="stylesheets/extra.css"' in index
    assert "max-width: 80rem" in (site / "stylesheets" / "extra.css").read_text()


def test_the_theory_page_is_typeset_as_mathml(site):
    theory = (site / "theory" / "index.html").read_text()
    assert theory.count("<math ") >= 40
    assert 'display="block"' in theory
    assert "arithmatex" not in theory  # every marked formula was converted
    # Hats are the unstretched modifier circumflex, not a chevron floating above the letter.
    assert theory.count("&#x002C6;") >= 10
    assert "<mo>&#x0005E;</mo></mover>" not in theory


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):
        pass


@pytest.fixture(scope="module")
def served(site):
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


def _pages(site: Path) -> list[str]:
    pages = []
    for html in sorted(site.rglob("index.html")):
        relative = html.parent.relative_to(site).as_posix()
        pages.append("/" if relative == "." else f"/{relative}/")
    return pages


_READ_PAGE = """() => {
    // The text a reader sees: visible text nodes outside code, scripts and MathML.
    const body = document.querySelector('article') || document.body;
    const walker = document.createTreeWalker(body, NodeFilter.SHOW_TEXT);
    const parts = [];
    // Bounded: a page whose DOM kept growing under the walk could hold the test forever.
    let left = 200000;
    while (left-- > 0 && walker.nextNode()) {
        const parent = walker.currentNode.parentElement;
        if (!parent || parent.closest('pre, code, script, style, math')) continue;
        if (!parent.checkVisibility()) continue;
        parts.push(walker.currentNode.nodeValue);
    }
    const images = [...document.images].map(img => ({
        src: img.currentSrc || img.src,
        ok: img.complete && img.naturalWidth > 0,
        output: !!img.closest('.jp-OutputArea-output, .output_png, .jp-RenderedImage'),
    }));
    return {text: parts.join(' '), images: images,
            mathml: document.querySelectorAll('math').length};
}"""


def test_every_page_reads_cleanly_in_a_headless_browser(site, served):
    from playwright.sync_api import sync_playwright

    pages = _pages(site)
    assert len(pages) >= 30
    problems: list[str] = []
    notebook_pages = 0
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=viz.find_chromium(), args=viz.browser._CHROMIUM_ARGS, headless=True
        )
        try:
            page = browser.new_page()
            page.set_default_timeout(60_000)  # every wait on the page, not only navigation
            outside: list[str] = []
            errors: list[str] = []
            page.on(
                "request",
                lambda r: (
                    None if r.url.startswith((served, "data:", "blob:")) else outside.append(r.url)
                ),
            )
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            for path in pages:
                outside.clear()
                errors.clear()
                page.goto(served + path, wait_until="networkidle")
                seen = page.evaluate(_READ_PAGE)
                if outside:
                    problems.append(f"{path}: requests outside the site: {outside[:3]}")
                if errors:
                    problems.append(f"{path}: console errors: {errors[:3]}")
                raw = RAW_LATEX.findall(seen["text"])
                if raw:
                    problems.append(f"{path}: raw LaTeX in the text: {raw[:5]}")
                broken = [i["src"] for i in seen["images"] if not i["ok"]]
                if broken:
                    problems.append(f"{path}: images that did not load: {broken[:3]}")
                if path.startswith("/notebooks/"):
                    notebook_pages += 1
                    if not any(i["output"] and i["ok"] for i in seen["images"]):
                        problems.append(f"{path}: no output image")
        finally:
            browser.close()
    assert notebook_pages == len(list((REPO / "docs" / "notebooks").glob("*.ipynb")))
    assert problems == []
