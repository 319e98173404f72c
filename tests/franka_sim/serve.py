"""Serve a simulated Franka FR3 on 127.0.0.1:1337, loopback only and offline.

Run by the python of the venv ``tests/franka_sim/make-venv`` builds (franka-sim 1.1.7,
a MuJoCo FR3 speaking the FCI protocol v10, beside franky-sim 1.0.4 for its bundled FR3
MJCF)::

    .franka-sim-venv/bin/python tests/franka_sim/serve.py [--parent-pid PID] [--hand] [--gripper]

What it adds to franka-sim, without touching its installed files:

* every socket the process opens is on 127.0.0.1. franka-sim binds its FCI listener and
  its gripper listener to 0.0.0.0 by default and leaves its UDP state socket unbound,
  so that the kernel binds it to INADDR_ANY at the first ``sendto``. Here the listener is
  given ``host="127.0.0.1"`` and ``socket.socket`` is replaced, before franka-sim is
  imported, by a subclass that turns a bind to ""/0.0.0.0 into 127.0.0.1 (:: into ::1)
  and binds a socket that is still unbound to (127.0.0.1, 0) before it sends, connects,
  receives or listens;
* the model is franky-sim's FR3 MJCF (MuJoCo Menagerie ``franka_fr3``), given to
  franka-sim through ``$FR3_MJCF``, so franka-sim never fetches its own with git. The
  bundled file names a mesh directory that is not in the wheel (``assets``, the meshes are
  in ``meshes``) and carries a Franka Hand, so a derived copy is written into the venv
  with the real mesh directory and, unless ``--hand``, without the hand, to match the
  hand-less FR3 URDF the server hands to clients (``GetRobotModel``);
* enforcement on, as on the real robot: communication constraints (20 lost cycles abort
  with ``communication_constraints_violation``) and motion limits (torque rate, joint
  limits...). No viewer. The gripper server is off unless ``--gripper`` (then also on
  127.0.0.1, port 1338);
* it dies with its parent: ``PR_SET_PDEATHSIG`` = SIGKILL, so a killed test run cannot
  leave it holding port 1337 (the signal follows the death of the parent *thread* that
  started it). ``--parent-pid`` closes the race of a parent that died before that was
  set;
* one line ``ready 127.0.0.1:1337 pid=<pid>`` on stdout, flushed, once the listener is up
  and the physics is stepping; afterwards stdout goes to stderr, so an unread pipe can
  never stall the 1 kHz loops. The log is on stderr;
* SIGTERM (or SIGINT) stops it cleanly through franka-sim's own bounded shutdown, exit
  status 0.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib.util
import logging
import os
import signal
import socket
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

HOST = "127.0.0.1"
PORT = 1337  # fixed by libfranka / pylibfranka
GRIPPER_PORT = 1338
PR_SET_PDEATHSIG = 1
READY_TIMEOUT_S = 120.0


def die_with_parent(parent_pid: int | None) -> None:
    """SIGKILL this process when the thread that started it exits."""
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"prctl(PR_SET_PDEATHSIG): {os.strerror(err)}")
    if parent_pid is not None and os.getppid() != parent_pid:
        # The parent died before the death signal was armed: nobody will stop us.
        os._exit(1)


_WILDCARD = {socket.AF_INET: ("", "0.0.0.0"), socket.AF_INET6: ("", "::")}
_LOOPBACK = {socket.AF_INET: HOST, socket.AF_INET6: "::1"}


class LoopbackSocket(socket.socket):
    """A ``socket.socket`` that can only ever be bound to the loopback address."""

    def _loopback(self, address):
        wildcard = _WILDCARD.get(self.family, ())
        if isinstance(address, tuple) and address and address[0] in wildcard:
            return (_LOOPBACK[self.family], *address[1:])
        return address

    def _ensure_bound(self) -> None:
        # Called at 1 kHz on the state socket: one attribute look-up once it is bound.
        if getattr(self, "_on_loopback", False) or self.family not in _WILDCARD:
            return
        try:
            port = self.getsockname()[1]
        except OSError:
            return  # closed: let the call itself fail as it would have
        if port == 0:
            super().bind((_LOOPBACK[self.family], 0))
        self._on_loopback = True

    def bind(self, address):
        super().bind(self._loopback(address))
        self._on_loopback = True

    def listen(self, *args):
        self._ensure_bound()
        return super().listen(*args)

    def connect(self, address):
        self._ensure_bound()
        return super().connect(address)

    def connect_ex(self, address):
        self._ensure_bound()
        return super().connect_ex(address)

    def sendto(self, *args):
        self._ensure_bound()
        return super().sendto(*args)

    def sendmsg(self, *args):
        self._ensure_bound()
        return super().sendmsg(*args)

    def recvfrom(self, *args):
        self._ensure_bound()
        return super().recvfrom(*args)

    def recvfrom_into(self, *args):
        self._ensure_bound()
        return super().recvfrom_into(*args)


def confine_sockets_to_loopback() -> None:
    """Make every ``socket.socket(...)`` made from now on a :class:`LoopbackSocket`."""
    socket.socket = LoopbackSocket  # type: ignore[misc]


def franky_assets() -> Path:
    spec = importlib.util.find_spec("franky_sim")
    if spec is None or spec.origin is None:
        raise SystemExit("serve.py: franky_sim is not installed in this venv (run make-venv)")
    assets = Path(spec.origin).resolve().parent / "assets"
    if not (assets / "fr3.xml").is_file() or not (assets / "meshes").is_dir():
        raise SystemExit(f"serve.py: no FR3 MJCF with meshes under {assets}")
    return assets


HAND_ONLY_SECTIONS = ("tendon", "equality", "keyframe")


def fr3_mjcf(with_hand: bool) -> Path:
    """A copy of franky-sim's FR3 MJCF that loads: real mesh directory, hand optional."""
    assets = franky_assets()
    tree = ET.parse(assets / "fr3.xml")
    root = tree.getroot()
    root.find("compiler").set("meshdir", str(assets / "meshes"))
    if not with_hand:
        link7 = root.find(".//body[@name='fr3_link7']")
        hand = link7.find("body[@name='hand']")
        link7.remove(hand)
        actuators = root.find("actuator")
        for general in actuators.findall("general[@name='hand']"):
            actuators.remove(general)
        # The finger tendon and coupling, and the 9-dof home keyframe, name the hand.
        for tag in HAND_ONLY_SECTIONS:
            for section in root.findall(tag):
                root.remove(section)
    name = "fr3.xml" if not with_hand else "fr3_hand.xml"
    out_dir = Path(sys.prefix) / "franka-sim-fr3"
    out_dir.mkdir(exist_ok=True)
    out = out_dir / name
    staging = out_dir / f".{name}.{os.getpid()}"
    tree.write(staging, encoding="unicode")
    os.replace(staging, out)
    return out


def listening(port: int) -> bool:
    """Whether 127.0.0.1:``port`` is in LISTEN state (from /proc/net/tcp)."""
    want = f"0100007F:{port:04X}"
    with open("/proc/net/tcp") as table:
        return any(
            fields[1] == want and fields[3] == "0A"
            for fields in (line.split() for line in list(table)[1:])
        )


def announce_when_ready(server, stopping: threading.Event) -> None:
    deadline = time.monotonic() + READY_TIMEOUT_S
    while not stopping.is_set() and time.monotonic() < deadline:
        if (
            server.running
            and server.server_socket is not None
            and getattr(server.physics_sim, "running", False)
            and listening(server.port)
        ):
            print(f"ready {HOST}:{server.port} pid={os.getpid()}", flush=True)
            # From now on nothing reads stdout: send it where the log goes.
            sys.stdout.flush()
            os.dup2(2, 1)
            return
        time.sleep(0.02)
    if not stopping.is_set():
        print(f"serve.py: not ready after {READY_TIMEOUT_S:.0f} s", file=sys.stderr, flush=True)
        os.kill(os.getpid(), signal.SIGTERM)


#: Logged once a second each while no client is connected (the accept loop's timeout).
IDLE_CHATTER = ("Server ready for new client connection...", "Robot state initialized")


def quiet_idle_accept_loop(record: logging.LogRecord) -> bool:
    return record.getMessage() not in IDLE_CHATTER


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--parent-pid", type=int, default=None, help="exit at once unless this is still our parent"
    )
    parser.add_argument(
        "--hand",
        action="store_true",
        help="keep franky-sim's Franka Hand on the arm (default: bare FR3)",
    )
    parser.add_argument(
        "--gripper",
        action="store_true",
        help=f"also serve the gripper protocol on {HOST}:{GRIPPER_PORT}",
    )
    args = parser.parse_args(argv)

    die_with_parent(args.parent_pid)
    confine_sockets_to_loopback()
    os.environ["FR3_MJCF"] = str(fr3_mjcf(with_hand=args.hand))
    for var in ("FRANKA_SIM_ENFORCE_COMM_CONSTRAINTS", "FRANKA_SIM_ENFORCE_MOTION_LIMITS"):
        os.environ[var] = "1"
    os.environ.pop("FRANKA_HAND_MJCF", None)

    logging.basicConfig(
        level=logging.INFO,
        stream=sys.stderr,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    logging.getLogger("numba").setLevel(logging.WARNING)
    for handler in logging.getLogger().handlers:
        handler.addFilter(quiet_idle_accept_loop)

    from franka_sim.franka_sim_server import FrankaSimServer
    from franka_sim.run_server import _shutdown

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    signal.signal(signal.SIGINT, interrupt)

    server = FrankaSimServer(
        host=HOST,
        port=PORT,
        enable_vis=False,
        enable_gripper=args.gripper,
        physics="mujoco",
        enforce_comm_constraints=True,
        enforce_motion_limits=True,
    )
    stopping = threading.Event()
    watcher = threading.Thread(
        target=announce_when_ready, args=(server, stopping), name="ready", daemon=True
    )
    watcher.start()
    try:
        server.start()  # blocks: the physics loop runs in this thread
    except KeyboardInterrupt:
        logging.getLogger(__name__).info("SIGTERM/SIGINT: shutting down")
    finally:
        stopping.set()
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _shutdown(server)
    return 0


if __name__ == "__main__":
    sys.exit(main())
