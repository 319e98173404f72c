"""Every notebook runs top to bottom in a real Jupyter kernel (``python3``)."""

from __future__ import annotations

import nbformat
import pytest
from helpers import REPO
from nbclient import NotebookClient

NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))


def _text(cell) -> str:
    return "".join(
        out.get("text", "") for out in cell.get("outputs", []) if out.get("output_type") == "stream"
    )


def test_there_are_notebooks_stored_without_outputs():
    assert NOTEBOOKS
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), path.name


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(
        nb, timeout=240, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    text = "\n".join(_text(c) for c in nb.cells if c.cell_type == "code")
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
            for c in nb.cells
            if c.cell_type == "code"
            for out in c.get("outputs", [])
            if "text/html" in out.get("data", {})
        ]
        assert any("<iframe srcdoc=" in out["data"]["text/html"] for out in html_outputs)
    if path.name.startswith("02_"):
        assert "fine_motion      success" in text
        assert "panda fine_motion      success" in text
        assert (tmp_path / "ur5_dome.html").is_file()
    if path.name.startswith("03_"):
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
