"""The process settings of a paced loop: the CPU it runs on, its memory locked in RAM, its
scheduling class. Each is asked for before the loop, applied for it, and undone after it.

[`process_settings`][finemotion.bench.process.process_settings] checks what is asked (a
[`ConfigError`][finemotion.errors.ConfigError] naming the bad value and what is allowed);
[`realtime_process`][finemotion.bench.process.realtime_process] applies it for a ``with``
block and restores the affinity, the memory lock and the scheduler on the way out, error or
not. What the system refuses (``mlockall`` without ``CAP_IPC_LOCK`` beyond
``RLIMIT_MEMLOCK``, ``SCHED_FIFO`` without ``CAP_SYS_NICE``) is not an error: the loop runs
without it, and the notes say what was refused and its errno.
"""

from __future__ import annotations

import ctypes
import errno
import os
import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass

from finemotion.errors import ConfigError

__all__ = ["PIN_LAST", "ProcessSettings", "process_settings", "realtime_process"]

PIN_LAST = "last"
"""``pin=PIN_LAST``: the last CPU the process may run on (CPU 0 takes most interrupts)."""
_MCL_CURRENT, _MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux


@dataclass(frozen=True, kw_only=True)
class ProcessSettings:
    """What a paced loop asks of the operating system.

    Attributes:
        cpu: the one CPU the loop's thread runs on (``None``: wherever the scheduler puts it).
        mlock: lock the process's memory in RAM (``mlockall(MCL_CURRENT | MCL_FUTURE)``), so
            that no page of it faults during the loop.
        fifo: the ``SCHED_FIFO`` priority of the loop's thread (``None``: the default
            time-sharing class).
    """

    cpu: int | None
    mlock: bool
    fifo: int | None


def process_settings(*, pin: int | str | None, mlock: bool, fifo: int | None) -> ProcessSettings:
    """The settings asked for, checked before any work.

    Args:
        pin: a CPU the process may run on (``os.sched_getaffinity``), `PIN_LAST`, or ``None``
            (no pinning). `PIN_LAST` pins where the system can (Linux), and does not elsewhere.
        mlock: lock the process's memory during the loop.
        fifo: a ``SCHED_FIFO`` priority, from ``os.sched_get_priority_min`` to ``_max``
            (1 to 99 on Linux), or ``None``.

    Raises:
        ConfigError: a CPU the process may not run on, a pin that is none of the above, a
            non-boolean ``mlock``, a priority out of range; or a pin or a priority on a
            system that has neither.
    """
    can_pin = hasattr(os, "sched_setaffinity")
    allowed = sorted(os.sched_getaffinity(0)) if can_pin else []
    cpu: int | None
    if pin is None:
        cpu = None
    elif isinstance(pin, str) and pin == PIN_LAST:
        cpu = allowed[-1] if allowed else None
    elif isinstance(pin, int) and not isinstance(pin, bool) and pin in allowed:
        cpu = pin
    else:
        cpus = ", ".join(str(c) for c in allowed) if allowed else "none: it cannot pin"
        raise ConfigError(
            f"pin must be a CPU this process may run on ({cpus}), {PIN_LAST!r} or None, got "
            f"{pin!r}",
            name="pin",
            value=pin,
        )
    if not isinstance(mlock, bool):
        raise ConfigError(f"mlock must be True or False, got {mlock!r}", name="mlock", value=mlock)
    if fifo is not None:
        if not hasattr(os, "SCHED_FIFO"):
            raise ConfigError(
                f"fifo must be None on {sys.platform} (no SCHED_FIFO), got {fifo!r}",
                name="fifo",
                value=fifo,
            )
        low, high = (
            os.sched_get_priority_min(os.SCHED_FIFO),
            os.sched_get_priority_max(os.SCHED_FIFO),
        )
        if isinstance(fifo, bool) or not isinstance(fifo, int) or not low <= fifo <= high:
            raise ConfigError(
                f"fifo must be a SCHED_FIFO priority from {low} to {high}, or None, got {fifo!r}",
                name="fifo",
                value=fifo,
            )
    return ProcessSettings(cpu=cpu, mlock=mlock, fifo=fifo)


def _refused(code: int) -> str:
    """``"refused: EPERM (Operation not permitted)"``."""
    return f"refused: {errno.errorcode.get(code, str(code))} ({os.strerror(code)})"


@contextmanager
def realtime_process(settings: ProcessSettings) -> Iterator[dict[str, str]]:
    """Apply ``settings`` for the ``with`` block, and undo them after it, error or not.

    Yields:
        What was applied, in words, for the run's summary: ``cpu`` (``"1"``, ``"not
        pinned"`` or why not), ``mlock`` (``"locked"``, ``"off"`` or ``"refused: ENOMEM
        (...)"``), ``scheduler`` (``"SCHED_FIFO 10"``, ``"SCHED_OTHER"`` or why not).
    """
    notes = {"cpu": "not pinned", "mlock": "off", "scheduler": "SCHED_OTHER"}
    with ExitStack() as undo:
        if settings.cpu is not None:
            before = os.sched_getaffinity(0)
            os.sched_setaffinity(0, {settings.cpu})
            undo.callback(os.sched_setaffinity, 0, before)
            notes["cpu"] = str(settings.cpu)
        if settings.mlock:
            notes["mlock"] = _lock_memory(undo)
        if settings.fifo is not None:
            notes["scheduler"] = _fifo(settings.fifo, undo)
        yield notes


def _lock_memory(undo: ExitStack) -> str:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``, with ``munlockall`` on ``undo``."""
    if not sys.platform.startswith("linux"):
        return f"not available on {sys.platform}"
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        return _refused(ctypes.get_errno())
    undo.callback(libc.munlockall)
    return "locked"


def _fifo(priority: int, undo: ExitStack) -> str:
    """``SCHED_FIFO`` at ``priority`` for the calling thread, with the old class on ``undo``."""
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as e:
        return f"SCHED_FIFO {_refused(e.errno or 0)}"
    undo.callback(os.sched_setscheduler, 0, policy, param)
    return f"SCHED_FIFO {priority}"
