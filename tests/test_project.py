"""The project itself: README commands, CI script, packaging, lint and types."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from helpers import REPO

README = (REPO / "README.md").read_text()


def _block_after(marker: str) -> list[str]:
    match = re.search(rf"<!-- {marker} -->\s*```bash\n(.*?)```", README, re.S)
    assert match is not None, f"README has no bash block after <!-- {marker} -->"
    return [line for line in match.group(1).splitlines() if line.strip()]


def test_readme_gives_exactly_two_setup_commands():
    main, tests = _block_after("main-command"), _block_after("test-command")
    assert len(main) == 1
    assert len(tests) == 1
    assert "finemotion reproduce" in main[0]
    assert "pytest" in tests[0]
    section = README.split("## Set up on a fresh machine")[1].split("\n## ")[0]
    assert section.count("```bash") == 2


def test_ci_runs_both_readme_commands_each_in_a_fresh_venv():
    script = (REPO / ".ci" / "run").read_text()
    assert "main_command=$(readme_block main-command)" in script
    assert "test_command=$(readme_block test-command)" in script
    assert script.index("fresh_venv .ci-main-venv") < script.index("fresh_venv .ci-venv")
    assert "python3 -m venv" in script
    assert "-eq 5" in script
    assert "results/summary.json" in script
    # The script's own awk program finds the README's two blocks.
    program = re.search(r"awk -v marker=\"<!-- \$1 -->\" '(.*?)' README.md", script).group(1)
    for marker in ("main-command", "test-command"):
        extracted = subprocess.run(
            ["awk", "-v", f"marker=<!-- {marker} -->", program, str(REPO / "README.md")],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        assert extracted == _block_after(marker)[0]


def test_the_license_is_pyprojects_and_the_changelog_names_the_version():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    license_text = (REPO / "LICENSE").read_text()
    assert project["license"] == "BSD-3-Clause"
    assert license_text.startswith("BSD 3-Clause License")
    assert "Neither the name of the copyright holder nor the names of its" in license_text
    changelog = (REPO / "CHANGELOG.md").read_text()
    assert f"## {project['version']}" in changelog
    title = "Adaptive Control for Robot Manipulators Executing Fine Motion Tasks"
    assert f'*"{title}"*' in README
    assert f'*"{title}"*' in (REPO / "docs" / "index.md").read_text()


def test_paper_urdf_is_the_packaged_one():
    top = REPO / "urdf" / "planar_2dof.urdf"
    packaged = REPO / "finemotion" / "urdf" / "planar_2dof.urdf"
    assert top.read_bytes() == packaged.read_bytes()


@pytest.mark.slow
def test_wheel_ships_the_paper_arm_and_loads_it_when_installed(tmp_path):
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        # The build's requirements are this environment's (the dev extra): an isolated build
        # would install pin again before it compiles anything.
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheel_dir),
            str(REPO),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = wheel_dir.glob("finemotion-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    assert "finemotion/urdf/planar_2dof.urdf" in names
    assert any(name.endswith("entry_points.txt") for name in names)
    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    # -S: no site hooks, so that the checkout's editable install does not take the import;
    # the wheel's folder first, then this environment's packages (pin's among them).
    site = Path(sysconfig.get_paths()["purelib"])
    paths = [str(target), str(site), *map(str, site.glob("cmeel.prefix/lib/python*/site-packages"))]
    code = (
        f"import sys; sys.path[:0] = {paths!r}; "
        "import finemotion, pathlib; arm = finemotion.paper_arm(); "
        "print(pathlib.Path(finemotion.__file__).parent); print(arm.urdf_path); "
        "print(arm.total_mass); print(finemotion.step_backend().split(':')[0])"
    )
    done = subprocess.run(
        [sys.executable, "-S", "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    )
    package_dir, urdf, mass, backend = done.stdout.split()
    assert Path(package_dir) == target / "finemotion"
    assert Path(urdf).is_relative_to(target)
    assert float(mass) == 17.0
    # Built here with a compiler: the installed wheel carries the compiled step, and it loads.
    assert [n for n in names if n.startswith("finemotion/_step.")]
    assert backend == "compiled"


@pytest.mark.slow
@pytest.mark.parametrize(
    "command",
    [
        ["ruff", "check", "finemotion", "tests"],
        ["ruff", "format", "--check", "finemotion", "tests"],
        ["mypy"],
    ],
    ids=["ruff-check", "ruff-format", "mypy"],
)
def test_lint_and_types_are_clean(command):
    done = subprocess.run(
        [sys.executable, "-m", *command], cwd=REPO, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_importing_starts_nothing_and_reads_no_environment():
    code = (
        "import os, sys, socket\n"
        "seen = []\n"
        "def ours(depth):\n"
        "    return '/finemotion/' in sys._getframe(depth).f_code.co_filename\n"
        "class Env(dict):\n"
        "    def __getitem__(self, k):\n"
        "        seen.append(k) if ours(2) else None\n"
        "        return super().__getitem__(k)\n"
        "    def get(self, k, d=None):\n"
        "        seen.append(k) if ours(2) else None\n"
        "        return super().get(k, d)\n"
        "    def __contains__(self, k):\n"
        "        seen.append(k) if ours(2) else None\n"
        "        return super().__contains__(k)\n"
        "os.environ = Env(os.environ)\n"
        "real_getenv = os.getenv\n"
        "def getenv(k, d=None):\n"
        "    seen.append(k) if ours(2) else None\n"
        "    return real_getenv(k, d)\n"
        "os.getenv = getenv\n"
        "opened = []\n"
        "real = socket.socket\n"
        "class S(real):\n"
        "    def __init__(self, *a, **k):\n"
        "        opened.append(a); super().__init__(*a, **k)\n"
        "socket.socket = S\n"
        "import finemotion, finemotion.studies, finemotion.cli\n"
        "finemotion.cli.build_parser()\n"
        "print(len(opened), sorted(set(seen)), isinstance(os.environ, Env))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "0 [] True"
    # The check can fail: the same probe sees a read made from inside the package.
    probe = code.replace(
        "finemotion.cli.build_parser()\n",
        "finemotion.cli.build_parser()\nexec(compile('import os; os.environ.get(\"HOME\")', "
        "finemotion.__file__, 'exec'))\n",
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "0 ['HOME'] True"
    source = "\n".join(p.read_text() for p in (REPO / "finemotion").rglob("*.py"))
    assert "os.environ" not in source
    assert "getenv" not in source


def test_readme_command_table_names_every_subcommand():
    from finemotion.cli import build_parser

    parser = build_parser()
    commands = set(parser._subparsers._group_actions[0].choices)  # type: ignore[union-attr]
    table = README.split("## Command line")[1].split("\n## ")[0]
    assert {c for c in commands if f"`finemotion {c}" in table} == commands


def test_the_test_command_installs_chromium_or_says_in_one_line_what_to_install(tmp_path):
    script = REPO / "tests" / "install-browser"
    # Chromium on PATH: nothing to do, nothing said.
    found = subprocess.run(["bash", str(script)], capture_output=True, text=True)
    assert (found.returncode, found.stdout, found.stderr) == (0, "", "")
    # Neither Chromium nor apt-get: one line, at once, naming what to install.
    (tmp_path / "id").symlink_to(shutil.which("id"))
    missing = subprocess.run(
        ["/bin/bash", str(script)], capture_output=True, text=True, env={"PATH": str(tmp_path)}
    )
    assert missing.returncode == 1
    assert missing.stdout == ""
    assert len(missing.stderr.splitlines()) == 1
    assert "Chromium is missing" in missing.stderr
    assert "chromium" in missing.stderr.split(":", 1)[1]
    # pytest itself stops at once with one line when there is no browser.
    env = {**os.environ, "PATH": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/test_ties.py"],
        cwd=REPO,
        capture_output=True,
        text=True,
        env=env,
    )
    assert done.returncode == pytest.ExitCode.USAGE_ERROR
    said = [line for line in (done.stdout + done.stderr).splitlines() if "Chromium" in line]
    assert len(said) == 1, said
    assert "run `bash tests/install-browser`" in said[0]
    assert "passed" not in done.stdout
