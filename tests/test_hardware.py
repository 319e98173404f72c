"""Sensing, actuation and friction between the controller and the arm, against closed forms."""

from __future__ import annotations

import copy
import dataclasses
import math
import pickle
import re
import sys

import numpy as np
import pytest
from helpers import REPO, load, study, task_of

import finemotion as fm
from finemotion.hardware import HardwareLoop, hardware_preset
from finemotion.studies.zoo import ZOO_ARMS, zoo_toml

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

T = 1e-3


def loop(robot=None, **effects):
    return HardwareLoop(fm.Hardware(**effects), robot or load("paper_arm"), T)


@pytest.fixture(scope="module")
def paper_task():
    return task_of("paper_study", duration=1.0)


def run(paper_task, hardware=None, duration=0.3, controller=None):
    belief = paper_task.robot.perturbed(mass_scale=0.9, inertia_scale=0.9)
    controller = controller or fm.FineMotionController(
        belief, paper_task.constraint, paper_task.trajectory, control_period=T
    )
    q0 = paper_task.constraint.project(
        paper_task.trajectory.evaluate(0.0).q + np.array([-0.1, 0.0])
    )
    return fm.simulate(
        fm.FreePlant(paper_task.robot),
        controller,
        duration=duration,
        dt=5e-4,
        q0=q0,
        control_period=T,
        hardware=hardware,
    )


def test_with_every_effect_off_the_run_is_the_same_bit_for_bit(paper_task):
    plain = run(paper_task)
    off = run(paper_task, fm.Hardware(seed=7))
    for name, value in plain.as_dict().items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(off, name), value, err_msg=name)
    assert off.hardware_events == {}
    assert off.q_measured.size == 0


def test_the_loop_chains_one_object_per_effect_that_is_on():
    from finemotion import hardware

    plain = loop(delay_periods=2)
    assert (plain.encoder, plain.position_noise, plain.velocity) == (None, None, None)
    assert (plain.torque_noise, plain.rate_limit, plain.saturation) == (None, None, None)
    assert plain.delay.periods == 2
    assert not plain.has_friction
    full = loop(
        counts_per_revolution=4096,
        position_noise=1e-4,
        velocity="filtered",
        velocity_cutoff=50.0,
        torque_noise=0.1,
        torque_rate_limit=500.0,
        torque_limits=[30.0, 5.0],
        actuator_lag=1e-3,
        coulomb_friction=0.5,
    )
    assert isinstance(full.encoder, hardware.Encoder)
    assert isinstance(full.position_noise, hardware.GaussianNoise)
    assert isinstance(full.velocity, hardware.DifferencedVelocity)
    assert full.velocity.gain == pytest.approx(1 - math.exp(-2 * math.pi * 50.0 * T))
    assert isinstance(full.torque_noise, hardware.GaussianNoise)
    assert full.rate_limit.step.tolist() == pytest.approx([0.5, 0.5])
    assert full.saturation.limits.tolist() == [30.0, 5.0]
    assert full.lag.time_constant == 1e-3
    assert full.has_friction


def test_encoders_quantize_to_whole_counts():
    counts = 4096
    step = 2 * math.pi / counts
    hw = loop(counts_per_revolution=counts)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-3, 3, 2)
        q_m, v_m = hw.measure(q, np.zeros(2))
        np.testing.assert_allclose(q_m / step, np.round(q / step), atol=1e-9)
        assert np.abs(q_m - q).max() <= step / 2 + 1e-15
        np.testing.assert_array_equal(v_m, np.zeros(2))  # 'exact': the true velocity


def test_a_delay_shifts_the_measurement_by_whole_periods():
    hw = loop(delay_periods=3)
    seen = [hw.measure(np.array([0.01 * k, -0.02 * k]), np.zeros(2))[0] for k in range(10)]
    for k in range(10):
        np.testing.assert_array_equal(seen[k], [0.01 * max(0, k - 3), -0.02 * max(0, k - 3)])


def test_the_differenced_and_filtered_velocities_have_their_step_responses():
    c, cutoff = 0.5, 40.0  # a ramp of 0.5 rad/s from k = 1; a 40 Hz filter
    a = 1 - math.exp(-2 * math.pi * cutoff * T)
    raw, filtered = loop(velocity="difference"), loop(velocity="filtered", velocity_cutoff=cutoff)
    for k in range(30):
        q = np.array([c * T * max(0, k - 1), 0.0])
        v_raw = raw.measure(q, np.zeros(2))[1]
        v_f = filtered.measure(q, np.zeros(2))[1]
        expected_raw = c if k >= 2 else 0.0
        assert v_raw[0] == pytest.approx(expected_raw, abs=1e-12)
        # First-order low-pass of a step starting at k = 2: c (1 - (1 - a)^(k - 1)).
        assert v_f[0] == pytest.approx(c * (1 - (1 - a) ** max(0, k - 1)), abs=1e-12)


def test_saturation_clips_at_the_limits_and_counts_the_instants():
    arm = load("paper_arm")
    hw = loop(arm, torque_limits=[30.0, 5.0])
    assert hw.command(np.array([10.0, 2.0])).tolist() == [10.0, 2.0]
    assert hw.command(np.array([-50.0, 2.0])).tolist() == [-30.0, 2.0]
    assert hw.command(np.array([40.0, 9.0])).tolist() == [30.0, 5.0]
    assert hw.saturation_events == 2
    urdf = loop(arm, torque_limits="urdf")
    np.testing.assert_array_equal(urdf.limits, arm.torque_limits)
    with pytest.raises(fm.ConfigError, match="torque_limits must be > 0"):
        loop(arm, torque_limits=[30.0, 0.0])


def test_the_torque_rate_limit_moves_the_command_by_r_t_per_period():
    hw = loop(torque_rate_limit=2000.0)  # 2 N m per 1 ms period
    first = hw.command(np.zeros(2))
    taus = [hw.command(np.array([7.0, -1.0])) for _ in range(5)]
    assert first.tolist() == [0.0, 0.0]
    assert [t[0] for t in taus] == pytest.approx([2.0, 4.0, 6.0, 7.0, 7.0])
    assert [t[1] for t in taus] == pytest.approx([-1.0] * 5)
    assert hw.rate_limit_events == 3


def test_the_actuator_lag_is_first_order():
    hw = loop(actuator_lag=4e-3)
    hw.command(np.zeros(2))
    hw.apply(np.zeros(2), 5e-4)
    target = np.array([3.0, -1.0])
    for n in range(1, 21):
        applied = hw.apply(target, 5e-4)
        np.testing.assert_allclose(applied, target * (1 - math.exp(-n * 5e-4 / 4e-3)), rtol=1e-12)


def test_friction_opposes_the_motion_with_its_level_and_holds_a_joint_at_rest():
    arm = load("paper_arm")
    hw = loop(arm, coulomb_friction=[3.0, 1.0], viscous_friction=[0.5, 0.2])
    q = np.array([0.3, 0.4])
    moving = hw.friction(q, np.array([2.0, -1.0]), np.zeros(2), 5e-4)
    np.testing.assert_allclose(moving, [-3.0 - 0.5 * 2.0, 1.0 + 0.2 * 1.0])
    # At rest, a small acceleration is cancelled: the torque is what stops it, below the level.
    effective = 1 / np.diag(np.linalg.inv(arm.mass_matrix(q)))
    small = np.array([0.01, -0.02])
    np.testing.assert_allclose(hw.friction(q, np.zeros(2), small, 5e-4), -effective * small)
    # Stribeck: the breakaway level at rest, falling to Coulomb's when moving fast.
    stribeck = loop(arm, coulomb_friction=1.0, stribeck_friction=2.5, stribeck_velocity=0.1)
    assert stribeck.friction(q, np.array([1e-6, 0.0]), np.array([-1e6, 0.0]), 5e-4)[0] == (
        pytest.approx(2.5)
    )
    fast = stribeck.friction(q, np.array([1.0, 0.0]), np.zeros(2), 5e-4)[0]
    assert fast == pytest.approx(-(1.0 + 1.5 * math.exp(-100.0)))
    with pytest.raises(fm.ConfigError, match="stribeck_friction"):
        loop(arm, coulomb_friction=2.0, stribeck_friction=1.0)


def test_a_run_through_the_hardware_logs_what_the_controller_saw(paper_task):
    r = run(
        paper_task,
        fm.Hardware(counts_per_revolution=2**16, torque_limits=[200.0, 40.0], delay_periods=1),
    )
    assert r.completed
    step = 2 * math.pi / 2**16
    assert r.q_measured.shape == r.q.shape
    # Every control instant (every second sample) measures the true position, quantized.
    held = slice(0, None, 2)
    assert np.abs(r.q_measured[held] - r.q[held]).max() <= step / 2 + 1e-12
    np.testing.assert_allclose(r.q_measured[held] / step, np.round(r.q[held] / step), atol=1e-6)
    assert np.abs(r.tau_applied).max(axis=0).tolist() <= [200.0, 40.0]
    assert r.hardware_events["saturation"] >= 1
    assert r.config["hardware"]["delay_periods"] == 1


def test_a_hardware_never_changes_and_says_how_to_build_another():
    panda = hardware_preset("panda")[1]
    with pytest.raises(
        fm.ImmutableError,
        match=re.escape(
            "Hardware.delay_periods cannot change after it is built: build a new one, e.g. "
            "dataclasses.replace(obj, delay_periods=3)"
        ),
    ) as caught:
        panda.delay_periods = 3
    assert (caught.value.owner, caught.value.name, caught.value.value) == (
        "Hardware",
        "delay_periods",
        3,
    )
    assert isinstance(caught.value, AttributeError)
    assert isinstance(caught.value, dataclasses.FrozenInstanceError)
    with pytest.raises(fm.ImmutableError, match=r"Hardware.seed cannot be deleted"):
        del panda.seed
    with pytest.raises(fm.ImmutableError, match=r"Hardware has no field 'delay'.*delay_periods"):
        panda.delay = 3
    later = dataclasses.replace(panda, delay_periods=3)
    assert (later.delay_periods, panda.delay_periods) == (3, 1)
    assert copy.deepcopy(later) == later == pickle.loads(pickle.dumps(later))
    # A list given is kept as a tuple: changing the list, or the preset's, changes nothing.
    limits = [10.0, 5.0]
    given = fm.Hardware(torque_limits=limits, coulomb_friction=np.array([0.1, 0.2]))
    limits[0] = 0.0
    assert given.torque_limits == (10.0, 5.0)
    assert given.coulomb_friction == (0.1, 0.2)
    assert hash(given) == hash(fm.Hardware(torque_limits=(10.0, 5.0), coulomb_friction=[0.1, 0.2]))
    assert given.describe()["torque_limits"] == [10.0, 5.0]
    assert hardware_preset("panda")[1] == panda


def test_immutable_needs_a_frozen_dataclass():
    from finemotion._frozen import immutable

    class Plain:
        pass

    with pytest.raises(TypeError, match=r"@immutable needs a frozen dataclass, got Plain"):
        immutable(Plain)
    with pytest.raises(TypeError, match=r"got Mutable"):
        immutable(dataclasses.make_dataclass("Mutable", ["x"]))


def test_hardware_needs_sampled_control_and_names_its_options(paper_task):
    with pytest.raises(fm.ConfigError, match=r"hardware .* needs sampled control"):
        fm.simulate(
            fm.FreePlant(paper_task.robot),
            fm.ComputedTorqueController(paper_task.robot, paper_task.trajectory),
            duration=0.01,
            dt=5e-4,
            q0=paper_task.trajectory.evaluate(0.0).q,
            hardware=fm.Hardware(delay_periods=1),
        )
    with pytest.raises(
        fm.ConfigError,
        match=r"velocity must be one of \('exact', 'difference', 'filtered', 'observer'\)",
    ):
        fm.Hardware(velocity="kalman")
    with pytest.raises(fm.ConfigError, match="velocity_cutoff"):
        fm.Hardware(velocity="filtered")
    with pytest.raises(fm.ConfigError, match="delay_periods must be a whole number"):
        fm.Hardware(delay_periods=1.5)
    with pytest.raises(fm.ConfigError, match="counts_per_revolution"):
        fm.Hardware(counts_per_revolution=0)


def test_a_scenario_turns_the_hardware_on_and_a_campaign_varies_it():
    quiet = study("paper_mirror", duration=0.2, settle_time=0.0)
    assert fm.studies.build_hardware(quiet.scenario) is None  # all off: the plain run
    real = study(
        "paper_mirror",
        duration=0.2,
        settle_time=0.0,
        **{
            "hardware.counts_per_revolution": 2**16,
            "hardware.velocity": "filtered",
            "hardware.velocity_cutoff": 100.0,
            "hardware.delay_periods": 1,
            "hardware.torque_limits": "urdf",
        },
    )
    hardware = fm.studies.build_hardware(real.scenario)
    assert hardware == fm.Hardware(
        counts_per_revolution=2**16,
        velocity="filtered",
        velocity_cutoff=100.0,
        delay_periods=1,
        torque_limits="urdf",
    )
    result = fm.studies.run_one(real, "fine_motion")
    assert result.completed
    assert result.config["hardware"]["delay_periods"] == 1
    assert result.q_measured.shape == result.q.shape
    with pytest.raises(fm.ConfigError, match=r"\[hardware\] key 'delay_periods' must be a whole"):
        study("paper_mirror", **{"hardware.delay_periods": 0.5})
    with pytest.raises(fm.ConfigError, match=r"'exact', 'difference', 'filtered' or 'observer'"):
        study("paper_mirror", **{"hardware.velocity": "kalman"})
    with pytest.raises(fm.ConfigError, match=r"velocity='observer' needs velocity_cutoff"):
        study("paper_mirror", **{"hardware.velocity": "observer"})
    campaign = fm.studies.parse_study(
        {
            "name": "delays",
            "scenario": "paper_mirror",
            "samples": 6,
            "seed": 1,
            "set": {"duration": 0.1, "settle_time": 0.0},
            "vary": {"hardware.delay_periods": {"choice": [0, 1, 2]}},
        }
    )
    delays = {run.values["hardware.delay_periods"] for run in campaign.runs()}
    assert delays <= {0, 1, 2}
    assert len(delays) >= 2


def test_the_presets_are_the_figures_the_docs_cite_and_what_they_do_to_the_design():
    page = (REPO / "docs" / "concepts" / "hardware.md").read_text()
    period, panda = hardware_preset("panda")
    assert period == 1e-3
    assert panda.torque_limits == (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # kept as a tuple
    assert panda.torque_rate_limit == 1000.0
    assert "| 87, 87, 87, 87, 12, 12, 12 | N m |" in page
    assert "| 1000 each | N m/s |" in page
    period, ur5e = hardware_preset("ur5e", delay_periods=2)
    assert period == 2e-3
    assert ur5e.torque_limits == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    assert ur5e.delay_periods == 2
    assert "| 150, 150, 150, 28, 28, 28 | N m |" in page
    with pytest.raises(fm.ConfigError, match="unknown hardware preset 'kuka'; presets: panda"):
        hardware_preset("kuka")
    # The designed gains of the Panda's zoo slide against the Panda's torque-rate limit.
    arm = next(a for a in ZOO_ARMS if a.name == "panda")
    slide = fm.studies.parse_study(tomllib.loads(zoo_toml(arm)))
    result = fm.studies.run_one(slide.with_changes({"hardware.preset": "panda"}), "fine_motion")
    instants = round(1.5 / 1e-3)
    assert result.hardware_events["rate_limit"] > 0.95 * instants  # measured 1497 of 1500
    assert result.first_contact_time() is not None  # measured 0.18 s
    # What it means for the band is the campaign's ("On real hardware").
    assert "[On real hardware](../real_hardware.md)" in page
    real = (REPO / "docs" / "real_hardware.md").read_text()
    assert "four times the Panda's\n  published 1000 N m/s on the Panda" in real
