"""The documentation site builds offline and strict, and covers every public name."""

from __future__ import annotations

import inspect
import re

import pytest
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


def test_the_build_hook_typesets_math_and_refuses_a_formula_it_cannot():
    import importlib.util
    import types

    from mkdocs.exceptions import PluginError

    spec = importlib.util.spec_from_file_location("docs_hooks", REPO / "docs_hooks.py")
    assert spec is not None
    assert spec.loader is not None
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    page = types.SimpleNamespace(file=types.SimpleNamespace(src_uri="theory.md"))
    good = '<p><span class="arithmatex">\\(\\hat\\theta &lt; 1\\)</span></p>'
    out = hooks.on_page_content(good, page)
    assert out.startswith('<p><math xmlns="http://www.w3.org/1998/Math/MathML" display="inline">')
    assert "&#x002C6;" in out  # the hat, unstretched
    assert "&#x0003C;" in out  # the escaped "<" reached the formula as "<"
    assert "arithmatex" not in out
    block = '<div class="arithmatex">\\[x^2\\]</div>'
    assert 'display="block"' in hooks.on_page_content(block, page)
    bad = '<span class="arithmatex">\\(\\begin{foo} x\\)</span>'
    with pytest.raises(PluginError, match=r"theory\.md: the formula '\\\\begin\{foo\} x'"):
        hooks.on_page_content(bad, page)
