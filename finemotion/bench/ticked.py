"""The paced loop on the compiled real-time step: no allocation in the control step.

[`TickedControl`][finemotion.bench.ticked.TickedControl] is the extension's real-time step
(``finemotion._step.Realtime``, the one ``finemotion drive`` ticks on an arm) with a guard
that guards nothing: every buffer is allocated when it is built, the reading is copied into
its input buffers, ``tick()`` steps the law and moves ``z`` one Euler step on, and the
command is a view of its output. [`run_ticked`][finemotion.bench.ticked.run_ticked] runs
the sampled loop of [`finemotion.loop`][finemotion.loop] on it::

    for each period k:                                    t_i = times[i], i = k * substeps
        clock.wait(k)
        q_in <- q; v_in <- v; tick()                       (the law, z += T z_dot)
        clock.controlled(k)
        for each of the period's substeps plant steps:
            q, v = advance(t_i, q, v, command, h)
            |v| <= max_velocity, else SimulationDivergedError
        clock.ended(k)

and a last tick at the last instant. The law, its samples of the desired motion and the
Euler step of ``z`` are those of ``simulate``'s compiled run, so the rows
[`TickedRows.stack`][finemotion.bench.ticked.TickedRows.stack] gives are its rows.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.drive import STOPS
from finemotion.dynamics import indefinite_model_error
from finemotion.errors import FinemotionError, SimulationDivergedError

if TYPE_CHECKING:
    from finemotion.controllers.controller import Controller
    from finemotion.loop import Clock

__all__ = ["TickedControl", "TickedRows", "run_ticked"]

Advance = Callable[
    [float, FloatArray, FloatArray, FloatArray, float], tuple[FloatArray, FloatArray]
]
"""``advance(t, q, v, tau, h) -> (q, v)``: the compiled plant step (``CompiledRun.advance``)."""

_LAW = STOPS.index("law")


class TickedControl:
    """The extension's real-time step of ``controller`` at the sampling ``instants``, with a
    guard that guards nothing (no limits, no rate limit, no gravity taken out, an infinite
    envelope): what leaves is the law's torque.

    Args:
        step: the extension (``finemotion._step``).
        controller: the controller, with a compiled form (``controller.compiled()``) and no
            front end.
        instants: the sampling instants, one tick each, shape (ticks,) [s].
        held: the Euler step of ``z`` per tick, the control period [s].

    Attributes:
        realtime: the extension's ``Realtime``.
        q_in: its reading buffer for the joint positions, a writable view, (nq,).
        v_in: the joint velocities', (nv,).
        command: its output, the torque to hold, a view, (nv,) [N m].
    """

    def __init__(self, step: Any, controller: Controller, instants: FloatArray, held: float):
        self.controller = controller
        nv = controller.model.nv
        guard = step.Guard()  # its envelope is infinite by default; no limits
        guard.initial = np.zeros(nv)
        samples = controller.trajectory.sample(instants)
        self.realtime = step.Realtime(
            controller.model.model,
            controller.compiled(),
            None,
            guard,
            controller.init(),
            float(held),
            samples.q,
            samples.v,
            samples.a,
            np.zeros((instants.size, 3)),  # the tool's points: no envelope to measure them
        )
        self.q_in = self.realtime.q_in
        self.v_in = self.realtime.v_in
        self.command = self.realtime.command

    def stopped(self, code: int, t: float, q: FloatArray) -> FinemotionError:
        """The error of a tick that returned ``code`` at ``(t, q)``, as the Python step
        raises it where it can: a singular constraint, an indefinite model; else why the
        tick stopped (a non-finite reading or torque), as a divergence at ``t``."""
        realtime = self.realtime
        value = float(realtime.stop_value)
        if code == _LAW and realtime.law_error == "singular":
            constraint = self.controller.constraint
            if constraint is not None:
                return constraint.singular_error(q, value)
        if code == _LAW and realtime.law_error == "indefinite":
            # The tick's value is the smallest LDL^T pivot, the one the message names.
            return indefinite_model_error(q, np.array([value]))
        reason = {
            "non_finite_reading": "non-finite state",
            "non_finite_command": "non-finite torque",
            "end": "past the last tick",
        }.get(STOPS[code], f"the law stopped ({realtime.law_error})")
        return SimulationDivergedError(
            f"the compiled step stopped at t = {t:.6g} s: {reason}", time=t, reason=reason
        )


class TickedRows:
    """The plant's rows of a ticked run (``t``, ``q``, ``v``), in arrays sized before it.

    Args:
        times: the plant steps' times, (rows,) [s].
        nq: joint positions per row.
        nv: joint velocities per row.
    """

    def __init__(self, times: FloatArray, nq: int, nv: int) -> None:
        self.t = times
        self.q = np.empty((times.size, nq))
        self.v = np.empty((times.size, nv))
        self.count = 0

    def stack(self, control: TickedControl, substeps: int, multipliers: int) -> dict[str, Any]:
        """The logged rows as [`RunLog.stack`][finemotion.loop.RunLog.stack] gives them: the
        command of each tick held over its period's rows, ``z`` (and its estimate) of the
        tick at the sampling instant and of the next tick at the period's other rows."""
        n = self.count
        logs = control.realtime.logs()
        after = np.asarray(control.realtime.state)  # z after the last tick
        z = np.vstack([logs["z"], after])
        theta = np.vstack([logs["theta"], control.controller.theta_hat(after)])
        row = np.arange(n)
        tick = row // substeps
        state_of = np.where(row % substeps == 0, tick, tick + 1)
        out = {"t": self.t[:n], "q": self.q[:n], "v": self.v[:n], "z": z[state_of]}
        out["theta"] = theta[state_of]
        for name in ("tau", "S", "e", "lam", "u", "cond"):
            out[name] = logs[name][tick]
        out["plant_lam"] = np.zeros((n, multipliers))
        out["contact"] = np.zeros((n, 3))
        return out


def run_ticked(
    control: TickedControl,
    q: FloatArray,
    v: FloatArray,
    *,
    substeps: int,
    h: float,
    advance: Advance,
    rows: TickedRows,
    max_velocity: float,
    clock: Clock,
) -> None:
    """The sampled loop on ``control`` from ``(q, v)`` at ``rows.t[0]`` (see the module);
    every plant row written into ``rows``.

    Raises:
        SimulationDivergedError: a joint speed beyond ``max_velocity`` (the rows up to the
            step's start logged), or a tick that stopped on a non-finite reading or torque.
        FinemotionError: the law stopped (a singular constraint, an indefinite model); the
            rows before logged.
    """
    stamps = rows.t.tolist()
    n = len(stamps) - 1
    q_rows, v_rows = rows.q, rows.v
    copy, tick, command = np.copyto, control.realtime.tick, control.command
    q_in, v_in = control.q_in, control.v_in
    i = k = 0
    while i < n:
        clock.wait(k)
        copy(q_in, q)
        copy(v_in, v)
        code = tick()
        clock.controlled(k)
        if code:
            raise control.stopped(code, stamps[i], q)
        for _ in range(min(substeps, n - i)):
            q_rows[i] = q
            v_rows[i] = v
            rows.count = i + 1
            q, v = advance(stamps[i], q, v, command, h)
            speed = float(np.abs(v).max())
            if not speed <= max_velocity:
                raise SimulationDivergedError.joint_speed(stamps[i + 1], speed, max_velocity)
            i += 1
        clock.ended(k)
        k += 1
    copy(q_in, q)
    copy(v_in, v)
    code = tick()
    if code:
        raise control.stopped(code, stamps[n], q)
    q_rows[n] = q
    v_rows[n] = v
    rows.count = n + 1
