"""Dynamics and regressors against independent formulas and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import load, random_state
from hypothesis import given, settings
from hypothesis import strategies as st

import finemotion as fm

# The paper's arm, written here from the textbook 2-link formulas.
L1, LC1, LC2 = 1.0, 0.42, 0.57
M1, M2, I1, I2 = 10.0, 7.0, 0.2, 0.1
G = 9.81


def closed_form(q, v):
    """M, C (Christoffel), g of a 2-link arm in a vertical plane, angles from the horizontal."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    m11 = M1 * LC1**2 + I1 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    h = -M2 * L1 * LC2 * s2
    M = np.array([[m11, m12], [m12, m22]])
    C = np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])
    g = np.array([(M1 * LC1 + M2 * L1) * G * c1 + M2 * LC2 * G * c12, M2 * LC2 * G * c12])
    return M, C, g


def test_paper_arm_matches_closed_form_two_link_model(paper, rng):
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-5, 5, 2)
        M, C, g = closed_form(q, v)
        for ours, ref in (
            (paper.mass_matrix(q), M),
            (paper.coriolis_matrix(q, v), C),
            (paper.gravity(q), g),
        ):
            worst = max(worst, float(np.abs(ours - ref).max()))
    assert worst < 1e-10


def test_paper_arm_tip_follows_the_stated_convention(paper, rng):
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        tip = paper.tool_position(q)
        expected = [
            1.0 * np.cos(q[0]) + 0.8 * np.cos(q[0] + q[1]),
            0.0,
            1.0 * np.sin(q[0]) + 0.8 * np.sin(q[0] + q[1]),
        ]
        np.testing.assert_allclose(tip, expected, atol=1e-14)
    # Positive angles raise the links towards +Z; gravity pulls along -Z.
    assert paper.tool_position([0.1, 0.0])[2] > 0.0
    assert paper.gravity([0.0, 0.0])[0] > 0.0


def test_paper_arm_facts(paper):
    assert paper.nq == paper.nv == 2
    assert paper.joint_names == ("joint1", "joint2")
    assert paper.total_mass == pytest.approx(17.0)
    assert paper.masses == {"joint1": 10.0, "joint2": 7.0}
    assert paper.num_parameters == 22
    np.testing.assert_array_equal(paper.damping, [0.0, 0.0])


def _relative(a, b):
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def test_regressor_times_parameters_is_inverse_dynamics(robot, rng):
    theta = robot.parameters
    for _ in range(30):
        q, v, a, _, _ = random_state(robot, rng)
        tau = robot.inverse_dynamics(q, v, a)
        assert _relative(robot.regressor(q, v, a) @ theta, tau) < 1e-10


def test_inverse_dynamics_includes_damping(rng):
    arm = load("paper_arm").with_damping([0.7, 0.3])
    q, v, a, _, _ = random_state(arm, rng)
    M, C, g = closed_form(q, v)
    expected = M @ a + C @ v + g + np.array([0.7, 0.3]) * v
    np.testing.assert_allclose(arm.inverse_dynamics(q, v, a), expected, atol=1e-10)
    np.testing.assert_allclose(arm.regressor(q, v, a) @ arm.parameters, expected, atol=1e-10)
    np.testing.assert_allclose(
        arm.nonlinear_effects(q, v), C @ v + g + np.array([0.7, 0.3]) * v, atol=1e-10
    )
    qdd = arm.forward_dynamics(q, v, expected)
    np.testing.assert_allclose(qdd, a, atol=1e-9)


def test_forward_dynamics_inverts_inverse_dynamics(robot, rng):
    for _ in range(10):
        q, v, a, _, _ = random_state(robot, rng)
        tau = robot.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), a, rtol=1e-8, atol=1e-8)


def _slotine_li_reference(robot, q, v, v_r, a_r):
    M = robot.mass_matrix(q)
    C = robot.coriolis_matrix(q, v)
    return M @ a_r + C @ v_r + robot.gravity(q) + robot.damping * v_r


def test_slotine_li_regressor_is_exact(robot, rng):
    theta = robot.parameters
    for _ in range(30):
        q, v, _, v_r, a_r = random_state(robot, rng)
        ref = _slotine_li_reference(robot, q, v, v_r, a_r)
        assert _relative(robot.slotine_li_regressor(q, v, v_r, a_r) @ theta, ref) < 1e-10


def test_slotine_li_regressor_with_damping_and_equal_velocities(rng):
    arm = load("ur5").with_damping(0.4)
    theta = arm.parameters
    q, v, a, _, _ = random_state(arm, rng)
    # With v_r = v it is the plain regressor.
    np.testing.assert_allclose(
        arm.slotine_li_regressor(q, v, v, a), arm.regressor(q, v, a), rtol=1e-10, atol=1e-9
    )
    v_r = rng.standard_normal(arm.nv)
    ref = _slotine_li_reference(arm, q, v, v_r, a)
    assert _relative(arm.slotine_li_regressor(q, v, v_r, a) @ theta, ref) < 1e-10


def test_regressor_differs_from_pinocchio_reference_velocity_regressor(ur5, rng):
    """computeJointTorqueRegressor(q, v_r, a_r) uses C(q, v_r) v_r: not Slotine–Li's Y_r."""
    q, v, _, v_r, a_r = random_state(ur5, rng)
    naive = ur5.regressor(q, v_r, a_r) @ ur5.parameters
    exact = _slotine_li_reference(ur5, q, v, v_r, a_r)
    assert np.abs(naive - exact).max() > 1e-3


@pytest.mark.parametrize("name", ["paper_arm", "ur5", "panda"])
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_mdot_minus_2c_is_skew_and_c_is_symmetric_bilinear(name, seed):
    robot = _cached(name)
    rng = np.random.default_rng(seed)
    q, v, _, w, _ = random_state(robot, rng)
    h = 1e-6
    model = robot.model
    Mdot = (
        robot.mass_matrix(pin.integrate(model, q, h * v))
        - robot.mass_matrix(pin.integrate(model, q, -h * v))
    ) / (2 * h)
    N = Mdot - 2 * robot.coriolis_matrix(q, v)
    scale = max(1.0, float(np.abs(Mdot).max()))
    assert np.abs(N + N.T).max() < 1e-6 * scale
    # Christoffel form: C(q, v) w = C(q, w) v, which the polarization relies on.
    lhs = robot.coriolis_matrix(q, v) @ w
    rhs = robot.coriolis_matrix(q, w) @ v
    assert np.abs(lhs - rhs).max() < 1e-10 * max(1.0, float(np.abs(lhs).max()))


@pytest.mark.parametrize("name", ["paper_arm", "ur5", "panda"])
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(1e-3, 30.0))
def test_slotine_li_regressor_exact_over_random_states(name, seed, scale):
    robot = _cached(name)
    rng = np.random.default_rng(seed)
    q, v, _, v_r, a_r = random_state(robot, rng, scale=scale)
    ref = _slotine_li_reference(robot, q, v, v_r, a_r)
    assert _relative(robot.slotine_li_regressor(q, v, v_r, a_r) @ robot.parameters, ref) < 1e-10


_ROBOTS: dict[str, fm.Robot] = {}


def _cached(name: str) -> fm.Robot:
    if name not in _ROBOTS:
        _ROBOTS[name] = load(name)
    return _ROBOTS[name]


def test_mass_matrix_is_symmetric_and_matches_rnea_columns(robot, rng):
    q = robot.random_configuration(rng)
    zero = np.zeros(robot.nv)
    M = robot.mass_matrix(q)
    columns = np.column_stack(
        [robot.inverse_dynamics(q, zero, e) - robot.gravity(q) for e in np.eye(robot.nv)]
    )
    np.testing.assert_allclose(M, M.T, atol=0.0)
    np.testing.assert_allclose(M, columns, atol=1e-10)
    assert np.linalg.eigvalsh(M)[0] > 0.0


def test_module_level_regressors_match_robot_methods(ur5, rng):
    q, v, a, v_r, a_r = random_state(ur5, rng)
    model = ur5.model
    data = model.createData()
    np.testing.assert_allclose(
        fm.joint_torque_regressor(model, data, q, v, a), ur5.regressor(q, v, a), atol=1e-12
    )
    np.testing.assert_allclose(
        fm.slotine_li_regressor(model, data, q, v, v_r, a_r),
        ur5.slotine_li_regressor(q, v, v_r, a_r),
        atol=1e-12,
    )
    np.testing.assert_allclose(fm.model_parameters(model), ur5.parameters)


class TestBaseParameters:
    def test_paper_arm_has_six_rigid_body_base_parameters(self, paper):
        base = paper.base_parameters(include_damping=False)
        assert base.count == 6
        assert len(base.names) == 6
        # Each link's in-plane first moments (x and z) and link 2's mass and inertia.
        assert set(base.names) >= {"joint1.mcx", "joint1.mcz", "joint2.mcx", "joint2.mcz"}
        with_damping = paper.base_parameters()
        assert with_damping.count == 8

    def test_rank_matches_singular_values(self, robot):
        base = robot.base_parameters()
        s = base.singular_values
        assert np.sum(s > 1e-8 * s[0]) == base.count
        assert base.count < robot.num_parameters

    def test_null_space_moves_leave_every_prediction_unchanged(self, robot, rng):
        base = robot.base_parameters()
        theta = robot.parameters
        z = rng.standard_normal(base.null_space.shape[1])
        moved = theta + base.null_space @ z
        assert np.abs(moved - theta).max() > 0.1
        for _ in range(10):
            q, v, a, _, _ = random_state(robot, rng)
            Y = robot.regressor(q, v, a)
            scale = max(1.0, float(np.abs(Y @ theta).max()))
            assert np.abs(Y @ moved - Y @ theta).max() < 1e-9 * scale
            np.testing.assert_allclose(
                base.reduce(Y) @ base.base_values(theta), Y @ theta, rtol=1e-9, atol=1e-9 * scale
            )
        np.testing.assert_allclose(base.base_values(moved), base.base_values(theta), atol=1e-9)

    def test_damping_columns_are_identifiable(self, ur5):
        base = ur5.base_parameters()
        damping = [n for n in base.names if n.endswith(".b")]
        assert len(damping) == ur5.nv
