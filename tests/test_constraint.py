"""The constraint phi(q), its derivatives, and the joint-space decomposition (paper §2–3)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import load, study
from hypothesis import given, settings
from hypothesis import strategies as st

import finemotion as fm

MIRROR = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])

# One constraint per robot and surface kind: the paper's mirror, a dome, a pillar.
CASES = {
    "paper_arm-plane": ("paper_arm", MIRROR, 0.001),
    "paper_arm-sphere": ("paper_arm", fm.SphereSurface([1.0, 0.0, 0.6], 0.3), 0.002),
    "ur5-plane": ("ur5", fm.PlaneSurface([0.0, 0.0, 0.1], [0.0, 0.0, 1.0]), 0.005),
    "ur5-sphere": ("ur5", fm.SphereSurface([0.45, 0.1, 0.0], 0.25), 0.005),
    "panda-cylinder": ("panda", fm.CylinderSurface([0.5, 0.0, 0.0], [0, 0, 1], 0.08), 0.01),
    "panda-line": (
        "panda",
        fm.IntersectionSurface(
            fm.PlaneSurface([0, 0, 0.3], [0, 0, 1]), fm.PlaneSurface([0.4, 0, 0], [-1, 0, 0])
        ),
        0.0,
    ),
}
_ROBOTS: dict[str, fm.Robot] = {}


def constraint_for(case: str) -> fm.Constraint:
    name, surface, delta = CASES[case]
    if name not in _ROBOTS:
        _ROBOTS[name] = load(name)
    return fm.Constraint(_ROBOTS[name], surface, delta)


def random_state(robot: fm.Robot, seed: int):
    rng = np.random.default_rng(seed)
    return (
        robot.random_configuration(rng),
        rng.standard_normal(robot.nv),
        rng.standard_normal(robot.nv),
    )


@pytest.mark.parametrize("case", sorted(CASES))
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_derivatives_by_finite_differences(case, seed):
    c = constraint_for(case)
    robot = c.robot
    model = robot.model
    q, v, a = random_state(robot, seed)
    try:
        J = c.jacobian(q)
    except fm.SurfaceSingularityError:
        return
    h = 1e-6

    def phi_along(t):
        return c.phi(pin.integrate(model, q, t * v + 0.5 * t * t * a))

    # J_phi by central differences along each joint.
    fd_J = np.column_stack(
        [
            (c.phi(pin.integrate(model, q, h * e)) - c.phi(pin.integrate(model, q, -h * e)))
            / (2 * h)
            for e in np.eye(robot.nv)
        ]
    )
    np.testing.assert_allclose(J, fd_J, atol=1e-8)
    # phi_dd = J_phi a + gamma along q(t) = q + t v + t^2/2 a.
    k = 1e-4
    phi_dd = (phi_along(k) - 2 * phi_along(0.0) + phi_along(-k)) / k**2
    np.testing.assert_allclose(J @ a + c.drift(q, v), phi_dd, rtol=1e-5, atol=2e-5)
    # Jdot_phi along v.
    fd_dJ = (
        c.jacobian(pin.integrate(model, q, h * v)) - c.jacobian(pin.integrate(model, q, -h * v))
    ) / (2 * h)
    np.testing.assert_allclose(c.jacobian_derivative(q, v), fd_dJ, atol=1e-7)
    np.testing.assert_allclose(c.jacobian_derivative(q, v) @ v, c.drift(q, v), atol=1e-10)
    # Q spans the tangent space; Qdot is its time derivative (partition fixed).
    try:
        Q = c.Q(q)
        state = c.evaluate(q, v)
        fd_Q = (c.Q(pin.integrate(model, q, h * v)) - c.Q(pin.integrate(model, q, -h * v))) / (
            2 * h
        )
    except fm.SingularConstraintError:
        return
    scale = max(1.0, float(np.abs(Q).max()))
    assert Q.shape == (robot.nv, robot.nv - c.dim)
    assert np.abs(J @ Q).max() <= 1e-12 * scale
    np.testing.assert_allclose(state.Qdot, fd_Q, atol=1e-6 * scale**2)
    np.testing.assert_allclose(state.Q, Q, atol=1e-14)
    # Identity block on q1, Omega on q2.
    np.testing.assert_array_equal(Q[list(c.q1_indices)], np.eye(robot.nv - c.dim))
    np.testing.assert_allclose(Q[list(c.q2_indices)], c.Omega(q), atol=1e-14)


@pytest.mark.parametrize("case", sorted(CASES))
def test_evaluate_agrees_with_the_single_methods(case, rng):
    c = constraint_for(case)
    for _ in range(20):
        q = c.robot.random_configuration(rng)
        v = rng.standard_normal(c.robot.nv)
        try:
            s = c.evaluate(q, v)
        except (fm.SingularConstraintError, fm.SurfaceSingularityError):
            continue
        np.testing.assert_allclose(s.phi, c.phi(q), atol=1e-14)
        np.testing.assert_allclose(s.J_phi, c.jacobian(q), atol=1e-14)
        np.testing.assert_allclose(s.gamma, c.drift(q, v), atol=1e-12)
        np.testing.assert_allclose(s.Jdot_phi, c.jacobian_derivative(q, v), atol=1e-12)
        np.testing.assert_allclose(s.phi_dot, c.jacobian(q) @ v, atol=1e-13)
        np.testing.assert_allclose(s.Jdot_phi @ v, s.gamma, atol=1e-12)
        np.testing.assert_allclose(s.x, c.robot.tool_position(q), atol=1e-15)
        assert s.condition_number == pytest.approx(c.condition_number(q))
        return
    pytest.fail("no regular state found")


def test_drift_for_the_plane_is_the_tool_drift_acceleration(rng):
    c = constraint_for("paper_arm-plane")
    q, v = rng.uniform(-2, 2, 2), rng.standard_normal(2)
    # Theta = 1.2 - x: gamma = -a0_x, no curvature term.
    assert c.drift(q, v)[0] == pytest.approx(-c.robot.tool_drift_acceleration(q, v)[0])


def test_phi_and_clearance_follow_the_sign_convention(paper):
    c = fm.Constraint(paper, MIRROR, 0.001)
    q = np.array([-0.2, 0.3])
    x = paper.tool_position(q)[0]
    assert c.clearance(q)[0] == pytest.approx(1.2 - x)
    assert c.phi(q)[0] == pytest.approx(1.2 - x - 0.001)
    assert c.delta == 0.001
    assert c.dim == 1


def test_partition_is_chosen_once_and_kept(ur5, rng):
    c = fm.Constraint(ur5, fm.PlaneSurface([0, 0, 0.1], [0, 0, 1]), 0.005)
    assert c.partition is None
    q = np.array([0.0, -1.2, 1.6, -1.97, -1.57, 0.0])
    Q = c.Q(q)
    chosen = c.partition
    assert chosen is not None
    # The last joint turns the tool about its own axis: its column of J_phi is zero.
    assert abs(c.jacobian(q)[0, 5]) < 1e-12
    assert chosen != (5,)
    assert np.abs(c.jacobian(q) @ Q).max() < 1e-12
    other = ur5.random_configuration(rng)
    c.Q(other)
    assert c.partition == chosen
    assert c.choose_partition([other]) == chosen


def test_choose_partition_picks_the_best_conditioned_joint(paper):
    c = fm.Constraint(paper, MIRROR, 0.001)
    # Near q1 + q2 = 0 link 2 is parallel to the mirror's normal: joint 2 barely moves x.
    configurations = [np.array([-0.5, 0.5 + d]) for d in (-0.05, 0.0, 0.05)]
    worst = c.partition_conditions(configurations)
    assert worst[(1,)] > 100 * worst[(0,)]
    assert c.choose_partition(configurations) == (0,)
    assert c.partition is None  # choosing changes nothing: the chosen one is a new constraint
    chosen = c.with_partition(c.choose_partition(configurations))
    assert (chosen.q1_indices, chosen.q2_indices) == ((1,), (0,))
    assert (chosen.surface, chosen.delta, chosen.robot) == (c.surface, c.delta, c.robot)
    with pytest.raises(fm.ConfigError, match="no partition yet"):
        _ = c.q1_indices


def test_a_controller_or_a_plan_never_changes_the_constraint_it_was_given(paper):
    # The probe: a controller built on a constraint without a partition used to fix
    # one on the caller's object, which a second controller on another trajectory inherited.
    c = fm.Constraint(paper, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5)
    planned = fm.plan_on_surface(c, path, duration=1.0, q_guess=[-0.88, 1.67])
    assert c.partition is None
    assert planned.task.partition == (1,)
    first = fm.FineMotionController(paper, c, planned, control_period=1e-3)
    assert c.partition is None
    assert first.constraint.partition == planned.task.partition
    # Another trajectory, held where joint 1 is the better q2: its controller chooses its
    # own, and the first keeps the plan's.
    q = fm.Constraint(paper, MIRROR, 0.001).project(np.array([0.3, 1.0]))  # on the surface
    still = fm.SampledJointTrajectory(paper, np.linspace(0.0, 1.0, 6), np.tile(q, (6, 1)))
    second = fm.FineMotionController(paper, c, still, control_period=1e-3)
    assert c.choose_partition([q]) == (0,)
    assert second.constraint.partition == (0,)
    assert first.constraint.partition == (1,)
    assert c.partition is None


def test_named_partition_and_singular_decomposition(paper):
    c = fm.Constraint(paper, MIRROR, 0.001, partition=["joint2"])
    assert c.partition == (1,)
    q = np.array([-0.5, 0.5])  # s12 = 0: J2 (joint 2's column) vanishes
    assert c.condition_number(q) == np.inf
    with pytest.raises(fm.SingularConstraintError, match="near singular") as info:
        c.Q(q)
    assert info.value.condition_number == np.inf
    assert info.value.partition == (1,)
    np.testing.assert_array_equal(info.value.q, q)
    with pytest.raises(fm.SingularConstraintError):
        c.evaluate(q, np.zeros(2))
    strict = fm.Constraint(paper, MIRROR, 0.001, partition=[1], max_condition=1.5)
    q = np.array([0.5, 0.3])
    assert strict.condition_number(q) > 1.5
    with pytest.raises(fm.SingularConstraintError, match=r"exceeds 1\.5"):
        strict.Omega(q)


def test_project_lands_on_the_growth_surface_with_minimal_motion(robot, rng):
    surface = {
        "planar_2dof": MIRROR,
        "ur5": fm.SphereSurface([0.45, 0.1, 0.0], 0.25),
        "panda": fm.CylinderSurface([0.5, 0.0, 0.0], [0, 0, 1], 0.08),
    }[robot.name]
    c = fm.Constraint(robot, surface, 0.003)
    start = robot.reference_configuration if robot.name != "planar_2dof" else np.array([-0.9, 1.7])
    on = c.project(robot.integrate(start, 0.05 * rng.standard_normal(robot.nv)))
    assert np.abs(c.phi(on)).max() <= 1e-12
    # From a small step off the manifold the motion back is normal to it, in range(J_phi^T).
    q0 = robot.integrate(on, 1e-3 * rng.standard_normal(robot.nv))
    q = c.project(q0)
    assert np.abs(c.phi(q)).max() <= 1e-12
    d = robot.difference(q0, q)
    J = c.jacobian(q)
    tangential = d - J.T @ np.linalg.solve(J @ J.T, J @ d)
    assert np.linalg.norm(d) > 1e-6
    assert np.linalg.norm(tangential) < 1e-2 * np.linalg.norm(d)


def test_project_failure(paper):
    far = fm.Constraint(paper, fm.PlaneSurface([3.0, 0, 0], [-1, 0, 0]), 0.0)
    with pytest.raises(fm.ProjectionError) as info:
        far.project([0.3, 0.4])
    assert info.value.residual > 1.0


def test_constraint_errors(paper, ur5):
    with pytest.raises(fm.ConfigError, match="clearance must be finite and >= 0"):
        fm.Constraint(paper, MIRROR, -0.001)
    line = fm.IntersectionSurface(MIRROR, fm.PlaneSurface([0, 0, 0], [0, 0, 1]))
    with pytest.raises(fm.ConfigError, match="more than 2 joints"):
        fm.Constraint(paper, line, 0.0)
    with pytest.raises(fm.ConfigError, match=r"must be a finemotion\.Robot"):
        fm.Constraint("paper", MIRROR, 0.0)
    with pytest.raises(fm.ConfigError, match="must be a finemotion Surface"):
        fm.Constraint(paper, "mirror", 0.0)
    with pytest.raises(fm.ConfigError, match="'elbow' is not a joint; joints are"):
        fm.Constraint(paper, MIRROR, 0.0, partition=["elbow"])
    with pytest.raises(fm.ConfigError, match="needs 1 distinct joints"):
        fm.Constraint(paper, MIRROR, 0.0, partition=[0, 1])
    with pytest.raises(fm.ConfigError, match=r"velocity index in 0\.\.5"):
        fm.Constraint(ur5, MIRROR, 0.0, partition=[6])
    with pytest.raises(fm.ConfigError, match="no partition yet"):
        _ = fm.Constraint(paper, MIRROR, 0.0).q1_indices
    with pytest.raises(fm.InvalidArrayError, match="q must be finite"):
        fm.Constraint(paper, MIRROR, 0.0).phi([np.nan, 0.0])
    with pytest.raises(fm.ConfigError, match="at least one configuration"):
        fm.Constraint(paper, MIRROR, 0.0).choose_partition([])
    with pytest.raises(fm.SingularConstraintError, match="every choice"):
        # At q = 0 the arm is stretched along x, normal to the mirror: J_phi = 0.
        fm.Constraint(paper, MIRROR, 0.0).choose_partition([np.zeros(2)])


def test_a_partition_whose_j2_changes_sign_is_singular_however_fine_the_samples():
    # The Panda's helix around the pillar: joint 4's dphi/dq goes from -0.31 to +0.27 and
    # crosses zero at 1.35 s, between samples that are all well conditioned.
    setup = fm.studies.build_setup(study("panda_pillar_nozzle", duration=1.0).scenario)
    long = study("panda_pillar_nozzle", duration=3.0).scenario
    with pytest.raises(fm.SingularConstraintError, match=r"every choice of q2 joints") as info:
        fm.studies.build_setup(long)
    assert info.value.condition_number == math.inf
    # Over the first second joint 4 keeps its sign: it is the partition, and finite.
    assert setup.task.partition == (3,)
    samples = setup.trajectory.sample(np.linspace(0.0, 1.0, 21)).q
    worst = setup.task.partition_conditions(samples)
    assert 1.0 < worst[(3,)] < 10.0
    assert worst[(6,)] == math.inf  # the last joint's dphi/dq flickers around zero
