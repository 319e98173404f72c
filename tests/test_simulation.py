"""Plants, the simulation loop and results: the theory's claims and the loop's bookkeeping."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import load, smallest_pseudo_inertia_eigenvalue, study, task_of

import finemotion as fm


class ZeroTorque(fm.Controller):
    """A test-only controller: no torque at all."""

    def init(self):
        return np.zeros(0)

    def step(self, t, q, v, z):
        zero = np.zeros(self.model.nv)
        return fm.Command(zero, zero[:0], zero[:0], zero, zero, float("nan")), z

    def describe(self):
        return {"name": "zero"}


@pytest.fixture(scope="module")
def paper_task():
    return task_of("paper_study", duration=3.0)


@pytest.fixture(scope="module")
def behind(paper_task):
    """The paper's start: on the growth surface, behind the desired point."""
    q_d0 = paper_task.trajectory.evaluate(0.0).q
    return paper_task.constraint.project(q_d0 + np.array([-0.1, 0.0]))


def fine_motion(task, belief, stabilizer, **overrides):
    # The paper's plain gradient law (finemotion's default projects the estimate).
    options = {
        "Kd": [50.0, 10.0],
        "Gamma": 5.0,
        "alpha": 10.0,
        "lambda_d": 10.0,
        "physically_consistent": False,
    }
    options.update(overrides)
    return fm.FineMotionController(
        belief, task.constraint, task.trajectory, stabilizer=stabilizer, **options
    )


SLIDING = fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01)
BAUMGARTE = fm.BaumgarteStabilizer(10.0, 50.0)


# ---------------------------------------------------------------- plants


def test_free_plant_is_the_forward_dynamics_with_the_push(paper, rng):
    arm = paper.with_damping([0.3, 0.1])

    def push(t, x, xdot):
        return np.array([20.0, 0.0, -5.0 * t])

    plant = fm.FreePlant(arm, external_force=push)
    q, v, tau = rng.uniform(-1, 1, 2), rng.standard_normal(2), rng.standard_normal(2)
    qdd, lam, contact = plant.acceleration(0.5, q, v, tau)
    J = arm.tool_jacobian(q)
    np.testing.assert_allclose(
        qdd, arm.forward_dynamics(q, v, tau + J.T @ push(0.5, None, None)), atol=1e-12
    )
    assert lam.size == 0
    assert np.all(contact == 0.0)  # a push is no contact with the real object
    free = fm.FreePlant(arm)
    np.testing.assert_allclose(
        free.acceleration(0.0, q, v, tau)[0], arm.forward_dynamics(q, v, tau), atol=1e-12
    )
    with pytest.raises(fm.ConfigError, match="external_force must be callable"):
        fm.FreePlant(arm, external_force=20.0)
    bad = fm.FreePlant(arm, external_force=lambda t, x, xdot: [1.0, 2.0])
    with pytest.raises(fm.ConfigError, match=r"finite force of shape \(3,\)"):
        bad.acceleration(0.0, q, v, tau)


def test_constrained_plant_holds_the_constraint(paper_task, rng):
    arm = paper_task.robot
    plant = fm.ConstrainedPlant(arm, paper_task.constraint, baumgarte=(20.0, 30.0))
    c = paper_task.constraint
    q = c.project(paper_task.trajectory.evaluate(0.5).q + 0.01)
    v = rng.standard_normal(2)
    tau = rng.standard_normal(2) * 10
    qdd, lam, contact = plant.acceleration(0.0, q, v, tau)
    assert np.all(contact == 0.0)
    J = c.jacobian(q)
    phi_dd = J @ qdd + c.drift(q, v)
    np.testing.assert_allclose(phi_dd, -50.0 * (J @ v) - 600.0 * c.phi(q), atol=1e-9)
    M, n = arm.mass_matrix(q), arm.nonlinear_effects(q, v)
    np.testing.assert_allclose(M @ qdd + n, tau + J.T @ lam, atol=1e-9)
    with pytest.raises(fm.ConfigError, match=r"baumgarte must be a pair"):
        fm.ConstrainedPlant(arm, c, baumgarte=(1.0,))
    with pytest.raises(fm.ConfigError, match=r"must be a finemotion\.Constraint"):
        fm.ConstrainedPlant(arm, "mirror")


@pytest.mark.slow
def test_free_arm_without_torque_conserves_energy(paper_task):
    arm = paper_task.robot
    q0 = np.array([0.3, -0.5])
    result = fm.simulate(
        fm.FreePlant(arm), ZeroTorque(arm, paper_task.trajectory), duration=3.0, dt=1e-4, q0=q0
    )
    assert result.completed
    model = arm.model
    data = model.createData()

    def energy(q, v):
        return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(
            model, data, q
        )

    energies = np.array([energy(q, v) for q, v in zip(result.q, result.v, strict=True)])
    swing = np.abs(result.v).max()
    assert swing > 1.0  # the arm really falls and swings
    assert np.abs(energies - energies[0]).max() <= 1e-8 * abs(energies[0])


# ---------------------------------------------------------------- the theory (ideal plant)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_arm", "ur5"])
def test_ideal_plant_lyapunov_function_never_increases(name):
    if name == "paper_arm":
        task = task_of("paper_study", duration=2.0)
        gains = {"Kd": [50.0, 10.0], "Gamma": 5.0}
    else:
        robot = load("ur5")
        table = fm.PlaneSurface([0.0, 0.0, 0.15], [0.0, 0.0, 1.0])
        constraint = fm.Constraint(robot, table, 0.005)
        path = fm.slide_on_plane(
            table, 0.005, [0.45, 0.1, 0.0], [0.0, 1.0, 0.0], speed=0.1, ramp_time=0.5
        )
        traj = fm.plan_on_surface(
            constraint, path, duration=2.0, q_guess=[0.0, -1.2, 1.6, -1.97, -1.57, 0.0]
        )
        task = type("Task", (), {"robot": robot, "constraint": constraint, "trajectory": traj})
        gains = {"Kd": 10.0, "Gamma": 0.5}
    belief = task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    controller = fm.FineMotionController(
        belief,
        task.constraint,
        task.trajectory,
        alpha=10.0,
        lambda_d=10.0,
        # On the constrained plant phi stays zero, so the stabilizer is never excited.
        stabilizer=BAUMGARTE,
        physically_consistent=False,
        **gains,
    )
    q0 = task.constraint.project(
        task.robot.integrate(task.trajectory.evaluate(0.0).q, np.full(task.robot.nv, -0.05))
    )
    plant = fm.ConstrainedPlant(task.robot, task.constraint)
    result = fm.simulate(plant, controller, duration=2.0, dt=1e-3, q0=q0)
    assert result.completed, result.message
    V = result.V
    assert np.all(np.isfinite(V))
    assert np.diff(V).max() <= 1e-9 * V[0]  # never increases beyond integration error
    assert V[-1] < 0.9 * V[0]
    e = np.abs(result.tracking_error)
    assert e[-1].max() < 0.05 * e[0].max()  # q1 tracking error tends to zero
    assert np.abs(result.theta_hat).max() < 10 * np.abs(belief.parameters).max()
    assert np.all(np.isfinite(result.plant_multiplier))
    assert np.abs(result.plant_multiplier).max() < 1e4
    assert result.max_abs_phi() < 1e-9


# ---------------------------------------------------------------- free plant, the paper's task


@pytest.mark.slow
@pytest.mark.parametrize("stabilizer", [SLIDING, BAUMGARTE], ids=["sliding", "baumgarte"])
@pytest.mark.parametrize(
    "options",
    [{"Gamma": 0.0}, {"multiplier": "initial"}],
    ids=["no-adaptation", "adapting-multiplier-from-the-exact-guess"],
)
def test_exact_model_keeps_the_tool_on_the_growth_surface(paper_task, behind, stabilizer, options):
    # The multiplier comes from the exact model (adaptation would move the estimate away).
    controller = fine_motion(paper_task, paper_task.robot, stabilizer, **options)
    # Continuous control: the sliding mode's boundary layer has a gain b / eps = 5000 1/s,
    # which RK4 integrates stably only for dt < 2.8 / 5000 s.
    result = fm.simulate(
        fm.FreePlant(paper_task.robot), controller, duration=1.0, dt=2e-4, q0=behind
    )
    assert result.completed
    assert result.max_abs_phi() < 1e-6
    assert result.first_contact_time() is None
    start = np.linalg.norm(result.cartesian_error[0])
    assert start == pytest.approx(0.1, abs=0.02)
    assert result.final_tracking_error() < 0.1 * start


@pytest.mark.slow
def test_sliding_mode_beats_baumgarte_with_wrong_inertias(paper_task, behind):
    belief = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    plant = fm.FreePlant(paper_task.robot)
    runs = {
        name: fm.simulate(
            plant, fine_motion(paper_task, belief, stab), duration=1.5, dt=2e-4, q0=behind
        )
        for name, stab in (("sliding", SLIDING), ("baumgarte", BAUMGARTE))
    }
    assert runs["sliding"].max_abs_phi() < runs["baumgarte"].max_abs_phi()
    assert runs["sliding"].max_abs_phi() < 1e-3  # within the paper's 1 mm
    assert runs["sliding"].first_contact_time() is None


@pytest.mark.slow
def test_computed_torque_with_the_exact_model_tracks(paper_task):
    s0 = paper_task.trajectory.evaluate(0.0)
    controller = fm.ComputedTorqueController(
        paper_task.robot, paper_task.trajectory, poles=(-240, -250)
    )
    result = fm.simulate(
        fm.FreePlant(paper_task.robot),
        controller,
        duration=3.0,
        dt=1e-3,
        q0=s0.q,
        v0=s0.v,
        task=paper_task.constraint,
    )
    assert result.completed
    assert np.abs(result.joint_error).max() < 1e-6
    assert np.linalg.norm(result.cartesian_error, axis=1).max() < 1e-6
    assert np.isnan(result.V).all()


@pytest.mark.slow
def test_rk4_and_scipy_agree_and_sampled_control_is_close(paper_task, behind):
    belief = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    controller = fine_motion(paper_task, belief, BAUMGARTE)
    plant = fm.FreePlant(paper_task.robot)
    rk4 = fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=behind)
    dop = fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=behind, integrator="dop853")
    assert dop.completed
    np.testing.assert_allclose(rk4.t, dop.t)
    # Measured: 4.2e-11 rad and 1.4e-9; the bounds are about twice that.
    assert np.abs(rk4.q - dop.q).max() < 1e-10
    assert np.abs(rk4.theta_hat - dop.theta_hat).max() < 3e-9
    sampled = fm.simulate(plant, controller, duration=1.0, dt=1e-4, q0=behind, control_period=1e-3)
    assert sampled.completed
    assert sampled.t.size == 10001
    fine = fm.simulate(plant, controller, duration=1.0, dt=1e-4, q0=behind)
    # Holding the torque for 1 ms moves the tool by 0.48 mm at most and changes max |phi|
    # by 0.17 mm (measured); the bounds are about twice that.
    assert np.linalg.norm(sampled.x - fine.x, axis=1).max() < 1e-3
    assert abs(sampled.max_abs_phi() - fine.max_abs_phi()) < 3.5e-4
    held = fm.simulate(
        plant, controller, duration=0.2, dt=1e-3, q0=behind, control_period=2e-3, integrator="rk45"
    )
    assert held.completed
    np.testing.assert_array_equal(held.tau[0], held.tau[1])  # held over the period


# ---------------------------------------------------------------- statuses keep what was computed


def test_divergence_ends_the_run_and_keeps_the_samples(paper_task):
    s0 = paper_task.trajectory.evaluate(0.0)
    wild = fm.ComputedTorqueController(paper_task.robot, paper_task.trajectory, Kp=1e9, Kv=1e5)
    # The faster pole of s^2 + 1e5 s + 1e9 is 8.9e4 1/s: RK4 at 1 ms is far beyond it.
    with pytest.warns(fm.UnstableGainWarning, match="fastest loop") as caught:
        result = fm.simulate(
            fm.FreePlant(paper_task.robot),
            wild,
            duration=1.0,
            dt=1e-3,
            q0=s0.q + 0.01,
            task=paper_task.constraint,
        )
    assert caught[0].message.largest_stable == pytest.approx(2.785 / 88729.8, rel=1e-4)
    assert result.status == "diverged"
    assert "diverged" in result.message
    assert 1 <= result.t.size < 1001
    for name in ("q", "v", "tau", "x", "phi", "clearance", "joint_error"):
        assert getattr(result, name).shape[0] == result.t.size
    assert np.isfinite(result.q).all()


def test_singular_decomposition_ends_the_run(paper_task, behind):
    # With joint 1 as q2, J2 (joint 1's column of J_phi) nearly vanishes half-way along the
    # slide; a strict threshold makes that a singular decomposition.
    named = fm.Constraint(
        paper_task.robot,
        paper_task.constraint.surface,
        0.001,
        partition=["joint1"],
        max_condition=10.0,
    )
    controller = fm.FineMotionController(
        paper_task.robot,
        named,
        paper_task.trajectory,
        Kd=[50, 10],
        Gamma=5.0,
        alpha=10.0,
        lambda_d=10.0,
        stabilizer=BAUMGARTE,
    )
    result = fm.simulate(
        fm.FreePlant(paper_task.robot), controller, duration=3.0, dt=1e-3, q0=behind
    )
    assert result.status == "singular"
    assert "near singular" in result.message
    assert 0.5 < result.t[-1] < 2.5
    assert result.condition_number.max() <= named.max_condition
    assert result.condition_number[-1] > 3 * result.condition_number[0]


def test_indefinite_model_ends_the_run(paper_task, behind):
    theta = paper_task.robot.parameters
    controller = fine_motion(paper_task, paper_task.robot, SLIDING, Gamma=2e4)
    result = fm.simulate(
        fm.FreePlant(paper_task.robot), controller, duration=1.0, dt=5e-4, q0=behind
    )
    # The estimate leaves the physical set within the first step's RK4 stages.
    assert result.status == "indefinite_model"
    assert "not positive definite" in result.message
    assert result.t.size < 2001
    assert theta.size == result.theta_hat.shape[1]


# ---------------------------------------------------------------- results


def synthetic_result(t, clearance, phi_dot, tau):
    n = t.size
    zeros = np.zeros((n, 2))
    return fm.SimulationResult(
        t=t,
        q=zeros,
        v=zeros,
        tau=tau,
        q_desired=zeros,
        joint_error=zeros,
        S=zeros,
        tracking_error=zeros[:, :1],
        lambda_hat=zeros[:, :1],
        u_cs=zeros[:, :1],
        plant_multiplier=zeros[:, :0],
        contact_force=np.outer(np.maximum(-clearance[:, 0], 0.0), [-1e4, 0.0, 0.0]),
        theta_hat=zeros[:, :0],
        controller_state=zeros[:, :0],
        phi=clearance - 0.001,
        phi_dot=phi_dot,
        clearance=clearance,
        # The tool 1 mm off on each axis of a desired path 0.1 m long (for t in [0, 1] s).
        x=np.outer(t, [0.1, 0.0, 0.0]) + 0.001,
        x_desired=np.outer(t, [0.1, 0.0, 0.0]),
        cartesian_error=np.full((n, 3), 0.001),
        V=np.full(n, np.nan),
        condition_number=np.ones(n),
        delta=0.001,
        status="completed",
    )


def test_result_metrics():
    t = np.linspace(0.0, 1.0, 11)
    speed = -0.01
    clearance = (0.005 + speed * (t - 0.1)).reshape(-1, 1)  # crosses 0 at t = 0.6
    tau = np.column_stack([np.sin(t), 2 * np.ones_like(t)])
    result = synthetic_result(t, clearance, np.full((11, 1), speed), tau)
    assert result.first_contact_time() == pytest.approx(0.6, abs=1e-12)
    assert result.max_penetration() == pytest.approx(0.004)
    assert result.max_band_error(after=0.5) == pytest.approx(0.005)
    assert result.max_abs_phi() == pytest.approx(0.005)
    np.testing.assert_allclose(result.rms_torque(), [np.sqrt(np.mean(np.sin(t) ** 2)), 2.0])
    assert result.torque_variation() == pytest.approx(np.abs(np.diff(np.sin(t))).sum())
    assert result.final_tracking_error() == pytest.approx(np.sqrt(3) * 0.001)
    curved = synthetic_result(t, (0.3 - t**2).reshape(-1, 1), (-2 * t).reshape(-1, 1), tau)
    assert curved.first_contact_time() == pytest.approx(np.sqrt(0.3), abs=1e-12)
    never = synthetic_result(t, np.full((11, 1), 0.001), np.zeros((11, 1)), tau)
    assert never.first_contact_time() is None
    assert never.max_penetration() == 0.0
    assert result.max_contact_force() == pytest.approx(40.0)  # 1e4 N/m at 4 mm deep
    assert never.max_contact_force() == 0.0
    summary = result.summary()
    assert summary["first_contact_s"] == pytest.approx(0.6)
    assert summary["max_contact_force_N"] == pytest.approx(40.0)
    with pytest.raises(fm.ConfigError, match="status must be one of"):
        synthetic_result(t, clearance, clearance, tau).__class__(
            **{**result.as_dict(), "status": "exploded"}
        )


def test_save_and_load_round_trip(paper_task, behind, tmp_path):
    controller = fine_motion(paper_task, paper_task.robot, SLIDING)
    result = fm.simulate(
        fm.FreePlant(paper_task.robot), controller, duration=0.05, dt=5e-4, q0=behind
    )
    path = result.save(tmp_path / "run")
    assert path.suffix == ".npz"
    again = fm.SimulationResult.load(path)
    for name, value in result.as_dict().items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(again, name), value)
    assert again.config["controller"]["name"] == "fine_motion"
    assert again.config["controller"]["stabilizer"]["name"] == "sliding_mode"
    assert again.status == result.status
    assert again.delta == 0.001
    # The logged state replays the logged command exactly.
    k = 17
    command, _ = controller.step(
        float(result.t[k]), result.q[k], result.v[k], result.controller_state[k]
    )
    np.testing.assert_allclose(command.tau, result.tau[k], rtol=1e-12, atol=1e-12)


def test_progress_bar(paper_task, behind, capsys):
    controller = fine_motion(paper_task, paper_task.robot, BAUMGARTE)
    result = fm.simulate(
        fm.FreePlant(paper_task.robot), controller, duration=0.3, dt=1e-3, q0=behind, progress=True
    )
    assert result.completed
    assert "300/300" in capsys.readouterr().err


def test_simulate_errors(paper_task, behind):
    plant = fm.FreePlant(paper_task.robot)
    controller = fine_motion(paper_task, paper_task.robot, SLIDING)
    with pytest.raises(
        fm.ConfigError, match=r"integrator must be one of \('rk4', 'rk45', 'dop853'\)"
    ):
        fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=behind, integrator="euler")
    with pytest.raises(fm.ConfigError, match="whole multiple of dt"):
        fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=behind, control_period=1.5e-3)
    with pytest.raises(fm.ConfigError, match="whole number of steps"):
        fm.simulate(plant, controller, duration=1.0005, dt=1e-3, q0=behind)
    with pytest.raises(fm.InvalidArrayError, match=r"q0 must have shape \(2,\)"):
        fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=[0.0])
    with pytest.raises(fm.ConfigError, match="must be a finemotion Plant"):
        fm.simulate("plant", controller, duration=1.0, dt=1e-3, q0=behind)
    ur5 = load("ur5")
    with pytest.raises(fm.ConfigError, match="controller's model has nq = 2"):
        fm.simulate(fm.FreePlant(ur5), controller, duration=1.0, dt=1e-3, q0=np.zeros(6))
    with pytest.raises(fm.ConfigError, match=r"task must be a finemotion\.Constraint"):
        fm.simulate(plant, controller, duration=1.0, dt=1e-3, q0=behind, task="mirror")


@pytest.mark.parametrize("law", ["fine_motion", "slotine_li"])
def test_consistent_adaptation_keeps_a_real_arm_on_the_paper_task(law):
    """Plain adaptation leaves the consistent set within milliseconds; the option never does."""
    scenario = study("paper_study", duration=0.5).scenario
    setup = fm.studies.build_setup(scenario)
    gains, top = scenario.section("gains"), scenario.section("")
    runs = {}
    for consistent in (False, True):
        options = {"Kd": gains["Kd"], "Gamma": gains["Gamma"], "physically_consistent": consistent}
        if law == "fine_motion":
            controller = fm.FineMotionController(
                setup.model,
                setup.task,
                setup.trajectory,
                alpha=gains["alpha"],
                lambda_d=gains["lambda_d"],
                stabilizer=fm.BaumgarteStabilizer(10.0, 50.0),
                **options,
            )
        else:
            controller = fm.SlotineLiController(
                setup.model, setup.trajectory, Lambda=gains["Lambda"], **options
            )
        result = fm.simulate(
            fm.FreePlant(setup.true_arm),
            controller,
            duration=top["duration"],
            dt=top["dt"],
            q0=setup.q0,
        )
        assert result.status == "completed"
        eig = np.array([smallest_pseudo_inertia_eigenvalue(th, 2) for th in result.theta_hat])
        masses = result.theta_hat[:, [0, 10]]
        runs[consistent] = (result, eig, masses)
    plain, eig_plain, _ = runs[False]
    consistent, eig_consistent, masses = runs[True]
    assert eig_plain.min() < 0.0
    assert plain.t[np.argmax(eig_plain < 0.0)] <= 0.01
    assert eig_consistent.min() > 0.0
    assert masses.min() > 0.0
    for k in range(0, consistent.t.size, 500):  # M_hat of the estimate in use
        M = setup.model.with_parameters(consistent.theta_hat[k]).mass_matrix(consistent.q[k])
        assert np.linalg.eigvalsh(M).min() > 0.0
    if law == "fine_motion":  # and on this task the surface is held better: 1.8 mm vs 12 mm
        assert consistent.max_abs_phi() < plain.max_abs_phi() / 3.0


def test_the_verdict_needs_a_completed_measured_run_within_the_band(tmp_path):
    import dataclasses
    import json as json_module

    t = np.linspace(0.0, 1.0, 11)
    tau = np.ones((11, 2))
    inside = synthetic_result(t, np.full((11, 1), 0.0015), np.zeros((11, 1)), tau)
    good = inside.outcome(settle_time=0.5)
    assert good.success
    assert good.reason == ""
    assert (good.contact, good.first_contact_s) == (False, None)
    assert good.band_error_m == pytest.approx(0.0005)
    assert (good.settle_time_s, good.band_m) == (0.5, 0.001)
    # The same samples, but the run diverged: never within the band.
    diverged = dataclasses.replace(inside, status="diverged").outcome(settle_time=0.5)
    assert not diverged.success
    assert diverged.reason == "the run did not complete (diverged)"
    # A settle time the run never reached: the band error is not measured, and fails.
    late = inside.outcome(settle_time=2.0)
    assert late.band_error_m is None
    assert late.reason == "band error after 2 s not measured; tracking error after 2 s not measured"
    # A NaN metric is not a pass either.
    phi = inside.phi.copy()
    phi[-1] = np.nan
    nan = dataclasses.replace(inside, phi=phi).outcome(settle_time=0.5)
    assert nan.band_error_m is None
    assert not nan.success
    # A tighter band, given explicitly.
    tight = inside.outcome(settle_time=0.5, band=0.0004)
    assert tight.reason == "band error 0.5 mm after 0.5 s exceeds 0.4 mm"
    # No surface measured: contact is unknown, never "no contact".
    unmeasured = dataclasses.replace(
        inside,
        phi=np.zeros((11, 0)),
        phi_dot=np.zeros((11, 0)),
        clearance=np.zeros((11, 0)),
        delta=float("nan"),
    )
    outcome = unmeasured.outcome(settle_time=0.5)
    assert (outcome.contact, outcome.band_error_m, outcome.band_m) == (None, None, None)
    assert "contact not measured (no surface)" in outcome.reason
    with pytest.raises(fm.MetricNotMeasuredError, match="measured against no surface"):
        unmeasured.first_contact_time()
    summary = unmeasured.summary(settle_time=0.5)
    assert json_module.loads(json_module.dumps(summary, allow_nan=False))["contact"] is None
    again = fm.SimulationResult.load(unmeasured.save(tmp_path / "unmeasured"))
    assert np.isnan(again.delta)
    assert not again.measured
    for bad, match in ((-1.0, "settle_time must be >= 0"), (float("nan"), "finite number")):
        with pytest.raises(fm.ConfigError, match=match):
            inside.outcome(settle_time=bad)
    with pytest.raises(fm.ConfigError, match=r"band must be a finite number > 0 \[m\]"):
        inside.outcome(settle_time=0.5, band=0.0)


def test_a_run_always_knows_the_surface_it_is_measured_against(paper_task, behind):
    plant = fm.FreePlant(paper_task.robot)
    baseline = fm.ComputedTorqueController(
        paper_task.robot, paper_task.trajectory, poles=(-240, -250)
    )
    # The baseline knows no surface, but its trajectory was planned on one.
    assert baseline.constraint is None
    assert paper_task.trajectory.task is paper_task.constraint
    measured = fm.simulate(plant, baseline, duration=0.05, dt=1e-3, q0=behind)
    assert measured.measured
    assert measured.config["task"] == repr(paper_task.constraint)
    # A trajectory planned on no surface: the run is refused unless task=None says so.
    free = fm.SinusoidalJointTrajectory(
        paper_task.robot, [0.3, 1.0], [[0.1, 0.1]], [1.0], duration=0.05
    )
    wandering = fm.ComputedTorqueController(paper_task.robot, free, poles=(-20, -25))
    with pytest.raises(fm.ConfigError, match="knows no surface to measure the clearance against"):
        fm.simulate(plant, wandering, duration=0.05, dt=1e-3, q0=[0.3, 1.0])
    unmeasured = fm.simulate(plant, wandering, duration=0.05, dt=1e-3, q0=[0.3, 1.0], task=None)
    assert not unmeasured.measured
    assert unmeasured.outcome(settle_time=0.0).contact is None


def test_a_push_outside_its_interval_costs_no_jacobian_and_changes_nothing(rng):
    """The plant skips a push's Jacobian outside [start, end); its acceleration equals a
    generic force's that returns the same values, zero outside and the force inside."""
    arm = fm.paper_arm()
    push = fm.Push([20.0, 0.0, -5.0], 0.3, 0.6)
    generic = fm.FreePlant(arm, external_force=lambda t, x, xdot: push(t, x, xdot).copy())
    pushed = fm.FreePlant(arm, external_force=push)
    free = fm.FreePlant(arm)
    q, v, tau = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
    for t in (0.0, 0.2999, 0.6, 1.0):  # outside: exactly the unforced arm
        np.testing.assert_array_equal(
            pushed.acceleration(t, q, v, tau)[0], free.acceleration(t, q, v, tau)[0]
        )
        np.testing.assert_array_equal(
            pushed.acceleration(t, q, v, tau)[0], generic.acceleration(t, q, v, tau)[0]
        )
    for t in (0.3, 0.45):  # inside: the force acts, as the generic one does
        a = pushed.acceleration(t, q, v, tau)[0]
        np.testing.assert_array_equal(a, generic.acceleration(t, q, v, tau)[0])
        assert not np.allclose(a, free.acceleration(t, q, v, tau)[0], rtol=1e-3, atol=0)


def test_a_run_past_the_end_of_its_trajectory_is_refused_before_any_step(paper_task, behind):
    plant = fm.FreePlant(paper_task.robot)
    controller = fine_motion(paper_task, paper_task.robot, SLIDING)
    assert paper_task.trajectory.duration == 3.0
    with pytest.raises(
        fm.ConfigError,
        match=r"duration \(3\.5 s\) runs past the end of the "
        r"controller's trajectory \(3 s\)",
    ) as caught:
        fm.simulate(plant, controller, duration=3.5, dt=1e-3, q0=behind)
    assert caught.value.name == "duration"
    assert caught.value.value == 3.5
    # Up to the plan's end is a run (its last sample at 3 s).
    result = fm.simulate(plant, controller, duration=3.0, dt=1e-3, q0=behind, control_period=1e-3)
    assert (result.status, result.t[-1]) == ("completed", 3.0)


@pytest.mark.parametrize(
    ("times", "name"),
    [
        ({"dt": True}, "dt"),
        ({"duration": "0.1"}, "duration"),
        ({"control_period": True}, "control_period"),
        ({"dt": "1e-3"}, "dt"),
    ],
)
def test_times_are_real_numbers_not_bools_or_strings(paper_task, behind, times, name):
    plant = fm.FreePlant(paper_task.robot)
    controller = fine_motion(paper_task, paper_task.robot, SLIDING)
    given = {"duration": 0.1, "dt": 1e-3, **times}
    with pytest.raises(fm.ConfigError, match=rf"^{name} must be a real number .*, got ") as caught:
        fm.simulate(plant, controller, q0=behind, **given)
    assert caught.value.name == name
    assert caught.value.value is times[name]


def test_a_control_period_is_a_whole_multiple_of_dt_by_a_relative_rule(paper_task, behind):
    from finemotion._validation import whole_multiple

    plant = fm.FreePlant(paper_task.robot)
    controller = fine_motion(paper_task, paper_task.robot, SLIDING)
    with pytest.raises(fm.ConfigError, match=r"control_period \(1\.5e-10 s\) must be a whole "):
        fm.simulate(plant, controller, duration=3e-10, dt=1e-10, q0=behind, control_period=1.5e-10)
    # The absolute 1e-9 s of before accepted 1.5e-10 / 1e-10 as 2; the relative rule does not,
    # at any scale, and needs a ratio of at least 1.
    assert whole_multiple(1.5e-10, 1e-10) is None
    assert whole_multiple(1.5e-3, 1e-3) is None
    assert whole_multiple(3e-10, 1e-10) == 3
    assert whole_multiple(2e-3, 1e-3) == 2
    assert whole_multiple(1.5, 5e-4) == 3000  # 3000.0000000000005: rounding is not a reason
    assert whole_multiple(0.4e-3, 1e-3) is None
    assert whole_multiple(1e-3 * (1 + 1e-12), 1e-3) == 1
    assert whole_multiple(1e-3 * (1 + 1e-6), 1e-3) is None


# ---------------------------------------------------------------- the sampled loop


class Driver:
    """A stand-in for a real arm's driver: it sends the period's torque and returns the state
    of the next tick (here a FreePlant's step), and knows nothing at the last sample."""

    def __init__(self, plant):
        self.plant, self.sent = plant, []

    def advance(self, t, q, v, tau, h):
        self.sent.append(tau.copy())
        q_next, v_next, _, _ = self.plant.advance(t, q, v, tau, h)
        return fm.PlantStep(q_next, v_next, np.zeros(0), np.zeros(3))

    def acceleration(self, t, q, v, tau):
        return fm.PlantAcceleration(np.zeros(q.size), np.zeros(0), np.zeros(3))


class Ticks:
    """A clock that only notes the order of its calls (the arm's ticks would pace it)."""

    def __init__(self):
        self.calls = []

    def wait(self, k):
        self.calls.append(("wait", k))

    def controlled(self, k):
        self.calls.append(("controlled", k))

    def ended(self, k):
        self.calls.append(("ended", k))


def test_a_driver_and_its_clock_run_in_the_loop_simulate_runs(paper_task, behind):
    from finemotion.loop import RunLog, run_sampled

    def controller():
        return fine_motion(paper_task, paper_task.robot, SLIDING, control_period=1e-3)

    plant = fm.FreePlant(paper_task.robot)
    reference = fm.simulate(
        plant,
        controller(),
        duration=0.05,
        dt=1e-3,
        q0=behind,
        control_period=1e-3,
        backend="python",
    )
    law, driver, clock = controller(), Driver(fm.FreePlant(paper_task.robot)), Ticks()
    times = np.arange(51) * 1e-3
    law.prepare(times)
    log = RunLog(law, plant, times.size, hardware=False)
    run_sampled(
        times,
        behind,
        np.zeros(2),
        law.init(),
        h=1e-3,
        substeps=1,
        step=law.step,
        arm=driver,
        log=log,
        max_velocity=1e3,
        clock=clock,
    )
    logs = log.stack()
    for ours, theirs in (("q", "q"), ("v", "v"), ("z", "controller_state"), ("tau", "tau")):
        np.testing.assert_array_equal(logs[ours], getattr(reference, theirs), err_msg=ours)
    np.testing.assert_array_equal(np.array(driver.sent), reference.tau[:-1])
    assert clock.calls == [(name, k) for k in range(50) for name in ("wait", "controlled", "ended")]


def test_a_run_through_the_hardware_that_fails_keeps_one_reading_per_sample(paper_task, behind):
    def force(t, x, xdot):
        return np.zeros(3) if t < 0.02 else np.zeros(2)  # a bad force ends the run

    controller = fine_motion(paper_task, paper_task.robot, SLIDING, control_period=1e-3)
    result = fm.simulate(
        fm.FreePlant(paper_task.robot, external_force=force),
        controller,
        duration=0.05,
        dt=5e-4,
        q0=behind,
        control_period=1e-3,
        hardware=fm.Hardware(delay_periods=1, coulomb_friction=0.1),
    )
    assert result.status == "failed"
    assert "external_force must return a finite force" in result.message
    assert result.t[-1] == pytest.approx(0.019)  # the step from 0.0195 s failed at its end
    for name in ("q_measured", "v_measured", "tau_applied"):
        assert getattr(result, name).shape[0] == result.t.size, name
