"""The MuJoCo plant against the Pinocchio plants: dynamics, closed loop, payload, force, contact."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from helpers import PAPER_URDF, controller_of, random_state, setup_of

import finemotion as fm


def relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def test_mass_matrix_and_bias_forces_equal_pinocchio(robot, rng):
    plant = fm.MujocoPlant(robot)
    model = robot.model
    data = model.createData()
    for _ in range(30):
        q, v, *_ = random_state(robot, rng)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.rnea(model, data, q, v, np.zeros(robot.nv))
        assert relative(plant.mass_matrix(q), M) < 1e-12
        assert relative(plant.bias_forces(q, v), b) < 1e-12


def test_accelerations_equal_the_free_plant(robot, rng):
    mj, free = fm.MujocoPlant(robot), fm.FreePlant(robot)
    for _ in range(30):
        q, v, *_ = random_state(robot, rng)
        tau = 10.0 * rng.standard_normal(robot.nv)
        a_mj, lam, contact = mj.acceleration(0.0, q, v, tau)
        assert lam.shape == (0,)
        assert np.all(contact == 0.0)  # no obstacle: no contact
        assert relative(a_mj, free.acceleration(0.0, q, v, tau)[0]) < 1e-12


def test_damping_and_armature_come_from_the_robot(paper, rng):
    damped = paper.with_damping([0.7, 0.3])
    plant = fm.MujocoPlant(damped)
    assert plant.mj_model.dof_damping.tolist() == [0.7, 0.3]
    assert plant.mj_model.dof_armature.tolist() == [0.0, 0.0]
    q, v, *_ = random_state(paper, rng)
    tau = np.array([3.0, -1.0])
    a_free = fm.FreePlant(damped).acceleration(0.0, q, v, tau)[0]
    assert relative(plant.acceleration(0.0, q, v, tau)[0], a_free) < 1e-12
    # The damping is really there: without it the accelerations differ.
    assert relative(fm.MujocoPlant(paper).acceleration(0.0, q, v, tau)[0], a_free) > 1e-3


def test_coulomb_friction_is_ignored_by_every_plant_alike(tmp_path, rng):
    text = PAPER_URDF.read_text().replace('damping="0" friction="0"', 'damping="0.2" friction="3"')
    urdf = tmp_path / "friction.urdf"
    urdf.write_text(text)
    with pytest.warns(fm.UnmodelledFrictionWarning, match=r"joint1 \(3\), joint2 \(3\)"):
        robot = fm.Robot.from_urdf(urdf, "tool")
    np.testing.assert_array_equal(robot.model.friction, [3.0, 3.0])  # Pinocchio read it
    plant = fm.MujocoPlant(robot)
    assert plant.mj_model.dof_frictionloss.tolist() == [0.0, 0.0]
    assert plant.mj_model.dof_damping.tolist() == [0.2, 0.2]
    free = fm.FreePlant(robot)
    for _ in range(10):
        q, v, *_ = random_state(robot, rng)
        v = 0.05 * v  # slow: where friction would matter most against the torque
        tau = 0.5 * rng.standard_normal(2)
        a_free = free.acceleration(0.0, q, v, tau)[0]
        assert relative(plant.acceleration(0.0, q, v, tau)[0], a_free) < 1e-12
        step = plant.advance(0.0, q, v, tau, 1e-3)
        np.testing.assert_allclose(step.q, free.advance(0.0, q, v, tau, 1e-3).q, atol=1e-9)


def test_the_tool_site_sits_on_a_link_named_like_a_joint():
    arm = fm.Robot.from_example("so100")  # tool frame 'gripper': a link and a joint's name
    plant = fm.MujocoPlant(arm)
    m, d = plant.mj_model, plant.mj_data
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "finemotion_tool")
    q = arm.reference_configuration
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.site_xpos[site], arm.tool_position(q), atol=1e-12)


def test_panda_fingers_locked_and_tool_site_on_the_tool_point(panda, rng):
    plant = fm.MujocoPlant(panda)
    m = plant.mj_model
    assert m.nq == m.nv == 7
    names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt))
    assert names == panda.joint_names
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "finemotion_tool")
    for _ in range(10):
        q = panda.random_configuration(rng)
        plant.mj_data.qpos[:] = q
        mujoco.mj_kinematics(m, plant.mj_data)
        np.testing.assert_allclose(
            plant.mj_data.site_xpos[site], panda.tool_position(q), atol=1e-12
        )


def test_continuous_joints_map_cos_sin_to_angles(tmp_path, rng):
    text = PAPER_URDF.read_text().replace('type="revolute"', 'type="continuous"')
    urdf = tmp_path / "continuous.urdf"
    urdf.write_text(text)
    robot = fm.Robot.from_urdf(urdf, "tool")
    assert (robot.nq, robot.nv) == (4, 2)
    mj, free = fm.MujocoPlant(robot), fm.FreePlant(robot)
    for _ in range(10):
        q = robot.random_configuration(rng)
        v, tau = rng.standard_normal(2), rng.standard_normal(2)
        assert relative(
            mj.acceleration(0.0, q, v, tau)[0], free.acceleration(0.0, q, v, tau)[0]
        ) < (1e-12)
        q1 = mj.advance(0.0, q, v, tau, 1e-3).q
        assert q1.shape == (4,)
        np.testing.assert_allclose(q1[0::2] ** 2 + q1[1::2] ** 2, 1.0, atol=1e-14)


def test_payload_gives_the_accelerations_of_the_pinocchio_payload(ur5, rng):
    inertia = np.diag([2e-3, 3e-3, 1e-3])
    carrying = ur5.with_payload(0.8, com=[0.01, -0.02, 0.05], inertia=inertia, name="camera")
    payload = carrying.payloads[-1]
    plant = fm.MujocoPlant(ur5, payload=payload)
    free = fm.FreePlant(carrying)
    bare = fm.FreePlant(ur5)
    for _ in range(20):
        q, v, *_ = random_state(ur5, rng)
        tau = 5.0 * rng.standard_normal(ur5.nv)
        a_mj = plant.acceleration(0.0, q, v, tau)[0]
        assert relative(a_mj, free.acceleration(0.0, q, v, tau)[0]) < 1e-12
        assert relative(a_mj, bare.acceleration(0.0, q, v, tau)[0]) > 1e-4
    assert plant.robot is ur5
    assert [p.name for p in plant.payloads] == ["camera"]


def test_attach_keeps_the_state(paper):
    plant = fm.MujocoPlant(paper)
    plant.mj_data.qpos[:] = [0.3, -0.4]
    plant.mj_data.qvel[:] = [1.5, 2.5]
    payload = paper.with_payload(0.5, name="camera").payloads[-1]
    plant.attach(payload)
    assert plant.mj_data.qpos.tolist() == [0.3, -0.4]
    assert plant.mj_data.qvel.tolist() == [1.5, 2.5]
    with pytest.raises(fm.ConfigError, match="'camera' is already used"):
        plant.attach(payload)


def test_external_force_gives_the_accelerations_of_the_free_plant(panda, rng):
    push = fm.Push([20.0, -5.0, 10.0], 0.0, 1.0)
    mj = fm.MujocoPlant(panda, external_force=push)
    free = fm.FreePlant(panda, external_force=push)
    bare = fm.FreePlant(panda)
    for _ in range(20):
        q, v, *_ = random_state(panda, rng)
        tau = rng.standard_normal(panda.nv)
        a_mj = mj.acceleration(0.5, q, v, tau)[0]
        assert relative(a_mj, free.acceleration(0.5, q, v, tau)[0]) < 1e-12
        assert relative(a_mj, bare.acceleration(0.5, q, v, tau)[0]) > 1e-3
    # The force also sees the tool's velocity, as the free plant's does.
    seen = []

    def recorder(t, x, xdot):
        seen.append((x.copy(), xdot.copy()))
        return np.zeros(3)

    q, v, *_ = random_state(panda, rng)
    fm.MujocoPlant(panda, external_force=recorder).acceleration(0.0, q, v, np.zeros(7))
    np.testing.assert_allclose(seen[0][0], panda.tool_position(q), atol=1e-12)
    np.testing.assert_allclose(seen[0][1], panda.tool_velocity(q, v), atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("controller", "period"),
    [("fine_motion_sliding", None), ("fine_motion_sampled_sliding", 1e-3)],
)
def test_closed_loop_fine_motion_matches_the_pinocchio_plant(controller, period):
    changes = {"duration": 1.0, "control_period": period or "continuous"}
    runs = {}
    for name in ("pinocchio", "mujoco"):
        scenario, setup, law = controller_of(controller, plant=name, **changes)
        plant = fm.studies.build_plant(scenario, setup)
        assert isinstance(plant, fm.MujocoPlant if name == "mujoco" else fm.FreePlant)
        runs[name] = fm.simulate(
            plant if name == "pinocchio" else fm.MujocoPlant(setup.true_arm),
            law,
            duration=1.0,
            dt=scenario.section("")["dt"],
            q0=setup.q0,
            control_period=period,
        )
    a, b = runs["pinocchio"], runs["mujoco"]
    assert a.completed
    assert b.completed
    assert b.config["plant"]["name"] == "mujoco"
    assert np.abs(a.x - b.x).max() < 1e-8
    assert a.max_abs_phi() < 1e-3  # the run did something: it held the tool near the surface
    assert np.abs(b.x[-1] - b.x[0]).max() > 0.05


@pytest.mark.slow
def test_mirror_obstacle_stops_the_baseline_and_records_the_force():
    scenario, setup, _ = controller_of("slotine_li", duration=0.5)
    mirror = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])
    kwargs = {"duration": 0.5, "dt": scenario.section("")["dt"], "q0": setup.q0}
    free = fm.simulate(
        fm.FreePlant(setup.true_arm), controller_of("slotine_li", duration=0.5)[2], **kwargs
    )
    hit = fm.simulate(
        fm.MujocoPlant(setup.true_arm, obstacle=mirror),
        controller_of("slotine_li", duration=0.5)[2],
        **kwargs,
    )
    assert hit.completed
    contact = hit.first_contact_time()
    assert contact is not None
    assert contact == pytest.approx(free.first_contact_time(), abs=1e-5)
    # The object pushes back: the tool goes far less deep than through thin air.
    assert free.max_penetration() > 5e-3
    assert hit.max_penetration() < 0.1 * free.max_penetration()
    force = hit.contact_force
    touching = hit.clearance[:, 0] < 0.0
    assert np.all(force[~touching] == 0.0)
    # Frictionless contact with the plane x = 1.2: the force on the tool points to -x.
    assert force[touching, 0].min() < -10.0
    np.testing.assert_allclose(force[:, 1:], 0.0, atol=1e-9)
    assert hit.max_contact_force() == pytest.approx(np.abs(force[:, 0]).max())
    assert np.all(free.contact_force == 0.0)


def test_sphere_and_cylinder_obstacles_push_the_tool_out(ur5):
    q = ur5.reference_configuration
    x = ur5.tool_position(q)
    for surface, normal in (
        (fm.SphereSurface(x + np.array([0.0, 0.0, -0.1 + 2e-4]), 0.1), np.array([0.0, 0.0, 1.0])),
        (
            fm.CylinderSurface(x + np.array([0.0, -0.05 + 2e-4, 0.0]), [1.0, 0.0, 0.0], 0.05),
            np.array([0.0, 1.0, 0.0]),
        ),
    ):
        plant = fm.MujocoPlant(ur5, obstacle=surface)
        f = plant.acceleration(0.0, q, np.zeros(ur5.nv), np.zeros(ur5.nv)).contact_force
        assert f @ normal > 1.0  # 0.2 mm deep: the object pushes along its outward normal
        np.testing.assert_allclose(np.cross(f, normal), 0.0, atol=1e-9 * np.linalg.norm(f))
        clear = fm.MujocoPlant(ur5, obstacle=surface)
        away = ur5.integrate(q, np.full(ur5.nv, 0.3))
        assert np.all(clear.acceleration(0.0, away, np.zeros(6), np.zeros(6)).contact_force == 0.0)


def test_diverging_run_ends_with_its_status_and_leaves_no_log_file(paper, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plant = fm.MujocoPlant(paper)
    with pytest.raises(fm.SimulationDivergedError, match="mjWARN_BADQACC"):
        plant.advance(0.0, np.array([0.1, 0.2]), np.zeros(2), np.array([1e300, 0.0]), 1e-3)
    setup = setup_of(duration=0.2)
    wild = fm.ComputedTorqueController(setup.model, setup.trajectory, poles=(-1e9, -1.1e9))
    with pytest.warns(fm.UnstableGainWarning, match=r"control period 0.001 s is beyond"):
        r = fm.simulate(
            fm.MujocoPlant(setup.true_arm),
            wild,
            duration=0.2,
            dt=1e-3,
            q0=setup.q0,
            control_period=1e-3,
        )
    assert r.status == "diverged"
    assert "MuJoCo reported" in r.message
    assert r.t.size >= 1
    assert np.isfinite(r.q).all()
    assert os.listdir(tmp_path) == []


def rk4(plant, q, v, tau, h):
    """One classical RK4 step of ``plant``'s accelerations under a held torque."""

    def f(q, v):
        return plant.acceleration(0.0, q, v, tau)[0]

    a1 = f(q, v)
    a2 = f(q + 0.5 * h * v, v + 0.5 * h * a1)
    a3 = f(q + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
    a4 = f(q + h * (v + 0.5 * h * a2), v + h * a3)
    q_next = q + h / 6 * (v + 2 * (v + 0.5 * h * a1) + 2 * (v + 0.5 * h * a2) + v + h * a3)
    return q_next, v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def test_mujoco_rk4_is_classical_rk4_and_timestep_splits_the_step(paper):
    q, v = np.array([0.2, 0.5]), np.array([0.3, -0.1])
    tau = np.array([1.0, 2.0])
    free = fm.FreePlant(paper)
    one = fm.MujocoPlant(paper).advance(0.0, q, v, tau, 2e-3)
    expected = rk4(free, q, v, tau, 2e-3)
    np.testing.assert_allclose(one[0], expected[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(one[1], expected[1], rtol=0, atol=1e-12)
    four = fm.MujocoPlant(paper, timestep=5e-4).advance(0.0, q, v, tau, 2e-3)
    state = q, v
    for _ in range(4):
        state = rk4(free, *state, tau, 5e-4)
    np.testing.assert_allclose(four[1], state[1], rtol=0, atol=1e-12)
    assert np.abs(four[1] - one[1]).max() > 1e-12  # four small steps are another integration
    euler = fm.MujocoPlant(paper, integrator="euler").advance(0.0, q, v, tau, 2e-3)
    a = free.acceleration(0.0, q, v, tau)[0]
    # MuJoCo's semi-implicit Euler: v first, then q with the new v.
    np.testing.assert_allclose(euler[1], v + 2e-3 * a, atol=1e-12)
    np.testing.assert_allclose(euler[0], q + 2e-3 * euler[1], atol=1e-14)
    with pytest.raises(fm.ConfigError, match="must divide the simulation step"):
        fm.MujocoPlant(paper, timestep=3e-4).advance(0.0, q, v, tau, 1e-3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"integrator": "verlet"}, r"integrator must be one of \('rk4', 'euler'"),
        ({"obstacle": "mirror"}, "obstacle must be one of"),
        ({"timestep": -1e-3}, "timestep"),
        ({"external_force": 3.0}, "external_force must be callable"),
        ({"contact_solref": (0.01,)}, "contact_solref must be"),
        ({"contact_friction": -0.1}, "contact_friction"),
        ({"payload": "camera"}, "payload must be a finemotion.Payload"),
        (
            {"obstacle": fm.SphereSurface([2.0, 0.0, 0.0], 5e-4)},
            "a sphere obstacle needs a radius above 0.001 m, got 0.0005",
        ),
        (
            {"obstacle": fm.CylinderSurface([2.0, 0.0, 0.0], [0, 0, 1], 1e-3)},
            "a cylinder obstacle needs a radius above 0.001 m, got 0.001",
        ),
    ],
)
def test_bad_arguments_name_the_value(paper, kwargs, match):
    with pytest.raises(fm.ConfigError, match=match):
        fm.MujocoPlant(paper, **kwargs)


def wavy_surface():
    return fm.ImplicitSurface(
        lambda x: x[2] - 0.1 * np.sin(x[0]),
        gradient=lambda x: [-0.1 * np.cos(x[0]), 0.0, 1.0],
        hessian=lambda x: [[0.1 * np.sin(x[0]), 0, 0], [0, 0, 0], [0, 0, 0]],
    )


def test_implicit_surface_obstacle_lists_the_kinds(paper):
    with pytest.raises(fm.ConfigError, match="PlaneSurface") as info:
        fm.MujocoPlant(paper, obstacle=wavy_surface())
    assert info.value.name == "obstacle"


def test_true_plant_by_name(paper):
    mirror = fm.PlaneSurface([1.2, 0.0, 0.0], [-1.0, 0.0, 0.0])
    assert isinstance(fm.plants.true_plant("pinocchio", paper, obstacle=mirror), fm.FreePlant)
    on_mujoco = fm.plants.true_plant("mujoco", paper, obstacle=mirror)
    assert isinstance(on_mujoco, fm.MujocoPlant)
    assert on_mujoco.obstacle is mirror
    assert fm.plants.true_plant("mujoco", paper, obstacle=wavy_surface()).obstacle is None
    with pytest.raises(fm.ConfigError, match=r"plant must be one of \('pinocchio', 'mujoco'\)"):
        fm.plants.true_plant("bullet", paper)
