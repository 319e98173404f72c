"""Timing one call, or two interleaved, on a loaded machine: best of several repeats."""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["time_call", "time_pair"]


def _calls_per_repeat(fn: Callable[[], object], min_time: float) -> int:
    number = 1
    while True:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        if time.perf_counter() - start >= min_time:
            return number
        number *= 2


def _per_call(fn: Callable[[], object], number: int) -> float:
    start = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - start) / number


def time_call(fn: Callable[[], object], *, min_time: float = 0.05, repeat: int = 5) -> float:
    """Best-of-``repeat`` time of one call of ``fn`` [us], each repeat lasting >= ``min_time`` s."""
    number = _calls_per_repeat(fn, min_time)
    return min(_per_call(fn, number) for _ in range(repeat)) * 1e6


def time_pair(
    ours: Callable[[], object],
    bare: Callable[[], object],
    *,
    min_time: float = 0.05,
    repeat: int = 7,
) -> dict[str, float]:
    """Time ``ours`` against ``bare``, interleaved so that both see the same machine load.

    Returns:
        ``us`` and ``pinocchio_us`` (best of ``repeat``, per call [us]) and their ``ratio``.
    """
    n_ours = _calls_per_repeat(ours, min_time / 2)
    n_bare = _calls_per_repeat(bare, min_time / 2)
    best_ours = best_bare = float("inf")
    for _ in range(repeat):
        best_ours = min(best_ours, _per_call(ours, n_ours))
        best_bare = min(best_bare, _per_call(bare, n_bare))
    return {"us": best_ours * 1e6, "pinocchio_us": best_bare * 1e6, "ratio": best_ours / best_bare}
