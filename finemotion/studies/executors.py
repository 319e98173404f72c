"""Where a study's runs execute: the one executor layer of ``run``, ``reproduce``,
``campaign`` and ``bench``.

- ``"local"``: a spawn process pool on this machine. Its workers watch their parent and
  exit as soon as it is gone (even when it was killed), and it opens no network port.
  Its processes, and the ``"dask"`` cluster's, are capped at the CPUs this process may use
  and at the number of tasks (`usable_workers`); a cap on a count that was given is logged.
- ``"serial"``: one run after the other in this process (no pool).
- ``"dask"``: a Dask ``LocalCluster`` bound to 127.0.0.1 only, its scratch space in a
  temporary directory removed afterwards.
- ``"tcp://host:port"`` / ``"tls://host:port"``: an existing Dask scheduler (its workers
  need finemotion installed). An address that does not answer as a Dask scheduler within
  ``DASK_CONNECT_TIMEOUT`` (5 s), whether nothing listens there, a server that never
  answers the handshake or one that sends other bytes, is an ``ExecutorError``.
- any ``concurrent.futures.Executor``, used as it is (and not shut down).
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from finemotion.errors import ConfigError, ExecutorError, FinemotionError

logger = logging.getLogger(__name__)

__all__ = [
    "EXECUTORS",
    "SerialExecutor",
    "check_executor",
    "check_workers",
    "open_executor",
    "usable_cpus",
    "usable_workers",
]

EXECUTORS = ("local", "serial", "dask")
"""The named executors; an address ``tcp://host:port`` / ``tls://host:port`` or any
``concurrent.futures.Executor`` is also accepted."""

DASK_CONNECT_TIMEOUT = 5.0
"""How long a Dask address has to answer as a scheduler (connection, handshake and a first
request) before it is refused [s]."""

_QUIET_WORKERS = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "5s",
}
"""Dask settings of the ``"dask"`` executor's cluster: a worker's statistical profiler and
its fast monitors share the GIL with the simulation and slow a CPU-bound simulation by up to half
(measured on the paper task); studies need neither."""


class SerialExecutor(cf.Executor):
    """Runs each submitted call at once, in this process: ``executor="serial"``."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        future: cf.Future[Any] = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as e:  # handed to the caller through the future, as a pool does
            future.set_exception(e)
        return future


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the system has one)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # pragma: no cover - macOS and Windows have no affinity
        return os.cpu_count() or 1


def usable_workers(max_workers: int | None, tasks: int | None = None) -> int:
    """The processes of a pool on this machine: ``max_workers`` (default: every usable CPU),
    at most the CPUs this process may use and at most ``tasks`` (when known, and >= 1).

    A ``max_workers`` that is lowered is logged (a warning of this module's logger, which the
    command line prints): more processes than CPUs only share them, and more than tasks idle.

    Raises:
        ConfigError: ``max_workers`` is not an integer >= 1.
    """
    asked = check_workers(max_workers)
    cpus = usable_cpus()
    workers = min(asked, cpus)
    if tasks is not None:
        workers = max(1, min(workers, tasks))
    if max_workers is not None and workers < max_workers:
        why = (
            "the CPUs this process may use"
            if workers == cpus
            else f"the {tasks} task{'s' if tasks != 1 else ''} to run"
        )
        logger.warning("workers (--workers) %d capped at %d (%s)", max_workers, workers, why)
    return workers


def check_workers(max_workers: int | None) -> int:
    """The number of workers asked for: ``max_workers``, or every usable CPU when ``None``.

    Raises:
        ConfigError: not an integer >= 1.
    """
    if max_workers is None:
        return usable_cpus()
    if not (
        isinstance(max_workers, int) and not isinstance(max_workers, bool) and max_workers >= 1
    ):
        raise ConfigError(
            f"workers must be an integer >= 1 (or None for every core), got {max_workers!r}",
            name="workers",
            value=max_workers,
        )
    return max_workers


def check_executor(spec: Any, max_workers: int | None = None) -> None:
    """Refuse an unknown executor or a bad worker count before anything starts.

    Raises:
        ConfigError: naming the value and the options.
    """
    if isinstance(spec, cf.Executor):
        return
    check_workers(max_workers)
    if spec in EXECUTORS or (isinstance(spec, str) and spec.startswith(("tcp://", "tls://"))):
        return
    raise ConfigError(
        f"executor must be one of {EXECUTORS}, an address tcp://host:port or "
        f"tls://host:port, or a concurrent.futures.Executor, got {spec!r}",
        name="executor",
        value=spec,
    )


def watch_parent(parent: int) -> None:
    """In a pool worker: exit as soon as the parent process ``parent`` is gone."""

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(0)
            time.sleep(0.2)

    threading.Thread(target=watch, daemon=True, name="finemotion-watch-parent").start()


def _check_scheduler(address: str) -> None:
    """Refuse, within ``DASK_CONNECT_TIMEOUT``, an address that is not a Dask scheduler.

    ``distributed.Client`` bounds only the TCP connection by its timeout: a server that
    accepts it and never answers the handshake (an HTTP server) holds it forever, and one
    that answers other bytes makes Dask read them as a frame's length. So the address is
    asked for its identity first, the whole exchange under one deadline, in a thread of
    its own (the caller may be inside an event loop).

    Raises:
        ExecutorError: nothing answered in time, or not as a Dask scheduler.
    """
    from distributed.comm import connect
    from distributed.security import Security

    async def identify() -> Any:
        # Connection attempts end before the deadline, so that a TimeoutError is a
        # connection made that got no Dask handshake; the deadline leaves room, within
        # DASK_CONNECT_TIMEOUT, for the imports and the event loop's start and end.
        comm = await connect(
            address,
            timeout=0.8 * DASK_CONNECT_TIMEOUT,
            **Security().get_connection_args("client"),
        )
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    answer: dict[str, Any] = {}

    def probe() -> None:
        try:
            answer["identity"] = asyncio.run(
                asyncio.wait_for(identify(), 0.9 * DASK_CONNECT_TIMEOUT)
            )
        except BaseException as e:  # any failure of the exchange is the address's answer
            answer["error"] = e

    thread = threading.Thread(target=probe, daemon=True, name="finemotion-dask-probe")
    thread.start()
    thread.join(DASK_CONNECT_TIMEOUT)
    error = answer.get("error")
    identity = answer.get("identity")
    if isinstance(identity, dict) and identity.get("type") == "Scheduler":
        return
    if "identity" in answer:
        why = f"it answered, but not as a Dask scheduler: {str(identity)[:200]}"
    elif error is None or isinstance(error, TimeoutError):
        why = "it accepted the connection but gave no Dask handshake"
    elif isinstance(error, OSError):
        why = f"{type(error).__name__}: {error}"
    else:
        why = f"it answered, but not as a Dask scheduler ({type(error).__name__}: {error})"
    raise ExecutorError(
        f"cannot reach the Dask scheduler at {address} within {DASK_CONNECT_TIMEOUT:g} s "
        f"({why}); start one (dask scheduler) or use --executor local"
    ) from error


@contextlib.contextmanager
def open_executor(
    spec: Any, max_workers: int | None = None, *, tasks: int | None = None
) -> Iterator[cf.Executor]:
    """The executor ``spec`` (see the module), shut down and cleaned up on exit.

    Args:
        spec: ``"local"``, ``"serial"``, ``"dask"``, a Dask address, or an executor.
        max_workers: processes of ``"local"`` and ``"dask"`` (default: every usable CPU),
            capped by `usable_workers`.
        tasks: how many futures will be submitted, if known: no more processes start.

    Raises:
        ConfigError: an unknown executor (the options listed), a bad worker count.
        ExecutorError: a Dask address that does not answer as a Dask scheduler within
            ``DASK_CONNECT_TIMEOUT`` (5 s).
        FinemotionError: Dask is not installed.
    """
    check_executor(spec, max_workers)
    if isinstance(spec, cf.Executor):
        yield spec
        return
    if spec == "serial":
        yield SerialExecutor()
        return
    if spec == "local":
        workers = usable_workers(max_workers, tasks)
        pool = cf.ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=watch_parent,
            initargs=(os.getpid(),),
        )
        try:
            yield pool
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError as e:  # pragma: no cover - the dask extra is installed in CI
        raise FinemotionError(
            "Dask is needed for this executor: pip install 'finemotion[dask]'"
        ) from e
    if spec == "dask":
        import dask

        workers = usable_workers(max_workers, tasks)
        with (
            tempfile.TemporaryDirectory(prefix="finemotion-dask-") as scratch,
            # Every part of the cluster (the nannies' lock files too) keeps to the scratch.
            dask.config.set({**_QUIET_WORKERS, "temporary-directory": scratch}),
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
                worker_dashboard_address=None,
                local_directory=scratch,
            ) as cluster,
            Client(cluster) as client,
        ):
            yield client.get_executor()
        return
    _check_scheduler(spec)
    try:
        client = Client(spec, timeout=f"{DASK_CONNECT_TIMEOUT:g}s")
    except Exception as e:  # it was a scheduler a moment ago: any failure is the executor's
        raise ExecutorError(
            f"cannot reach the Dask scheduler at {spec} within {DASK_CONNECT_TIMEOUT:g} s "
            f"({type(e).__name__}: {e}); start one (dask scheduler) or use --executor local"
        ) from e
    with client:
        yield client.get_executor()
