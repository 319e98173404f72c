"""A simulated Franka FR3 for the tests: franka-sim's FCI server on 127.0.0.1:1337.

``with franka_sim() as sim:`` builds (once) the simulator's own venv at
``<checkout>/.franka-sim-venv`` with ``tests/franka_sim/make-venv`` (franka-sim pins
numpy 1.26 and mujoco 3.2, which this project's environment cannot hold), starts
``tests/franka_sim/serve.py`` from it, waits for its ``ready`` line and yields a
:class:`FrankaSim`; pylibfranka connects with ``Robot(sim.host, RealtimeConfig.kIgnore)``.
The server is offline (franky-sim's bundled FR3 MJCF, no git fetch), has every socket on
127.0.0.1, enforces the communication constraints and the motion limits, cancels gravity
itself (commands must not contain it) and dies with the process that started it. On exit
the server is stopped by its PID (SIGTERM, then SIGKILL on its process group after 10 s)
and checked to be gone. Port 1337 is fixed by libfranka, so one server at a time per
machine.
"""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import psutil

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent / "franka_sim"
MAKE_VENV = HERE / "make-venv"
SERVE = HERE / "serve.py"
VENV = REPO / ".franka-sim-venv"
HOST = "127.0.0.1"
PORT = 1337
LOOPBACK = ("127.0.0.1", "::1")
READY_TIMEOUT_S = 60.0
STOP_GRACE_S = 10.0


class FrankaSimError(RuntimeError):
    """The simulator could not be built, did not come up, or did not go away."""


def sim_venv(venv: Path = VENV) -> Path:
    """The python of the simulator's venv, built by ``make-venv`` if missing or stale."""
    try:
        done = subprocess.run(
            ["bash", str(MAKE_VENV), str(venv)],
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            timeout=900,
            check=False,
        )
    except subprocess.TimeoutExpired as e:
        raise FrankaSimError(f"make-venv {venv} took more than {e.timeout:.0f} s") from None
    if done.returncode != 0:
        raise FrankaSimError(
            f"make-venv {venv} failed (exit {done.returncode}):\n{done.stderr[-4000:]}"
        )
    python = Path(done.stdout.strip().splitlines()[-1]) / "bin" / "python"
    if not python.exists():
        raise FrankaSimError(f"make-venv printed {done.stdout!r}, but {python} does not exist")
    return python


class Socket(NamedTuple):
    """One socket of the server: ``proto`` is tcp, udp, tcp6 or udp6; ``local`` (ip, port)."""

    proto: str
    local: tuple[str, int]


@dataclass
class FrankaSim:
    """A running simulator, as handed out by :func:`franka_sim`."""

    host: str
    port: int
    pid: int
    log_path: Path
    process: subprocess.Popen[bytes] = field(repr=False)

    def sockets(self) -> list[Socket]:
        """The server's internet sockets and their local addresses, now."""
        proc = psutil.Process(self.pid)
        connections = getattr(proc, "net_connections", None) or proc.connections
        out = []
        for c in connections(kind="inet"):
            proto = "tcp" if c.type == socket.SOCK_STREAM else "udp"
            if c.family == socket.AF_INET6:
                proto += "6"
            out.append(Socket(proto, (c.laddr.ip, c.laddr.port) if c.laddr else ("", 0)))
        return sorted(out)

    def off_loopback(self) -> list[Socket]:
        """The server's sockets that are not bound to a loopback address (should be none)."""
        return [s for s in self.sockets() if s.local[0] not in LOOPBACK]

    def log(self) -> str:
        """Everything the server has logged so far (its stderr)."""
        return self.log_path.read_text(errors="replace")


def _tail(path: Path, n: int = 4000) -> str:
    try:
        return path.read_text(errors="replace")[-n:]
    except OSError:
        return "(no log)"


def _wait_ready(proc: subprocess.Popen[bytes], timeout: float) -> str:
    """The server's ready line, or raise when it exits or the timeout passes first."""
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout
    buf = b""
    while b"\n" not in buf:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise FrankaSimError(f"franka-sim was not ready within {timeout:.0f} s")
        readable, _, _ = select.select([fd], [], [], min(remaining, 0.5))
        if readable:
            chunk = os.read(fd, 4096)
            if not chunk:
                proc.wait(timeout=5)
                raise FrankaSimError(f"franka-sim exited (status {proc.returncode}) before ready")
            buf += chunk
    return buf.split(b"\n", 1)[0].decode(errors="replace")


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """SIGTERM by PID, SIGKILL on the process group after STOP_GRACE_S; check it is gone."""
    pid = proc.pid
    if proc.poll() is None:
        with suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
        with suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=STOP_GRACE_S)
    # Whatever is left of its process group (its own, start_new_session: pgid == pid).
    with suppress(ProcessLookupError):
        os.killpg(pid, signal.SIGKILL)
    proc.wait(timeout=10)
    try:
        os.killpg(pid, 0)
    except ProcessLookupError:
        pass
    else:
        raise FrankaSimError(f"franka-sim's process group {pid} is still alive")
    assert proc.returncode is not None, f"franka-sim (pid {pid}) was not reaped"
    assert not psutil.pid_exists(pid), f"franka-sim (pid {pid}) is still running"


@contextmanager
def franka_sim(*args: str, timeout: float = READY_TIMEOUT_S) -> Iterator[FrankaSim]:
    """Run the simulated FR3 for the duration of the block (``args`` go to serve.py:
    ``--hand``, ``--gripper``)."""
    python = sim_venv()
    fd, log_name = tempfile.mkstemp(prefix="franka-sim-", suffix=".log")
    log_path = Path(log_name)
    try:
        proc = subprocess.Popen(
            [str(python), str(SERVE), "--parent-pid", str(os.getpid()), *args],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=fd,
            start_new_session=True,
            close_fds=True,
        )
    finally:
        os.close(fd)
    clean = False
    try:
        try:
            line = _wait_ready(proc, timeout)
        except FrankaSimError as e:
            raise FrankaSimError(f"{e}; its log ({log_path}):\n{_tail(log_path)}") from None
        assert proc.stdout is not None
        proc.stdout.close()  # serve.py writes nothing more to it
        want = f"ready {HOST}:{PORT} pid={proc.pid}"
        if line != want:
            raise FrankaSimError(f"franka-sim said {line!r}, not {want!r}")
        sim = FrankaSim(host=HOST, port=PORT, pid=proc.pid, log_path=log_path, process=proc)
        yield sim
        crashed = proc.poll()
        if crashed is not None:
            raise FrankaSimError(
                f"franka-sim exited (status {crashed}) during the test; its log:\n{_tail(log_path)}"
            )
        clean = True
    finally:
        _stop(proc)
        if clean and proc.returncode != 0:
            raise FrankaSimError(
                f"franka-sim did not stop cleanly on SIGTERM (status {proc.returncode}); "
                f"its log ({log_path}):\n{_tail(log_path)}"
            )
        if clean:
            log_path.unlink(missing_ok=True)


if __name__ == "__main__":  # manual use: serve until Ctrl+C
    with franka_sim(*sys.argv[1:]) as running:
        print(f"franka-sim on {running.host}:{running.port}, pid {running.pid}", flush=True)
        with suppress(KeyboardInterrupt):
            signal.pause()
