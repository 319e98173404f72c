"""Time laws, Cartesian paths on the growth surface, IK to joint trajectories, excitation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import PAPER_URDF

import finemotion as fm

MIRROR = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])
DOME = fm.SphereSurface([0.45, 0.1, 0.0], 0.25)
PILLAR = fm.CylinderSurface([0.5, 0.0, 0.0], [0, 0, 1], 0.08)
UR5_GUESS = np.array([0.0, -1.2, 1.6, -1.97, -1.57, 0.0])


def fd(f, t, h):
    return (f(t + h) - f(t - h)) / (2 * h)


# ---------------------------------------------------------------- time laws


@pytest.mark.parametrize(
    "law", [fm.RampedSpeed(0.16, 0.5), fm.RampedSpeed(0.3), fm.RestToRest(0.4, 1.5)], ids=repr
)
def test_time_law_derivatives_are_consistent(law):
    h = 1e-6
    for t in np.linspace(-0.2, 2.0, 37):
        s = law.evaluate(t)
        for k in range(3):
            numeric = fd(lambda u, k=k: law.evaluate(u)[k], t, h)
            assert numeric == pytest.approx(s[k + 1], abs=1e-6 * max(1.0, abs(s[k + 1])))


def test_ramped_speed_reaches_speed_smoothly():
    law = fm.RampedSpeed(0.16, 0.5)
    assert law.evaluate(-1.0) == (0.0, 0.0, 0.0, 0.0)
    s, sd, sdd, sddd = law.evaluate(0.5)
    assert (s, sd, sdd, sddd) == pytest.approx((0.04, 0.16, 0.0, 0.0), abs=1e-15)
    assert law.evaluate(1.5)[0] == pytest.approx(0.04 + 0.16)
    # C^3 at both ends of the ramp: jerk and acceleration vanish there.
    assert law.evaluate(1e-9)[2:] == pytest.approx((0.0, 0.0), abs=1e-6)
    assert law.evaluate(0.5 - 1e-9)[2:] == pytest.approx((0.0, 0.0), abs=1e-6)
    assert law.duration is None


def test_rest_to_rest():
    law = fm.RestToRest.with_peak_speed(0.3, speed=0.1)
    assert law.duration == pytest.approx(35 / 16 * 3.0)
    assert law.evaluate(law.duration) == (0.3, 0.0, 0.0, 0.0)
    assert law.evaluate(law.duration / 2)[1] == pytest.approx(0.1)


# ---------------------------------------------------------------- paths


def paths():
    return {
        "slide": (
            MIRROR,
            0.001,
            fm.slide_on_plane(MIRROR, 0.001, [1.1, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5),
        ),
        "raster": (
            MIRROR,
            0.002,
            fm.raster_on_plane(
                MIRROR,
                0.002,
                [1.2, -0.1, 0.0],
                [0, 1, 0],
                across=[0, 0, 1],
                length=0.2,
                width=0.1,
                lines=3,
                speed=0.1,
            ),
        ),
        "arc": (
            DOME,
            0.005,
            fm.arc_on_sphere(DOME, 0.005, [-0.6, 0, 0.8], [0.6, 0, 0.8], speed=0.1, ramp_time=0.3),
        ),
        "arc_rest": (
            DOME,
            0.005,
            fm.arc_on_sphere(
                DOME, 0.005, [-0.6, 0, 0.8], [0.6, 0, 0.8], speed=0.1, rest_to_rest=True
            ),
        ),
        "helix": (
            PILLAR,
            0.01,
            fm.helix_on_cylinder(
                PILLAR,
                0.01,
                start_angle=math.pi,
                start_height=0.35,
                pitch=0.05,
                speed=0.1,
                ramp_time=0.3,
            ),
        ),
    }


PATHS = paths()


@pytest.mark.parametrize("name", sorted(PATHS))
def test_paths_lie_on_the_growth_surface_with_consistent_derivatives(name):
    surface, delta, path = PATHS[name]
    h = 1e-5
    end = path.duration or 3.0
    # Away from t = 0, where the jerk has a corner (the time laws are C^3, not C^4).
    for t in np.linspace(0.0123, end - 0.0123, 41):
        sample = path.evaluate(t)
        assert surface.value(sample.x)[0] == pytest.approx(delta, abs=1e-12)
        # The velocity is tangent to the growth surface.
        assert abs(surface.gradient(sample.x)[0] @ sample.xd) < 1e-12
        np.testing.assert_allclose(fd(lambda u: path.evaluate(u).x, t, h), sample.xd, atol=1e-8)
        np.testing.assert_allclose(fd(lambda u: path.evaluate(u).xd, t, h), sample.xdd, atol=1e-7)
        np.testing.assert_allclose(fd(lambda u: path.evaluate(u).xdd, t, h), sample.xddd, atol=1e-5)


def test_slide_speed_and_direction():
    _, _, slide = PATHS["slide"]
    x0 = slide.position(0.0)
    np.testing.assert_allclose(x0, [1.199, 0.0, -0.2])
    sample = slide.evaluate(2.0)
    np.testing.assert_allclose(sample.xd, [0.0, 0.0, 0.16], atol=1e-15)
    assert sample.x[2] == pytest.approx(-0.2 + 0.04 + 0.16 * 1.5)


def test_raster_visits_the_corners_and_stops_there():
    _, _, raster = PATHS["raster"]
    assert raster.duration is not None
    end = raster.evaluate(raster.duration)
    np.testing.assert_allclose(end.x, [1.198, 0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(end.xd, 0.0, atol=1e-15)
    xs = np.array([raster.position(t) for t in np.linspace(0, raster.duration, 400)])
    assert xs[:, 1].min() == pytest.approx(-0.1)
    assert xs[:, 1].max() == pytest.approx(0.1)
    assert xs[:, 2].min() == pytest.approx(0.0)
    assert xs[:, 2].max() == pytest.approx(0.1)
    speeds = [np.linalg.norm(raster.evaluate(t).xd) for t in np.linspace(0, raster.duration, 400)]
    assert max(speeds) == pytest.approx(0.1, rel=1e-3)


def test_arc_and_helix_geometry():
    _, _, arc = PATHS["arc_rest"]
    end = arc.evaluate(arc.duration)
    np.testing.assert_allclose(end.x, DOME.center + 0.255 * np.array([0.6, 0, 0.8]), atol=1e-12)
    _, _, helix = PATHS["helix"]
    # One turn of arc length 2 pi sqrt(r^2 + b^2) rises by the pitch.
    r, b = 0.09, 0.05 / (2 * math.pi)
    turn = 2 * math.pi * math.hypot(r, b) / 0.1
    t0 = 0.5
    rise = helix.position(t0 + turn)[2] - helix.position(t0)[2]
    assert rise == pytest.approx(0.05, abs=1e-12)


def test_projected_user_path():
    with pytest.warns(fm.NumericalDerivativeWarning, match="central differences in time"):
        path = fm.projected_path(lambda t: [1.0, 0.05 * t, 0.3 * math.sin(t)], MIRROR, 0.001)
    for t in (0.0, 0.7, 1.4):
        sample = path.evaluate(t)
        assert MIRROR.value(sample.x)[0] == pytest.approx(0.001, abs=1e-13)
        np.testing.assert_allclose(sample.xd, [0.0, 0.05, 0.3 * math.cos(t)], atol=1e-9)
        np.testing.assert_allclose(sample.xdd, [0.0, 0.0, -0.3 * math.sin(t)], atol=1e-6)


def test_path_errors():
    with pytest.raises(fm.ConfigError, match="normal to the plane"):
        fm.slide_on_plane(MIRROR, 0.001, [1.1, 0, 0], [1, 0, 0], speed=0.1)
    with pytest.raises(fm.ConfigError, match="speed must be finite and > 0"):
        fm.slide_on_plane(MIRROR, 0.001, [1.1, 0, 0], [0, 0, 1], speed=0.0)
    with pytest.raises(fm.ConfigError, match="must be a PlaneSurface"):
        fm.slide_on_plane(DOME, 0.001, [1.1, 0, 0], [0, 0, 1], speed=0.1)
    with pytest.raises(fm.ConfigError, match="lines must be an integer >= 2"):
        fm.raster_on_plane(
            MIRROR, 0.0, [1.2, 0, 0], [0, 1, 0], length=0.1, width=0.1, lines=1, speed=0.1
        )
    with pytest.raises(fm.ConfigError, match="parallel"):
        fm.arc_on_sphere(DOME, 0.0, [0, 0, 1], [0, 0, 2], speed=0.1)
    with pytest.raises(fm.ConfigError, match="only the last path"):
        fm.SequencePath([PATHS["slide"][2], PATHS["slide"][2]])
    with pytest.raises(fm.ConfigError, match="fn must be callable"):
        fm.projected_path("x(t)", MIRROR, 0.0)


# ---------------------------------------------------------------- planning


def check_trajectory(constraint, path, trajectory, *, tangency_rtol, between_tol):
    robot = constraint.robot
    times = trajectory.sample_times
    inside = times[(times >= 0.0) & (times <= trajectory.duration + 1e-12)]
    samples = trajectory.sample(inside)
    phis = np.array([constraint.phi(q) for q in samples.q])
    assert np.abs(phis).max() <= 1e-9
    q1, q2 = list(constraint.q1_indices), list(constraint.q2_indices)
    assert len(q2) == constraint.dim
    v_scale = np.abs(samples.v).max()
    worst = 0.0
    for q, v in zip(samples.q, samples.v, strict=True):
        worst = max(worst, float(np.abs(v - constraint.Q(q) @ v[q1]).max()))
    assert worst <= tangency_rtol * v_scale
    # The tool follows the path between the samples too.
    for t in np.linspace(0.0, trajectory.duration, 37) + 0.0003:
        x = robot.tool_position(trajectory.evaluate(t).q)
        assert np.linalg.norm(x - path.position(t)) <= between_tol
    # Derivatives are consistent with finite differences of q_d.
    h = 1e-5
    for t in np.linspace(0.05, trajectory.duration - 0.05, 23):
        s = trajectory.evaluate(t)
        for lower, upper, scale in (("q", "v", 1.0), ("v", "a", 1.0), ("a", "jerk", 10.0)):
            numeric = fd(lambda u, name=lower: getattr(trajectory.evaluate(u), name), t, h)
            target = getattr(s, upper)
            np.testing.assert_allclose(
                numeric, target, atol=1e-6 * scale * max(1.0, np.abs(target).max())
            )


@pytest.mark.slow
def test_plan_the_paper_slide(paper):
    constraint = fm.Constraint(paper, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5)
    trajectory = fm.plan_on_surface(constraint, path, duration=3.0, q_guess=[-0.88, 1.67])
    assert trajectory.duration == 3.0
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-9, between_tol=1e-9)
    samples = trajectory.sample(np.linspace(0, 3, 31))
    assert np.all(samples.q[:, 1] > 0.0)  # the elbow branch of the guess is kept
    assert constraint.partition is not None
    # After the ramp the tool moves along +Z at 0.16 m/s.
    s = trajectory.evaluate(2.0)
    np.testing.assert_allclose(paper.tool_jacobian(s.q) @ s.v, [0.0, 0.0, 0.16], atol=1e-9)


@pytest.mark.slow
def test_plan_ur5_over_a_dome(ur5):
    constraint = fm.Constraint(ur5, DOME, 0.005)
    _, _, path = PATHS["arc"]
    trajectory = fm.plan_on_surface(constraint, path, duration=2.0, q_guess=UR5_GUESS)
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-6, between_tol=1e-8)
    assert constraint.partition != (5,)


@pytest.mark.slow
def test_plan_panda_along_a_helix(panda):
    constraint = fm.Constraint(panda, PILLAR, 0.01)
    _, _, path = PATHS["helix"]
    trajectory = fm.plan_on_surface(constraint, path, duration=2.0)
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-6, between_tol=1e-8)
    assert trajectory.robot is panda


def test_ik_failures_name_time_residual_and_reason(paper, tmp_path):
    far = fm.PlaneSurface([1.9, 0, 0], [-1, 0, 0])
    constraint = fm.Constraint(paper, far, 0.0)
    path = fm.slide_on_plane(far, 0.0, [1.9, 0, 0.0], [0, 0, 1], speed=0.1)
    with pytest.raises(fm.IKError, match=r"t = 0 s.*unreachable") as info:
        fm.plan_on_surface(constraint, path, duration=0.1, q_guess=[0.1, 0.1])
    assert info.value.reason == "unreachable"
    assert info.value.time == 0.0
    assert info.value.residual == pytest.approx(0.1, abs=2e-3)  # the arm's reach is 1.8 m
    # The boundary of the workspace: reachable only stretched out, where J loses rank.
    edge = fm.PlaneSurface([1.8, 0, 0], [-1, 0, 0])
    path = fm.slide_on_plane(edge, 0.0, [1.8, 0, 0.0], [0, 0, 1], speed=0.1)
    with pytest.raises(fm.IKError, match="singular") as info:
        fm.plan_on_surface(fm.Constraint(paper, edge, 0.0), path, duration=0.1, q_guess=[0.1, 0.1])
    assert info.value.reason == "singular"
    assert info.value.residual < 1e-4
    # A tighter elbow limit than the slide needs.
    urdf = PAPER_URDF.read_text().replace(
        'lower="-3.141592653589793" upper="3.141592653589793" effort="5000" velocity="10"/>\n'
        '    <dynamics damping="0" friction="0"/>\n  </joint>\n\n  <link name="link2">',
        'lower="1.5" upper="1.7" effort="5000" velocity="10"/>\n'
        '    <dynamics damping="0" friction="0"/>\n  </joint>\n\n  <link name="link2">',
    )
    assert 'lower="1.5"' in urdf
    (tmp_path / "limited.urdf").write_text(urdf)
    limited = fm.Robot.from_urdf(tmp_path / "limited.urdf", "tool")
    constraint = fm.Constraint(limited, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.5)
    with pytest.raises(fm.IKError, match=r"joint2.*joint limit") as info:
        fm.plan_on_surface(constraint, path, duration=2.0, q_guess=[-0.88, 1.67])
    assert info.value.reason == "joint limit"
    assert 0.0 < info.value.time < 2.0


def test_plan_rejects_a_path_off_the_growth_surface(paper):
    constraint = fm.Constraint(paper, MIRROR, 0.001)
    wrong = fm.slide_on_plane(MIRROR, 0.002, [1.199, 0, -0.2], [0, 0, 1], speed=0.1)
    with pytest.raises(fm.ConfigError, match="leaves the growth surface at t = 0 s"):
        fm.plan_on_surface(constraint, wrong, duration=0.5, q_guess=[-0.88, 1.67])


# ---------------------------------------------------------------- joint trajectories


def test_sinusoidal_trajectory_and_excitation_family(ur5):
    q0 = UR5_GUESS
    traj = fm.SinusoidalJointTrajectory(
        ur5, q0, [[0.1] * 6, [0.05] * 6], [1.0, 3.0], phases=[0.0, 0.5], duration=4.0
    )
    t = 0.8
    s = traj.evaluate(t)
    expected = q0 + 0.1 * np.sin(t) + 0.05 * np.sin(3 * t + 0.5)
    np.testing.assert_allclose(s.q, expected, atol=1e-15)
    np.testing.assert_allclose(s.v, 0.1 * np.cos(t) + 0.15 * np.cos(3 * t + 0.5), atol=1e-15)
    np.testing.assert_allclose(s.a, -0.1 * np.sin(t) - 0.45 * np.sin(3 * t + 0.5), atol=1e-15)
    np.testing.assert_allclose(s.jerk, -0.1 * np.cos(t) - 1.35 * np.cos(3 * t + 0.5), atol=1e-14)
    family = fm.excitation_family(ur5, q0, [0.1, 0.2, 0.3], [1.0, 2.0], duration=5.0)
    assert len(family) == 6
    assert family[-1].evaluate(0.25 * math.pi).q[0] == pytest.approx(q0[0] + 0.3)
    samples = traj.sample([0.0, 0.5, 1.0])
    assert samples.q.shape == (3, 6)
    assert samples.jerk.shape == (3, 6)


def test_sampled_trajectory_reproduces_its_samples(paper):
    times = np.linspace(0, 1, 11)
    positions = np.column_stack([np.sin(times), times**2])
    traj = fm.SampledJointTrajectory(paper, times, positions)
    for t, q in zip(times, positions, strict=True):
        np.testing.assert_allclose(traj.evaluate(t).q, q, atol=1e-14)
    s = traj.evaluate(0.55)
    assert s.v[1] == pytest.approx(1.1, abs=1e-12)
    assert s.a[1] == pytest.approx(2.0, abs=1e-10)
    assert s.v[0] == pytest.approx(math.cos(0.55), abs=1e-6)


def test_joint_trajectory_errors(paper):
    with pytest.raises(fm.ConfigError, match="strictly increasing"):
        fm.SampledJointTrajectory(paper, [0, 1, 2], np.zeros((3, 2)))
    with pytest.raises(fm.ConfigError, match="strictly increasing"):
        fm.SampledJointTrajectory(paper, [0, 1, 1, 2, 3, 4], np.zeros((6, 2)))
    with pytest.raises(fm.InvalidArrayError, match=r"shape \(6, 2\)"):
        fm.SampledJointTrajectory(paper, np.arange(6.0), np.zeros((6, 3)))
    with pytest.raises(fm.InvalidArrayError, match="amplitudes"):
        fm.SinusoidalJointTrajectory(paper, [0, 0], [[0.1, 0.1, 0.1]], [1.0], duration=1.0)
    with pytest.raises(fm.InvalidArrayError, match="frequencies"):
        fm.SinusoidalJointTrajectory(paper, [0, 0], [[0.1, 0.1]], [1.0, 2.0], duration=1.0)
    with pytest.raises(fm.ConfigError, match="duration must be finite and > 0"):
        fm.SinusoidalJointTrajectory(paper, [0, 0], [0.1, 0.1], [1.0], duration=0.0)
    with pytest.raises(fm.ConfigError, match=r"must be a finemotion\.Robot"):
        fm.SinusoidalJointTrajectory("arm", [0, 0], [0.1, 0.1], [1.0], duration=1.0)


def test_vectorized_sampling_equals_pointwise_evaluation(ur5, paper):
    times = np.array([-0.01, 0.0, 0.137, 0.5, 0.9999, 1.0, 1.3])
    positions = np.column_stack([np.sin(np.linspace(0, 1, 12)), np.linspace(0, 1, 12) ** 3])
    spline = fm.SampledJointTrajectory(paper, np.linspace(0, 1, 12), positions)
    sine = fm.SinusoidalJointTrajectory(
        ur5, UR5_GUESS, [[0.1] * 6, [0.02] * 6], [1.0, 4.0], duration=2.0
    )
    for trajectory in (spline, sine):
        samples = trajectory.sample(times)
        for i, t in enumerate(times):
            s = trajectory.evaluate(t)
            for name in ("q", "v", "a", "jerk"):
                np.testing.assert_allclose(getattr(samples, name)[i], getattr(s, name), atol=1e-13)
