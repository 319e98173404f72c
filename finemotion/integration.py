"""The classical fourth-order Runge–Kutta step, on a configuration space.

One implementation serves the plants (a step under a held torque), the simulation
(controller and plant integrated together under continuous control) and the planner
(the velocity-level inverse kinematics along a path).
"""

from __future__ import annotations

from collections.abc import Callable

from finemotion._validation import FloatArray

__all__ = ["rk4_step"]


def rk4_step(
    rate: Callable[[float, FloatArray], FloatArray],
    t: float,
    y: FloatArray,
    h: float,
    add: Callable[[FloatArray, FloatArray], FloatArray],
    k1: FloatArray | None = None,
    t_next: float | None = None,
) -> FloatArray:
    """One RK4 step of ``dy/dt = rate(t, y)`` from ``t`` to ``t + h``::

        k1 = rate(t, y)                   k2 = rate(t + h/2, y (+) h/2 k1)
        k3 = rate(t + h/2, y (+) h/2 k2)  k4 = rate(t + h, y (+) h k3)
        y(t + h) = y (+) h/6 (k1 + 2 k2 + 2 k3 + k4)

    ``(+)`` is ``add``: ``y + dy`` on a vector space, ``pin.integrate`` on joint
    positions with continuous joints (the rate is then a tangent vector).

    Args:
        rate: ``(t, y) -> dy/dt``, a tangent vector.
        t: the step's start [s].
        y: the state there.
        h: the step [s].
        add: ``(y, dy) -> y (+) dy``.
        k1: ``rate(t, y)`` when the caller has it already (it logs the first stage).
        t_next: the time of the last stage when the caller holds it exactly (a time grid's
            next point, which ``t + h`` may miss by a rounding); default ``t + h``.
    """
    half = 0.5 * h
    if k1 is None:
        k1 = rate(t, y)
    k2 = rate(t + half, add(y, half * k1))
    k3 = rate(t + half, add(y, half * k2))
    k4 = rate(t + h if t_next is None else t_next, add(y, h * k3))
    return add(y, (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4))
