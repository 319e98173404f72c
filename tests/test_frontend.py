"""The arm's spec and the controller's front end: stated once, designed for, run the same in
simulation and on an arm (docs: On real hardware; Theory: the front end, gains for a real arm)."""

from __future__ import annotations

import dataclasses
import math
import re
import sys
import warnings

import numpy as np
import pytest
import scipy.linalg
from helpers import REPO
from quoting import close, same_output

import finemotion as fm
from finemotion.controllers.design import loop_delay
from finemotion.frontend import observer_gains, observer_noise, shape_command
from finemotion.loop import SimulatedHardware, run_sampled
from finemotion.spec import PRESET_SOURCES
from finemotion.studies.build import build_setup
from finemotion.studies.zoo import (
    HARDWARE_PRESETS,
    ZOO_ARMS,
    hardware_zoo_scenario,
    hardware_zoo_table,
    run_hardware_zoo,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ZOO_PAGE = (REPO / "docs" / "zoo.md").read_text()


def between(text: str, marker: str) -> str:
    return text.split(f"<!-- {marker} -->\n", 1)[1].split(f"<!-- end {marker} -->", 1)[0]


@pytest.fixture(scope="module")
def panda_slide():
    """The Panda's shipped table slide: its model, task and plan."""
    study = fm.studies.load_study("panda_table_slide")
    return build_setup(study.scenario)


# ---------------------------------------------------------------------- the spec


def test_the_presets_state_every_figure_with_its_source():
    panda = fm.ArmSpec.preset("panda")
    assert panda.control_period == 1e-3
    assert panda.torque_limits == (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    assert panda.torque_rate_limit == 1000.0
    assert (panda.delay_periods, panda.counts_per_revolution) == (1, 2**20)
    assert (panda.velocity, panda.velocity_cutoff, panda.actuator_lag) == (
        "filtered",
        100.0,
        1.6e-3,
    )
    ur5e = fm.ArmSpec.preset("ur5e")
    assert ur5e.control_period == 2e-3
    assert ur5e.torque_limits == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert fm.ArmSpec.preset("ur10e").torque_limits[0] == 330.0
    for name in ("panda", "fr3", "ur3e", "ur5e", "ur10e"):
        sources = PRESET_SOURCES[name]
        for figure in ("control_period", "torque_limits", "torque_rate_limit", "delay_periods"):
            assert figure in sources, (name, figure)
            assert sources[figure].startswith(("published", "assumed")), (name, figure)
        # The preset states no friction; the Hardware that simulates it has the preset's.
        spec = fm.ArmSpec.preset(name)
        assert spec.coulomb_friction == 0.0
        assert spec.hardware() == fm.hardware.hardware_preset(name)[1]


def test_a_spec_by_hand_uses_the_hardware_words_and_refuses_what_they_refuse():
    spec = fm.ArmSpec(
        control_period=2e-3,
        torque_limits=np.array([10.0, 5.0]),
        torque_rate_limit=200.0,
        delay_periods=2,
        counts_per_revolution=4096,
        velocity="filtered",
        velocity_cutoff=50.0,
    )
    assert spec.torque_limits == (10.0, 5.0)  # kept as a tuple: the spec cannot change
    with pytest.raises(fm.ImmutableError):
        spec.delay_periods = 3  # type: ignore[misc]
    assert dataclasses.replace(spec, delay_periods=3).delay_periods == 3
    with pytest.raises(fm.ConfigError, match=r"'exact', 'difference', 'filtered'.*'observer'"):
        fm.ArmSpec(control_period=1e-3, velocity="observer")
    with pytest.raises(fm.ConfigError, match="needs velocity_cutoff"):
        fm.ArmSpec(control_period=1e-3, velocity="filtered")
    with pytest.raises(fm.ConfigError, match="unknown arm preset 'kuka'; presets: panda, fr3"):
        fm.ArmSpec.preset("kuka")
    with pytest.raises(fm.ConfigError, match="delay_periods must be a whole number"):
        fm.ArmSpec(control_period=1e-3, delay_periods=-1)
    # The arm a Hardware simulates, as its controller knows it.
    _, hardware = fm.hardware.hardware_preset("panda", velocity="observer")
    stated = fm.ArmSpec.from_hardware(hardware, 1e-3)
    assert stated.velocity == "difference"  # the observer is the controller's business
    assert (stated.delay_periods, stated.actuator_lag) == (1, 1.6e-3)
    assert stated.torque_limits == hardware.torque_limits


# ---------------------------------------------------------------------- the observer


@pytest.mark.parametrize(("period", "bandwidth"), [(1e-3, 100.0), (2e-3, 50.0), (1e-3, 5.0)])
def test_the_observer_places_its_three_poles_and_its_noise_is_the_steady_covariance(
    period, bandwidth
):
    L = observer_gains(period, bandwidth)
    T = period
    A = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    F = (np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])) @ A
    p = math.exp(-2.0 * math.pi * bandwidth * T)
    # The characteristic polynomial is (z - p)^3 (coefficients, which a triple root keeps
    # to rounding; its computed roots would scatter by eps^(1/3)).
    np.testing.assert_allclose(np.poly(F), np.poly([p, p, p]), rtol=0, atol=1e-12)
    # The velocity noise: against scipy's solver of F P F^T - P + L L^T = 0, in the scaled
    # state (q, T v, T^2 delta), where the entries are of one size and the solve is well
    # conditioned.
    D = np.diag([1.0, T, T * T])
    scaled = scipy.linalg.solve_discrete_lyapunov(D @ F @ np.linalg.inv(D), np.outer(D @ L, D @ L))
    expected = math.sqrt(scaled[1, 1]) / T
    assert observer_noise(period, bandwidth) == pytest.approx(expected, rel=1e-6)


def test_the_shaping_keeps_the_constraint_and_is_the_closest_point_that_does(rng):
    reached = 0
    for _ in range(50):
        n = 7
        tau = 10.0 * rng.standard_normal(n)
        centre = tau + 3.0 * rng.standard_normal(n)
        low, high = centre - 1.0, centre + 1.0  # a box that tau is outside of
        a = rng.standard_normal(n)
        shaped = shape_command(tau, low, high, a[None, :])
        assert np.all(shaped >= low)
        assert np.all(shaped <= high)
        reachable = (
            float(a @ np.where(a > 0, low, high))
            <= a @ tau
            <= float(a @ np.where(a > 0, high, low))
        )
        if reachable:
            reached += 1
            # A tau is kept (to the bisection's rounding), and no point of the box that
            # keeps it is closer: the KKT condition is shaped = clip(tau + mu a).
            assert a @ shaped == pytest.approx(
                a @ tau, rel=1e-9, abs=1e-9 * np.abs(a) @ np.abs(tau)
            )
            inside = (shaped > low + 1e-12) & (shaped < high - 1e-12)
            if np.count_nonzero(inside & (a != 0)) >= 1:
                mu = (shaped - tau)[inside] / a[inside]
                np.testing.assert_allclose(mu, mu[0], rtol=1e-6, atol=1e-9)
    assert reached >= 10  # the draws exercise the kept direction
    # Without a row, the box's clip.
    tau = np.array([3.0, -5.0, 0.5])
    box = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    np.testing.assert_array_equal(shape_command(tau, *box), [1.0, -1.0, 0.5])


def test_every_remedy_can_be_set_or_switched_off(panda_slide):
    setup = panda_slide
    spec = fm.ArmSpec.preset("panda")
    chosen = fm.FineMotionController(
        setup.model, setup.task, setup.trajectory, spec=spec
    ).describe()["front_end"]
    assert {k: v["value"] for k, v in chosen.items() if isinstance(v["value"], bool)} == {
        "observer": True,
        "predict": True,
        "shape": True,
        "friction_compensation": False,
        "disturbance_rejection": True,
        "anti_windup": True,
    }
    off = fm.FrontEnd(observer=False, predict=False, shape=False, disturbance_rejection=False)
    chosen = fm.FineMotionController(
        setup.model, setup.task, setup.trajectory, spec=spec, front_end=off
    ).describe()["front_end"]
    assert chosen["observer"] == {"value": False, "why": "set"}
    assert chosen["shape"] == {"value": False, "why": "set"}
    with pytest.raises(fm.ConfigError, match="disturbance_rejection needs the observer"):
        fm.FineMotionController(
            setup.model,
            setup.task,
            setup.trajectory,
            spec=spec,
            front_end=fm.FrontEnd(observer=False, disturbance_rejection=True),
        )
    with pytest.raises(fm.ConfigError, match="front_end needs spec="):
        fm.FineMotionController(
            setup.model, setup.task, setup.trajectory, control_period=1e-3, front_end=off
        )
    with pytest.raises(fm.ConfigError, match="margin must be in"):
        fm.FrontEnd(margin=1.5)


# ---------------------------------------------------------------------- the design


def test_the_design_keeps_its_margins_for_the_delay_and_the_lag(panda_slide):
    setup = panda_slide
    spec = fm.ArmSpec.preset("panda")
    ideal = fm.design_gains(setup.model, setup.trajectory, control_period=1e-3)
    real = fm.design_gains(setup.model, setup.trajectory, spec=spec)
    lag = loop_delay(spec, 1e-3)
    assert lag == pytest.approx(1e-3 * 1.5 + 1.6e-3, rel=1e-12)  # T/2 + d T + tau_a
    assert real.loop_delay == lag
    assert ideal.loop_delay == pytest.approx(0.5e-3)
    assert ideal.loop_gain == pytest.approx(0.5, rel=1e-9)
    # rho T / tau_l = 0.5 unless the noise rule lowered a joint's Kd below it.
    assert real.loop_gain <= 0.5 * 1e-3 / lag * (1 + 1e-9)
    assert real.loop_gain > 0.1
    assert real.stabilizer.loop_gain == pytest.approx(0.3 * 1e-3 / lag, rel=1e-12)
    assert ideal.stabilizer.loop_gain == 0.5
    assert real.observer_bandwidth is not None
    assert 10.0 <= real.observer_bandwidth <= 100.0
    # The damping's noise on the encoders fits a quarter of the rate budget.
    sigma_q = (2 * math.pi / 2**20) / math.sqrt(12.0)
    noise = math.sqrt(2.0) * real.Kd * sigma_q * observer_noise(1e-3, real.observer_bandwidth)
    assert np.all(noise <= 0.25 * 1000.0 * 1e-3 * (1 + 1e-9))
    # The poles of computed torque, the faster keeping |p| tau_l <= 0.5.
    fast = max(abs(p) for p in real.poles)
    assert fast * lag == pytest.approx(0.5, rel=1e-9)
    with pytest.raises(fm.ConfigError, match=r"contradicts the spec's 0\.001 s"):
        fm.design_gains(setup.model, setup.trajectory, control_period=2e-3, spec=spec)


def test_an_infeasible_spec_is_a_warning_that_names_the_figure(panda_slide):
    setup = panda_slide
    coarse = fm.ArmSpec(control_period=1e-3, counts_per_revolution=256)
    with pytest.warns(fm.InfeasibleSpecWarning, match="counts_per_revolution = 256") as caught:
        fm.design_gains(setup.model, setup.trajectory, spec=coarse)
    needed = caught[0].message.needed
    assert caught[0].message.figure == "counts_per_revolution"
    # What it says would do is enough: no warning there.
    with warnings.catch_warnings():
        warnings.simplefilter("error", fm.InfeasibleSpecWarning)
        fm.design_gains(
            setup.model,
            setup.trajectory,
            spec=dataclasses.replace(coarse, counts_per_revolution=needed),
        )
    weak = fm.ArmSpec(control_period=1e-3, torque_limits=1.0)  # the Panda holds ~30 N m
    with pytest.warns(fm.InfeasibleSpecWarning, match="torque_limits = .* below the motion"):
        fm.design_gains(setup.model, setup.trajectory, spec=weak)


# ---------------------------------------------------------------------- the front end


def test_an_ideal_spec_adds_a_front_end_that_changes_nothing(panda_slide):
    setup = panda_slide
    kwargs = dict(duration=0.3, dt=1e-3, q0=setup.q0, control_period=1e-3, task=setup.task)
    plant = fm.FreePlant(setup.true_arm)
    bare = fm.FineMotionController(setup.model, setup.task, setup.trajectory, control_period=1e-3)
    spec = fm.ArmSpec(control_period=1e-3)  # nothing late, nothing quantized, no limits
    fronted = fm.FineMotionController(setup.model, setup.task, setup.trajectory, spec=spec)
    chosen = fronted.describe()["front_end"]
    assert {k: chosen[k]["value"] for k in ("observer", "predict", "shape")} == {
        "observer": False,
        "predict": False,
        "shape": False,
    }
    for backend in ("python", "compiled"):
        a = fm.simulate(plant, bare, backend=backend, **kwargs)
        b = fm.simulate(plant, fronted, backend=backend, **kwargs)
        np.testing.assert_array_equal(a.tau, b.tau)
        np.testing.assert_array_equal(a.q, b.q)
    assert fm.simulate(plant, fronted, **kwargs).config["backend"] == "compiled"


def test_the_front_end_shapes_its_command_and_stops_the_adaptation_meanwhile(panda_slide):
    setup = panda_slide
    spec = fm.ArmSpec.preset("panda", torque_rate_limit=300.0)  # tight: the shaping acts
    controller = fm.FineMotionController(setup.model, setup.task, setup.trajectory, spec=spec)
    result = fm.simulate(
        fm.FreePlant(setup.true_arm),
        controller,
        duration=0.4,
        dt=5e-4,
        q0=setup.q0,
        control_period=1e-3,
        task=setup.task,
        hardware=spec.hardware(),
    )
    assert result.status == "completed"
    sent = result.tau[::2]  # one command per period (two plant steps)
    limits = 0.9 * np.array(spec.torque_limits)
    assert np.all(np.abs(sent) <= limits * (1 + 1e-12))
    step = np.abs(np.diff(sent, axis=0))
    assert np.all(step <= 0.9 * 300.0 * 1e-3 * (1 + 1e-9))
    shaped = np.any(step >= 0.9 * 300.0 * 1e-3 * (1 - 1e-9), axis=1)  # on the rate bound
    assert shaped.sum() >= 10
    p = controller.num_parameters
    theta = result.controller_state[::2, :p]
    frozen = np.all(theta[1:] == theta[:-1], axis=1)  # frozen[k]: theta[k + 1] == theta[k]
    # While the command was shaped the estimate did not move (step[k] is command k + 1's
    # change, whose period moves theta from k + 1 to k + 2); it moves elsewhere.
    assert np.all(frozen[1:][shaped[:-1]])
    assert not np.all(frozen)


def test_the_same_controller_object_runs_in_simulate_and_in_the_sampled_loop(panda_slide):
    """A real arm's driver runs `run_sampled` (finemotion.loop): the controller object is the
    one `simulate` ran, its state from `init`; the two runs are the same."""
    setup = panda_slide
    spec = fm.ArmSpec.preset("panda")
    controller = fm.FineMotionController(setup.model, setup.task, setup.trajectory, spec=spec)
    plant = fm.FreePlant(setup.true_arm)
    hardware = spec.hardware()
    result = fm.simulate(
        plant,
        controller,
        duration=0.2,
        dt=1e-3,
        q0=setup.q0,
        control_period=1e-3,
        task=setup.task,
        hardware=hardware,
        backend="python",  # the loop below is the Python path's, bit for bit
    )
    from finemotion.hardware import HardwareLoop
    from finemotion.loop import RunLog

    times = np.arange(201) * 1e-3
    log = RunLog(controller, plant, len(times), hardware=True)
    devices = HardwareLoop(hardware, plant.robot, 1e-3, controller.model)
    run_sampled(
        times,
        setup.q0.copy(),
        np.zeros(plant.robot.nv),
        controller.init(),
        h=1e-3,
        substeps=1,
        step=controller.step,
        arm=plant,
        log=log,
        max_velocity=1e3,
        hardware=SimulatedHardware(devices, plant),
    )
    rows = log.stack()
    np.testing.assert_array_equal(rows["tau"], result.tau)
    np.testing.assert_array_equal(rows["q"], result.q)


def test_the_baselines_take_a_spec_too(panda_slide):
    setup = panda_slide
    spec = fm.ArmSpec.preset("panda")
    plant = fm.FreePlant(setup.true_arm)
    for controller in (
        fm.SlotineLiController(setup.model, setup.trajectory, spec=spec),
        fm.ComputedTorqueController(setup.model, setup.trajectory, spec=spec),
    ):
        assert controller.control_period == 1e-3
        result = fm.simulate(
            plant,
            controller,
            duration=0.1,
            dt=5e-4,
            q0=setup.q0,
            control_period=1e-3,
            task=setup.task,
            hardware=spec.hardware(),
        )
        assert result.status == "completed"
        p = controller.num_parameters
        assert result.theta_hat.shape == (len(result.t), p)  # the front end's state is not theta
        assert result.controller_state.shape[1] > p
        assert controller.describe()["front_end"]["observer"]["value"] is True


# ---------------------------------------------------------------------- the hardware zoo


def test_the_hardware_zoo_files_give_a_spec_and_nothing_else():
    for arm in ZOO_ARMS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", fm.UnmodelledFrictionWarning)  # test_zoo checks it
            data = hardware_zoo_scenario(arm)
        assert "gains" not in data
        assert "stabilizer" not in data
        preset = HARDWARE_PRESETS.get(arm.name)
        assert data["spec"]["arm"] == (preset or "panda")
        assert data["hardware"]["preset"] == (preset or "panda")
        assert data["control_period"] == fm.ArmSpec.preset(preset or "panda").control_period
        if preset is None:  # sized: limits 3x the plan's peak, at least 2 N m
            assert data["spec"]["torque_limits"] == data["hardware"]["torque_limits"]
            assert min(data["spec"]["torque_limits"]) >= 2.0


@pytest.mark.slow
def test_every_zoo_arm_holds_the_band_on_hardware_terms_with_only_a_spec():
    rows = run_hardware_zoo(executor="local")
    assert [r["arm"] for r in rows] == [a.name for a in ZOO_ARMS]
    for row in rows:
        assert row["status"] == "completed", (row["arm"], row["message"])
        assert row["contact"] is False, row["arm"]
        assert row["band_error_m"] is not None
        assert row["band_error_m"] <= 5e-4, (row["arm"], row["band_error_m"])
        assert row["success"] is True, (row["arm"], row["reason"])
    same_output(
        between(ZOO_PAGE, "hardware zoo table"),
        hardware_zoo_table(rows),
        "docs/zoo.md's hardware zoo table",
        rel=0.02,  # the page's stated precision
    )
    worst = max(r["band_error_m"] for r in rows)
    track = max(r["tracking_error_m"] for r in rows)
    quoted = re.search(
        r"stays within (\d+) um of\nthe growth surface on every arm, its tool within ([\d.]+) mm",
        ZOO_PAGE,
    )
    assert quoted is not None
    assert close(quoted[1], 1e6 * worst, rel=0.02)
    assert close(quoted[2], 1e3 * track, rel=0.02)


def test_a_spec_section_builds_the_spec_and_refuses_a_bad_one(tmp_path):
    arm = next(a for a in ZOO_ARMS if a.name == "panda")
    data = hardware_zoo_scenario(arm)
    study = fm.studies.parse_study(data)
    from finemotion.studies.build import build_spec

    assert build_spec(study.scenario) == fm.ArmSpec.preset("panda")
    data["spec"] = {"arm": "hardware", "delay_periods": 2}
    spec = build_spec(fm.studies.parse_study(data).scenario)
    assert (spec.delay_periods, spec.torque_rate_limit, spec.name) == (2, 1000.0, None)
    data["spec"] = {"arm": "kuka"}
    with pytest.raises(fm.ConfigError, match=r"spec.*arm.*one of hardware, panda, fr3"):
        fm.studies.parse_study(data)
    text = tomllib.loads('[spec]\narm = "ur5e"\n')
    assert text == {"spec": {"arm": "ur5e"}}
