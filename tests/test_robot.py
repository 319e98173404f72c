"""Loading, kinematics of the tool point, parameter edits and URDF round trips."""

from __future__ import annotations

import copy
import itertools
import pickle
import queue
import sys
import warnings
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import PAPER_URDF, assert_bitwise_replay, load, random_state

import finemotion as fm

# ---------------------------------------------------------------- loading


def test_paper_arm_from_package_data_equals_bundled_urdf(paper, rng):
    packaged = fm.paper_arm()
    assert packaged.urdf_path.name == "planar_2dof.urdf"
    q, v, a, _, _ = random_state(paper, rng)
    np.testing.assert_array_equal(packaged.parameters, paper.parameters)
    np.testing.assert_allclose(packaged.inverse_dynamics(q, v, a), paper.inverse_dynamics(q, v, a))


def test_paper_arm_damping_is_settable():
    arm = fm.paper_arm(damping=0.5)
    np.testing.assert_array_equal(arm.damping, [0.5, 0.5])
    np.testing.assert_array_equal(fm.paper_arm(damping=[0.1, 0.2]).damping, [0.1, 0.2])


def test_ur5_default_tool_frame_and_facts(ur5):
    assert ur5.tool_frame == "tool0"
    assert ur5.nq == ur5.nv == 6
    assert ur5.joint_names[0] == "shoulder_pan_joint"
    lower, upper = ur5.position_limits
    assert lower.shape == upper.shape == (6,)
    assert np.all(lower < upper)
    assert ur5.torque_limits.tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    assert ur5.velocity_limits.shape == (6,)
    assert ur5.num_parameters == 66


def test_panda_is_reduced_to_seven_arm_joints(panda):
    import example_robot_data

    full = example_robot_data.load("panda").model
    assert full.nq == 9
    assert panda.nq == panda.nv == 7
    assert all("finger" not in name for name in panda.joint_names)
    assert set(panda.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert panda.tool_frame == "panda_hand_tcp"
    # The fingers' masses are merged into the hand's body, not lost.
    full_mass = sum(full.inertias[j].mass for j in range(1, full.njoints))
    assert panda.total_mass == pytest.approx(full_mass, rel=1e-12)
    assert panda.reference_configuration.shape == (7,)
    assert panda.reference_configuration[3] == pytest.approx(-2.35619)


def test_model_property_is_a_copy(paper):
    model = paper.model
    model.inertias[1] = pin.Inertia.Random()
    assert paper.masses["joint1"] == 10.0


# ---------------------------------------------------------------- threads and copies


def _fresh_answers(robot: fm.Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> dict:
    """What the Robot's methods must return at (q, v, a), computed by Pinocchio itself in
    a Data made for this call alone."""
    model = robot.model
    frame = model.getFrameId(robot.tool_frame)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    data = model.createData()
    M = pin.crba(model, data, q)
    data = model.createData()
    tau = pin.rnea(model, data, q, v, a) + model.damping * v
    data = model.createData()
    qdd = pin.aba(model, data, q, v, tau - model.damping * v)
    data = model.createData()
    Y = pin.computeJointTorqueRegressor(model, data, q, v, a)
    data = model.createData()
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    x = pin.updateFramePlacement(model, data, frame).translation
    dJ = pin.getFrameJacobianTimeVariation(model, data, frame, lwa)[:3]
    return {
        "mass_matrix": np.array(M),
        "inverse_dynamics": np.array(tau),
        "forward_dynamics": np.array(qdd),
        "regressor": np.array(Y),
        "tool_position": np.array(x),
        "tool_jacobian_derivative": np.array(dJ),
    }


def _answers(robot: fm.Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> dict:
    """The same quantities from the Robot's own methods."""
    tau = robot.inverse_dynamics(q, v, a)
    return {
        "mass_matrix": robot.mass_matrix(q),
        "inverse_dynamics": tau,
        "forward_dynamics": robot.forward_dynamics(q, v, tau),
        "regressor": robot.regressor(q, v, a)[:, : -robot.nv],
        "tool_position": robot.tool_position(q),
        "tool_jacobian_derivative": robot.tool_jacobian_derivative(q, v),
    }


def _wrong(got: dict, want: dict) -> list[str]:
    """The names whose values differ by more than the round-off of one evaluation.

    The same Pinocchio algorithm on the same model gives the same numbers whatever Data it
    runs in, up to the order of its sums: 1e-12 of the largest entry is room for that,
    while another thread's state (another configuration) is off by order one.
    """
    return [
        name
        for name, value in want.items()
        if not np.allclose(got[name], value, rtol=0.0, atol=1e-12 * max(1.0, np.abs(value).max()))
    ]


def test_two_threads_on_one_robot_get_the_answers_of_a_fresh_data(ur5):
    """A plant and a controller on the same Robot in two threads never share its Data.

    Python switches threads only between bytecodes, so a shared Data could go wrong only
    between two Pinocchio calls of one method (forward kinematics, then a frame placement
    read from it). The test makes that happen every time: at each line that thread A runs
    in finemotion, it waits while thread B computes a whole state of its own on the same
    Robot. Sharing one Data, A would read B's kinematics.
    """
    robot = ur5.with_damping(0.3)  # damping enters tau and qdd
    assert robot.tool_frame == "tool0"
    states = [
        [random_state(robot, np.random.default_rng(seed + 100 * k))[:3] for seed in range(6)]
        for k in range(2)
    ]
    expected = [[_fresh_answers(robot, *state) for state in run] for run in states]
    package = str(Path(fm.__file__).parent)
    to_b: queue.Queue[int | None] = queue.Queue()
    from_b: queue.Queue[list[str]] = queue.Queue()

    def thread_b() -> int:
        turns = 0
        while (turn := to_b.get()) is not None:
            k = turn % len(states[1])
            from_b.put(_wrong(_answers(robot, *states[1][k]), expected[1][k]))
            turns += 1
        return turns

    wrong_in_b: list[str] = []
    turn_numbers = itertools.count()

    def hand_over(frame, event, arg):
        if event == "line":
            to_b.put(next(turn_numbers))
            wrong_in_b.extend(from_b.get(timeout=60))
        return hand_over

    def interleaved(frame, event, arg):
        return hand_over if frame.f_code.co_filename.startswith(package) else None

    def thread_a() -> list[str]:
        sys.settrace(interleaved)
        try:
            return [
                name
                for state, want in zip(states[0], expected[0], strict=True)
                for name in _wrong(_answers(robot, *state), want)
            ]
        finally:
            sys.settrace(None)

    with ThreadPoolExecutor(max_workers=2) as pool:
        b = pool.submit(thread_b)
        try:
            wrong_in_a = pool.submit(thread_a).result(timeout=120)
        finally:
            to_b.put(None)
        handed_over = b.result(timeout=60)
    # B ran at least twice inside each method call of A.
    assert handed_over >= 2 * len(expected[0][0]) * len(states[0])
    assert wrong_in_a == []
    assert wrong_in_b == []
    # And the Robot still answers in the main thread.
    for state, want in zip(states[0], expected[0], strict=True):
        assert _wrong(_answers(robot, *state), want) == []


def test_a_pickled_or_copied_robot_computes_the_same_answers(ur5, rng):
    """Robots go to worker processes by pickle; the per-thread Data is made again there."""
    q, v, a, _, _ = random_state(ur5, rng)
    want = _fresh_answers(ur5, q, v, a)
    for twin in (pickle.loads(pickle.dumps(ur5)), copy.copy(ur5), copy.deepcopy(ur5)):
        assert _wrong(_answers(twin, q, v, a), want) == []
        np.testing.assert_array_equal(twin.parameters, ur5.parameters)
        assert (twin.tool_frame, twin.nq, twin.payloads) == (ur5.tool_frame, ur5.nq, ur5.payloads)


def test_from_urdf_with_locked_joint(rng):
    arm = fm.Robot.from_urdf(PAPER_URDF, "tool", locked_joints={"joint2": 0.5})
    assert arm.nq == 1
    assert arm.total_mass == pytest.approx(17.0)
    q1 = 0.3
    expected = [np.cos(q1) + 0.8 * np.cos(q1 + 0.5), 0.0, np.sin(q1) + 0.8 * np.sin(q1 + 0.5)]
    np.testing.assert_allclose(arm.tool_position([q1]), expected, atol=1e-14)


# ---------------------------------------------------------------- tool-point kinematics


@pytest.fixture(scope="module", params=["paper_arm", "ur5", "panda"])
def offset_robot(request):
    """Each robot with a tool offset, so that the offset path is exercised too."""
    robot = load(request.param)
    return fm.Robot.from_urdf(
        robot.urdf_path,
        robot.tool_frame,
        tool_offset=(0.03, -0.02, 0.1),
        locked_joints=robot.locked_joints,
    )


def test_tool_offset_is_expressed_in_the_tool_frame(offset_robot, rng):
    plain = fm.Robot.from_urdf(
        offset_robot.urdf_path, offset_robot.tool_frame, locked_joints=offset_robot.locked_joints
    )
    model = plain.model
    data = model.createData()
    q = offset_robot.random_configuration(rng)
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId(plain.tool_frame)]
    expected = placement.translation + placement.rotation @ np.array([0.03, -0.02, 0.1])
    np.testing.assert_allclose(offset_robot.tool_position(q), expected, atol=1e-14)


def test_tool_jacobian_by_finite_differences(offset_robot, rng):
    model = offset_robot.model
    h = 1e-6
    for _ in range(5):
        q = offset_robot.random_configuration(rng)
        J = offset_robot.tool_jacobian(q)
        assert J.shape == (3, offset_robot.nv)
        fd = np.column_stack(
            [
                (
                    offset_robot.tool_position(pin.integrate(model, q, h * e))
                    - offset_robot.tool_position(pin.integrate(model, q, -h * e))
                )
                / (2 * h)
                for e in np.eye(offset_robot.nv)
            ]
        )
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_tool_velocity_and_drift_acceleration_by_finite_differences(offset_robot, rng):
    model = offset_robot.model
    h = 1e-4
    for _ in range(5):
        q = offset_robot.random_configuration(rng)
        v = rng.standard_normal(offset_robot.nv)
        np.testing.assert_allclose(
            offset_robot.tool_velocity(q, v), offset_robot.tool_jacobian(q) @ v, atol=1e-12
        )
        # Along q(t) = q + t v the joint acceleration is zero: x'' is the drift.
        x = [offset_robot.tool_position(pin.integrate(model, q, s * h * v)) for s in (-1, 0, 1)]
        fd = (x[2] - 2 * x[1] + x[0]) / h**2
        np.testing.assert_allclose(offset_robot.tool_drift_acceleration(q, v), fd, atol=1e-6)


def test_tool_jacobian_derivative_by_finite_differences(offset_robot, rng):
    model = offset_robot.model
    h = 1e-6
    q = offset_robot.random_configuration(rng)
    v = rng.standard_normal(offset_robot.nv)
    fd = (
        offset_robot.tool_jacobian(pin.integrate(model, q, h * v))
        - offset_robot.tool_jacobian(pin.integrate(model, q, -h * v))
    ) / (2 * h)
    dJ = offset_robot.tool_jacobian_derivative(q, v)
    np.testing.assert_allclose(dJ, fd, atol=1e-8)
    np.testing.assert_allclose(dJ @ v, offset_robot.tool_drift_acceleration(q, v), atol=1e-12)


# ---------------------------------------------------------------- parameters


def test_with_parameters_round_trips(robot, rng):
    again = robot.with_parameters(robot.parameters)
    np.testing.assert_array_equal(again.parameters, robot.parameters)
    q, v, a, _, _ = random_state(robot, rng)
    np.testing.assert_allclose(again.inverse_dynamics(q, v, a), robot.inverse_dynamics(q, v, a))
    assert again is not robot
    assert again.tool_frame == robot.tool_frame


def test_with_parameters_changes_the_dynamics(paper, rng):
    theta = paper.parameters
    theta[10] = 9.0  # mass of body 2; its first moment m c stays, so c moves
    changed = paper.with_parameters(theta)
    assert changed.masses["joint2"] == 9.0
    q, v, a, _, _ = random_state(paper, rng)
    np.testing.assert_allclose(
        changed.inverse_dynamics(q, v, a), paper.regressor(q, v, a) @ theta, atol=1e-10
    )


def test_perturbed_scales_masses_and_inertias(robot, rng):
    wrong = robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    p = robot.num_parameters - robot.nv
    np.testing.assert_allclose(wrong.parameters[:p], 0.9 * robot.parameters[:p], rtol=1e-12)
    np.testing.assert_array_equal(wrong.parameters[p:], robot.parameters[p:])
    assert wrong.total_mass == pytest.approx(0.9 * robot.total_mass)
    q, v, a, _, _ = random_state(robot, rng)
    Y = robot.regressor(q, v, a)
    np.testing.assert_allclose(Y @ wrong.parameters, wrong.inverse_dynamics(q, v, a), atol=1e-9)


def test_perturbed_mass_only_keeps_centres_of_mass_and_rotational_inertia(paper):
    heavier = paper.perturbed(mass_scale=1.3)
    model, original = heavier.model, paper.model
    for j in (1, 2):
        np.testing.assert_allclose(model.inertias[j].lever, original.inertias[j].lever)
        np.testing.assert_allclose(model.inertias[j].inertia, original.inertias[j].inertia)
        assert model.inertias[j].mass == pytest.approx(1.3 * original.inertias[j].mass)
    lighter_inertia = paper.perturbed(inertia_scale=0.5).model
    assert lighter_inertia.inertias[2].inertia[1, 1] == pytest.approx(0.05)
    assert lighter_inertia.inertias[2].mass == pytest.approx(7.0)


def test_perturbed_per_link_scales_each_body_and_its_payload(paper, tmp_path):
    carrying = paper.with_payload(0.5, com=[0.1, 0.0, 0.0], name="camera")
    wrong = carrying.perturbed(mass_scale=0.9, inertia_scale=0.9, link_scales=[1.2, 0.7])
    theta, truth = wrong.parameters, carrying.parameters
    np.testing.assert_allclose(theta[:10], 0.9 * 1.2 * truth[:10], rtol=1e-12)
    np.testing.assert_allclose(theta[10:20], 0.9 * 0.7 * truth[10:20], rtol=1e-12)
    assert wrong.payloads[0].inertia.mass == pytest.approx(0.5 * 0.9 * 0.7)
    # The payload record and the merged body agree: the URDF round trip keeps theta.
    again = fm.Robot.from_urdf(wrong.to_urdf(tmp_path / "wrong.urdf"), "tool")
    np.testing.assert_allclose(again.parameters, theta, atol=1e-12)
    with pytest.raises(fm.ConfigError, match="link_scales"):
        paper.perturbed(link_scales=[1.0, 1.0, 1.0])
    with pytest.raises(fm.ConfigError, match=r"link_scales must all be > 0, got \[1.0, -0.5\]"):
        paper.perturbed(link_scales=[1.0, -0.5])


def test_perturbed_noise_is_reproducible_and_physical(ur5):
    a = ur5.perturbed(relative_noise=0.2, rng=np.random.default_rng(1))
    b = ur5.perturbed(relative_noise=0.2, rng=np.random.default_rng(1))
    c = ur5.perturbed(relative_noise=0.2, rng=np.random.default_rng(2))
    np.testing.assert_array_equal(a.parameters, b.parameters)
    assert np.abs(a.parameters - c.parameters).max() > 1e-3
    assert np.abs(a.parameters - ur5.parameters).max() > 1e-3
    model = a.model
    for j in range(1, model.njoints):
        assert model.inertias[j].mass > 0
        assert np.linalg.eigvalsh(model.inertias[j].inertia)[0] > -1e-15


def test_with_payload_adds_mass_at_the_tool(paper, rng):
    camera = paper.with_payload(0.5, com=(0.02, 0.0, 0.0))
    assert camera.total_mass == pytest.approx(17.5)
    assert camera.masses["joint2"] == pytest.approx(7.5)
    # Centre of mass of body 2: the weighted mean of link 2's (0.57) and the camera's (0.82).
    lever = camera.model.inertias[2].lever
    np.testing.assert_allclose(lever, [(7 * 0.57 + 0.5 * 0.82) / 7.5, 0.0, 0.0], atol=1e-14)
    # Gravity torque grows by m g d cos(q1 + q2) on both joints (d along link 2 from joint 2).
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 2)
        extra = camera.gravity(q) - paper.gravity(q)
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        expected = [0.5 * 9.81 * (1.0 * c1 + 0.82 * c12), 0.5 * 9.81 * 0.82 * c12]
        np.testing.assert_allclose(extra, expected, atol=1e-12)
    # The regressor predicts the new torques with the new parameters.
    q, v, a, _, _ = random_state(paper, rng)
    np.testing.assert_allclose(
        paper.regressor(q, v, a) @ camera.parameters, camera.inverse_dynamics(q, v, a), atol=1e-10
    )
    assert "payload" in camera.frame_names
    assert camera.payloads[0].inertia.mass == 0.5


def test_with_payload_rotational_inertia(paper):
    disk = paper.with_payload(1.0, inertia=np.diag([0.01, 0.02, 0.03]))
    point = paper.with_payload(1.0)
    model_disk, model_point = disk.model, point.model
    difference = model_disk.inertias[2].inertia - model_point.inertias[2].inertia
    np.testing.assert_allclose(difference, np.diag([0.01, 0.02, 0.03]), atol=1e-14)


@pytest.mark.parametrize("name", ["paper_arm", "ur5", "panda"])
def test_to_urdf_reloads_to_the_same_dynamics(name, tmp_path, rng):
    robot = load(name).perturbed(mass_scale=0.9, inertia_scale=0.8).with_damping(0.25)
    robot = robot.with_payload(0.8, com=(0.0, 0.01, 0.05), inertia=np.diag([1e-3, 2e-3, 3e-3]))
    path = robot.to_urdf(tmp_path / f"{name}.urdf")
    again = fm.Robot.from_urdf(path, robot.tool_frame)
    assert again.nq == robot.nq
    assert again.joint_names == robot.joint_names
    for _ in range(10):
        q, v, _, _, _ = random_state(robot, rng)
        np.testing.assert_allclose(again.mass_matrix(q), robot.mass_matrix(q), atol=1e-10)
        np.testing.assert_allclose(
            again.coriolis_matrix(q, v), robot.coriolis_matrix(q, v), atol=1e-10
        )
        np.testing.assert_allclose(again.gravity(q), robot.gravity(q), atol=1e-10)
        np.testing.assert_allclose(again.tool_position(q), robot.tool_position(q), atol=1e-12)
    np.testing.assert_allclose(again.damping, robot.damping)
    np.testing.assert_allclose(again.parameters, robot.parameters, atol=1e-10)
    # The payload is a link of its own in the file, so a diff shows it.
    tree = ET.parse(path)
    payload = tree.find("./link[@name='payload']/inertial/mass")
    assert payload is not None
    # perturbed() came before with_payload(), so the payload keeps its 0.8 kg.
    assert float(payload.get("value")) == pytest.approx(0.8)


def test_to_urdf_of_paper_arm_is_a_small_diff(paper, tmp_path):
    path = paper.with_payload(0.5).to_urdf(tmp_path / "arm.urdf")
    tree = ET.parse(path)
    masses = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in tree.findall("link")
        if link.find("inertial") is not None
    }
    assert masses == {"link1": 10.0, "link2": 7.0, "payload": 0.5}


# ---------------------------------------------------------------- errors


def test_missing_urdf(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(fm.URDFNotFoundError, match=r"nope\.urdf") as info:
        fm.Robot.from_urdf(missing, "tool")
    assert isinstance(info.value, FileNotFoundError)
    assert info.value.path == str(missing)


def test_malformed_urdf_says_what_the_parser_said(tmp_path):
    no_limits = tmp_path / "no_limits.urdf"
    no_limits.write_text(
        '<robot name="x"><link name="a"/><link name="b"/>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(fm.URDFParseError, match="does not specify limits") as info:
        fm.Robot.from_urdf(no_limits, "b")
    assert info.value.path == str(no_limits)
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="x"><link name="a"/>')
    with pytest.raises(fm.URDFParseError, match="XML_ERROR"):
        fm.Robot.from_urdf(broken, "a")


def test_unknown_tool_frame_lists_the_frames():
    with pytest.raises(fm.FrameNotFoundError, match=r"frames are: .*link2.*tool") as info:
        fm.Robot.from_urdf(PAPER_URDF, "camera")
    assert info.value.frame == "camera"
    assert "tool" in info.value.available


def test_unknown_example_lists_the_names():
    with pytest.raises(fm.UnknownRobotError, match=r"ur5.*") as info:
        fm.Robot.from_example("ur55")
    assert "panda" in info.value.available
    assert "ur5" in str(info.value)


def test_floating_base_example_is_refused():
    with pytest.raises(fm.FloatingBaseError, match=r"anymal.*floating base"):
        fm.Robot.from_example("anymal")


def test_floating_base_urdf_is_refused(tmp_path):
    path = tmp_path / "floating.urdf"
    inertial = (
        '<inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    path.write_text(
        f'<robot name="f"><link name="world"/><link name="body">{inertial}</link>'
        '<joint name="free" type="floating"><parent link="world"/><child link="body"/>'
        "</joint></robot>"
    )
    with pytest.raises(fm.FloatingBaseError, match=r"'free'.*free-flyer") as info:
        fm.Robot.from_urdf(path, "body")
    assert info.value.joint == "free"


@pytest.mark.parametrize(
    ("method", "args", "bad"),
    [
        ("mass_matrix", ([0.1, 0.2, 0.3],), "q"),
        ("gravity", ([np.nan, 0.0],), "q"),
        ("coriolis_matrix", ([0.0, 0.0], [1.0]), "v"),
        ("inverse_dynamics", ([0.0, 0.0], [0.0, 0.0], [np.inf, 0.0]), "a"),
        ("forward_dynamics", ([0.0, 0.0], [0.0, 0.0], "xy"), "tau"),
        ("tool_position", ([[0.0, 0.0]],), "q"),
        ("tool_velocity", ([0.0, 0.0], [np.nan, 1.0]), "v"),
        ("regressor", ([np.nan, 0.0], [0.0, 0.0], [0.0, 0.0]), "q"),
        ("regressor", ([0.0, 0.0], [0.0, np.nan], [0.0, 0.0]), "v"),
        ("regressor", ([0.0, 0.0], [0.0, 0.0], [np.inf, 0.0]), "a"),
        ("regressor", ([0.0, 0.0], [0.0, 0.0], [0.0]), "a"),
        ("slotine_li_regressor", ([0.0, 0.0], [0.0, 0.0], [0.0, np.inf], [0.0, 0.0]), "v_r"),
        ("slotine_li_regressor", ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [np.nan, 0.0]), "a_r"),
        ("slotine_li_regressor", ([0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), "v"),
    ],
)
def test_bad_arrays_raise_invalid_array_error(paper, method, args, bad):
    with pytest.raises(fm.InvalidArrayError, match=bad) as info:
        getattr(paper, method)(*args)
    assert info.value.name == bad
    assert isinstance(info.value, fm.ConfigError)


@pytest.mark.parametrize("index", range(7))
def test_non_finite_configuration_entries_are_caught_by_the_regressors(panda, index):
    q = panda.reference_configuration.copy()
    q[index] = np.nan
    zero = np.zeros(7)
    with pytest.raises(fm.InvalidArrayError, match="q must be finite"):
        panda.regressor(q, zero, zero)
    with pytest.raises(fm.InvalidArrayError, match="q must be finite"):
        panda.slotine_li_regressor(q, zero, zero, zero)
    with pytest.raises(fm.InvalidArrayError, match="q must be finite"):
        panda.mass_matrix(q)


def test_huge_but_finite_inputs_overflow_with_a_clear_error(paper):
    with pytest.raises(fm.InvalidArrayError, match="overflowed"):
        paper.regressor([0.0, 0.0], [1e200, 0.0], [0.0, 0.0])


def test_bad_parameter_edits(paper):
    theta = paper.parameters
    with pytest.raises(fm.InvalidArrayError, match=r"theta must have shape \(22,\)"):
        paper.with_parameters(theta[:-1])
    negative_mass = theta.copy()
    negative_mass[10] = -1.0
    with pytest.raises(fm.ConfigError, match=r"joint2\.m.*> 0"):
        paper.with_parameters(negative_mass)
    negative_damping = theta.copy()
    negative_damping[-1] = -0.1
    with pytest.raises(fm.ConfigError, match=r"joint2\.b.*>= 0"):
        paper.with_parameters(negative_damping)
    with pytest.raises(fm.ConfigError, match="mass_scale must be finite and > 0"):
        paper.perturbed(mass_scale=0.0)
    with pytest.raises(fm.ConfigError, match="inertia_scale"):
        paper.perturbed(inertia_scale=float("nan"))
    with pytest.raises(fm.ConfigError, match="relative_noise must be finite and >= 0"):
        paper.perturbed(relative_noise=-0.1)
    with pytest.raises(fm.InvalidArrayError, match="damping"):
        paper.with_damping([1.0, 2.0, 3.0])
    with pytest.raises(fm.ConfigError, match="n_samples"):
        paper.base_parameters(n_samples=0)


def test_bad_payloads(paper):
    with pytest.raises(fm.ConfigError, match="mass must be finite and > 0"):
        paper.with_payload(0.0)
    with pytest.raises(fm.ConfigError, match="symmetric positive semi-definite"):
        paper.with_payload(1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(fm.ConfigError, match="symmetric positive semi-definite"):
        paper.with_payload(1.0, inertia=np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(fm.FrameNotFoundError, match="frame 'flange' not found"):
        paper.with_payload(1.0, frame="flange")
    with pytest.raises(fm.ConfigError, match="'link2' is already a frame"):
        paper.with_payload(1.0, name="link2")
    with pytest.raises(fm.ConfigError, match="fixed to the world"):
        paper.with_payload(1.0, frame="base_link")
    with pytest.raises(fm.InvalidArrayError, match=r"com must have shape \(3,\)"):
        paper.with_payload(1.0, com=(0.0, 0.0))


def test_to_urdf_refuses_a_body_lighter_than_its_payload(paper, tmp_path):
    heavy = paper.with_payload(5.0)
    theta = heavy.parameters
    theta[10] = 1.0  # body 2 now weighs less than the 5 kg payload it carries
    with pytest.raises(fm.ConfigError, match=r"joint2.*positive mass"):
        heavy.with_parameters(theta).to_urdf(tmp_path / "x.urdf")


def test_bad_locked_joints_and_offsets():
    with pytest.raises(fm.ConfigError, match=r"cannot lock joint\(s\) \['elbow'\].*joint1"):
        fm.Robot.from_urdf(PAPER_URDF, "tool", locked_joints={"elbow": 0.0})
    with pytest.raises(fm.InvalidArrayError, match="tool_offset"):
        fm.Robot.from_urdf(PAPER_URDF, "tool", tool_offset=(0.0, 1.0))


def test_every_error_is_a_finemotion_error():
    for name in fm.__all__:
        obj = getattr(fm, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and not issubclass(obj, Warning):
            assert issubclass(obj, fm.FinemotionError), name
    assert issubclass(fm.FinemotionWarning, UserWarning)


# ---------------------------------------------------------------- physical checks at load

_INERTIA = '<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/>'


def _inertial(mass="1.5", com="0.2 0 0", ixx="0.01", iyy="0.02", izz="0.02"):
    return (
        f'<inertial><origin xyz="{com}"/><mass value="{mass}"/>'
        + _INERTIA.format(ixx=ixx, iyy=iyy, izz=izz)
        + "</inertial>"
    )


def arm_urdf(
    tmp_path,
    *,
    forearm=None,
    elbow="",
    tool="",
    base="",
    extra="",
    elbow_type="revolute",
    name="arm.urdf",
):
    """A 2-link arm (joints 'shoulder' and 'elbow', links 'upper' and 'forearm', a fixed
    'tool' link) written to tmp_path; each keyword replaces or adds a piece of XML."""
    forearm = _inertial() if forearm is None else forearm
    limit = '<limit lower="-1" upper="2" effort="10" velocity="1"/>'
    text = f"""<robot name="arm">
  <link name="base">{base}</link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 1 0"/>{limit}</joint>
  <link name="upper">{_inertial(mass="2")}</link>
  <joint name="elbow" type="{elbow_type}"><parent link="upper"/><child link="forearm"/>
    <origin xyz="0.4 0 0"/>{elbow or '<axis xyz="0 1 0"/>'}{limit}</joint>
  <link name="forearm">{forearm}</link>
  <joint name="tool_joint" type="fixed"><parent link="forearm"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
  <link name="tool">{tool}</link>
  {extra}
</robot>"""
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("pieces", "link", "joint", "rule", "value"),
    [
        ({"forearm": _inertial(mass="-1.5")}, "forearm", "elbow", "mass", "'-1.5'"),
        ({"forearm": _inertial(mass="abc")}, "forearm", "elbow", "mass", "'abc'"),
        ({"forearm": _inertial(mass="nan")}, "forearm", "elbow", "mass", "'nan'"),
        ({"tool": _inertial(mass="inf")}, "tool", "elbow", "mass", "'inf'"),
        ({"forearm": _inertial(ixx="abc")}, "forearm", "elbow", "inertia ixx", "'abc'"),
        ({"forearm": _inertial(ixx="-0.01")}, "forearm", "elbow", "semi-definite", "-0.01"),
        (
            {"forearm": _inertial(ixx="0.01", iyy="0.01", izz="0.05")},
            "forearm",
            "elbow",
            "triangle inequality",
            "[0.01, 0.01, 0.05]",
        ),
        ({"forearm": ""}, "forearm", "elbow", "mass must be finite and > 0", "0.0"),
        (
            {"forearm": _inertial(ixx="0", iyy="0", izz="0")},
            "forearm",
            "elbow",
            "positive definite",
            "[0, 0, 0]",
        ),
        (
            {
                "forearm": _inertial(mass="1e300", com="1e10 0 0"),
                "tool": _inertial(mass="1e300", com="-1.0000000003e10 0 0"),
            },
            "forearm",
            "elbow",
            "rotational inertia must be finite",
            "inf",
        ),
        ({"elbow": '<axis xyz="0 0 0"/>'}, None, "elbow", "axis", "'0 0 0'"),
        (
            {"elbow": '<axis xyz="0 1 0"/><dynamics damping="-0.5"/>'},
            None,
            "elbow",
            "<dynamics damping>",
            "'-0.5'",
        ),
    ],
)
def test_non_physical_urdf_is_refused_naming_link_joint_rule_value(
    tmp_path, pieces, link, joint, rule, value
):
    path = arm_urdf(tmp_path, **pieces)
    with pytest.raises(fm.NonPhysicalModelError) as info:
        fm.Robot.from_urdf(path, "tool")
    error = info.value
    assert isinstance(error, fm.ModelLoadError)
    assert (error.link, error.joint) == (link, joint)
    assert rule in error.rule
    assert value in str(error.value)
    where = f"link '{link}' (moved by joint '{joint}')" if link else f"joint '{joint}'"
    assert str(error).startswith(f"{where}: {error.rule}, got ")
    assert str(path) in str(error)


def test_bad_friction_is_already_a_parse_error(tmp_path):
    path = arm_urdf(tmp_path, elbow='<axis xyz="0 1 0"/><dynamics friction="-1"/>')
    with pytest.raises(fm.URDFParseError, match="min_dry_friction are greater than max"):
        fm.Robot.from_urdf(path, "tool")


def test_negative_mass_message_is_the_one_a_user_reads(tmp_path):
    path = arm_urdf(tmp_path, forearm=_inertial(mass="-1.5"))
    with pytest.raises(
        fm.NonPhysicalModelError,
        match=r"^link 'forearm' \(moved by joint 'elbow'\): mass must be a finite number "
        r">= 0, got '-1\.5'",
    ):
        fm.Robot.from_urdf(path, "tool")


def test_massless_links_merged_into_a_heavy_body_are_fine(tmp_path):
    # forearm has no <inertial>, the fixed tool link carries the body's 0.5 kg.
    path = arm_urdf(tmp_path, forearm="", tool=_inertial(mass="0.5", com="0 0 0"))
    arm = fm.Robot.from_urdf(path, "tool")
    assert arm.masses == {"shoulder": 2.0, "elbow": 0.5}
    # A link fixed to the world has no effect on the dynamics and is not checked.
    bad_base = arm_urdf(tmp_path, base=_inertial(mass="abc"), name="base.urdf")
    assert fm.Robot.from_urdf(bad_base, "tool").total_mass == pytest.approx(3.5)


def test_a_nearly_singular_mass_matrix_is_refused(tmp_path):
    # The forearm's mass sits on the elbow axis and its inertia is 1e-20 kg m^2: each body
    # passes on its own, but M(q_ref) has eigenvalues ~1e-20 and ~1.
    tiny = _inertial(mass="1", com="0 0 0", ixx="1e-20", iyy="1e-20", izz="1e-20")
    path = arm_urdf(tmp_path, forearm=tiny)
    with pytest.raises(fm.NonPhysicalModelError, match="mass matrix at the reference") as info:
        fm.Robot.from_urdf(path, "tool")
    assert info.value.joint == "elbow"
    assert info.value.link is None
    assert "eigenvalues from 1e-20" in str(info.value.value)


def test_with_parameters_shares_the_mass_and_damping_rules(paper):
    theta = paper.parameters
    theta[0] = 0.0
    with pytest.raises(fm.ConfigError, match=r"joint1\.m\) is a mass: mass must be finite and > 0"):
        paper.with_parameters(theta)


def test_so100_is_loaded_fixed_base_and_is_physical():
    # example-robot-data marks it free-flyer, but its URDF has no floating joint.
    arm = fm.Robot.from_example("so100")
    assert (arm.nq, arm.nv) == (5, 5)
    assert arm.locked_joints == {"gripper": pytest.approx(0.9)}  # mid-range of [-0.2, 2]
    assert arm.joint_names == (
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
    )
    assert arm.total_mass == pytest.approx(0.6089654, rel=1e-12)  # the base link excluded
    with pytest.raises(fm.FloatingBaseError):
        fm.Robot.from_example("so101")


# ---------------------------------------------------------------- example-robot-data fixes


def test_ur3_loads_the_ur3_file_not_the_ur5_one():
    ur3, ur5 = fm.Robot.from_example("ur3"), fm.Robot.from_example("ur5")
    assert ur3.urdf_path.name == "ur3_robot.urdf"
    tree = ET.parse(ur3.urdf_path)
    masses = [float(m.get("value")) for m in tree.findall("./link/inertial/mass")]
    base = float(tree.find("./link[@name='base_link']/inertial/mass").get("value"))
    assert ur3.total_mass == pytest.approx(sum(masses) - base, rel=1e-12)
    assert ur3.total_mass == pytest.approx(8.63, rel=1e-12)
    assert abs(ur3.total_mass - ur5.total_mass) > 8.0
    assert ur3.tool_frame == "tool0"


# ---------------------------------------------------------------- <mimic> joints

_FINGERS = """
  <joint name="finger1" type="prismatic"><parent link="tool"/><child link="left"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.04" effort="10" velocity="1"/></joint>
  <link name="left">{left}</link>
  <joint name="finger2" type="prismatic"><parent link="tool"/><child link="right"/>
    <axis xyz="0 0 -1"/><limit lower="0" upper="0.1" effort="10" velocity="1"/>
    <mimic joint="finger1" multiplier="2" offset="0.001"/></joint>
  <link name="right">{right}</link>
"""


def _gripper_arm(tmp_path):
    finger = _inertial(mass="0.1", com="0 0 0", ixx="1e-4", iyy="1e-4", izz="1e-4")
    return arm_urdf(tmp_path, extra=_FINGERS.format(left=finger, right=finger))


def test_a_free_mimic_joint_is_refused_naming_it_and_its_leader(tmp_path):
    path = _gripper_arm(tmp_path)
    with pytest.raises(
        fm.MimicJointError, match=r"joint 'finger2'.*mimics joint 'finger1'"
    ) as info:
        fm.Robot.from_urdf(path, "tool")
    assert (info.value.joint, info.value.leader) == ("finger2", "finger1")
    assert "locked_joints" in str(info.value)
    with pytest.raises(fm.MimicJointError, match=r"panda_finger_joint2.*panda_finger_joint1"):
        fm.Robot.from_example("panda", locked_joints={})


def test_a_locked_mimic_joint_follows_its_leader(tmp_path):
    path = _gripper_arm(tmp_path)
    # The follower alone: finger1 stays a joint, finger2 is fixed at 2 * 0.02 + 0.001.
    arm = fm.Robot.from_urdf(path, "tool", locked_joints={"finger2": float("nan")})
    assert arm.joint_names == ("shoulder", "elbow", "finger1")
    assert arm.locked_joints == {"finger2": pytest.approx(0.041)}
    assert arm.reference_configuration[2] == pytest.approx(0.02)
    # Both: the leader at 0.01 and the follower coupled to it.
    both = fm.Robot.from_urdf(
        path, "tool", locked_joints={"finger1": 0.01, "finger2": float("nan")}
    )
    assert both.joint_names == ("shoulder", "elbow")
    assert both.locked_joints == {"finger1": 0.01, "finger2": pytest.approx(0.021)}
    assert both.masses["elbow"] == pytest.approx(1.7)


# ---------------------------------------------------------------- frame names


def test_a_name_shared_by_a_link_and_a_joint_means_the_link(tmp_path):
    # Joint 'wrist' starts 0.25 m beyond link 'wrist' (which the elbow moves), as in ROS files.
    extra = (
        """
  <joint name="wrist_mount" type="fixed"><parent link="tool"/><child link="wrist"/></joint>
  <link name="wrist"/>
  <joint name="wrist" type="revolute"><parent link="wrist"/><child link="hand"/>
    <origin xyz="0.25 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="hand">"""
        + _inertial(mass="0.2", com="0.05 0 0", ixx="1e-3", iyy="1e-3", izz="1e-3")
        + "</link>"
    )
    path = arm_urdf(tmp_path, extra=extra)
    arm = fm.Robot.from_urdf(path, "wrist")
    q = [0.3, -0.4, 0.0]
    x = 0.4 * np.cos(0.3) + 0.3 * np.cos(-0.1)
    z = -(0.4 * np.sin(0.3) + 0.3 * np.sin(-0.1))
    np.testing.assert_allclose(arm.tool_position(q), [x, 0.0, z], atol=1e-12)
    # A payload on 'wrist' goes to the link too: the elbow's body, not the wrist joint's.
    carrying = arm.with_payload(0.5, frame="wrist")
    assert carrying.masses["elbow"] == pytest.approx(2.0)
    assert carrying.masses["wrist"] == pytest.approx(0.2)
    assert carrying.perturbed(link_scales=[1.0, 2.0, 1.0]).payloads[0].inertia.mass == 1.0
    again = fm.Robot.from_urdf(carrying.to_urdf(tmp_path / "again.urdf"), "wrist")
    np.testing.assert_allclose(again.parameters, carrying.parameters, atol=1e-12)


def test_so100_tool_frame_is_the_gripper_link_not_the_gripper_joint():
    arm = fm.Robot.from_example("so100", tool_frame="gripper")
    model = arm.model
    data = model.createData()
    q = arm.reference_configuration
    pin.framesForwardKinematics(model, data, q)
    body = model.getFrameId("gripper", pin.FrameType.BODY)
    np.testing.assert_allclose(arm.tool_position(q), data.oMf[body].translation, atol=1e-14)
    assert fm.Robot.from_example("so100").tool_frame == "gripper"


def test_a_clash_without_a_link_frame_lists_the_candidates(paper):
    from finemotion._loading import ModelSource

    model = paper.model
    tool = model.getFrameId("tool")
    for kind in (pin.FrameType.OP_FRAME, pin.FrameType.SENSOR):
        model.addFrame(pin.Frame("camera", 2, tool, pin.SE3.Identity(), kind))
    source = ModelSource(paper.urdf_path, (), (), "twice")
    with pytest.raises(fm.AmbiguousFrameError, match=r"'camera' is shared by 2 frames") as info:
        fm.Robot(model, tool_frame="camera", source=source)
    assert info.value.candidates == (("OP_FRAME", "joint2"), ("SENSOR", "joint2"))
    assert isinstance(info.value, LookupError)
    assert "camera" in info.value.available


# ---------------------------------------------------------------- friction


def test_coulomb_friction_warns_once_at_load(tmp_path):
    path = arm_urdf(tmp_path, elbow='<axis xyz="0 1 0"/><dynamics damping="0.1" friction="2"/>')
    with pytest.warns(fm.UnmodelledFrictionWarning, match=r"elbow \(2\).*ignored") as record:
        arm = fm.Robot.from_urdf(path, "tool")
    assert len(record) == 1
    assert record[0].message.friction == {"elbow": 2.0}
    assert record[0].filename == __file__
    np.testing.assert_array_equal(arm.damping, [0.0, 0.1])
    arm.perturbed(mass_scale=0.9).with_damping(0.2)  # no second warning (errors here)
    with pytest.warns(fm.UnmodelledFrictionWarning, match=r"'z1'.*joint2 \(2\)"):
        fm.Robot.from_example("z1")


# ---------------------------------------------------------------- reference posture


def test_reference_posture_without_srdf_is_mid_range(tmp_path):
    path = arm_urdf(tmp_path, elbow_type="continuous")
    arm = fm.Robot.from_urdf(path, "tool")
    # shoulder: mid-range of [-1, 2]; elbow continuous: angle 0, i.e. (cos, sin) = (1, 0).
    np.testing.assert_array_equal(arm.reference_configuration, [0.5, 1.0, 0.0])
    given = fm.Robot.from_urdf(path, "tool", reference_configuration=[0.2, np.pi / 2])
    np.testing.assert_allclose(given.reference_configuration, [0.2, 0.0, 1.0], atol=1e-15)
    with pytest.raises(fm.ConfigError, match=r"within the joint limits: shoulder = 3 not in"):
        fm.Robot.from_urdf(path, "tool", reference_configuration=[3.0, 0.0])
    with pytest.raises(fm.InvalidArrayError, match=r"reference_configuration must have shape"):
        fm.Robot.from_urdf(path, "tool", reference_configuration=[0.0])


def test_srdf_posture_outside_the_limits_falls_back_to_mid_range(caplog):
    with caplog.at_level("INFO", logger="finemotion"):
        kinova = fm.Robot.from_example("kinova")
    assert "'arm_up' of kinova.srdf is outside the joint limits" in caplog.text
    assert "j2s6s200_joint_3 = -1.5707" in caplog.text
    lower, upper = kinova.position_limits
    q = kinova.reference_configuration
    assert np.all((lower <= q) & (q <= upper))
    assert q[3] == pytest.approx(0.5 * (0.331612557879 + 5.9515727493))
    # Inside the limits, the SRDF's posture is kept.
    assert fm.Robot.from_example("panda").reference_configuration[3] == pytest.approx(-2.35619)


# ---------------------------------------------------------------- default tool frame


@pytest.mark.parametrize(
    ("name", "frame", "locked", "dof"),
    [
        ("kinova", "j2s6s200_end_effector", set(), (9, 6)),
        ("z1", "gripperStator", {"jointGripper"}, (6, 6)),
        ("xarm7", "link_eef", set(), (7, 7)),
        ("bravo7_no_ee", "end_effector_ball", set(), (9, 6)),
        (
            "bravo7_gripper",
            "grasping_poing",
            {"bravo_finger1_joint", "bravo_finger2_joint"},
            (9, 6),
        ),
        ("ur10", "tool0", set(), (6, 6)),
    ],
)
def test_example_robots_default_to_the_end_of_the_arm(name, frame, locked, dof):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fm.UnmodelledFrictionWarning)
        arm = fm.Robot.from_example(name)
    assert arm.tool_frame == frame
    assert set(arm.locked_joints) == locked
    assert (arm.nq, arm.nv) == dof
    assert arm.tool_frame_reason != "given"
    lower, upper = arm.position_limits
    assert np.all((lower <= arm.reference_configuration) & (arm.reference_configuration <= upper))


def test_default_tool_frame_of_a_urdf(tmp_path):
    limit = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'
    fixed = '<joint name="{0}_joint" type="fixed"><parent link="{1}"/><child link="{0}"/></joint>'
    fingers = fixed.format("finger_tip", "tool") + '<link name="finger_tip"/>'
    flange = fixed.format("flange", "forearm") + '<link name="flange"/>'
    arm = fm.Robot.from_urdf(arm_urdf(tmp_path, extra=fingers + flange))
    assert arm.tool_frame == "flange"
    assert (
        arm.tool_frame_reason
        == "default: the tool-like frame after the last actuated joint 'elbow'"
    )
    plain = fm.Robot.from_urdf(arm_urdf(tmp_path, extra=fingers, name="plain.urdf"))
    assert plain.tool_frame == "tool"  # the fingertip is left out
    # No fixed link after the last joint: its own link.
    bare = tmp_path / "bare.urdf"
    bare.write_text(
        arm_urdf(tmp_path)
        .read_text()
        .replace('<joint name="tool_joint" type="fixed">', '<joint name="last" type="revolute">')
        .replace('<origin xyz="0.3 0 0"/>', '<origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>' + limit)
        .replace('link="tool"/>', 'link="knob"/>')
        .replace('<link name="tool"></link>', '<link name="knob">' + _inertial() + "</link>")
    )
    last = fm.Robot.from_urdf(bare)
    assert (last.tool_frame, last.nv) == ("knob", 3)
    assert last.tool_frame_reason == "default: the link moved by the last actuated joint 'last'"
    assert fm.Robot.from_urdf(arm_urdf(tmp_path), "forearm").tool_frame_reason == "given"


# ---------------------------------------------------------------- angles and configurations


def test_angles_and_configurations_of_continuous_joints(rng):
    kinova = fm.Robot.from_example("kinova")
    assert (kinova.nq, kinova.nv) == (9, 6)
    angles = np.array([0.5, 3.0, 2.0, -2.5, 1.0, np.pi])
    q = kinova.configuration_from_angles(angles)
    np.testing.assert_allclose(
        q,
        [np.cos(0.5), np.sin(0.5), 3.0, 2.0, np.cos(-2.5), np.sin(-2.5), 1.0, -1.0, 0.0],
        atol=1e-15,
    )
    np.testing.assert_allclose(kinova.angles(q), angles, atol=1e-15)
    np.testing.assert_allclose(kinova.as_configuration(angles, "q_guess"), q, atol=1e-15)
    # Within 1e-3 of unit norm: normalized.
    nearly = q.copy()
    nearly[0:2] *= 1.0008
    np.testing.assert_allclose(kinova.as_configuration(nearly), q, atol=1e-15)
    far = q.copy()
    far[4:6] *= 1.01
    with pytest.raises(fm.ConfigError, match=r"q_guess\[4:6\].*'j2s6s200_joint_4'.*norm 1\.01"):
        kinova.as_configuration(far, "q_guess")
    with pytest.raises(
        fm.InvalidArrayError, match=r"q0 must have shape \(9,\).* or \(6,\)"
    ) as info:
        kinova.as_configuration(np.zeros(7), "q0")
    assert info.value.name == "q0"
    with pytest.raises(fm.InvalidArrayError, match="q0 must be finite"):
        kinova.as_configuration([np.nan] * 6, "q0")
    # Without continuous joints the two shapes are one.
    ur5 = fm.Robot.from_example("ur5")
    q5 = ur5.random_configuration(rng)
    np.testing.assert_array_equal(ur5.angles(q5), q5)
    np.testing.assert_array_equal(ur5.as_configuration(q5), q5)


def test_simulate_accepts_angles_for_q0(tmp_path):
    arm = fm.Robot.from_urdf(arm_urdf(tmp_path, elbow_type="continuous"), "tool")
    start = arm.configuration_from_angles([0.2, 0.7])
    desired = fm.SinusoidalJointTrajectory(arm, start, [0.1, 0.1], [2.0], duration=0.05)
    controller = fm.ComputedTorqueController(arm, desired, poles=[-20.0, -25.0])
    runs = [
        fm.simulate(fm.FreePlant(arm), controller, duration=0.05, dt=1e-3, q0=q0, task=None)
        for q0 in ([0.2, 0.7], start)
    ]
    assert_bitwise_replay(runs[0].q, runs[1].q)
    np.testing.assert_allclose(runs[0].q[0], start, atol=1e-15)
