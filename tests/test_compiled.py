"""The compiled step (``finemotion._step``) against the Python reference.

Every robot and every controller the extension covers: one control step and one plant
step from the same state agree to 1e-12 (relative to the largest entry); whole runs,
sampled and continuous, completed or ended early, agree in status, message and every
logged array; a run it does not cover takes the Python path and says why.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import sysconfig
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import FRICTION, REPO, line_constraint, load, task_of
from quoting import same_output

import finemotion as fm
from finemotion import _compiled
from finemotion.studies import build_controller, build_plant, build_setup, load_study
from finemotion.studies.zoo import ZOO_ARMS, zoo_toml

STEP_TOLERANCE = 1e-12
"""Per step, relative to the largest entry: the issue's bound. Measured: 6.7e-13 at most, on
``z_dot`` when a perturbed estimate is off the consistent set (the projection's
eigendecomposition, LAPACK's against Eigen's, divided by the 1 ms pull period); 5e-14 on the
paper arm."""

RUN_TOLERANCE = 3e-12
"""Over a whole run, relative to the largest entry of each array. Measured: 1.3e-12 at most
(``u_cs`` of a continuous run), 2.6e-13 on the others."""


@pytest.mark.numerics
def test_the_compiled_step_is_built_here():
    # CI installs with a compiler: the compiled path must be what these tests compare.
    assert fm.step_backend().startswith("compiled: finemotion._step, on Pinocchio ")
    assert _compiled._STEP is not None


# ---------------------------------------------------------------------- the tasks


def _zoo_setup(tmp_path_factory, name):
    arm = next(a for a in ZOO_ARMS if a.name == name)
    path = tmp_path_factory.mktemp(name) / f"{name}.toml"
    path.write_text(zoo_toml(arm), encoding="utf-8")
    study = load_study(path)
    return study.scenario, build_setup(study.scenario)


def _line_task(panda):
    """The Panda's tool on the line where two planes meet (m = 2)."""
    constraint, x0 = line_constraint(panda)
    # Along x, the slide on the first growth plane stays on the second one too.
    first = constraint.surface.surfaces[0]
    path = fm.slide_on_plane(
        first, constraint.delta, x0, [1.0, 0.0, 0.0], speed=0.05, ramp_time=0.3
    )
    q_ref = panda.reference_configuration
    return constraint, fm.plan_on_surface(constraint, path, duration=1.0, q_guess=q_ref)


@pytest.fixture(scope="module")
def tasks(tmp_path_factory):
    """(robot, constraint, trajectory, belief) per task: every surface kind, every robot
    kind (2-DOF, 6-DOF, 7-DOF, continuous joints with a locked mimic finger)."""
    out = {}
    for name in ("paper_mirror", "ur5_dome_camera", "ur5_wavy_panel", "panda_pillar_nozzle"):
        setup = build_setup(load_study(name).scenario)
        out[name] = (setup.true_arm, setup.task, setup.trajectory, setup.model)
    _, setup = _zoo_setup(tmp_path_factory, "awkward_arm")
    out["awkward_arm"] = (setup.true_arm, setup.task, setup.trajectory, setup.model)
    panda = load("panda")
    constraint, trajectory = _line_task(panda)
    out["panda_line"] = (panda, constraint, trajectory, panda.perturbed(mass_scale=0.9))
    return out


STABILIZERS = {
    "none": lambda T: fm.NoStabilizer(),
    "baumgarte": lambda T: fm.BaumgarteStabilizer(20.0, 30.0),
    "pid": lambda T: fm.PIDStabilizer(400.0, 50.0, 40.0),
    "sliding_mode": lambda T: fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01),
    "sampled_sliding_mode": lambda T: fm.SampledSlidingModeStabilizer(10.0, 50.0, 10.0, T),
    "sampled_sliding_mode_delay": lambda T: fm.SampledSlidingModeStabilizer(
        10.0, 50.0, 10.0, T, delay_periods=2
    ),
    "super_twisting": lambda T: fm.SuperTwistingStabilizer.design(T),
}
"""One entry per stabilizer kind at least (`test_every_kind_has_a_compiled_form_tested`)."""

FINE_MOTION_OPTIONS = {
    "designed": {},
    "paper law": {"physically_consistent": False},
    "initial multiplier": {"multiplier": "initial"},
    "no adaptation": {"Gamma": 0.0},
    "dead zone, sigma leakage": {"dead_zone": 0.01, "leakage": 0.5},
    "e-modification": {"leakage": 0.5, "leakage_kind": "e"},
}


def _controllers(task):
    _, constraint, trajectory, belief = task
    T = 1e-3
    for stabilizer, make in STABILIZERS.items():
        yield (
            f"fine_motion/{stabilizer}",
            fm.FineMotionController(
                belief, constraint, trajectory, control_period=T, stabilizer=make(T)
            ),
        )
    for option, kwargs in FINE_MOTION_OPTIONS.items():
        yield (
            f"fine_motion/{option}",
            fm.FineMotionController(belief, constraint, trajectory, control_period=T, **kwargs),
        )
    yield "slotine_li", fm.SlotineLiController(belief, trajectory, control_period=T)
    yield (
        "slotine_li/paper law",
        fm.SlotineLiController(
            belief, trajectory, control_period=T, physically_consistent=False, dead_zone=0.01
        ),
    )
    yield "computed_torque", fm.ComputedTorqueController(belief, trajectory, control_period=T)


def _scaled_error(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    if a.size == 0:
        return 0.0
    if np.isnan(a).all() and np.isnan(b).all():
        return 0.0
    return float(np.abs(a - b).max() / max(1.0, float(np.abs(a).max())))


STOPS = {
    fm.IndefiniteModelError: "indefinite",
    fm.SingularConstraintError: "singular",
    fm.SurfaceSingularityError: "surface",
}

TASK_NAMES = (
    "paper_mirror",
    "ur5_dome_camera",
    "ur5_wavy_panel",
    "panda_pillar_nozzle",
    "awkward_arm",
    "panda_line",
)


@pytest.mark.numerics
@pytest.mark.parametrize("name", TASK_NAMES)
def test_one_step_equals_the_python_step(tasks, name):
    task = tasks[name]
    robot, _, trajectory, _ = task
    rng = np.random.default_rng(7)
    plant = fm.FreePlant(robot, external_force=fm.Push([3.0, -2.0, 5.0], 0.0, 10.0))
    worst = 0.0
    seen = stopped = 0
    for label, controller in _controllers(task):
        compiled, why = _compiled.compiled_run(
            plant, controller, integrator="rk4", hardware=None, max_velocity=1e3
        )
        assert compiled is not None, (label, why)
        for t in (0.2, 0.7):
            s = trajectory.evaluate(t)
            q = robot.integrate(s.q, 0.005 * rng.standard_normal(robot.nv))
            v = s.v + 0.05 * rng.standard_normal(robot.nv)
            z = controller.init()
            z = z * (1.0 + 0.2 * rng.standard_normal(z.size)) + 0.01 * rng.standard_normal(z.size)
            controller.prepare([t])
            try:
                cmd, z_dot = controller.step(t, q, v, z)
            except fm.FinemotionError as error:
                # A perturbed estimate off the consistent set: both stop, for the same reason.
                kind = STOPS[type(error)]
                with pytest.raises(ValueError, match=f"the step stopped: {kind}$"):
                    compiled.step(q, v, z, (s.q, s.v, s.a))
                stopped += 1
                continue
            got = compiled.step(q, v, z, (s.q, s.v, s.a))
            expected = (*cmd, z_dot)
            for field, a, b in zip((*cmd._fields, "z_dot"), expected, got, strict=True):
                error = _scaled_error(a, b)
                assert error <= STEP_TOLERANCE, (name, label, t, field, error)
                worst = max(worst, error)
            tau = cmd.tau
            stepped = plant.advance(t, q, v, tau, 5e-4)
            q_next, v_next = compiled.advance(t, q, v, tau, 5e-4)
            for a, b in ((stepped.q, q_next), (stepped.v, v_next)):
                error = _scaled_error(a, b)
                assert error <= STEP_TOLERANCE, (name, label, "plant", error)
                worst = max(worst, error)
            seen += 1
    assert seen + stopped == 2 * (len(STABILIZERS) + len(FINE_MOTION_OPTIONS) + 3)
    assert stopped <= 2, stopped
    assert worst > 0.0  # two implementations, not one called twice


# ---------------------------------------------------------------------- whole runs

RUN_FIELDS = (
    "t",
    "q",
    "v",
    "tau",
    "theta_hat",
    "controller_state",
    "S",
    "tracking_error",
    "lambda_hat",
    "u_cs",
    "condition_number",
    "phi",
    "phi_dot",
    "clearance",
    "x",
    "x_desired",
    "V",
)


def _both(plant, controller, **kwargs):
    python = fm.simulate(plant, controller, backend="python", **kwargs)
    compiled = fm.simulate(plant, controller, backend="compiled", **kwargs)
    assert python.config.pop("backend") == "python"
    assert compiled.config.pop("backend") == "compiled"
    assert python.config == compiled.config
    assert (python.status, python.message) == (compiled.status, compiled.message)
    worst = 0.0
    for field in RUN_FIELDS:
        error = _scaled_error(getattr(python, field), getattr(compiled, field))
        assert error <= RUN_TOLERANCE, (field, error)
        worst = max(worst, error)
    _same_verdict(python.outcome(settle_time=0.1), compiled.outcome(settle_time=0.1))
    return python, worst


CONTACT_TIME_TOLERANCE = 1e-9
"""[s]: a crossing of the clearance moved by ``RUN_TOLERANCE`` (metres of ``phi``) at a
crossing speed of 3 mm/s or more."""


def _same_verdict(python, compiled):
    """The same verdict: its decisions equal, its numbers to the runs' agreement (never
    compared exactly: the paths round differently)."""
    for name in ("success", "status", "completed", "contact", "settle_time_s", "band_m"):
        assert getattr(python, name) == getattr(compiled, name), name
    for name, tolerance in (
        ("band_error_m", RUN_TOLERANCE),  # phi's own agreement (|phi| < 1 m)
        ("first_contact_s", CONTACT_TIME_TOLERANCE),
    ):
        a, b = getattr(python, name), getattr(compiled, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert abs(a - b) <= tolerance, (name, a, b)
    same_output(python.reason, compiled.reason, "the verdict's reason")


@pytest.mark.numerics
@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "controller", "control_period"),
    [
        ("paper_claim", "fine_motion_sampled_sliding", 1e-3),
        ("paper_claim", "fine_motion_baumgarte", 2e-3),
        ("paper_claim", "slotine_li", 1e-3),
        ("paper_claim", "computed_torque", 1e-3),
        ("paper_claim", "fine_motion_sliding", None),
    ],
)
def test_a_campaign_condition_runs_the_same(name, controller, control_period):
    # The paper's campaign task with its 20 N push: sampled at 1 and 2 ms, and continuous.
    changes = {"push.magnitude": 20.0, "truth.push_start": 0.5, "duration": 1.0}
    if control_period is None:
        changes |= {"dt": 2.5e-4}
    study = load_study(name).with_changes({**changes, "control_period": control_period or 1e-3})
    spec = study.controllers[controller]
    scenario = study.scenario.with_changes(spec["set"])
    setup = build_setup(scenario)
    law = build_controller(spec["controller"], scenario, setup)
    plant = build_plant(scenario, setup)
    values = scenario.values[""]
    python, _ = _both(
        plant,
        law,
        duration=values["duration"],
        dt=values["dt"],
        q0=setup.q0,
        control_period=control_period,
    )
    assert python.status == "completed"


@pytest.mark.numerics
@pytest.mark.slow
def test_the_robots_run_the_same(tasks):
    for name in ("ur5_dome_camera", "panda_pillar_nozzle", "awkward_arm", "panda_line"):
        robot, constraint, trajectory, belief = tasks[name]
        controller = fm.FineMotionController(belief, constraint, trajectory, control_period=1e-3)
        q0 = trajectory.evaluate(0.0).q
        python, _ = _both(
            fm.FreePlant(robot), controller, duration=0.3, dt=5e-4, q0=q0, control_period=1e-3
        )
        assert python.status == "completed", name


SHIPPED = (
    "paper_mirror",
    "paper_unknown_camera",
    "panda_table_slide",
    "panda_pillar_nozzle",
    "ur5_dome_camera",
    "ur5_wavy_panel",
)
"""Every shipped scenario that runs one task (paper_study is paper_mirror's study)."""


def _scenario_runs_the_same(scenario, setup, duration):
    controller = build_controller("fine_motion", scenario, setup)
    plant = build_plant(scenario, setup)
    values = scenario.values[""]
    python, _ = _both(
        plant,
        controller,
        duration=duration,
        dt=values["dt"],
        q0=setup.q0,
        control_period=values["control_period"],
    )
    return python


@pytest.mark.numerics
@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_every_shipped_scenario_runs_the_same(name):
    scenario = load_study(name).scenario
    if (
        scenario.values["hardware"]["preset"] is not None
        or scenario.values[""]["control_period"] is None
    ):
        scenario = scenario.with_changes({"control_period": 1e-3})
    python = _scenario_runs_the_same(scenario, build_setup(scenario), 0.1)
    assert python.status == "completed", name


@pytest.mark.numerics
@pytest.mark.slow
def test_every_zoo_arm_runs_the_same(tmp_path_factory):
    for arm in ZOO_ARMS:
        with warnings.catch_warnings():
            if arm.name in FRICTION:  # its URDF's friction, which no plant models: said once
                warnings.simplefilter("ignore", fm.UnmodelledFrictionWarning)
            scenario, setup = _zoo_setup(tmp_path_factory, arm.name)
        python = _scenario_runs_the_same(scenario, setup, 0.05)
        assert python.status == "completed", arm.name


def _paper_runs(setup, controller, *, duration):
    """`_both` on the paper arm's task, sampled at 1 kHz."""
    plant = fm.FreePlant(setup.true_arm)
    kwargs = {"dt": 5e-4, "q0": setup.q0, "control_period": 1e-3}
    return _both(plant, controller, duration=duration, **kwargs)


@pytest.mark.numerics
def test_a_run_that_ends_early_ends_the_same():
    # Divergence: a damping gain far beyond the held loop's bound.
    task = task_of("paper_mirror")
    setup = task.setup
    with pytest.warns(fm.UnstableGainWarning):
        controller = fm.FineMotionController(
            setup.model, task.constraint, task.trajectory, control_period=1e-3, Kd=3e5
        )
    with pytest.warns(fm.UnstableGainWarning):
        python, _ = _paper_runs(setup, controller, duration=0.5)
    assert python.status == "diverged"
    assert 0 < python.t.size < 1001


@pytest.mark.numerics
def test_a_singular_decomposition_ends_the_same():
    task = task_of("paper_mirror")
    setup = task.setup
    # A condition bound the task exceeds from its first step.
    constraint = fm.Constraint(
        setup.nominal,
        task.constraint.surface,
        task.constraint.delta,
        partition=task.constraint.partition,
        max_condition=1.01,
    )
    controller = fm.FineMotionController(
        setup.model, constraint, task.trajectory, control_period=1e-3
    )
    python, _ = _paper_runs(setup, controller, duration=0.2)
    assert python.status == "singular"
    assert python.t.size == 0


# ---------------------------------------------------------------------- the contract


def test_every_kind_has_a_compiled_form_tested():
    # Adding a stabilizer means its class, its struct and an entry in STABILIZERS above.
    from finemotion.stabilizers import KINDS

    tested = {make(1e-3).kind for make in STABILIZERS.values()}
    assert set(KINDS) == tested
    for kind, cls in KINDS.items():
        assert cls.kind == kind
        assert "compiled" in vars(cls), kind  # declared beside its law, not inherited


@pytest.mark.parametrize("make", list(STABILIZERS.values()), ids=list(STABILIZERS))
def test_a_built_stabilizer_cannot_change(make):
    stabilizer = make(1e-3)
    for name in [f.name for f in dataclasses.fields(stabilizer) if f.init] or ["kind"]:
        with pytest.raises(
            fm.errors.ImmutableError, match=rf"{name}.* cannot change after it is built"
        ):
            setattr(stabilizer, name, 3)
    if dataclasses.fields(stabilizer):
        name = dataclasses.fields(stabilizer)[0].name
        changed = dataclasses.replace(stabilizer, **{name: 2.0 * getattr(stabilizer, name) + 1})
        assert changed.describe() != stabilizer.describe()


def test_surfaces_and_pushes_cannot_change():
    for surface, name in (
        (fm.PlaneSurface([0, 0, 0], [0, 0, 1]), "_normal"),
        (fm.SphereSurface([0, 0, 0], 0.3), "_radius"),
        (fm.CylinderSurface([0, 0, 0], [0, 0, 1], 0.1), "_radius"),
        (fm.WaveSurface(amplitude=0.01, wavelength_x=0.2, wavelength_y=0.3), "amplitude"),
    ):
        before = surface.value([0.1, 0.2, 0.3])
        with pytest.raises(fm.errors.ImmutableError, match="cannot change after it is built"):
            setattr(surface, name, 5.0)
        np.testing.assert_array_equal(surface.value([0.1, 0.2, 0.3]), before)
    push = fm.Push([1.0, 0.0, 0.0], 0.0, 1.0)
    with pytest.raises(fm.errors.ImmutableError, match=r"Push\.force cannot change"):
        push.force = np.zeros(2)  # the issue's probe: a 2-vector the compiled path ignored
    with pytest.raises(ValueError, match="read-only"):
        push.force[0] = 5.0


def test_the_issues_probes_no_longer_split_the_two_paths():
    # A changed gain used to split the paths (Python kept its cached gains, the compiled
    # step rebuilt from describe()), a changed delay to write out of bounds: both are
    # refused now, and the changed stabilizer is a new object that both paths read.
    task = task_of("paper_mirror")
    setup = task.setup
    stab = fm.BaumgarteStabilizer(20.0, 30.0)
    with pytest.raises(fm.errors.ImmutableError):
        stab.a = 1.0
    sampled = fm.SampledSlidingModeStabilizer(10.0, 50.0, 10.0, 1e-3)
    with pytest.raises(fm.errors.ImmutableError):
        sampled.delay_periods = 3
    changed = dataclasses.replace(stab, a=1.0, b=5.0)
    law = fm.FineMotionController(
        setup.model, task.constraint, task.trajectory, control_period=1e-3, stabilizer=changed
    )
    python, worst = _paper_runs(setup, law, duration=0.3)
    assert python.status == "completed"
    assert python.config["controller"]["stabilizer"] == {"name": "baumgarte", "a": 1.0, "b": 5.0}
    assert worst > 0.0


def test_a_law_overridden_without_its_compiled_form_takes_the_python_path():
    class Softer(fm.BaumgarteStabilizer):
        def evaluate(self, phi, phi_dot, state):
            u, rate = super().evaluate(phi, phi_dot, state)
            return 0.5 * u, rate

    class Rounder(fm.PlaneSurface):
        def evaluate(self, x):
            return super().evaluate(x)

    task = task_of("paper_mirror")
    setup = task.setup
    law = fm.FineMotionController(
        setup.model,
        task.constraint,
        task.trajectory,
        control_period=1e-3,
        stabilizer=Softer(20.0, 30.0),
    )
    assert law.stabilizer.compiled() is None
    assert fm.BaumgarteStabilizer(20.0, 30.0).compiled() is not None
    plant = fm.FreePlant(setup.true_arm)
    compiled, why = _compiled.compiled_run(
        plant, law, integrator="rk4", hardware=None, max_velocity=1e3
    )
    assert compiled is None
    assert why == "the stabilizer Softer has no compiled form"
    assert Rounder([1.2, 0, 0], [-1, 0, 0]).compiled() is None


def _compiled_paper_run(stabilizer=None):
    task = task_of("paper_mirror")
    setup = task.setup
    law = fm.FineMotionController(
        setup.model, task.constraint, task.trajectory, control_period=1e-3, stabilizer=stabilizer
    )
    plant = fm.FreePlant(setup.true_arm)
    return setup, law, plant, law.compiled(), plant.compiled()


def test_an_unknown_kind_is_an_error_in_the_extension():
    step = _compiled._STEP
    setup, _, _, form, plant_form = _compiled_paper_run()
    with pytest.raises(TypeError):
        form.stabilizer = object()  # not one of the stabilizers the extension knows
    with pytest.raises(TypeError):
        form.surface = [fm.SphereSurface([0, 0, 0], 1.0)]  # a Python surface, not a struct
    with pytest.raises(TypeError):
        step.Run(setup.true_arm.model, setup.model.model, plant_form, object(), 1e3)
    with pytest.raises(TypeError):
        step.Run(setup.true_arm.model, setup.model.model, {"damping": [0.0, 0.0]}, form, 1e3)


def _refused(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_the_extension_checks_every_size_and_value_it_receives():
    step = _compiled._STEP
    setup, law, _, form, plant_form = _compiled_paper_run()
    arm, belief = setup.true_arm.model, setup.model.model

    def run_with(**changes):
        f = law.compiled()
        for key, value in changes.items():
            target = f.adaptation if key in ("Kd", "Gamma", "theta0") else f
            setattr(target, key, value)
        return step.Run(arm, belief, plant_form, f, 1e3)

    _refused(lambda: run_with(Kd=np.ones(3)), "Kd must have 2 entries")
    _refused(lambda: run_with(Kd=np.array([1.0, np.nan])), r"Kd\[1\] must be finite")
    _refused(lambda: run_with(Gamma=np.ones(5)), "Gamma must have 22 entries")
    _refused(lambda: run_with(theta0=np.ones(12)), "theta0 has 12 parameters, the model 22")
    _refused(lambda: run_with(q2=[2]), "must split the 2 velocity indices")
    _refused(lambda: run_with(q1=[0], q2=[0]), "must split the 2 velocity indices")
    _refused(lambda: run_with(alpha=np.ones(2)), "alpha must have 1 entries")
    _refused(lambda: run_with(frame=10_000), "frame 10000 is not a frame")
    _refused(lambda: run_with(surface=[]), "the surface has 0 components")
    _refused(
        lambda: step.SampledSlidingModeStabilizer(10, 50, 10, 1e-3, 0.1, 1.0, -1, 0.0),
        "delay_periods must be >= 0",
    )
    _refused(lambda: step.BaumgarteStabilizer(0.0, 1.0), "a must be > 0")
    _refused(
        lambda: step.PlaneSurface(np.zeros(3), np.array([0.0, 0.0, 2.0])),
        "normal must be a unit vector",
    )
    _refused(lambda: step.Push(np.array([1.0, 2.0]), 0.0, 1.0, 0), "force must have 3 entries")
    kernel = step.Run(arm, belief, plant_form, form, 1e3)
    s = law.trajectory.evaluate(0.1)
    z = law.init()
    _refused(lambda: kernel.step(s.q[:1], s.v, z, s.q, s.v, s.a), "q has 1 entries, expected 2")
    _refused(lambda: kernel.step(s.q, s.v, z[:-1], s.q, s.v, s.a), "z has .* expected")
    _refused(lambda: kernel.advance(0.0, s.q, s.v, np.ones(3), 1e-3), "tau has 3 entries")
    _refused(lambda: kernel.advance(0.0, s.q, s.v, np.ones(2), -1e-3), "h must be > 0")
    times = np.arange(11) * 5e-4
    desired = law.trajectory.sample(times[::2])
    _refused(
        lambda: kernel.run(times, s.q, s.v, z, 5e-4, 2, True, desired.q[:3], desired.v, desired.a),
        "the desired motion must have 6 rows",
    )
    _refused(
        lambda: kernel.run(times, s.q, s.v, z, 5e-4, 0, True, desired.q, desired.v, desired.a),
        "substeps must be >= 1",
    )
    # The issue's crash: a stabilizer with 3 periods of delay given a state sized for none
    # (it wrote out of bounds and aborted the process): refused, sizes checked.
    delayed = law.compiled()
    delayed.stabilizer = step.SampledSlidingModeStabilizer(10, 50, 10, 1e-3, 0.1, 1.0, 3, 0.0)
    kernel = step.Run(arm, belief, plant_form, delayed, 1e3)
    assert kernel.state_size == law.init().size + 3
    _refused(
        lambda: kernel.run(times, s.q, s.v, z, 5e-4, 2, True, desired.q, desired.v, desired.a),
        "z has",
    )


# ---------------------------------------------------------------------- what it does not cover


def test_a_run_it_does_not_cover_takes_the_python_path():
    task = task_of("paper_mirror")
    setup = task.setup
    controller = fm.FineMotionController(
        setup.model, task.constraint, task.trajectory, control_period=1e-3
    )
    plant = fm.FreePlant(setup.true_arm, external_force=lambda t, x, xdot: np.zeros(3))
    kwargs = {"duration": 0.05, "dt": 5e-4, "q0": setup.q0, "control_period": 1e-3}
    result = fm.simulate(plant, controller, **kwargs)
    assert result.config["backend"] == "python"
    with pytest.raises(fm.ConfigError, match="external force other than a Push"):
        fm.simulate(plant, controller, backend="compiled", **kwargs)
    with pytest.raises(fm.ConfigError, match="integrator 'rk45' has no compiled step"):
        fm.simulate(
            fm.FreePlant(setup.true_arm),
            controller,
            backend="compiled",
            integrator="rk45",
            **kwargs,
        )
    with pytest.raises(fm.ConfigError, match=r"backend must be one of \('auto', 'python'"):
        fm.simulate(fm.FreePlant(setup.true_arm), controller, backend="fast", **kwargs)
    assert (
        fm.simulate(fm.FreePlant(setup.true_arm), controller, **kwargs).config["backend"]
        == "compiled"
    )


# ---------------------------------------------------------------------- without a compiler

WITHOUT_COMPILER = """
import sys
sys.path[:0] = {paths!r}
import finemotion as fm
assert fm.__file__.startswith({wheel!r}), fm.__file__
print(fm.step_backend())
from finemotion.cli import main
code = main(["run", "paper_mirror", "--out", {out!r}, "--quiet", "--executor", "local",
             "--workers", "2"])
import json, pathlib
summary = json.loads((pathlib.Path({out!r}) / "summary.json").read_text())
setup = fm.studies.build_setup(fm.studies.load_study("paper_mirror").scenario)
law = fm.FineMotionController(setup.model, setup.task, setup.trajectory, control_period=1e-3)
result = fm.simulate(fm.FreePlant(setup.true_arm), law, duration=0.1, dt=5e-4, q0=setup.q0,
                     control_period=1e-3)
print(code, [run["status"] for run in summary["runs"]], result.config["backend"])
"""


@pytest.mark.slow
def test_without_a_compiler_it_installs_and_runs_on_the_python_path(tmp_path):
    env = {**os.environ, "CXX": str(tmp_path / "no-such-compiler")}
    built = subprocess.run(
        # The build's requirements are this environment's (the dev extra).
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(tmp_path),
            "-v",
        ],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    output = (built.stdout + built.stderr).splitlines()
    notes = [line.strip() for line in output if "finemotion: no C++ compiler" in line]
    assert notes == [
        "-- finemotion: no C++ compiler found: the compiled step is not built, and finemotion "
        "runs on its Python path"
    ], output[-60:]
    (wheel,) = tmp_path.glob("finemotion-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert not [n for n in names if "_step" in n and not n.endswith(".py")]
    assert "finemotion/urdf/planar_2dof.urdf" in names
    unpacked = tmp_path / "wheel"
    zipfile.ZipFile(wheel).extractall(unpacked)
    # -S: no site-packages hooks, so that the checkout's editable install is not imported.
    site = Path(sysconfig.get_paths()["purelib"])
    paths = [
        str(unpacked),
        str(site),
        *map(str, site.glob("cmeel.prefix/lib/python*/site-packages")),
    ]
    out = tmp_path / "out"
    ran = subprocess.run(
        [
            sys.executable,
            "-S",
            "-c",
            WITHOUT_COMPILER.format(paths=paths, wheel=str(unpacked), out=str(out)),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert ran.returncode == 0, ran.stderr[-3000:]
    lines = ran.stdout.splitlines()
    assert lines[0] == (
        "python: the compiled step is not built (finemotion was installed without a C++ compiler)"
    )
    assert lines[-1] == "0 ['completed', 'completed', 'completed'] python"
    said = [line for line in ran.stderr.splitlines() if "Python path" in line]
    assert said == [f"finemotion: note: runs take the Python path: {lines[0][len('python: ') :]}"]


# ---------------------------------------------------------------------- through hardware

HARDWARE_TOLERANCE = 1e-12
"""Over the first 20 control periods of a run through `Hardware`, relative to the largest
entry of each array (and to 1 about zero): the issue's bound, for each effect. Measured:
9.3e-14 at most (the observer's run), 3.1e-13 with the compiled step built with FMA
contraction (tests/perturbed_arithmetic.py). The two paths round differently from the first
step (the friction's ``exp`` and the effective inertia's inverse are numpy's against libm's
and Eigen's: 1e-16 on the applied torque), and the loop carries that on: over 50 periods the
differenced velocity, divided by the 1 ms period, takes it to 1.8e-13, and to 1e-10 under FMA
contraction. Over a whole run the two paths can part further, as a run does on another
machine's arithmetic: a difference of 1e-13 that tips an encoder's rounding changes that
reading by one count, and the run goes on from it (the stored campaign rows, rerun, hold the
verdicts)."""

CAMPAIGN_TOLERANCE = 1e-10
"""The same for the ten controllers of `paper_claim_realistic` through the preset's hardware.
Measured: 2.8e-14 at most (the robust law's dead zone); 1.5e-11 with FMA contraction, already
in the 8th period: the sampled stabilizer's boundary layer, where the quantized, predicted
state sits, multiplies a contraction's rounding of the multiplier by its gain."""

HARDWARE_FIELDS = (*RUN_FIELDS, "q_measured", "v_measured", "tau_applied")

HARDWARE_CASES = {
    "panda_preset": {"hardware.preset": "panda"},
    "delay": {"hardware.delay_periods": 2},
    "encoders": {"hardware.counts_per_revolution": 4096},
    "filtered": {"hardware.velocity": "filtered", "hardware.velocity_cutoff": 50.0},
    "difference": {"hardware.velocity": "difference"},
    "observer": {"hardware.velocity": "observer", "hardware.velocity_cutoff": 100.0},
    "friction": {
        "hardware.coulomb_friction": 0.5,
        "hardware.stribeck_friction": 0.8,
        "hardware.viscous_friction": 0.1,
    },
    "limits": {"hardware.torque_limits": "urdf", "hardware.torque_rate_limit": 50.0},
    "saturation": {"hardware.torque_limits": 2.0},
    "noise": {"hardware.torque_noise": 0.1, "hardware.position_noise": 1e-5, "hardware.seed": 7},
    "lag": {"hardware.actuator_lag": 2e-3},
}
"""Each effect of `Hardware` on the Panda's table slide at 1 kHz, and the preset's all at once."""


def _through_hardware(scenario, kind, periods):
    """The Python and the compiled run of ``kind`` on ``scenario`` for ``periods`` control
    periods (``None``: the scenario's duration), through its hardware; the largest difference
    of their arrays (scaled)."""
    setup = build_setup(scenario)
    values = scenario.values[""]
    duration = values["duration"] if periods is None else periods * values["control_period"]
    runs = []
    for backend in ("python", "compiled"):
        runs.append(
            fm.simulate(
                build_plant(scenario, setup),
                build_controller(kind, scenario, setup),
                duration=duration,
                dt=values["dt"],
                q0=setup.q0,
                control_period=values["control_period"],
                task=setup.task,
                hardware=fm.studies.build_hardware(scenario),
                backend=backend,
            )
        )
    python, compiled = runs
    assert compiled.config.pop("backend") == "compiled"
    assert python.config.pop("backend") == "python"
    assert python.config == compiled.config
    assert (python.status, python.message) == (compiled.status, compiled.message)
    assert python.hardware_events == compiled.hardware_events
    errors = {f: _scaled_error(getattr(python, f), getattr(compiled, f)) for f in HARDWARE_FIELDS}
    return python, errors


@pytest.mark.numerics
@pytest.mark.parametrize("kind", ["fine_motion", "slotine_li", "computed_torque"])
@pytest.mark.parametrize("case", list(HARDWARE_CASES))
def test_a_run_through_hardware_runs_the_same(case, kind):
    scenario = load_study("panda_table_slide").scenario.with_changes(
        {**HARDWARE_CASES[case], "control_period": 1e-3}
    )
    python, errors = _through_hardware(scenario, kind, periods=20)
    assert python.status == "completed"
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] <= HARDWARE_TOLERANCE, (worst, errors[worst])
    # What each case switches on acts within the periods compared.
    events = python.hardware_events
    if case == "limits":
        assert events["rate_limit"] > 0
    if case == "saturation":
        assert events["saturation"] > 0
    if case == "encoders":
        step = 2 * np.pi / 4096
        np.testing.assert_allclose(np.round(python.q_measured / step) * step, python.q_measured)
    if case in ("filtered", "difference", "observer", "panda_preset"):
        assert np.abs(python.v_measured - python.v).max() > 0.0


@pytest.mark.numerics
@pytest.mark.parametrize("condition", [450, 1050])  # the paper's arm, the Panda: the preset
def test_every_controller_of_the_realistic_campaign_runs_the_same(condition):
    """The ten controllers of `paper_claim_realistic`, the default one behind its front end
    among them, through the preset's hardware with friction swept."""
    campaign = load_study("paper_claim_realistic")
    for name in campaign.controllers:
        run = campaign.run(condition, name)
        _, errors = _through_hardware(run.scenario, run.kind, periods=20)
        worst = max(errors, key=errors.__getitem__)
        assert errors[worst] <= CAMPAIGN_TOLERANCE, (name, worst, errors[worst])


@pytest.mark.numerics
@pytest.mark.parametrize(
    ("condition", "controller", "status"),
    [(0, "computed_torque", "diverged"), (202, "fine_motion_sampled", "indefinite_model")],
)
def test_a_run_through_hardware_that_ends_early_ends_the_same(condition, controller, status):
    """Two runs of `paper_claim_realistic` that end early (computed torque diverges at 40 ms;
    the sampled stabilizer's estimate leaves the physical set at 165 ms): the same status,
    message and samples, what was computed before kept."""
    run = load_study("paper_claim_realistic").run(condition, controller)
    scenario = run.scenario
    python, errors = _through_hardware(scenario, run.kind, periods=None)
    assert python.status == status
    worst = max(errors, key=errors.__getitem__)
    assert errors[worst] <= HARDWARE_TOLERANCE, (worst, errors[worst])
    assert np.isfinite(python.q_measured).all()
    assert python.t[-1] < scenario.values[""]["duration"]


def test_a_hardware_chain_that_is_not_the_shipped_one_takes_the_python_path():
    task = task_of("paper_mirror")
    setup = task.setup
    controller = fm.FineMotionController(
        setup.model, task.constraint, task.trajectory, control_period=1e-3
    )
    plant = fm.FreePlant(setup.true_arm)
    hardware = fm.Hardware(counts_per_revolution=4096, delay_periods=1)

    class Sharper(fm.hardware.HardwareLoop):
        def measure(self, q, v):
            return super().measure(q, v)

    def chain(kind=fm.hardware.HardwareLoop):
        return kind(hardware, setup.true_arm, 1e-3, model=controller.model)

    assert chain().compiled() is not None
    assert Sharper(hardware, setup.true_arm, 1e-3, model=controller.model).compiled() is None
    swapped = chain()
    swapped.encoder = type("Coarser", (fm.hardware.Encoder,), {})(swapped.encoder.step)
    assert swapped.compiled() is None
    for devices in (chain(Sharper), swapped):
        compiled, why = _compiled.compiled_run(
            plant, controller, integrator="rk4", hardware=devices, max_velocity=1e3
        )
        assert compiled is None
        assert "the hardware has no compiled form here" in why
    compiled, why = _compiled.compiled_run(
        plant, controller, integrator="rk4", hardware=chain(), max_velocity=1e3
    )
    assert compiled is not None
    assert why == ""


def test_the_extension_checks_the_hardware_it_receives():
    step = _compiled._STEP
    setup, law, _, form, plant_form = _compiled_paper_run()
    arm, belief = setup.true_arm.model, setup.model.model
    devices = fm.hardware.HardwareLoop(
        fm.Hardware(torque_noise=0.1, torque_limits=5.0, velocity="filtered", velocity_cutoff=50.0),
        setup.true_arm,
        1e-3,
        model=setup.model,
    )

    def hardware_with(**changes):
        h = devices.compiled()
        for key, value in changes.items():
            setattr(h, key, value)
        return step.Run(arm, belief, plant_form, form, 1e3, None, h)

    _refused(lambda: hardware_with(limits=np.ones(3)), "limits must have 2 entries")
    _refused(lambda: hardware_with(limits=np.array([1.0, 0.0])), r"limits must be > 0")
    _refused(lambda: hardware_with(velocity="guessed"), "velocity must be one of")
    _refused(lambda: hardware_with(filter_gain=1.5), "filter_gain must be <= 1")
    _refused(lambda: hardware_with(delay_periods=-1), r"delay_periods must be in \[0, 1000\]")
    _refused(lambda: hardware_with(period=0.0), "period must be > 0")
    _refused(lambda: hardware_with(torque_noise=np.array([0.1, np.inf])), "must be finite")
    kernel = hardware_with()
    s = law.trajectory.evaluate(0.0)
    z = law.init()
    times = np.arange(11) * 5e-4
    desired = law.trajectory.sample(times[::2])
    args = (times, s.q, s.v, z, 5e-4, 2, True, desired.q, desired.v, desired.a)
    _refused(lambda: kernel.run(*args, np.zeros((6, 3))), r"the noises must hold 6 rows of 2")
    _refused(lambda: kernel.run(*args), r"the noises must hold 6 rows of 2")
    # A period other than the hardware's: refused before the loop.
    slow = law.trajectory.sample(times[::4])
    _refused(
        lambda: kernel.run(
            times, s.q, s.v, z, 5e-4, 4, True, slow.q, slow.v, slow.a, np.zeros((3, 2))
        ),
        r"the hardware's period 0.001 s is not the loop's 0.002 s",
    )
