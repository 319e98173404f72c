"""The documentation site builds offline and strict, and covers every public name."""

from __future__ import annotations

import inspect
import re

from helpers import REPO

import finemotion as fm

API = "".join(page.read_text() for page in sorted((REPO / "docs" / "api").glob("*.md")))


def test_every_public_name_has_a_docstring_and_an_api_entry():
    missing_doc, missing_api = [], []
    for name in fm.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(fm, name)
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and not inspect.getdoc(obj):
            missing_doc.append(name)
        if f"::: finemotion.{name}\n" not in API:
            missing_api.append(name)
    assert missing_doc == []
    assert missing_api == []


def test_the_project_cites_no_document_outside_the_repository():
    """Docstrings and pages cite the project's own Theory page, not an outside design note."""
    texts = [
        REPO / "README.md",
        *(REPO / "docs").rglob("*.md"),
        *(REPO / "finemotion").rglob("*.py"),
    ]
    citing = [
        str(path.relative_to(REPO))
        for path in texts
        if re.search(r"DESIGN(\.md| ?§)", path.read_text(encoding="utf-8"))
    ]
    assert citing == []
    theory = (REPO / "docs" / "theory.md").read_text()
    cited = {
        path.relative_to(REPO).as_posix(): re.findall(
            r"\]\[([a-z0-9-]+)\]", "".join(re.findall(r"Theory: (.+?)\.\n", path.read_text(), re.S))
        )
        for path in (REPO / "finemotion").rglob("*.py")
        if "Theory: [" in path.read_text()
    }
    assert len(cited) >= 10, cited
    # Every section they cite is a heading of the Theory page.
    headings = set()
    for title in re.findall(r"^#+ (.+)$", theory, flags=re.M):
        explicit = re.search(r"\{#([a-z0-9-]+)\}", title)
        slug = re.sub(r"[^\w\s-]", "", title.lower()).strip().replace(" ", "-")
        headings.add(explicit.group(1) if explicit else slug)
    theory_refs = {anchor for refs in cited.values() for anchor in refs}
    assert len(theory_refs) >= 10
    assert theory_refs <= headings, theory_refs - headings
    assert "$$" in theory
