"""Where a study's runs execute: the one executor layer of ``run``, ``reproduce``,
``campaign`` and ``bench``.

- ``"local"``: a spawn process pool on this machine. Its workers watch their parent and
  exit as soon as it is gone (even when it was killed), and it opens no network port.
- ``"serial"``: one run after the other in this process (no pool).
- ``"dask"``: a Dask ``LocalCluster`` bound to 127.0.0.1 only, its scratch space in a
  temporary directory removed afterwards.
- ``"tcp://host:port"`` / ``"tls://host:port"``: an existing Dask scheduler (its workers
  need finemotion installed).
- any ``concurrent.futures.Executor``, used as it is (and not shut down).
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from finemotion.errors import ConfigError, ExecutorError, FinemotionError

__all__ = ["EXECUTORS", "SerialExecutor", "check_executor", "check_workers", "open_executor"]

EXECUTORS = ("local", "serial", "dask")
"""The named executors; an address ``tcp://host:port`` / ``tls://host:port`` or any
``concurrent.futures.Executor`` is also accepted."""

DASK_CONNECT_TIMEOUT = 5.0
"""How long to try to reach a Dask scheduler's address before giving up [s]."""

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


def check_workers(max_workers: int | None) -> int:
    """The number of workers: ``max_workers``, or every core when ``None``.

    Raises:
        ConfigError: not an integer >= 1.
    """
    if max_workers is None:
        return os.cpu_count() or 1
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


@contextlib.contextmanager
def open_executor(spec: Any, max_workers: int | None = None) -> Iterator[cf.Executor]:
    """The executor ``spec`` (see the module), shut down and cleaned up on exit.

    Args:
        spec: ``"local"``, ``"serial"``, ``"dask"``, a Dask address, or an executor.
        max_workers: processes of ``"local"`` and ``"dask"`` (default: every core).

    Raises:
        ConfigError: an unknown executor (the options listed), a bad worker count.
        ExecutorError: a Dask address that cannot be reached.
        FinemotionError: Dask is not installed.
    """
    check_executor(spec, max_workers)
    if isinstance(spec, cf.Executor):
        yield spec
        return
    if spec == "serial":
        yield SerialExecutor()
        return
    workers = check_workers(max_workers)
    if spec == "local":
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

        with (
            dask.config.set(_QUIET_WORKERS),
            tempfile.TemporaryDirectory(prefix="finemotion-dask-") as scratch,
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
    try:
        client = Client(spec, timeout=f"{DASK_CONNECT_TIMEOUT:g}s")
    except (OSError, TimeoutError) as e:
        raise ExecutorError(
            f"cannot reach the Dask scheduler at {spec} within {DASK_CONNECT_TIMEOUT:g} s "
            f"({type(e).__name__}: {e}); start one (dask scheduler) or use --executor local"
        ) from e
    with client:
        yield client.get_executor()
