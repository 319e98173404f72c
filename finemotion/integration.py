"""The classical fourth-order Runge–Kutta step, on a configuration space.

[`rk4_step`][finemotion.integration.rk4_step] serves the simulation (controller and plant
integrated together under continuous control) and the planner (the velocity-level inverse
kinematics along a path); [`rk4_step_second_order`][finemotion.integration.rk4_step_second_order]
is the same step on a mechanical state ``(q, v)`` kept as two arrays, for the plants' step under
a held torque (the hot loop of sampled control, where stacking and slicing the state would cost
as much as the dynamics).
"""

from __future__ import annotations

from collections.abc import Callable

from finemotion._validation import FloatArray

__all__ = ["rk4_step", "rk4_step_second_order"]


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


def rk4_step_second_order(
    acceleration: Callable[[float, FloatArray, FloatArray], FloatArray],
    t: float,
    q: FloatArray,
    v: FloatArray,
    h: float,
    integrate: Callable[[FloatArray, FloatArray], FloatArray],
    a1: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """One RK4 step of ``dq/dt = v, dv/dt = acceleration(t, q, v)`` from ``t`` to ``t + h``.

    [`rk4_step`][finemotion.integration.rk4_step] on ``y = (q, v)``, stage by stage and
    rounding for rounding, without stacking the state::

        q_i = q (+) c_i h v_{i-1},  v_i = v + c_i h a_{i-1}
        a_i = acceleration(t + c_i h, q_i, v_i)
        q(t + h) = q (+) h/6 (v + 2 (v_2 + v_3) + v_4)
        v(t + h) = v + h/6 (a_1 + 2 (a_2 + a_3) + a_4)

    with ``c = (0, 1/2, 1/2, 1)``, ``(q_1, v_1) = (q, v)``.

    Args:
        acceleration: ``(t, q, v) -> qdd``, shape (nv,).
        t: the step's start [s].
        q: joint positions there, shape (nq,).
        v: joint velocities there, shape (nv,).
        h: the step [s].
        integrate: ``(q, dq) -> q (+) dq`` (``pin.integrate`` with continuous joints).
        a1: ``acceleration(t, q, v)`` when the caller has it already.

    Returns:
        ``q`` and ``v`` at ``t + h``.
    """
    half = 0.5 * h
    if a1 is None:
        a1 = acceleration(t, q, v)
    v2 = v + half * a1
    a2 = acceleration(t + half, integrate(q, half * v), v2)
    v3 = v + half * a2
    a3 = acceleration(t + half, integrate(q, half * v2), v3)
    v4 = v + h * a3
    a4 = acceleration(t + h, integrate(q, h * v3), v4)
    sixth = h / 6.0
    return (
        integrate(q, sixth * (v + 2.0 * (v2 + v3) + v4)),
        v + sixth * (a1 + 2.0 * (a2 + a3) + a4),
    )
