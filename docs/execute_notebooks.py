"""Execute the notebooks and write the copies, with their outputs, that the site shows.

    python docs/execute_notebooks.py [NAME ...]

The notebooks in ``notebooks/`` are stored without outputs: they are what readers run. Each
of them (or each NAME given, e.g. ``01_paper_reproduction``) is executed top to bottom in a
real Jupyter kernel (``python3``), in a temporary working directory, and written with its
outputs to ``docs/notebooks/``, which the site shows as they are (mkdocs-jupyter with
``execute: false``). ``tests/test_notebooks.py`` fails when a copy's cells or printed text
differ from the notebook's: run this script after changing a notebook or what it prints.

A 3-D scene shown with ``viz.inline`` embeds the whole animation (the meshes and every
frame, megabytes). In the copy it becomes a poster: one frame, rendered by ``viz.poster``
in headless Chromium. An animation file smaller than ``SHIP_BELOW`` is kept beside its
page, as ``docs/notebooks/<notebook>/<file>``, and the poster links to it; a larger one is
not kept, and the poster's caption names the file that running the notebook writes.

Nothing is written outside ``docs/notebooks/``. Needs ``pip install -e '.[notebooks,viz]'``
and Debian's ``chromium``.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import nbformat
from IPython.core.formatters import format_display_data
from nbclient import NotebookClient

from finemotion import viz

REPO = Path(__file__).resolve().parents[1]
SOURCES = REPO / "notebooks"
COPIES = REPO / "docs" / "notebooks"

SHIP_BELOW = 3_000_000
"""An animation file smaller than this [bytes] is kept on the site beside its notebook."""

CELL_TIMEOUT = 600.0
"""The longest a cell may run [s]."""


def animation_outputs(nb: nbformat.NotebookNode) -> Iterator[tuple[nbformat.NotebookNode, str]]:
    """Each output of ``viz.inline`` in an executed notebook, with the file it shows."""
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            shown = output.get("metadata", {}).get("text/html", {}).get("finemotion", {})
            if "animation" in shown:
                yield output, shown["animation"]


def write_copy(source: Path) -> Path:
    """Execute one notebook and write its copy with outputs (and any animation kept)."""
    target = COPIES / source.name
    kept = COPIES / source.stem
    nb = nbformat.read(source, as_version=4)
    with tempfile.TemporaryDirectory(prefix="finemotion-notebook-") as scratch:
        work = Path(scratch)
        NotebookClient(
            nb,
            timeout=CELL_TIMEOUT,
            kernel_name="python3",
            record_timing=False,
            resources={"metadata": {"path": str(work)}},
        ).execute()
        shutil.rmtree(kept, ignore_errors=True)
        for output, name in animation_outputs(nb):
            html = work / name
            size = html.stat().st_size
            if size < SHIP_BELOW:
                kept.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(html, kept / html.name)
                poster = viz.poster(
                    html,
                    link=html.name,
                    caption=f"Click the image for the animation, {html.name} "
                    f"({size / 1e6:.1f} MB); it plays in any browser, offline.",
                )
            else:
                poster = viz.poster(
                    html,
                    link=False,
                    caption=f"Running this notebook writes the animation, {html.name} "
                    f"({size / 1e6:.1f} MB); open it in any browser, offline.",
                )
            data, _ = format_display_data(poster)
            output["data"] = data
            output["metadata"] = {}
    COPIES.mkdir(parents=True, exist_ok=True)
    target.write_text(nbformat.writes(nb) + "\n")
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument(
        "names", nargs="*", help="notebooks to execute, e.g. 01_paper_reproduction (default all)"
    )
    args = parser.parse_args()
    if COPIES.is_symlink():
        parser.error(f"{COPIES} is a symbolic link (to {COPIES.readlink()}): make it a folder")
    sources = sorted(SOURCES.glob("*.ipynb"))
    if args.names:
        wanted = {Path(name).stem for name in args.names}
        unknown = wanted - {s.stem for s in sources}
        if unknown:
            parser.error(
                f"no notebook {', '.join(sorted(unknown))} in {SOURCES}; "
                f"there are: {', '.join(s.stem for s in sources)}"
            )
        sources = [s for s in sources if s.stem in wanted]
    else:  # copies whose notebook is gone
        for old in COPIES.glob("*.ipynb"):
            if not (SOURCES / old.name).is_file():
                old.unlink()
                shutil.rmtree(COPIES / old.stem, ignore_errors=True)
    for source in sources:
        target = write_copy(source)
        kept = sorted((COPIES / source.stem).glob("*")) if (COPIES / source.stem).is_dir() else []
        also = "".join(f", {f.relative_to(COPIES)} ({f.stat().st_size:,} B)" for f in kept)
        print(f"wrote {target.relative_to(REPO)} ({target.stat().st_size:,} B){also}", flush=True)


if __name__ == "__main__":
    main()
