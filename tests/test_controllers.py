"""Controllers and stabilizers: each law against its formula, written out independently."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import line_constraint, smallest_pseudo_inertia_eigenvalue, task_of

import finemotion as fm


@pytest.fixture(scope="module")
def paper_task():
    return task_of("paper_study", duration=1.0)


@pytest.fixture(scope="module")
def panda_task():
    return task_of("panda_pillar_nozzle", duration=1.0)


class LinePath(fm.CartesianPath):
    """A straight path with a smooth speed-up (for the line where two planes meet)."""

    def __init__(self, start, direction, speed, ramp_time):
        self.start, self.direction = np.asarray(start, float), np.asarray(direction, float)
        self.law = fm.RampedSpeed(speed, ramp_time)

    @property
    def duration(self):
        return None

    def evaluate(self, t):
        s, sd, sdd, sddd = self.law.evaluate(t)
        d = self.direction
        return fm.PathSample(x=self.start + s * d, xd=sd * d, xdd=sdd * d, xddd=sddd * d)


@pytest.fixture(scope="module")
def panda_line_task(panda):
    """The Panda's tool on the line where two planes meet, 1 cm from both (m = 2)."""
    constraint, x0 = line_constraint(panda)
    path = LinePath(x0, [1.0, 0.0, 0.0], speed=0.05, ramp_time=0.3)
    trajectory = fm.plan_on_surface(
        constraint, path, duration=1.0, q_guess=panda.reference_configuration
    )
    return type("Task", (), {"robot": panda, "constraint": constraint, "trajectory": trajectory})


def fine_motion(task, belief=None, **overrides):
    options = {
        "Kd": [50.0, 10.0] if task.robot.nv == 2 else 10.0,
        "Gamma": 5.0,
        "alpha": 10.0,
        "lambda_d": 10.0,
        "stabilizer": fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01),
        "physically_consistent": False,  # the paper's plain gradient law
    }
    options.update(overrides)
    belief = belief or task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    return fm.FineMotionController(belief, task.constraint, task.trajectory, **options)


def model_acceleration(robot, theta, q, v, tau):
    """qdd of the model with parameters theta, from the regressor (linear in theta)."""
    zero = np.zeros(robot.nv)
    bias = robot.regressor(q, v, zero) @ theta
    gravity = robot.regressor(q, zero, zero) @ theta
    M = np.column_stack([robot.regressor(q, zero, e) @ theta - gravity for e in np.eye(robot.nv)])
    return np.linalg.solve(M, tau - bias)


def near_trajectory(task, rng, t=0.4):
    s = task.trajectory.evaluate(t)
    q = task.constraint.project(
        task.robot.integrate(s.q, 0.02 * rng.standard_normal(task.robot.nv))
    )
    return t, q, s.v + 0.05 * rng.standard_normal(task.robot.nv)


@pytest.mark.parametrize("which", ["paper", "panda", "panda_line"])
def test_fine_motion_step_is_the_papers_law(which, paper_task, panda_task, panda_line_task, rng):
    task = {"paper": paper_task, "panda": panda_task, "panda_line": panda_line_task}[which]
    assert task.constraint.dim == (2 if which == "panda_line" else 1)
    controller = fine_motion(task, Gamma=0.7)
    belief = controller.model
    c = fm.Constraint(
        task.robot,
        task.constraint.surface,
        task.constraint.delta,
        partition=controller.constraint.partition,  # the controller's own
    )
    q1, q2 = list(c.q1_indices), list(c.q2_indices)
    cfg = controller.config
    for _ in range(3):
        t, q, v = near_trajectory(task, rng)
        z0 = controller.init()
        z = z0 * (1.0 + 0.01 * rng.standard_normal(z0.size))
        command, z_dot = controller.step(t, q, v, z)
        s = task.trajectory.evaluate(t)
        # Eqs. (16)-(19) with Q and Qdot from the constraint (tested by finite differences).
        dq1 = (q - s.q)[q1]
        w = s.v[q1] - cfg.alpha * dq1
        Q, Qdot = c.Q(q), c.Qdot(q, v)
        v_r = Q @ w
        a_r = Qdot @ w + Q @ (s.a[q1] - cfg.alpha * (v[q1] - s.v[q1]))
        S = v - v_r
        theta = z[: belief.num_parameters]
        J = c.jacobian(q)
        Y_r = belief.slotine_li_regressor(q, v, v_r, a_r)
        U = Y_r @ theta - cfg.Kd * S - J.T @ cfg.lambda_d
        np.testing.assert_allclose(command.S, S, atol=1e-10)
        np.testing.assert_allclose(command.tracking_error, dq1, atol=1e-14)
        np.testing.assert_allclose(command.tau - J.T @ command.lambda_hat, U, rtol=1e-9, atol=1e-8)
        np.testing.assert_allclose(
            z_dot[: belief.num_parameters], -cfg.Gamma * (Y_r.T @ S), rtol=1e-9, atol=1e-9
        )
        # lambda_hat makes the controller's own model obey phi_dd = u_cs (Remark 2).
        qdd = model_acceleration(belief, theta, q, v, command.tau)
        phi_dd = J @ qdd + c.drift(q, v)
        np.testing.assert_allclose(phi_dd, command.u_cs, rtol=1e-8, atol=1e-8)
        expected_u = fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01).evaluate(
            c.phi(q), J @ v, np.zeros(0)
        )[0]
        np.testing.assert_allclose(command.u_cs, expected_u, atol=1e-12)
        assert command.condition_number == pytest.approx(c.condition_number(q))
        assert q2 == list(controller.constraint.q2_indices)


@pytest.mark.slow
def test_two_constraints_hold_the_tool_on_the_line_in_closed_loop(panda_line_task):
    task = panda_line_task
    controller = fine_motion(
        task,
        Kd=10.0,
        Gamma=0.05,
        stabilizer=fm.SampledSlidingModeStabilizer(10.0, 50.0, 10.0, 1e-3),
    )
    q0 = task.constraint.project(
        task.robot.integrate(task.trajectory.evaluate(0.0).q, np.full(7, 0.01))
    )
    result = fm.simulate(
        fm.FreePlant(task.robot), controller, duration=1.0, dt=1e-3, q0=q0, control_period=1e-3
    )
    assert result.status == "completed"
    assert result.phi.shape == (1001, 2)  # both planes measured
    # Measured: max |phi| 2.2e-6 and 1.3e-7 m; the bounds are about twice the larger.
    assert np.abs(result.phi).max() < 5e-6
    outcome = result.outcome(settle_time=0.0)
    assert outcome.success, outcome.reason
    start, end = (np.linalg.norm(result.cartesian_error[k]) for k in (0, -1))
    assert end < 0.35 * start  # measured 0.16


def test_gains_and_offsets_given_as_arrays_stay_the_callers(paper_task, ur5):
    Kd = np.array([50.0, 10.0])
    controller = fine_motion(paper_task, Kd=Kd)
    assert Kd.flags.writeable
    Kd[0] = 1.0  # the caller may change it; the controller keeps what it was given
    assert controller.config.Kd[0] == 50.0
    assert not controller.config.Kd.flags.writeable
    offset = np.array([0.0, 0.0, 0.1])
    arm = fm.Robot.from_example("ur5", tool_offset=offset)
    assert offset.flags.writeable
    offset[2] = 5.0
    np.testing.assert_array_equal(arm.tool_offset, [0.0, 0.0, 0.1])
    assert not arm.tool_offset.flags.writeable


def test_initial_multiplier_mode_uses_the_fixed_guess(paper_task, rng):
    controller = fine_motion(paper_task, multiplier="initial")
    belief = controller.model
    t, q, v = near_trajectory(paper_task, rng)
    z = controller.init() * 1.3  # an estimate far from the guess
    command, _ = controller.step(t, q, v, z)
    J = paper_task.constraint.jacobian(q)
    qdd = np.linalg.solve(belief.mass_matrix(q), command.tau - belief.nonlinear_effects(q, v))
    phi_dd = J @ qdd + paper_task.constraint.drift(q, v)
    np.testing.assert_allclose(phi_dd, command.u_cs, rtol=1e-8, atol=1e-8)


def test_no_adaptation_when_gamma_is_zero(paper_task, rng):
    controller = fine_motion(paper_task, Gamma=0.0)
    t, q, v = near_trajectory(paper_task, rng)
    _, z_dot = controller.step(t, q, v, controller.init())
    assert np.all(z_dot == 0.0)
    assert not controller.config.adapts


def test_indefinite_model_is_reported(paper_task, rng):
    controller = fine_motion(paper_task)
    t, q, v = near_trajectory(paper_task, rng)
    z = controller.init()
    z[6] = -50.0  # joint1.Iyy: link 1 with a large negative inertia about its axis
    with pytest.raises(fm.IndefiniteModelError, match="not positive definite") as info:
        controller.step(t, q, v, z)
    assert np.min(info.value.pivots) < 0.0


def test_consistent_option_uses_the_projection_and_pulls_the_state(paper_task, rng):
    consistent = fine_motion(paper_task, physically_consistent=True, consistency_period=2e-3)
    plain = fine_motion(paper_task)
    t, q, v = near_trajectory(paper_task, rng)
    z = consistent.init()
    z[6] = -50.0  # the state that makes the plain law raise IndefiniteModelError above
    projected = consistent.theta_hat(z)
    assert smallest_pseudo_inertia_eigenvalue(z, 2) < 0.0
    assert smallest_pseudo_inertia_eigenvalue(projected, 2) > 0.0
    np.testing.assert_array_equal(projected[10:], z[10:])  # link 2 was already consistent
    command, z_dot = consistent.step(t, q, v, z)
    z_used = z.copy()
    z_used[:22] = projected
    expected, plain_rate = plain.step(t, q, v, z_used)  # the plain law at P(theta)
    np.testing.assert_allclose(command.tau, expected.tau, rtol=1e-12)
    np.testing.assert_allclose(command.lambda_hat, expected.lambda_hat, rtol=1e-12)
    np.testing.assert_allclose(
        z_dot[:22], plain_rate[:22] + (projected - z[:22]) / 2e-3, rtol=1e-12, atol=1e-9
    )
    np.testing.assert_array_equal(z_dot[22:], plain_rate[22:])
    assert consistent.describe()["physically_consistent"] is True
    with pytest.raises(fm.ConfigError, match="consistency_period"):
        fine_motion(paper_task, physically_consistent=True, consistency_period=0.0)


def test_slotine_li_law(paper_task, rng):
    belief = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    controller = fm.SlotineLiController(
        belief,
        paper_task.trajectory,
        Kd=[50, 10],
        Gamma=5.0,
        Lambda=10.0,
        physically_consistent=False,
    )
    t, q, v = near_trajectory(paper_task, rng)
    z = controller.init()
    command, z_dot = controller.step(t, q, v, z)
    s = paper_task.trajectory.evaluate(t)
    e = q - s.q
    v_r = s.v - 10.0 * e
    a_r = s.a - 10.0 * (v - s.v)
    S = v - v_r
    Y_r = belief.slotine_li_regressor(q, v, v_r, a_r)
    np.testing.assert_allclose(command.tau, Y_r @ z - np.array([50.0, 10.0]) * S, rtol=1e-10)
    np.testing.assert_allclose(z_dot, -5.0 * (Y_r.T @ S), rtol=1e-10, atol=1e-12)
    assert command.lambda_hat.size == 0
    assert np.isnan(command.condition_number)


def test_computed_torque_law_and_poles(paper_task, rng):
    assert fm.gains_from_poles((-240, -250)) == (60000.0, 490.0)
    belief = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    controller = fm.ComputedTorqueController(belief, paper_task.trajectory, poles=(-240, -250))
    np.testing.assert_array_equal(controller.config.Kp, [60000.0, 60000.0])
    t, q, v = near_trajectory(paper_task, rng)
    command, _ = controller.step(t, q, v, controller.init())
    s = paper_task.trajectory.evaluate(t)
    a = s.a - 490.0 * (v - s.v) - 60000.0 * (q - s.q)
    expected = belief.mass_matrix(q) @ a + belief.nonlinear_effects(q, v)
    np.testing.assert_allclose(command.tau, expected, rtol=1e-10)


def test_stabilizer_laws():
    phi, phi_dot = np.array([0.002]), np.array([-0.03])
    u, rate = fm.BaumgarteStabilizer(10, 50).evaluate(phi, phi_dot, np.zeros(0))
    assert u[0] == pytest.approx(-60 * -0.03 - 500 * 0.002)
    sliding = fm.SlidingModeStabilizer(10, 50, 10, 0.01)
    u, _ = sliding.evaluate(phi, phi_dot, np.zeros(0))
    s = (-0.03 + 10 * 0.002) / 0.01  # = -1: at the saturation
    assert u[0] == pytest.approx(-10 * -0.03 - 50 * max(-1.0, min(1.0, s)))
    u_inside, _ = sliding.evaluate(np.array([0.0]), np.array([0.004]), np.zeros(0))
    assert u_inside[0] == pytest.approx(-10 * 0.004 - 50 * 0.4)
    two = sliding.evaluate(np.array([0.0, 0.01]), np.array([0.004, 0.0]), np.zeros(0))[0]
    np.testing.assert_allclose(two, [-10 * 0.004 - 50 * 0.4, -50.0])
    pid = fm.PIDStabilizer(kp=100, ki=10, kd=20)
    u, rate = pid.evaluate(phi, phi_dot, np.array([0.5]))
    assert u[0] == pytest.approx(-100 * 0.002 - 10 * 0.5 - 20 * -0.03)
    np.testing.assert_array_equal(rate, phi)
    assert pid.initial_state(2).shape == (2,)
    u, _ = fm.NoStabilizer().evaluate(phi, phi_dot, np.zeros(0))
    assert u[0] == 0.0


def test_controller_errors(paper_task, panda_task):
    belief = paper_task.robot
    traj = paper_task.trajectory
    stab = fm.BaumgarteStabilizer(10, 50)
    common = {"Gamma": 5.0, "alpha": 10.0, "lambda_d": 10.0, "stabilizer": stab}
    with pytest.raises(fm.ConfigError, match=r"Kd must have every diagonal entry > 0"):
        fm.FineMotionController(belief, paper_task.constraint, traj, Kd=[50, 0], **common)
    with pytest.raises(fm.InvalidArrayError, match=r"Kd must have shape \(2,\)"):
        fm.FineMotionController(belief, paper_task.constraint, traj, Kd=[1, 2, 3], **common)
    with pytest.raises(fm.ConfigError, match="Gamma must have every diagonal entry >= 0"):
        fm.FineMotionController(
            belief, paper_task.constraint, traj, Kd=50, **{**common, "Gamma": -1.0}
        )
    with pytest.raises(fm.ConfigError, match="must be diagonal"):
        fm.FineMotionController(belief, paper_task.constraint, traj, Kd=[[1, 1], [0, 1]], **common)
    with pytest.raises(
        fm.ConfigError, match=r"multiplier must be one of \('estimate', 'initial'\)"
    ):
        fm.FineMotionController(
            belief, paper_task.constraint, traj, Kd=50, multiplier="true", **common
        )
    with pytest.raises(fm.ConfigError, match="stabilizer must be a finemotion Stabilizer"):
        fm.FineMotionController(
            belief, paper_task.constraint, traj, Kd=50, **{**common, "stabilizer": "sliding"}
        )
    with pytest.raises(fm.ConfigError, match=r"constraint must be a finemotion\.Constraint"):
        fm.FineMotionController(belief, "mirror", traj, Kd=50, **common)
    with pytest.raises(fm.ConfigError, match="trajectory is for an arm"):
        fm.FineMotionController(
            belief, paper_task.constraint, panda_task.trajectory, Kd=50, **common
        )
    off = fm.Constraint(belief, fm.PlaneSurface([1.25, 0, 0], [-1, 0, 0]), 0.001, partition=[0])
    with pytest.raises(fm.ConfigError, match="off the growth surface"):
        fm.FineMotionController(belief, off, traj, Kd=50, **common)
    with pytest.raises(fm.ConfigError, match=r"model must be a finemotion\.Robot"):
        fm.SlotineLiController("arm", traj, Kd=1, Gamma=1, Lambda=1)
    with pytest.raises(fm.ConfigError, match="Lambda must have every diagonal entry > 0"):
        fm.SlotineLiController(belief, traj, Kd=1, Gamma=1, Lambda=0)
    with pytest.raises(fm.ConfigError, match="poles must be two negative"):
        fm.ComputedTorqueController(belief, traj, poles=(-1, 2))
    with pytest.raises(fm.ConfigError, match="either Kp and Kv, or poles"):
        fm.ComputedTorqueController(belief, traj, Kp=1, Kv=1, poles=(-1, -2))
    with pytest.raises(fm.ConfigError, match="give Kp and Kv"):
        fm.ComputedTorqueController(belief, traj, Kp=1)
    with pytest.raises(fm.ConfigError, match="b must be finite and > 0"):
        fm.BaumgarteStabilizer(1, 0)
    with pytest.raises(fm.ConfigError, match="boundary_layer"):
        fm.SlidingModeStabilizer(1, 1, 1, 0)
    with pytest.raises(fm.ConfigError, match="kp"):
        fm.PIDStabilizer(0, 1, 1)


def test_the_dead_zone_and_the_leakage_change_the_adaptation_by_their_equations(paper_task, rng):
    t, q, v = near_trajectory(paper_task, rng)
    plain = fine_motion(paper_task)
    z = plain.init()
    z[:22] *= 1.05  # an estimate away from the initial guess, so that leakage acts
    theta0 = plain.init()[:22]
    command, rate = plain.step(t, q, v, z)
    S = command.S
    eps = 0.5 * float(np.abs(S).max())  # one component inside the zone, one outside at most
    zoned = fine_motion(paper_task, dead_zone=eps)
    _, zoned_rate = zoned.step(t, q, v, z)
    # The gradient is linear in S: the dead-zoned rate is the plain one at S_dz.
    S_dz = S - eps * np.clip(S / eps, -1, 1)
    belief = plain.model
    s = paper_task.trajectory.evaluate(t)
    cfg = plain.config
    c = plain.constraint
    dq1 = (q - s.q)[list(c.q1_indices)]
    w = s.v[list(c.q1_indices)] - cfg.alpha * dq1
    v_r = c.Q(q) @ w
    a_r = c.Qdot(q, v) @ w + c.Q(q) @ (
        s.a[list(c.q1_indices)] - cfg.alpha * (v - s.v)[list(c.q1_indices)]
    )
    Y_r = belief.slotine_li_regressor(q, v, v_r, a_r)
    np.testing.assert_allclose(zoned_rate[:22], -cfg.Gamma * (Y_r.T @ S_dz), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rate[:22], -cfg.Gamma * (Y_r.T @ S), rtol=1e-9, atol=1e-9)
    # sigma-modification adds -sigma (theta - theta0); e-modification -sigma |S| (theta - theta0).
    sigma = fine_motion(paper_task, leakage=2.0)
    np.testing.assert_allclose(
        sigma.step(t, q, v, z)[1][:22], rate[:22] - 2.0 * (z[:22] - theta0), rtol=1e-12
    )
    e_mod = fine_motion(paper_task, leakage=2.0, leakage_kind="e")
    np.testing.assert_allclose(
        e_mod.step(t, q, v, z)[1][:22],
        rate[:22] - 2.0 * np.linalg.norm(S) * (z[:22] - theta0),
        rtol=1e-12,
    )
    assert e_mod.describe()["leakage_kind"] == "e"
    # Slotine-Li takes the same options.
    slotine = fm.SlotineLiController(
        belief,
        paper_task.trajectory,
        Kd=[50, 10],
        Gamma=5.0,
        Lambda=10.0,
        physically_consistent=False,
    )
    leaky = fm.SlotineLiController(
        belief,
        paper_task.trajectory,
        Kd=[50, 10],
        Gamma=5.0,
        Lambda=10.0,
        physically_consistent=False,
        leakage=3.0,
    )
    np.testing.assert_allclose(
        leaky.step(t, q, v, z[:22])[1],
        slotine.step(t, q, v, z[:22])[1] - 3.0 * (z[:22] - theta0),
        rtol=1e-12,
    )
    with pytest.raises(fm.ConfigError, match=r"leakage_kind must be one of \('sigma', 'e'\)"):
        fine_motion(paper_task, leakage=1.0, leakage_kind="mu")
    with pytest.raises(fm.ConfigError, match="dead_zone"):
        fine_motion(paper_task, dead_zone=-1.0)


def _reference_projection(theta: np.ndarray, n_bodies: int) -> np.ndarray:
    """The projection written out body by body: eigenvalues raised to the floor."""
    from finemotion.controllers._consistent import (
        _FROM_PSEUDO,
        _TO_PSEUDO,
        PSEUDO_INERTIA_FLOOR,
    )

    out = theta.copy()
    for body in range(n_bodies):
        J = (theta[10 * body : 10 * body + 10] @ _TO_PSEUDO).reshape(4, 4)
        values, vectors = np.linalg.eigh(J)
        floor = PSEUDO_INERTIA_FLOOR * max(values[values > 0].sum(), 1e-9)
        if values[0] < floor:
            J = vectors @ np.diag(np.maximum(values, floor)) @ vectors.T
            out[10 * body : 10 * body + 10] = J.reshape(16) @ _FROM_PSEUDO
    damping = out[10 * n_bodies :]
    damping[damping < 0] = 0.0
    return out


def test_the_projection_decides_by_cholesky_as_the_eigenvalues_do(rng):
    """The shortcut (a Cholesky of J - floor 1) leaves exactly the estimates that need no
    raising, and the projection equals the body-by-body one, near the floor and far."""
    from finemotion.controllers._consistent import (
        _FROM_PSEUDO,
        _TO_PSEUDO,
        PSEUDO_INERTIA_FLOOR,
        ConsistentProjection,
        _all_above_floor,
    )

    projection = ConsistentProjection(n_bodies=3, nv=3, period=1e-3)
    raised = untouched = 0
    for _ in range(400):
        bodies = []
        for _ in range(3):
            vectors = np.linalg.qr(rng.normal(size=(4, 4)))[0]
            values = rng.uniform(0.1, 2.0, size=4)
            # the smallest eigenvalue around the floor: a few floors above or below it
            values[0] = PSEUDO_INERTIA_FLOOR * values.sum() * rng.uniform(-1.0, 5.0)
            bodies.append((vectors @ np.diag(values) @ vectors.T).reshape(16) @ _FROM_PSEUDO)
        theta = np.concatenate([*bodies, rng.normal(size=3)])
        projected = projection.project(theta)
        np.testing.assert_allclose(projected, _reference_projection(theta, 3), rtol=0, atol=1e-12)
        if np.array_equal(projected[:30], theta[:30]):
            untouched += 1
        else:
            raised += 1
        rows = theta[:30].reshape(3, 10)
        needs_none = np.array_equal(_reference_projection(theta, 3)[:30], theta[:30])
        assert _all_above_floor(rows, (rows @ _TO_PSEUDO).reshape(3, 4, 4)) == needs_none
    assert raised > 50
    assert untouched > 50


@pytest.mark.parametrize(
    ("phi", "phi_dot", "state"),
    [
        (1e-4, -2e-3, [1e-3, 0.5]),  # inside the layer
        (0.3, 4.0, [0.0, 0.0]),  # saturated, and the estimate clipped at b
        (-0.3, -4.0, [2.0, -80.0]),
        (float("nan"), 0.1, [0.0, 0.0]),  # a non-finite measurement stays non-finite
    ],
)
def test_the_sampled_stabilizers_one_constraint_path_is_its_array_law(phi, phi_dot, state):
    """One constraint is computed in scalars; two identical constraints take the array
    code, and each of their rows must be the same numbers, bit for bit."""
    stabilizer = fm.SampledSlidingModeStabilizer(10, 50, 10, period=1e-3, compensation=0.7)
    u1, rate1 = stabilizer.evaluate(np.array([phi]), np.array([phi_dot]), np.array(state))
    u2, rate2 = stabilizer.evaluate(
        np.array([phi, phi]), np.array([phi_dot, phi_dot]), np.repeat(state, 2)
    )
    assert u1.shape == (1,)
    assert rate1.shape == (2,)
    np.testing.assert_array_equal(np.repeat(u1, 2), u2)
    np.testing.assert_array_equal(np.repeat(rate1, 2), rate2)


@pytest.mark.parametrize(
    ("law", "gains", "name"),
    [
        ("fine_motion", {"Kd": True}, "Kd"),
        ("fine_motion", {"Kd": "50"}, "Kd"),
        ("fine_motion", {"Kd": [50.0, True]}, "Kd"),
        ("fine_motion", {"Gamma": "5"}, "Gamma"),
        ("fine_motion", {"lambda_d": "10"}, "lambda_d"),
        ("slotine_li", {"Lambda": True}, "Lambda"),
        ("computed_torque", {"Kp": True, "Kv": 10.0}, "Kp"),
        ("computed_torque", {"Kp": 100.0, "Kv": "20"}, "Kv"),
        ("computed_torque", {"poles": ["-240", -250.0]}, "poles"),
    ],
)
def test_gains_are_real_numbers_not_bools_or_strings(paper_task, law, gains, name):
    # numpy reads True as 1.0 and '50' as 50.0: each would otherwise run as a gain.
    task = paper_task
    make = {
        "fine_motion": lambda: fine_motion(task, **gains),
        "slotine_li": lambda: fm.SlotineLiController(
            task.robot, task.trajectory, Kd=10.0, Gamma=1.0, **gains
        ),
        "computed_torque": lambda: fm.ComputedTorqueController(
            task.robot, task.trajectory, **gains
        ),
    }[law]
    with pytest.raises(fm.ConfigError, match=rf"^{name} must be a real number .*, got ") as caught:
        make()
    assert caught.value.name == name
