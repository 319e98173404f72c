"""Every notebook runs top to bottom in a real Jupyter kernel (``python3``), and the site
shows it executed.

``notebooks/`` holds the notebooks readers run, stored without outputs; ``docs/notebooks/``
holds the copies with outputs that the site shows, written by ``docs/execute_notebooks.py``.
A copy must have its notebook's cells and print what a fresh run prints, so it cannot go
stale; its 3-D scenes are posters, so it stays small.
"""

from __future__ import annotations

import importlib.util
import json
import re

import nbformat
import pytest
from helpers import REPO
from nbclient import NotebookClient
from quoting import same_output

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))
COPIES = REPO / "docs" / "notebooks"
SCRIPT = REPO / "docs" / "execute_notebooks.py"
RERUN = "run `python docs/execute_notebooks.py {}`"

PRECISION = re.compile(r"^# precision: (?P<percent>[\d.]+) % \(.+\)$", re.M)
"""A code cell whose run amplifies rounding states, in a comment, the precision of what it
prints; the docs copy's numbers are checked to that (else to their last digit)."""

MAX_OUTPUT = 300_000
"""The largest output of a docs copy [bytes of JSON]: a figure or a poster is under 150 kB,
a scene embedded by ``viz.inline`` megabytes."""

MAX_TOTAL = 4_000_000
"""All of ``docs/notebooks/`` [bytes]: the copies and the animations kept beside them."""


def _script():
    spec = importlib.util.spec_from_file_location("execute_notebooks", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _code(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def _cells(nb) -> list[tuple[str, str]]:
    return [(c.cell_type, c.source) for c in nb.cells]


def _printed(nb) -> list[dict[str, str]]:
    """What each code cell printed, by stream (``stdout``, ``stderr``)."""
    printed = []
    for cell in _code(nb):
        streams: dict[str, str] = {}
        for out in cell.get("outputs", []):
            if out.get("output_type") == "stream":
                streams[out["name"]] = streams.get(out["name"], "") + out["text"]
        printed.append(streams)
    return printed


def _shown(nb) -> list[list[list[str]]]:
    """The MIME types of each code cell's displayed outputs (figures, HTML), in order."""
    return [
        [sorted(out.get("data", {})) for out in cell.get("outputs", []) if "data" in out]
        for cell in _code(nb)
    ]


def _text(nb) -> str:
    return "\n".join(p.get("stdout", "") for p in _printed(nb))


def test_there_are_notebooks_stored_without_outputs():
    assert NOTEBOOKS
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert all(not c.get("outputs") for c in _code(nb)), path.name
        assert all(c.get("execution_count") is None for c in _code(nb)), path.name


def test_every_notebook_and_only_those_has_a_docs_copy():
    assert not COPIES.is_symlink()
    assert sorted(p.name for p in COPIES.glob("*.ipynb")) == [p.name for p in NOTEBOOKS]
    folders = sorted(p.name for p in COPIES.iterdir() if p.is_dir())
    assert set(folders) <= {p.stem for p in NOTEBOOKS}
    total = sum(p.stat().st_size for p in COPIES.rglob("*") if p.is_file())
    assert total < MAX_TOTAL


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_the_docs_copy_is_executed_small_and_shows_posters(path):
    copy = nbformat.read(COPIES / path.name, as_version=4)
    source = nbformat.read(path, as_version=4)
    rerun = RERUN.format(path.stem)
    assert _cells(copy) == _cells(source), f"the docs copy's cells are not the notebook's: {rerun}"
    assert all(c.get("execution_count") for c in _code(copy)), rerun
    outputs = [out for cell in _code(copy) for out in cell.get("outputs", [])]
    assert any("image/png" in out.get("data", {}) for out in outputs)
    for out in outputs:
        assert len(json.dumps(out)) < MAX_OUTPUT, out.get("output_type")
    assert "<iframe" not in (COPIES / path.name).read_text()
    # Each viz.inline scene is a poster: a PNG, linked to the animation kept beside the
    # page, or captioned with the file that running the notebook writes.
    posters = [
        out["data"]["text/html"]
        for out in outputs
        if 'class="finemotion-poster"' in out.get("data", {}).get("text/html", "")
    ]
    code = "".join(c.source for c in _code(source))
    assert len(posters) == code.count("viz.inline(")
    folder = COPIES / path.stem
    kept = sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []
    linked = []
    ship_below = _script().SHIP_BELOW
    for poster in posters:
        assert '<img src="data:image/png;base64,' in poster
        caption = re.search(r"<figcaption>(.*)</figcaption>", poster).group(1)
        href = re.search(r'<a href="([^"]+)">', poster)
        if href is not None:
            name = href.group(1)
            assert (folder / name).stat().st_size < ship_below
            assert name in caption
            linked.append(name)
        else:
            name = re.search(r"Running this notebook writes the animation, (\S+) \(", caption)
            assert name is not None, caption
            assert f'path="{name.group(1)}"' in code
    assert sorted(linked) == kept  # nothing kept that no poster links to


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    printed = _printed(nb)
    assert [p["stderr"] for p in printed if "stderr" in p] == []  # no stray warning
    # The docs copy holds this run's cells and printed text (and shows the same kinds of
    # outputs, the scenes as posters).
    copy = nbformat.read(COPIES / path.name, as_version=4)
    rerun = RERUN.format(path.stem)
    assert _cells(copy) == _cells(nb), f"the docs copy's cells are not the notebook's: {rerun}"
    for k, (cell, shown, now) in enumerate(zip(_code(nb), _printed(copy), printed, strict=True)):
        assert sorted(shown) == sorted(now), f"cell {k} of the docs copy printed on other streams"
        stated = PRECISION.search(cell.source)
        rel = 0.0 if stated is None else float(stated["percent"]) / 100
        for stream, text in now.items():
            where = f"{path.name}, code cell {k} ({stream}; {rerun})"
            same_output(shown[stream], text, where, rel=rel)
    assert _shown(copy) == _shown(nb), f"the docs copy shows other outputs: {rerun}"
    text = _text(nb)
    if path.name.startswith("01_"):
        assert "fine_motion_sliding: success" in text
        assert "computed_torque: fail: the tool touched the object at" in text
        assert "slotine_li: fail: the tool touched the object at" in text
        assert "paper sliding mode, 1 kHz: fail: band error" in text
        assert "sampled sliding mode, 1 kHz: success" in text
        assert "fine_motion_sliding  MuJoCo    no contact" in text
        assert (tmp_path / "paper_animation.html").stat().st_size > 500_000
        html_outputs = [
            out
            for c in _code(nb)
            for out in c.get("outputs", [])
            if "text/html" in out.get("data", {})
        ]
        assert any("<iframe srcdoc=" in out["data"]["text/html"] for out in html_outputs)
    if path.name.startswith("02_"):
        assert "fine_motion      success" in text
        assert "panda fine_motion      success" in text
        assert (tmp_path / "ur5_dome.html").is_file()
    if path.name.startswith("03_"):
        assert "NumericalDerivativeWarning: path derivatives by central differences" in text
        assert "fine_motion     success" in text
        assert (tmp_path / "wavy_panel.html").is_file()
    if path.name.startswith("04_"):
        line = next(x for x in text.splitlines() if x.startswith("t = 20.0 s"))
        mass = float(line.split("payload mass ")[1].split(" kg")[0])
        com = float(line.split("centre of mass ")[1].split(" m")[0])
        assert mass == pytest.approx(0.5, abs=0.01)
        assert com == pytest.approx(0.83, abs=0.01)
        assert "fine_motion (learned guess)  success" in text
        assert "computed_torque              fail: the tool touched the object" in text
        assert (tmp_path / "unknown_tool.html").is_file()
