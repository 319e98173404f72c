"""Gains designed from the model: the rule, the warnings, and controllers built with no gains."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import FRICTION, REPO, load, study, task_of

import finemotion as fm
from finemotion.controllers.design import parameter_scales, trajectory_postures
from finemotion.studies.zoo import ZOO_ARMS, zoo_scenario


@pytest.fixture(scope="module")
def paper_task():
    return task_of("paper_study", duration=3.0)


def table_task(name):
    """A zoo task (the slide half the reach in front of the arm) on one arm."""
    arm = next(a for a in ZOO_ARMS if a.name == name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", fm.UnmodelledFrictionWarning)
        study = fm.studies.parse_study(zoo_scenario(arm))
        setup = fm.studies.build_setup(study.scenario)
    # Loading warns of the friction it ignores, on the arms whose URDF has some; nothing else.
    kinds = {type(w.message) for w in caught}
    assert kinds == ({fm.UnmodelledFrictionWarning} if name in FRICTION else set())
    return setup


def held_loop_gain(robot, Kd, period, postures):
    """``T max eig(M^-1 diag(Kd))``, by numpy's general eigenvalues (not the design's eigh)."""
    return period * max(
        np.linalg.eigvals(np.linalg.inv(robot.mass_matrix(q)) @ np.diag(Kd)).real.max()
        for q in postures
    )


@pytest.mark.parametrize(("name", "period"), [("paper", 1e-3), ("ur10", 1e-3), ("panda", 2e-3)])
def test_designed_damping_holds_the_loop_gain_on_every_posture(paper_task, name, period):
    if name == "paper":
        model, trajectory = paper_task.robot.perturbed(mass_scale=0.9), paper_task.trajectory
    else:
        setup = table_task(name)
        model, trajectory = setup.model, setup.trajectory
    design = fm.design_gains(model, trajectory, control_period=period)
    postures = trajectory_postures(trajectory)
    assert held_loop_gain(model, design.Kd, period, postures) == pytest.approx(0.5, rel=1e-9)
    # Kd is proportional to each joint's smallest effective inertia 1 / (M^-1)_ii.
    effective = np.min([1.0 / np.diag(np.linalg.inv(model.mass_matrix(q))) for q in postures], 0)
    ratio = design.Kd / effective
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-12)
    # alpha T = 0.01, computed torque's poles (-0.24, -0.25) / T, the stabilizer at T.
    assert design.alpha == pytest.approx(0.01 / period)
    assert design.poles == pytest.approx((-0.24 / period, -0.25 / period))
    assert design.stabilizer.period == period
    assert design.lambda_d == 0.0


def test_the_uniform_gain_of_the_docs_is_unstable_on_the_ur10_and_warns(recwarn):
    setup = table_task("ur10")
    postures = trajectory_postures(setup.trajectory)
    rho = held_loop_gain(setup.model, np.full(6, 10.0), 1e-3, postures)
    assert rho > 10.0  # measured 19.8 at the reference posture
    with pytest.warns(fm.UnstableGainWarning, match=r"Kd = 10.0 makes the sampled loop") as w:
        controller = fm.FineMotionController(
            setup.model, setup.task, setup.trajectory, control_period=1e-3, Kd=10.0
        )
    warning = w[0].message
    assert warning.gain == "Kd"
    assert warning.rho == pytest.approx(rho, rel=1e-9)
    # The largest stable value is the one that puts the loop exactly at the bound.
    largest = warning.largest_stable
    assert held_loop_gain(setup.model, np.full(6, largest), 1e-3, postures) == pytest.approx(2.0)
    assert controller.designed == ("Gamma", "alpha", "lambda_d", "stabilizer")
    # Under continuous control there is no held loop: no warning.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fm.FineMotionController(setup.model, setup.task, setup.trajectory, Kd=10.0)


def test_every_parameter_adapts_at_the_same_relative_rate(paper_task):
    model = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    design = fm.design_gains(model, paper_task.trajectory, control_period=1e-3)
    s = parameter_scales(model, design.Kd)
    # Per body: m, m r (x3), m r^2 (x6) with r^2 = |c|^2 + trace(I_c) / (2 m); then the
    # damping, here zero, scaled by a tenth of Kd.
    pin_model = model.model
    body = pin_model.inertias[1]
    r2 = np.sum(np.array(body.lever) ** 2) + np.trace(body.inertia) / (2 * body.mass)
    np.testing.assert_allclose(s[:4], [body.mass, *[body.mass * np.sqrt(r2)] * 3])
    np.testing.assert_allclose(s[4:10], body.mass * r2)
    np.testing.assert_allclose(s[-2:], 0.1 * design.Kd)
    np.testing.assert_allclose(design.Gamma / s**2, design.gamma, rtol=1e-12)
    # The fastest combination of the parameter error converges at 2 1/s along the path.
    samples = paper_task.trajectory.sample(np.linspace(0, paper_task.trajectory.duration, 41))
    fastest = 0.0
    for q, v, a in zip(samples.q, samples.v, samples.a, strict=True):
        Y = model.slotine_li_regressor(q, v, v, a)
        rate = np.diag(design.Gamma) @ Y.T @ np.diag(1.0 / design.Kd) @ Y
        fastest = max(fastest, np.linalg.eigvals(rate).real.max())
    assert fastest == pytest.approx(2.0, rel=1e-6)


def test_controllers_are_built_with_no_gains(paper_task):
    model = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    traj = paper_task.trajectory
    fine = fm.FineMotionController(model, paper_task.constraint, traj, control_period=1e-3)
    slotine = fm.SlotineLiController(model, traj, control_period=1e-3)
    ct = fm.ComputedTorqueController(model, traj, control_period=1e-3)
    design = fm.design_gains(model, traj, control_period=1e-3)
    np.testing.assert_array_equal(fine.config.Kd, design.Kd)
    np.testing.assert_array_equal(slotine.config.Kd, design.Kd)
    np.testing.assert_array_equal(fine.config.Gamma, design.Gamma)
    np.testing.assert_array_equal(slotine.config.Lambda, design.alpha)
    assert fine.describe()["designed"] == ["Kd", "Gamma", "alpha", "lambda_d", "stabilizer"]
    assert fine.describe()["physically_consistent"] is True
    assert fine.stabilizer.describe()["name"] == "sampled_sliding_mode"
    assert ct.config.Kp[0] == pytest.approx(240.0 * 250.0)
    assert ct.config.Kv[0] == pytest.approx(490.0)
    assert ct.describe()["designed"] == ["poles"]
    # Continuous control designs at 1 ms: the same gains as 1 kHz.
    continuous = fm.FineMotionController(model, paper_task.constraint, traj)
    np.testing.assert_array_equal(continuous.config.Kd, design.Kd)
    assert continuous.control_period is None
    # An explicit gain overrides; the rest is designed around it.
    given = fm.FineMotionController(
        model, paper_task.constraint, traj, control_period=1e-3, Kd=[50.0, 10.0]
    )
    np.testing.assert_array_equal(given.config.Kd, [50.0, 10.0])
    assert given.designed == ("Gamma", "alpha", "lambda_d", "stabilizer")
    assert given.design is not None
    assert given.design.loop_gain < 0.5
    with pytest.raises(fm.ConfigError, match=r"loop_gain must be in \(0, 2\)"):
        fm.design_gains(model, traj, control_period=1e-3, loop_gain=2.0)
    with pytest.raises(fm.ConfigError, match="control_period"):
        fm.design_gains(model, traj, control_period=-1e-3)
    with pytest.raises(fm.ConfigError, match="give Kp and Kv together"):
        fm.ComputedTorqueController(model, traj, Kp=100.0)
    shown = str(design)
    assert "(T = 0.001 s, rho = 0.5)" in shown
    assert f"Kd {design.Kd.min():.3g}..{design.Kd.max():.3g} N m s/rad" in shown
    assert "poles -240, -250 1/s" in shown


@pytest.mark.numerics
def test_simulate_warns_when_dt_is_beyond_the_fastest_loop(paper_task):
    model = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    sliding = fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01)  # 5010 1/s inside the layer
    controller = fm.FineMotionController(
        model,
        paper_task.constraint,
        paper_task.trajectory,
        Kd=[50.0, 10.0],
        Gamma=5.0,
        alpha=10.0,
        lambda_d=10.0,
        stabilizer=sliding,
        physically_consistent=False,
    )
    q0 = paper_task.constraint.project(
        paper_task.trajectory.evaluate(0.0).q + np.array([-0.1, 0.0])
    )
    plant = fm.FreePlant(paper_task.robot)
    with pytest.warns(fm.UnstableGainWarning, match=r"RK4 step dt 0.01 s .* \(stabilizer") as w:
        coarse = fm.simulate(plant, controller, duration=3.0, dt=0.01, q0=q0, backend="python")
    with pytest.warns(fm.UnstableGainWarning, match=r"RK4 step dt 0.01 s"):
        compiled = fm.simulate(plant, controller, duration=3.0, dt=0.01, q0=q0, backend="compiled")
    assert w[0].message.largest_stable == pytest.approx(2.785 / 5010.0)
    # It completes, and it is wrong: the band error is several millimetres, on either path.
    # The chatter makes the exact figure rounding noise, so the page quotes none.
    assert coarse.completed
    page = (REPO / "docs" / "theory.md").read_text()
    assert "that run completes with a\n      band error of several millimetres" in page
    for run in (coarse, compiled):
        band = run.outcome(settle_time=0.5).band_error_m
        assert 3e-3 < band < 3e-2  # "several millimetres, several times the 1 mm band"
    # The same run at first, to the paths' per-step agreement (tests/test_compiled.py) ...
    assert np.abs(coarse.q[:3] - compiled.q[:3]).max() < 1e-12
    assert np.abs(coarse.q - compiled.q).max() > 1e-3  # ... radians apart later
    # Sampled at 1 kHz the stabilizer is not warned about (its chatter is measured), and
    # dt = 0.5 ms continuous is inside the bound: neither warns (warnings are errors here).
    fm.simulate(plant, controller, duration=0.1, dt=5e-4, q0=q0)
    fm.simulate(plant, controller, duration=0.1, dt=5e-4, q0=q0, control_period=1e-3)


def test_simulate_warns_when_dt_cannot_resolve_the_true_arms_damping():
    xarm = load("xarm7")
    # The xArm's URDF damps its wrist with 2 N m s/rad against 1.4e-4 kg m^2.
    setup = table_task("xarm7")
    controller = fm.ComputedTorqueController(setup.model, setup.trajectory, control_period=1e-3)
    with pytest.warns(fm.UnstableGainWarning, match="the true arm's damping") as w:
        result = fm.simulate(
            fm.FreePlant(setup.true_arm),
            controller,
            duration=0.01,
            dt=5e-4,
            q0=setup.q0,
            control_period=1e-3,
            task=setup.task,
        )
    assert w[0].message.largest_stable < 2.5e-4
    assert result.status == "diverged"
    assert xarm.damping.max() == 10.0


def test_a_result_that_touched_says_so_wherever_it_is_summarized():
    setup = table_task("ur10")
    controller = fm.SlotineLiController(setup.model, setup.trajectory, control_period=1e-3)
    result = fm.simulate(
        fm.FreePlant(setup.true_arm),
        controller,
        duration=0.2,
        dt=5e-4,
        q0=setup.q0,
        control_period=1e-3,
        task=setup.task,
    )
    assert result.completed
    first = result.first_contact_time()
    assert first is not None
    assert first < 0.15  # measured 0.102 s
    assert f"completed, touched the object at {first:.4g} s" in repr(result)
    outcome = result.outcome(settle_time=0.0)
    assert f"touched the object at {first:.4g} s" in str(outcome)
    assert str(outcome).startswith("fail (")


def test_the_theory_page_quotes_the_numbers_the_design_gives():
    page = (REPO / "docs" / "theory.md").read_text()
    quoted = []
    for name in ("ur5", "ur10", "z1", "xarm7"):
        arm = load(name)
        rho = held_loop_gain(arm, np.full(arm.nv, 10.0), 1e-3, [arm.reference_configuration])
        quoted.append(f"{rho:.3g}")
    words = " ".join(page.split())  # the page's prose, line breaks aside
    assert (
        f"$\\rho$ is {quoted[0]} on the UR5, {quoted[1]} on the UR10, {quoted[2]} on the z1 "
        f"and {quoted[3]} on the xArm 7"
    ) in words
    setup = fm.studies.build_setup(study("panda_pillar_nozzle").scenario)
    postures = trajectory_postures(setup.trajectory)
    D = np.max([np.diag(setup.model.mass_matrix(q)) for q in postures], axis=0)
    mu_max = held_loop_gain(setup.model, D, 1.0, postures)
    assert f"$\\mu_{{\\max}} = {mu_max:.3g}$ on the Panda" in words
    # The xArm's damping: the step the warning names.
    xarm = table_task("xarm7")
    controller = fm.ComputedTorqueController(xarm.model, xarm.trajectory, control_period=1e-3)
    with pytest.warns(fm.UnstableGainWarning, match="the true arm's damping") as w:
        fm.simulate(
            fm.FreePlant(xarm.true_arm),
            controller,
            duration=1e-3,
            dt=5e-4,
            q0=xarm.q0,
            control_period=1e-3,
            task=xarm.task,
        )
    assert f"needs $h < {1e3 * w[0].message.largest_stable:.2g}$ ms" in words
