"""Every code block of README.md and docs/**/*.md runs as it is, saved as a file.

Each fenced block is one of:

- ``python``: saved as ``block.py`` in a fresh, empty folder and run there in a fresh
  process, ``python -W error block.py``;
- ``bash``: command lines. ``finemotion run``, ``info`` and ``scenarios`` are run in a
  fresh folder. The commands too long for the suite (``finemotion reproduce``, a campaign)
  are parsed by the command's own parser, and what they name is loaded and validated as the
  command would do before running (the study file, every controller against its arm, the
  executor): ``finemotion reproduce`` itself runs in CI's main command and in
  ``tests/test_reproduce.py``, and the stored campaign reports are checked by
  ``tests/test_docs_numbers.py``. ``pip install`` lines must name extras that exist; they
  are not run (CI installs into fresh virtual environments). The README's two setup
  commands (and their copies) are CI's, which runs them (``tests/test_project.py``);
- ``toml``: a study file, saved as ``block.toml`` and loaded by
  :func:`finemotion.studies.load_study`;
- ``text``: output, not code. A ``text`` block that is the next block after a python or
  bash block, with no heading between, is what that block prints: the printed lines must be
  the same words, and each number the same to one unit of its last shown digit
  (``tests/quoting.py``), so a block must not show a run that amplifies rounding;
- illustrative: a block with ``<!-- illustrative -->`` (or ``<!-- illustrative: why -->``)
  on the line before its fence is not run. They must be few: :data:`ILLUSTRATIVE` lists
  them, and the test fails when the pages' markers differ from it.

A block must write only inside its folder: each run checks that no file appeared in the
repository, and that the block wrote the files :data:`WRITES` expects, and no others.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from helpers import REPO
from quoting import same_output

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
RUNNABLE = ("python", "bash", "toml")
OUTPUT = "text"
ILLUSTRATIVE = {
    ("README.md", "mkdocs build --strict"),  # the site's build: tests/test_site.py runs it
    ("docs/concepts/campaigns.md", "from distributed import Client"),  # a TLS Dask cluster
}
"""(page, first line) of every block marked ``<!-- illustrative -->``."""
MAX_ILLUSTRATIVE = 3

RUN_COMMANDS = ("run", "info", "scenarios")
"""``finemotion`` subcommands short enough to run here; the others are parsed and loaded."""

TIMEOUT = 600  # s, per block
SLOW_CALLS = ("simulate(", "run_one(", "run_study(", "record_excitation(", "finemotion run")
"""A block that makes one of these calls runs a closed loop: its test is marked slow."""

FENCE = re.compile(r"^(?P<indent> *)(?P<fence>`{3,}|~{3,})(?P<info>[^`]*)$")
MARKER = re.compile(r"^\s*<!--\s*illustrative\b(?P<rest>.*?)-->\s*$")
HEADING = re.compile(r"^#{1,6} ")


@dataclass(frozen=True)
class Block:
    """One fenced block of a page."""

    page: str  # relative to the repository
    line: int  # of the opening fence, 1-based
    lang: str  # the info string's first word
    code: str
    illustrative: str | None  # the marker's reason ("-" if none), None if not marked
    key: str  # page#langN: the N-th block of that language on the page
    output: tuple[str, ...] | None = None  # the text block that shows what it prints


def _blocks(path: Path) -> list[Block]:
    page = path.relative_to(REPO).as_posix()
    lines = path.read_text(encoding="utf-8").splitlines()
    found: list[Block] = []
    counts: dict[str, int] = {}
    heading_since_last = False
    i = 0
    while i < len(lines):
        if HEADING.match(lines[i]):
            heading_since_last = True
        opened = FENCE.match(lines[i])
        if opened is None:
            i += 1
            continue
        fence = opened["fence"]
        end = next(
            (
                j
                for j in range(i + 1, len(lines))
                if lines[j].strip().startswith(fence) and not lines[j].strip().strip(fence[0])
            ),
            None,
        )
        assert end is not None, f"{page}:{i + 1}: the fence is never closed"
        info = opened["info"].strip()
        lang = info.split()[0].strip("{}.") if info else ""
        marker = MARKER.match(lines[i - 1]) if i else None
        why = None if marker is None else marker["rest"].strip().lstrip(":").strip() or "-"
        counts[lang] = counts.get(lang, 0) + 1
        indent = len(opened["indent"])  # a block inside an admonition is indented
        code = "\n".join(line[indent:] for line in lines[i + 1 : end]) + "\n"
        block = Block(page, i + 1, lang, code, why, f"{page}#{lang}{counts[lang]}")
        previous = found[-1] if found else None
        if (
            lang == OUTPUT
            and previous is not None
            and previous.lang in ("python", "bash")
            and previous.illustrative is None
            and not heading_since_last
        ):
            found[-1] = Block(**{**previous.__dict__, "output": tuple(code.splitlines())})
        found.append(block)
        heading_since_last = False
        i = end + 1
    stray = [
        n + 1
        for n, line in enumerate(lines)
        if MARKER.match(line) and (n + 1 >= len(lines) or not FENCE.match(lines[n + 1]))
    ]
    assert not stray, f"{page}: illustrative markers not on the line before a fence: {stray}"
    return found


BLOCKS = [block for path in PAGES for block in _blocks(path)]


def _of(lang: str) -> list[Block]:
    return [b for b in BLOCKS if b.lang == lang and b.illustrative is None]


def _param(block: Block):
    slow = any(call in block.code for call in SLOW_CALLS)
    marks = [pytest.mark.slow] if slow else []
    if block.output is not None:  # its printed numbers are checked against the page's
        marks.append(pytest.mark.numerics)
    return pytest.param(block, id=block.key, marks=marks)


# ---------------------------------------------------------------- what each block writes

WRITES: dict[str, set[str]] = {
    "README.md#python1": {"arm_with_camera.urdf"},
    "README.md#python3": {"clearance.png", "run.html", "frames"},
    "README.md#bash3": {"results"},
    "docs/index.md#python1": {"clearance.png"},
    "docs/concepts/campaigns.md#python1": {"results"},
}
"""The files and folders a block creates in its folder (every other block: none)."""

FIRST_EXAMPLE = REPO / "docs" / "assets" / "first_example.png"


def _first_example(cwd: Path, stdout: str) -> None:
    """The figure shown under the first page's example is the one that example writes."""
    from matplotlib.testing.compare import compare_images

    page = (REPO / "docs" / "index.md").read_text()
    code_end = page.index("```python\n")
    code_end = page.index("```\n", code_end + 10)
    after = page[code_end:].split("\n\n", 2)[1]
    assert after.startswith("!["), after  # the figure, right after the block
    assert "(assets/first_example.png)" in after, after
    difference = compare_images(str(FIRST_EXAMPLE), str(cwd / "clearance.png"), tol=2)
    assert difference is None, (
        f"{difference}: the figure the page shows is not the block's; if the block's is right, "
        f"cp {cwd / 'clearance.png'} {FIRST_EXAMPLE}"
    )


def _campaign_outputs(cwd: Path, stdout: str) -> None:
    out = cwd / "results" / "paper_claim_4"
    for name in ("rows.jsonl", "results.parquet", "report.md"):
        assert (out / name).is_file(), name


def _identification_numbers(cwd: Path, stdout: str) -> None:
    """The numbers the identification page's prose quotes (rms of the fit and of the guess;
    link 1's mass alone is not a base parameter: "fitted at 25.6 kg against a true 10 kg")."""
    fit, guess, mass = stdout.splitlines()
    numbers = [[float(x) for x in re.findall(r"\d+\.\d+", line)] for line in (fit, guess, mass)]
    np.testing.assert_allclose(numbers[0], [0.26, 0.032], rtol=0.05)
    np.testing.assert_allclose(numbers[1], [13.4, 3.2], rtol=0.02)
    np.testing.assert_allclose(numbers[2], [25.6, 10.0], rtol=0.01)


def _frames(cwd: Path, stdout: str) -> None:
    assert sorted(p.name for p in (cwd / "frames").iterdir()) == [
        "frame_0000.png",
        "frame_0001.png",
    ]


CHECKS: dict[str, Callable[[Path, str], None]] = {
    "docs/index.md#python1": _first_example,
    "docs/concepts/campaigns.md#python1": _campaign_outputs,
    "docs/concepts/identification.md#python1": _identification_numbers,
    "README.md#python3": _frames,
}
"""Checks beyond the printed lines and the files written, per block."""


# ------------------------------------------------------------------------------ helpers

_SKIPPED_DIRS = {".git", ".venv", "__pycache__", ".pytest_cache", ".ruff_cache", ".mypy_cache"}
_SKIPPED_DIRS |= {".cache", "site"}  # what a site build, in another process, writes
# What the test run itself keeps in the checkout, written by other tests and by CI while a block
# runs: CI's venvs and logs (the quoted-number log), the Franka simulator's venv and its lock.
_SCRATCH_PREFIXES = (".ci-", ".franka-sim-venv")


def _repo_files() -> set[str]:
    files = set()
    for root, dirs, names in os.walk(REPO):
        dirs[:] = [
            d for d in dirs if d not in _SKIPPED_DIRS and not d.startswith(_SCRATCH_PREFIXES)
        ]
        names = [n for n in names if root != str(REPO) or not n.startswith(_SCRATCH_PREFIXES)]
        files.update(os.path.relpath(os.path.join(root, n), REPO) for n in names)
    return files


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    env["PYTHONWARNINGS"] = "error"
    return env


def _run(argv: list[str], cwd: Path, where: str) -> str:
    before = _repo_files()
    done = subprocess.run(
        argv, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT, env=_env()
    )
    assert done.returncode == 0, f"{where}: {shlex.join(argv)} failed:\n{done.stderr[-4000:]}"
    appeared = sorted(_repo_files() - before)
    assert appeared == [], f"{where} wrote into the repository: {appeared}"
    return done.stdout


def _check_result(block: Block, cwd: Path, stdout: str, written: set[str]) -> None:
    where = f"{block.page}:{block.line}"
    if block.output is not None:
        same_output("\n".join(block.output), stdout.rstrip("\n"), where)
    assert written == WRITES.get(block.key, set()), f"{where} wrote {sorted(written)}"
    if block.key in CHECKS:
        CHECKS[block.key](cwd, stdout)


# ------------------------------------------------------------------------------- tests


def test_every_block_is_run_or_marked_illustrative():
    unmarked = [
        f"{b.page}:{b.line} ({b.lang or 'no language'})"
        for b in BLOCKS
        if b.illustrative is None and b.lang not in (*RUNNABLE, OUTPUT)
    ]
    assert unmarked == [], (
        "blocks that are neither runnable (python, bash, toml) nor output (text): make them "
        f"runnable or mark them <!-- illustrative -->: {unmarked}"
    )
    marked = [b for b in BLOCKS if b.illustrative is not None]
    print("illustrative blocks, not run:")
    for b in marked:
        print(f"  {b.page}:{b.line} ({b.illustrative}): {b.code.splitlines()[0]}")
    illustrative = {(b.page, b.code.splitlines()[0]) for b in marked}
    assert illustrative == ILLUSTRATIVE
    assert len(ILLUSTRATIVE) <= MAX_ILLUSTRATIVE
    assert {b.page for b in BLOCKS if b.lang == "python"} >= {"README.md", "docs/index.md"}


def test_the_first_page_opens_with_an_example_and_its_figure():
    page = (REPO / "docs" / "index.md").read_text()
    first = next(b for b in BLOCKS if b.page == "docs/index.md")
    assert first.lang == "python"
    assert first.illustrative is None
    assert first.output is not None
    assert 'savefig("clearance.png"' in first.code
    assert page.index("## A first example") < page.index("## Install and run")
    assert FIRST_EXAMPLE.is_file()


@pytest.mark.parametrize("block", [_param(b) for b in _of("python")])
def test_python_block_runs_as_a_file(block: Block, tmp_path: Path):
    (tmp_path / "block.py").write_text(block.code)
    stdout = _run(
        [sys.executable, "-W", "error", "block.py"], tmp_path, f"{block.page}:{block.line}"
    )
    written = {p.name for p in tmp_path.iterdir()} - {"block.py"}
    _check_result(block, tmp_path, stdout, written)


def _setup_commands() -> list[list[str]]:
    """The README's two setup commands (CI runs them, each in a fresh venv)."""
    readme = (REPO / "README.md").read_text()
    commands = []
    for marker in ("main-command", "test-command"):
        match = re.search(rf"<!-- {marker} -->\s*```bash\n(.*?)```", readme, re.S)
        assert match is not None, marker
        commands.append(shlex.split(match.group(1).strip(), comments=True))
    return commands


def _split(tokens: list[str]) -> list[list[str]]:
    commands: list[list[str]] = [[]]
    for token in tokens:
        if token == "&&":
            commands.append([])
        else:
            commands[-1].append(token)
    return commands


def _check_install(tokens: list[str], where: str) -> None:
    """``pip install`` of this project: every extra it names exists."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = set(project["optional-dependencies"])
    targets = [t for t in tokens[tokens.index("install") + 1 :] if not t.startswith("-")]
    assert targets, where
    for target in targets:
        match = re.fullmatch(r"(?P<name>\.|finemotion)(\[(?P<extras>[\w,-]+)\])?", target)
        assert match is not None, f"{where}: installs {target!r}, not finemotion"
        named = set((match["extras"] or "").split(",")) - {""}
        assert named <= extras, f"{where}: no extra {sorted(named - extras)} in pyproject.toml"


def _check_finemotion(tokens: list[str], where: str) -> bool:
    """Parse a ``finemotion`` command with the command's own parser and load what it names.

    Returns whether the command is one to run here (:data:`RUN_COMMANDS`).
    """
    from finemotion.cli import build_parser
    from finemotion.studies import load_study, paper_study
    from finemotion.studies.executors import check_executor

    try:
        args = build_parser().parse_args(tokens[1:])
    except SystemExit:
        pytest.fail(f"{where}: the command line parser refuses {shlex.join(tokens)}")
    if args.command in RUN_COMMANDS:
        return True
    if args.command == "campaign":
        campaign = load_study(args.campaign)
        if args.samples is not None:
            campaign.with_samples(args.samples)
    elif args.command == "reproduce":
        paper_study(quick=args.quick, plant=args.plant)
    elif args.command == "drive":
        # What the command refuses before it connects: the scenario, its controller, a spec
        # (test_drive.py runs the dry run; test_franka.py the arm, against its simulator).
        from finemotion.studies.build import build_spec
        from finemotion.studies.driving import study_run

        run = study_run(load_study(args.scenario), args.controller)
        assert build_spec(run.scenario) is not None, f"{where}: {args.scenario} has no [spec]"
        assert (args.host is not None) == (args.arm == "franka"), where
        return False
    else:
        pytest.fail(f"{where}: no check for `finemotion {args.command}`: run it or add one")
    check_executor(args.executor, args.workers)
    return False


@pytest.mark.parametrize("block", [_param(b) for b in _of("bash")])
def test_bash_block_runs_or_names_what_exists(block: Block, tmp_path: Path):
    setup = _setup_commands()
    stdout, ran_all = "", True
    for n, line in enumerate(block.code.splitlines(), start=block.line + 1):
        where = f"{block.page}:{n}"
        tokens = shlex.split(line, comments=True)
        if not tokens:
            continue
        from_ci = tokens in setup
        for command in _split(tokens):
            if "install" in command[:4] and "pip" in command[:3]:
                _check_install(command, where)
                ran_all = False
            elif command[:3] == ["python3", "-m", "pytest"] or command == [
                "bash",
                "tests/install-browser",
            ]:
                assert from_ci, f"{where}: the test suite is run by CI's README command only"
                ran_all = False
            elif command[0] == "finemotion":
                if _check_finemotion(command, where):
                    stdout += _run(["bash", "-c", shlex.join(command)], tmp_path, where)
                else:
                    ran_all = False
            else:
                pytest.fail(f"{where}: {shlex.join(command)!r} is not a command this test knows")
    assert block.output is None or ran_all, (
        f"{block.page}:{block.line}: output of a command not run"
    )
    written = {p.name for p in tmp_path.iterdir()}
    _check_result(block, tmp_path, stdout, written)


@pytest.mark.parametrize("block", [_param(b) for b in _of("toml")])
def test_toml_block_is_a_study_file_that_loads(block: Block, tmp_path: Path):
    from finemotion.studies import load_study

    file = tmp_path / "block.toml"
    file.write_text(block.code)
    before = _repo_files()
    study = load_study(file)
    assert study.name == tomllib.loads(block.code).get("name", study.name)
    assert sorted(_repo_files() - before) == []
    assert [p.name for p in tmp_path.iterdir()] == ["block.toml"]
