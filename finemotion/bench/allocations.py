"""What a step of the paced loop allocates, under ``tracemalloc``.

[`step_allocations`][finemotion.bench.allocations.step_allocations] measures a Python control
step (``step(t, q, v, z)``) and its plant, and
[`tick_allocations`][finemotion.bench.allocations.tick_allocations] the compiled real-time step
([`TickedControl`][finemotion.bench.ticked.TickedControl]), by replaying logged periods: for
each, the most bytes traced memory rose above where it was before the step (its peak), for
the control step and for the period's plant steps. ``tracemalloc`` is too slow to leave on
during the paced run itself.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np

from finemotion._validation import FloatArray
from finemotion.bench.ticked import Advance, TickedControl
from finemotion.loop import Arm, ControlStep

__all__ = ["NOT_MEASURED", "step_allocations", "tick_allocations"]

NOT_MEASURED: dict[str, float] = {
    "steps": 0,
    "control_peak_bytes": math.nan,
    "control_peak_bytes_max": math.nan,
    "plant_peak_bytes": math.nan,
}


class _Traced:
    """``tracemalloc`` on for a ``with`` block (a caller's tracing, ``python -X
    tracemalloc``, stays on), and the most bytes traced memory rose above where it was
    between ``begin`` and ``peak``. The mark is kept in an array made before, so that the
    measure itself leaves no object alive in between."""

    def __init__(self) -> None:
        self._mark = np.zeros(1)
        self._already = False

    def __enter__(self) -> _Traced:
        self._already = tracemalloc.is_tracing()
        if not self._already:
            tracemalloc.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._already:
            tracemalloc.stop()

    def begin(self) -> None:
        self._mark[0] = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()

    def peak(self) -> float:
        return tracemalloc.get_traced_memory()[1] - float(self._mark[0])


def _spread_bytes(control: FloatArray, plant: FloatArray) -> dict[str, float]:
    return {
        "steps": int(control.size),
        "control_peak_bytes": float(np.median(control)),
        "control_peak_bytes_max": float(control.max()),
        "plant_peak_bytes": float(np.median(plant)),
    }


def step_allocations(
    step: ControlStep,
    arm: Arm,
    times: FloatArray,
    logs: dict[str, FloatArray],
    substeps: int,
    steps: int,
) -> dict[str, float]:
    """Bytes the controller's step (with its Euler step of ``z``) and the period's plant
    steps allocate, under ``tracemalloc``, replaying the first ``steps`` periods from the
    logged states (the step is a function of them), after one unrecorded pass on the first."""
    if steps == 0:
        return dict(NOT_MEASURED)
    stamps = times.tolist()
    dt = stamps[1]
    held = substeps * dt
    control = np.empty(steps)
    plant_peak = np.empty(steps)
    with _Traced() as traced:
        for k in range(-1, steps):  # the first period twice: the interpreter's first pass
            i = max(k, 0) * substeps
            q, v, z = logs["q"][i], logs["v"][i], logs["z"][i]  # z at the sampling instant
            traced.begin()
            command, z_dot = step(stamps[i], q, v, z)
            z_next = z + held * z_dot
            held_bytes = traced.peak()
            tau = command.tau
            del command, z_dot, z_next
            traced.begin()
            for j in range(substeps):
                stepped = arm.advance(stamps[i + j], q, v, tau, dt)
                q, v = stepped.q, stepped.v
            if k >= 0:
                control[k], plant_peak[k] = held_bytes, traced.peak()
    return _spread_bytes(control, plant_peak)


def tick_allocations(
    replay: TickedControl,
    warm: TickedControl,
    advance: Advance,
    times: FloatArray,
    logs: dict[str, FloatArray],
    substeps: int,
    steps: int,
) -> dict[str, float]:
    """Bytes the compiled control step (the reading copied into the step's buffers, one
    tick) and the period's plant steps allocate, under ``tracemalloc``, replaying the first
    ``steps`` periods from the logged states on a fresh step (``replay``), after one period
    on ``warm`` through the same lines (the interpreter's first pass keeps 24 B)."""
    if steps == 0:
        return dict(NOT_MEASURED)
    stamps = times.tolist()
    dt = stamps[1]
    control = np.empty(steps)
    plant_peak = np.empty(steps)
    copy = np.copyto
    with _Traced() as traced:
        for k in range(-1, steps):
            step = warm if k < 0 else replay
            q_in, v_in, tick, command = step.q_in, step.v_in, step.realtime.tick, step.command
            i = max(k, 0) * substeps
            q, v = logs["q"][i], logs["v"][i]
            traced.begin()
            copy(q_in, q)
            copy(v_in, v)
            tick()
            held = traced.peak()
            traced.begin()
            for j in range(substeps):
                q, v = advance(stamps[i + j], q, v, command, dt)
            if k >= 0:
                control[k], plant_peak[k] = held, traced.peak()
    return _spread_bytes(control, plant_peak)
