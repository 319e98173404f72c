"""Headless Chromium renders a frame offline and leaves no trace: checked with strace.

The render runs in a child Python process under ``strace -ff`` (one trace file per process:
Python, Playwright's driver, the browser and each of its helpers), with ``HOME`` and
``TMPDIR`` pointed into this test's folder. From the system calls the test asserts:

- no DNS: no ``connect`` or ``send*`` to port 53 and no connection to a resolver daemon's
  socket (nscd, systemd-resolved), so no host name is resolved;
- no traffic: no TCP connection and no datagram to any address but loopback. Chromium's
  IPv6 reachability probe, a UDP ``connect`` that sends nothing, is the one connection to an
  outside address allowed. Reading ``/etc/resolv.conf`` is allowed too: Chromium's DNS
  configuration watcher reads it at start whatever the rules, and reading sends nothing;
- nothing written outside the output folder, the temporary folder (where the browser's
  profile lives) and ``/dev/shm``, ``/proc``, ``/dev/null``: every open for writing, creation,
  directory, rename and removal is checked;
- no trace: the home folder stays empty and the temporary folder is empty afterwards.

strace is installed by ``tests/install-browser`` with Chromium; without it this test fails
and says so (it is not skipped).
"""

from __future__ import annotations

import ipaddress
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import finemotion as fm
from finemotion import viz

TRACED = (
    "execve,openat,open,creat,mkdir,mkdirat,rename,renameat,renameat2,unlink,unlinkat,rmdir,"
    "connect,sendto,sendmsg,sendmmsg,socket"
)
RENDER = """
import sys
from finemotion import viz
viz.render_frames(sys.argv[1], [0.05], out_dir=sys.argv[2], width=320, height=240)
"""
CALL = re.compile(r"^(\w+)\((.*)\) += (-?\d+|\?)")
ADDRESS = re.compile(r'inet_addr\("([^"]+)"\)|inet_pton\(AF_INET6?, "([^"]+)"')
WRITING = re.compile(r"O_WRONLY|O_RDWR|O_CREAT|O_TRUNC")
QUOTED = re.compile(r'"((?:[^"\\]|\\.)*)"')
DIRFD = re.compile(r"^(?:AT_FDCWD|\d+<([^>]*)>)")
ALLOWED_SYSTEM = ("/dev/shm/", "/proc/", "/dev/null", "/dev/pts/", "/dev/tty")


def _loopback(text: str) -> bool:
    address = ipaddress.ip_address(text)
    mapped = getattr(address, "ipv4_mapped", None)
    return (mapped or address).is_loopback or address.is_unspecified


@pytest.fixture(scope="module")
def html(tmp_path_factory):
    study = fm.studies.load_study("paper_mirror").with_changes(
        {"duration": 0.1, "settle_time": 0.05}
    )
    run = fm.studies.run_one(study, "computed_torque")
    return viz.animate({"computed_torque": run}, path=tmp_path_factory.mktemp("page") / "a.html")


def _traces(folder: Path) -> list[tuple[str, str, str, str]]:
    """(executable, call, arguments, result) of every traced call, process by process."""
    calls = []
    for path in sorted(folder.iterdir()):
        executable = "?"
        for line in path.read_text(errors="replace").splitlines():
            found = CALL.match(line)
            if found is None:
                continue
            name, args, result = found.groups()
            if name == "execve" and result == "0":
                executable = QUOTED.search(args).group(1)  # type: ignore[union-attr]
            calls.append((executable, name, args, result))
    return calls


def _written_paths(name: str, args: str) -> list[str]:
    """The paths a call writes (creates, opens for writing, renames, removes), absolute
    where the trace resolves its directory descriptor."""
    if name in ("openat", "open") and not WRITING.search(args):
        return []
    if name not in (
        "openat",
        "open",
        "creat",
        "mkdir",
        "mkdirat",
        "rename",
        "renameat",
        "renameat2",
        "unlink",
        "unlinkat",
        "rmdir",
    ):
        return []
    base = ""
    if name.endswith("at") or name == "renameat2":
        folder = DIRFD.match(args)
        base = (folder.group(1) or "") if folder else ""
    paths = []
    for quoted in QUOTED.findall(args):
        paths.append(quoted if quoted.startswith("/") or not base else f"{base}/{quoted}")
    return paths[:2] if name.startswith("rename") else paths[:1]


def test_rendering_a_frame_resolves_no_name_sends_nothing_and_leaves_no_trace(html, tmp_path):
    strace = shutil.which("strace")
    assert strace, "strace is missing: run `bash tests/install-browser` (it installs it)"
    home, out, traces = (tmp_path / n for n in ("home", "out", "traces"))
    for folder in (home, out, traces):
        folder.mkdir()
    # A short temporary folder: Chromium's singleton socket path must fit in 108 bytes.
    temporary = Path(tempfile.mkdtemp(prefix="fm-"))
    try:
        _render_and_check(html, home, temporary, out, traces)
    finally:
        shutil.rmtree(temporary, ignore_errors=True)


def _render_and_check(html: Path, home: Path, temporary: Path, out: Path, traces: Path) -> None:
    strace = shutil.which("strace")
    assert strace is not None
    env = {k: v for k, v in os.environ.items() if not k.startswith("XDG_") and k != "TMPDIR"}
    env.update(HOME=str(home), TMPDIR=str(temporary), PYTHONDONTWRITEBYTECODE="1")
    done = subprocess.run(
        [
            strace,
            "-ff",
            "-qq",
            "-yy",
            "-e",
            f"trace={TRACED}",
            "-o",
            str(traces / "t"),
            sys.executable,
            "-c",
            RENDER,
            str(html),
            str(out),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert sorted(p.name for p in out.iterdir()) == ["frame_0000.png"]
    calls = _traces(traces)
    executables = {e for e, *_ in calls}
    assert any(e.endswith("chromium") for e in executables), executables  # the browser ran
    network = [c for c in calls if c[1] in ("connect", "sendto", "sendmsg", "sendmmsg")]
    assert any(name == "connect" for _, name, *_ in network)  # the trace sees the sockets
    dns = [
        c
        for c in network
        if "htons(53)" in c[2] or re.search(r"nscd|systemd/resolve|resolve1", c[2])
    ]
    assert dns == []
    outside = []
    for executable, name, args, result in network:
        addresses = [a or b for a, b in ADDRESS.findall(args)]
        if not addresses or all(_loopback(a) for a in addresses):
            continue
        # The one allowed: a UDP connect, which sends no packet (the IPv6 reachability probe).
        if name == "connect" and re.match(r"\d+<UDP", args):
            continue
        outside.append((executable, name, args[:200], result))
    assert outside == []
    allowed = (str(out), str(temporary))
    written = {
        path
        for _, name, args, result in calls
        if not result.startswith("-")
        for path in _written_paths(name, args)
    }
    assert any(p.startswith(str(temporary)) and "fm-chromium-" in p for p in written)
    strays = sorted(
        p for p in written if not p.startswith(allowed) and not p.startswith(ALLOWED_SYSTEM)
    )
    assert strays == []
    assert list(home.iterdir()) == []
    assert list(temporary.iterdir()) == []  # the profile and every temporary file are gone
