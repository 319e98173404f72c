"""Build hooks of the documentation site (``mkdocs.yml`` names this file under ``hooks``).

Two jobs, so that ``mkdocs build --strict`` in a fresh clone needs nothing run by hand:

- **The report of a run.** The page ``report/report.md`` and its figures are not stored: the
  build runs ``finemotion reproduce --quick`` into a temporary folder and serves what it
  wrote under ``report/``, so the page is always the report of the code being documented.
- **Math, typeset offline.** ``pymdownx.arithmatex`` (generic mode) marks ``$...$`` and
  ``$$...$$``; this hook turns every marked formula into MathML with ``latex2mathml``, which
  the browser renders natively: no script, no font and no request leave the site. A formula
  that does not convert stops the build.
"""

from __future__ import annotations

import html
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import latex2mathml.converter
from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

REPORT_FILES = {".md", ".png"}
_INLINE = re.compile(r'<span class="arithmatex">\\\((.+?)\\\)</span>', re.S)
_BLOCK = re.compile(r'<div class="arithmatex">\\\[(.+?)\\\]</div>', re.S)
_HAT = "<mo>&#x0005E;</mo></mover>"
_report_dir: tempfile.TemporaryDirectory[str] | None = None


def _reproduce_quick(folder: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "finemotion", "reproduce", "--quick", "--out", str(folder)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise PluginError(
            "the report page needs `finemotion reproduce --quick`, which failed:\n"
            + done.stdout[-2000:]
            + done.stderr[-2000:]
        )


def on_files(files: Files, config: Any) -> Files:
    """Serve the report of a quick run under ``report/``."""
    global _report_dir
    _report_dir = tempfile.TemporaryDirectory(prefix="finemotion-docs-report-")
    folder = Path(_report_dir.name)
    _reproduce_quick(folder)
    for item in sorted(folder.iterdir()):
        if item.suffix in REPORT_FILES:
            files.append(File.generated(config, f"report/{item.name}", abs_src_path=str(item)))
    return files


def _mathml(latex: str, display: str, where: str) -> str:
    source = html.unescape(latex).strip()
    try:
        mathml = str(latex2mathml.converter.convert(source, display=display))
    except Exception as e:  # latex2mathml raises many types; each is a bad formula
        why = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
        raise PluginError(
            f"{where}: the formula {source!r} does not convert to MathML ({why})"
        ) from e
    # latex2mathml writes \hat as a stretchy "^", which Chromium draws as a wide chevron
    # floating above the letter; the modifier circumflex, unstretched, sits on it.
    return mathml.replace(_HAT, '<mo stretchy="false">&#x002C6;</mo></mover>')


def on_page_content(page_html: str, page: Any, **_: Any) -> str:
    """Every formula ``pymdownx.arithmatex`` marked, as MathML."""
    where = page.file.src_uri if page is not None else "a page"
    page_html = _BLOCK.sub(lambda m: _mathml(m.group(1), "block", where), page_html)
    return _INLINE.sub(lambda m: _mathml(m.group(1), "inline", where), page_html)


def on_post_build(config: Any) -> None:
    """Remove the temporary report folder."""
    global _report_dir
    if _report_dir is not None:
        _report_dir.cleanup()
        _report_dir = None
