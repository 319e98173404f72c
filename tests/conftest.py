"""Shared fixtures: the bundled paper arm and two example-robot-data arms, a seeded rng.

After the whole session, no process started by the tests may be left running and none may
be listening on a socket (multiprocessing's resource tracker, which exits with this
interpreter, aside). A test marked ``paced`` has the machine to itself (`machine_share`).
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import psutil
import pytest
from helpers import REPO, ROBOT_NAMES, load

import finemotion as fm


@pytest.fixture(scope="session")
def paper() -> fm.Robot:
    return load("paper_arm")


@pytest.fixture(scope="session")
def ur5() -> fm.Robot:
    return load("ur5")


@pytest.fixture(scope="session")
def panda() -> fm.Robot:
    return load("panda")


@pytest.fixture(scope="session", params=ROBOT_NAMES)
def robot(request: pytest.FixtureRequest) -> fm.Robot:
    """Each of the paper arm, UR5 and Panda in turn."""
    return load(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


@pytest.fixture(scope="session")
def reproduction(tmp_path_factory):
    """One ``finemotion reproduce --json`` (the whole study) through the installed command:
    (dir, summary)."""
    import json
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path_factory.mktemp("results")
    exe = Path(sys.executable).with_name("finemotion")
    command = [str(exe)] if exe.exists() else [shutil.which("finemotion") or "finemotion"]
    done = subprocess.run(
        [*command, "reproduce", "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
        timeout=900,
    )
    return out, json.loads(done.stdout)


@pytest.fixture(scope="session")
def mujoco_reproduction(tmp_path_factory):
    """One ``finemotion reproduce --quick --plant mujoco``, in process: (dir, summary)."""
    import json

    from finemotion.cli import main

    out = tmp_path_factory.mktemp("mujoco")
    assert main(["reproduce", "--quick", "--plant", "mujoco", "--out", str(out)]) == 0
    return out, json.loads((out / "summary.json").read_text())


def _leftovers() -> list[psutil.Process]:
    alive = []
    for p in psutil.Process().children(recursive=True):
        try:
            if "resource_tracker" not in " ".join(p.cmdline()):
                alive.append(p)
        except psutil.NoSuchProcess:
            continue
    return alive


@pytest.fixture(scope="session", autouse=True)
def nothing_left_running():
    """Fail the session if a test leaves a process behind or a port open."""
    yield
    _, alive = psutil.wait_procs(_leftovers(), timeout=10)
    assert alive == [], f"processes left running after the tests: {alive}"
    ours = {psutil.Process().pid}
    listening = [
        c.laddr
        for c in psutil.net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN and c.pid in ours
    ]
    assert listening == [], f"sockets left listening after the tests: {listening}"


_MACHINE = Path(tempfile.gettempdir()) / (
    f"finemotion-tests-{os.getuid()}-{hashlib.sha256(str(REPO).encode()).hexdigest()[:12]}.lock"
)


@pytest.fixture(autouse=True)
def machine_share(request: pytest.FixtureRequest):
    """A test marked ``paced`` (a loop against the wall clock: a dry run, the Franka
    simulator) has the machine to itself: it takes an exclusive lock that every other test,
    in every xdist worker, takes shared. A loaded machine would stall a paced loop for a
    reason that is not the code's."""
    exclusive = request.node.get_closest_marker("paced") is not None
    with _MACHINE.open("a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def pytest_configure(config: pytest.Config) -> None:
    """Stop at once, in one line, when what the browser tests need is missing (rather than
    fail them one by one, or skip them)."""
    from finemotion import viz

    try:
        viz.find_chromium()
    except viz.BrowserNotFoundError:
        raise pytest.UsageError(
            "finemotion tests: Chromium is missing: run `bash tests/install-browser` (it "
            "installs Debian's chromium) or `sudo apt-get install chromium`, then run again"
        ) from None
