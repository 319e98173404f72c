"""Time laws, Cartesian paths on the growth surface, IK to joint trajectories, excitation."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import PAPER_URDF, load, study

import finemotion as fm
from finemotion.trajectory._reach import point_in_front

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
    assert trajectory.task.surface is constraint.surface
    constraint = trajectory.task  # the plan's, with the partition it chose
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
    # Derivatives are consistent with central differences of q_d, inside a spline piece
    # (where q_d is one quintic); the tolerance is the difference's own error bound.
    h = 1e-5
    knots = trajectory.sample_times
    for t in np.linspace(0.05, trajectory.duration - 0.05, 23):
        i = int(np.searchsorted(knots, t)) - 1
        t = 0.5 * (knots[i] + knots[i + 1])  # the piece's middle: t +- h stays inside
        s = trajectory.evaluate(t)
        for order, (lower, upper) in enumerate((("q", "v"), ("v", "a"), ("a", "jerk"))):
            numeric = fd(lambda u, name=lower: getattr(trajectory.evaluate(u), name), t, h)
            target = getattr(s, upper)
            bound = fd_bound(trajectory, order, h)
            np.testing.assert_allclose(numeric, target, rtol=0, atol=bound)


def fd_bound(trajectory, order: int, h: float) -> float:
    """The error bound of ``(f(t + h) - f(t - h)) / 2h`` for ``f = d^order q_d / dt^order``
    inside one piece: the truncation ``h^2 / 6 max |d^3 f / dt^3|``, plus the rounding of ``f``
    (a few ``eps`` of the sum of its terms' magnitudes, and of ``q``) divided by ``h``.
    From the spline's coefficients: per piece, highest power first, shape (6, T - 1, nv)."""
    c = trajectory._coefficients
    dt = np.diff(trajectory.sample_times)[:, None]

    def magnitude(k: int) -> float:  # the largest sum of |terms| of d^k q / dt^k on a piece
        terms = [np.abs(c[5 - j]) * math.perm(j, k) * dt ** (j - k) for j in range(k, 6)]
        return float(sum(terms).max())

    scale = magnitude(order) + (np.abs(trajectory.sample_positions).max() if order == 0 else 0)
    return h * h / 6 * magnitude(order + 3) + 8 * np.finfo(float).eps * scale / h


@pytest.mark.slow
@pytest.mark.numerics
def test_plan_the_paper_slide(paper):
    constraint = fm.Constraint(paper, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5)
    trajectory = fm.plan_on_surface(constraint, path, duration=3.0, q_guess=[-0.88, 1.67])
    assert trajectory.duration == 3.0
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-9, between_tol=1e-9)
    samples = trajectory.sample(np.linspace(0, 3, 31))
    assert np.all(samples.q[:, 1] > 0.0)  # the elbow branch of the guess is kept
    assert constraint.partition is None  # the plan's task has it; the caller's is unchanged
    assert trajectory.task.partition is not None
    assert trajectory.task.surface is constraint.surface
    # After the ramp the tool moves along +Z at 0.16 m/s.
    s = trajectory.evaluate(2.0)
    np.testing.assert_allclose(paper.tool_jacobian(s.q) @ s.v, [0.0, 0.0, 0.16], atol=1e-9)


@pytest.mark.slow
@pytest.mark.numerics
def test_plan_ur5_over_a_dome(ur5):
    constraint = fm.Constraint(ur5, DOME, 0.005)
    _, _, path = PATHS["arc"]
    trajectory = fm.plan_on_surface(constraint, path, duration=2.0, q_guess=UR5_GUESS)
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-6, between_tol=1e-8)
    assert trajectory.task.partition != (5,)


@pytest.mark.slow
@pytest.mark.numerics
def test_plan_panda_along_a_helix(panda):
    constraint = fm.Constraint(panda, PILLAR, 0.01)
    _, _, path = PATHS["helix"]
    # Over 2 s every joint's dphi/dq changes sign somewhere: no fixed partition is regular.
    with pytest.raises(fm.SingularConstraintError, match="every choice of q2 joints"):
        fm.plan_on_surface(fm.Constraint(panda, PILLAR, 0.01), path, duration=2.0)
    trajectory = fm.plan_on_surface(constraint, path, duration=1.0)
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


# ---------------------------------------------------------------- first posture, limits

L1, L2 = 1.0, 0.8  # the paper arm's links [m]
ZOO = ("ur3", "ur5", "ur10", "panda", "kinova", "z1", "xarm7", "bravo7_no_ee")


def paper_ik(x, z, elbow):
    """The paper arm's two postures reaching (x, z): elbow = +1 down (q2 > 0), -1 up."""
    q2 = elbow * math.acos((x * x + z * z - L1 * L1 - L2 * L2) / (2 * L1 * L2))
    q1 = math.atan2(z, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    return np.array([q1, q2])


def paper_variant(tmp_path, *, joint1="revolute", joint2_limits=(-math.pi, math.pi)):
    """The paper arm's URDF with joint1 of another type and other limits on joint2."""
    text = PAPER_URDF.read_text()
    first, second = text.split('<joint name="joint2"')
    first = first.replace(
        '<joint name="joint1" type="revolute">', f'<joint name="joint1" type="{joint1}">'
    )
    lo, hi = joint2_limits
    second = second.replace(
        'lower="-3.141592653589793" upper="3.141592653589793"', f'lower="{lo!r}" upper="{hi!r}"', 1
    )
    path = tmp_path / f"paper_{joint1}_{lo:.3f}_{hi:.3f}.urdf"
    path.write_text(first + '<joint name="joint2"' + second)
    return fm.Robot.from_urdf(path, "tool")


def within_limits(robot, q):
    """Joint by joint: one-coordinate joints within their limits, (cos, sin) pairs unit."""
    model = robot.model
    for j in range(1, model.njoints):
        i, nq = model.joints[j].idx_q, model.joints[j].nq
        if nq == 1:
            lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            assert np.all((q[:, i] >= lo - 1e-9) & (q[:, i] <= hi + 1e-9)), (model.names[j], lo, hi)
        else:
            np.testing.assert_allclose(np.hypot(q[:, i], q[:, i + 1]), 1.0, atol=1e-12)


def test_reach_is_a_ball_around_the_first_joint(paper, ur5, rng):
    origin, reach = paper.tool_kinematics().reach()
    np.testing.assert_allclose(origin, 0.0, atol=1e-15)
    assert reach == pytest.approx(L1 + L2, abs=1e-12)
    # UR5: shoulder offset, upper arm (with the elbow offset), forearm, wrists, flange [m].
    _, reach = ur5.tool_kinematics().reach()
    expected = 0.13585 + math.hypot(0.1197, 0.425) + 0.39225 + 0.093 + 0.09465 + 0.0823
    assert reach == pytest.approx(expected, abs=1e-9)
    for name in ("ur5", "panda", "kinova"):
        robot = ur5 if name == "ur5" else fm.Robot.from_example(name)
        origin, reach = robot.tool_kinematics().reach()
        distances = [
            np.linalg.norm(robot.tool_position(robot.random_configuration(rng)) - origin)
            for _ in range(300)
        ]
        assert max(distances) <= reach
        assert max(distances) > 0.6 * reach  # a bound, not a wild overestimate


def test_point_in_front_is_a_part_of_the_reach_ahead_of_the_base(paper, ur5):
    np.testing.assert_allclose(point_in_front(paper), [0.9, 0.0, 0.0], atol=1e-12)
    # UR5 at q = 0: the tool is at (a2 + a3, d4 + d6) from the base axis, the first joint d1 up.
    front = np.array([0.81725, 0.19145]) / math.hypot(0.81725, 0.19145)
    reach = ur5.tool_kinematics().reach()[1]
    expected = [*(0.3 * reach * front), 0.089159]
    np.testing.assert_allclose(point_in_front(ur5, 0.3), expected, atol=1e-9)
    with pytest.raises(fm.ConfigError, match=r"fraction must be in \(0, 1\].*got 1.5"):
        point_in_front(ur5, 1.5)


@pytest.mark.slow
def test_plan_the_paper_mirror_without_a_guess(paper):
    scenario = study("paper_mirror").scenario.values
    s, p = scenario["surface"], scenario["path"]
    mirror = fm.PlaneSurface(s["point"], s["normal"])
    path = fm.slide_on_plane(
        mirror,
        s["clearance"],
        p["start"],
        p["direction"],
        speed=p["speed"],
        ramp_time=p["ramp_time"],
    )
    constraint = fm.Constraint(paper, mirror, s["clearance"])
    # The default start q = 0 is the stretched, singular arm (the tool at x = l1 + l2). A
    # target straight along it is only a radial error, which the stretched arm's Jacobian
    # cannot see: from q = 0 alone the solve never bends the elbow.
    radial = fm.slide_on_plane(mirror, s["clearance"], [1.199, 0, 0], p["direction"], speed=0.1)
    with pytest.raises(fm.IKError, match=r"t = 0 s \(singular start\).*rank 1 < 2") as info:
        fm.plan_on_surface(constraint, radial, duration=0.1, ik_starts=0)
    assert info.value.reason == "singular start"
    assert info.value.residual == pytest.approx(L1 + L2 - 1.199, abs=1e-9)  # it never moved
    np.testing.assert_array_equal(info.value.start, [0.0, 0.0])
    # The scenario's target has a part across the arm, so decreasing steps bend the elbow
    # from q = 0 too, alone or with the spread starts: the solution nearest q = 0 is elbow
    # up (paper_study's second variant); the scenario's q_guess picks elbow down.
    x0 = np.array(p["start"])
    for starts in (0, 8):
        trajectory = fm.plan_on_surface(
            constraint, path, duration=scenario[""]["duration"], ik_starts=starts
        )
        np.testing.assert_allclose(
            trajectory.evaluate(0.0).q, paper_ik(x0[0], x0[2], -1), atol=1e-9
        )
    assert np.all(trajectory.sample(np.linspace(0, 3, 31)).q[:, 1] < 0.0)
    # The samples are solved to 1e-10 m, 1 ms apart: velocity errors up to ~1e-7 rad/s, 1e-6
    # of the 0.14 rad/s peak.
    check_trajectory(constraint, path, trajectory, tangency_rtol=1e-6, between_tol=1e-9)
    guessed = fm.plan_on_surface(
        constraint, path, duration=0.1, q_guess=scenario["robot"]["q_guess"]
    )
    np.testing.assert_allclose(guessed.evaluate(0.0).q, paper_ik(x0[0], x0[2], 1), atol=1e-9)


def test_first_posture_from_the_spread_starts_within_the_limits(tmp_path):
    elbow_up_only = paper_variant(tmp_path, joint2_limits=(-math.pi, 0.0))
    constraint = fm.Constraint(elbow_up_only, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.1)
    # The guess converges to elbow down, outside the limits; a spread start finds elbow up.
    trajectory = fm.plan_on_surface(constraint, path, duration=0.1, q_guess=[-0.88, 1.67])
    np.testing.assert_allclose(trajectory.evaluate(0.0).q, paper_ik(1.199, -0.2, -1), atol=1e-9)
    with pytest.raises(fm.IKError, match=r"\(joint limit\).*joint 'joint2' \(q = 1.67247") as info:
        fm.plan_on_surface(constraint, path, duration=0.1, q_guess=[-0.88, 1.67], ik_starts=0)
    e = info.value
    assert (e.reason, e.joint, e.time) == ("joint limit", "joint2", 0.0)
    assert e.value == pytest.approx(paper_ik(1.199, -0.2, 1)[1], abs=1e-9)
    assert e.limits == (-math.pi, 0.0)
    assert e.residual < 1e-12


def test_first_posture_failures_say_why(paper, ur5):
    constraint = fm.Constraint(paper, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.1)
    with pytest.raises(fm.IKError, match=r"\(no convergence\).*tolerance of 1e-30 m") as info:
        fm.plan_on_surface(constraint, path, duration=0.1, tolerance=1e-30)
    assert info.value.reason == "no convergence"
    assert info.value.residual < 1e-12
    assert info.value.start is not None
    # Within the reach bound, but not of the real arm: no start comes close.
    x = point_in_front(ur5, 0.95)
    table = fm.PlaneSurface(x, [0, 0, 1])
    path = fm.slide_on_plane(table, 0.0, x, [0, 1, 0], speed=0.1)
    with pytest.raises(fm.IKError, match=r"\(unreachable\): the residual stays above") as info:
        fm.plan_on_surface(fm.Constraint(ur5, table, 0.0), path, duration=0.1)
    assert info.value.reason == "unreachable"
    assert info.value.residual > 0.1
    with pytest.raises(fm.ConfigError, match=r"ik_starts must be an integer >= 0.*got -1"):
        fm.plan_on_surface(constraint, path, duration=0.1, ik_starts=-1)


@pytest.mark.parametrize("turns", [0, 1])
def test_joint_limits_hold_next_to_a_continuous_joint(tmp_path, turns):
    shift = 2 * math.pi * turns
    arm = paper_variant(tmp_path, joint1="continuous", joint2_limits=(1.5 + shift, 1.7 + shift))
    assert (arm.nq, arm.nv) == (3, 2)
    constraint = fm.Constraint(arm, MIRROR, 0.001)
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.5)
    # The guess as joint angles (nv,); the slide bends the elbow out of [1.5, 1.7] (+ 2 pi).
    with pytest.raises(fm.IKError, match=r"t = \S+ s leaves the limits of joint 'joint2'") as info:
        fm.plan_on_surface(constraint, path, duration=2.0, q_guess=[-0.88, 1.67])
    e = info.value
    assert (e.reason, e.joint) == ("joint limit", "joint2")
    assert 0.0 < e.time < 2.0
    assert e.limits == (1.5 + shift, 1.7 + shift)
    assert 0.0 < min(abs(e.value - 1.5 - shift), abs(e.value - 1.7 - shift)) < 0.01
    assert not 1.5 + shift <= e.value <= 1.7 + shift


@pytest.mark.parametrize(
    "limits",
    [
        (1.0 + 2 * math.pi, 2.5 + 2 * math.pi),  # only q2 + 2 pi fits, from the start on
        (1.67, 1.67 + 2 * math.pi + 0.05),  # q2 fits at the start, q2 + 2 pi all along
    ],
)
def test_a_limited_angle_moves_by_whole_turns_into_its_limits(paper, tmp_path, limits):
    path = fm.slide_on_plane(MIRROR, 0.001, [1.199, 0, -0.2], [0, 0, 1], speed=0.16, ramp_time=0.5)
    guess = [-0.88, 1.67]
    free = fm.plan_on_surface(
        fm.Constraint(paper, MIRROR, 0.001), path, duration=3.0, q_guess=guess
    )
    times = np.linspace(0.0, 3.0, 61)
    expected = free.sample(times).q
    assert expected[:, 1].min() < 1.67 < expected[0, 1]  # the elbow opens past 1.67 rad
    # joint1 continuous: (cos q1, sin q1).
    arm = paper_variant(tmp_path, joint1="continuous", joint2_limits=limits)
    constraint = fm.Constraint(arm, MIRROR, 0.001)
    q = fm.plan_on_surface(constraint, path, duration=3.0, q_guess=guess).sample(times).q
    np.testing.assert_allclose(q[:, 0], np.cos(expected[:, 0]), atol=1e-9)
    np.testing.assert_allclose(q[:, 1], np.sin(expected[:, 0]), atol=1e-9)
    np.testing.assert_allclose(q[:, 2], expected[:, 1] + 2 * math.pi, atol=1e-9)


def test_q_guess_is_normalized_or_given_as_angles():
    kinova = fm.Robot.from_example("kinova")
    x = point_in_front(kinova)
    table = fm.PlaneSurface(x, [0, 0, 1])
    constraint = fm.Constraint(kinova, table, 0.0)
    path = fm.slide_on_plane(table, 0.0, x, [0, 1, 0], speed=0.05)
    q0 = fm.plan_on_surface(constraint, path, duration=0.05).evaluate(0.0).q
    rounded = np.round(q0, 6)
    assert abs(rounded[0] ** 2 + rounded[1] ** 2 - 1.0) > 1e-8  # a (cos, sin) pair not unit
    for guess in (rounded, pin.difference(kinova.model, pin.neutral(kinova.model), q0)):
        start = fm.plan_on_surface(constraint, path, duration=0.05, q_guess=guess).evaluate(0.0).q
        np.testing.assert_allclose(start, q0, atol=1e-5)
        np.testing.assert_allclose(np.hypot(start[[0, 4, 7]], start[[1, 5, 8]]), 1.0, atol=1e-12)
    with pytest.raises(fm.ConfigError, match="q_guess"):
        fm.plan_on_surface(constraint, path, duration=0.05, q_guess=np.zeros(7))


@pytest.mark.slow
@pytest.mark.parametrize("name", ZOO)
def test_every_arm_plans_a_table_slide_without_a_guess(name):
    robot = load(name)
    x0 = point_in_front(robot)
    table = fm.PlaneSurface(x0 - [0.0, 0.0, 0.002], [0, 0, 1])
    constraint = fm.Constraint(robot, table, clearance=0.002)
    sideways = np.cross([0.0, 0.0, 1.0], x0)
    path = fm.slide_on_plane(table, 0.002, x0, sideways, speed=0.08, ramp_time=0.3)
    trajectory = fm.plan_on_surface(constraint, path, duration=1.5)
    times = trajectory.sample_times
    q = trajectory.sample(times[(times >= 0.0) & (times <= 1.5 + 1e-12)]).q
    within_limits(robot, q)
    assert max(float(np.abs(constraint.phi(qk)).max()) for qk in q) <= 1e-9
    np.testing.assert_allclose(robot.tool_position(q[0]), x0, atol=1e-9)
    end = robot.tool_position(q[-1])
    assert np.linalg.norm(end - x0) == pytest.approx(0.08 * (1.5 - 0.15), abs=1e-8)
    assert end[2] == pytest.approx(x0[2], abs=1e-9)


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
