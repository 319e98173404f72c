"""The remedies for real hardware: each does what its equation says."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import assert_bitwise_replay, load, study

import finemotion as fm
from finemotion.hardware import HardwareLoop

T = 1e-3


# ---------------------------------------------------------------------- velocity observer


def test_the_observer_error_decays_with_its_double_pole():
    observer = fm.VelocityObserver(T, 50.0)
    p = math.exp(-2 * math.pi * 50.0 * T)
    alpha, beta = observer.alpha, observer.beta
    assert (alpha, beta) == (pytest.approx(1 - p * p), pytest.approx((1 - p) ** 2))
    # The error recursion's matrix has the double root p (trace 2p, determinant p^2).
    A = np.array([[1 - alpha, T * (1 - alpha)], [-beta / T, 1 - beta]])
    assert np.trace(A) == pytest.approx(2 * p)
    assert np.linalg.det(A) == pytest.approx(p * p)
    # A motion of constant acceleration, the observer told the true acceleration, started
    # with the wrong velocity: its error follows A^k exactly.
    acceleration, v0 = np.array([3.0]), np.array([0.4])
    observer.start(np.zeros(1), np.array([0.0]))
    error = np.array([0.0, -v0[0]])
    for k in range(1, 40):
        t = k * T
        truth_q, truth_v = v0 * t + 0.5 * acceleration * t * t, v0 + acceleration * t
        v_hat = observer.update(truth_q, acceleration)
        error = A @ error
        assert v_hat[0] - truth_v[0] == pytest.approx(error[1], abs=1e-12)
        assert observer.position[0] - truth_q[0] == pytest.approx(error[0], abs=1e-15)
    assert abs(error[1]) < 1e-3 * v0[0]  # and it has converged


def test_the_observer_on_the_arm_sees_the_motion_without_the_filters_lag():
    """Exact encoders, the model = the arm: the observer's velocity is the truth to the
    hold's approximation, while a filter of the same bandwidth lags."""
    arm = load("paper_arm")
    observed = HardwareLoop(
        fm.Hardware(velocity="observer", velocity_cutoff=50.0), arm, T, model=arm
    )
    filtered = HardwareLoop(fm.Hardware(velocity="filtered", velocity_cutoff=50.0), arm, T)
    q, v = np.array([-0.9, 1.7]), np.zeros(2)
    tau = arm.gravity(q) + np.array([4.0, -2.0])  # accelerates from rest
    worst_observer = worst_filter = 0.0
    for k in range(200):
        v_obs = observed.measure(q, v)[1]
        v_fil = filtered.measure(q, v)[1]
        if k > 20:
            worst_observer = max(worst_observer, float(np.abs(v_obs - v).max()))
            worst_filter = max(worst_filter, float(np.abs(v_fil - v).max()))
        observed.command(tau)
        for _ in range(10):  # the true arm, under the held torque
            a = arm.forward_dynamics(q, v, tau)
            q, v = q + 1e-4 * v + 0.5e-8 * a, v + 1e-4 * a
    assert np.abs(v).max() > 0.2  # it did move (0.28 rad/s)
    # Measured: 3.9e-6 rad/s against 4.7e-3 rad/s.
    assert worst_observer < 8e-6
    assert worst_filter > 2.3e-3


def test_the_observer_needs_a_bandwidth_and_the_model():
    with pytest.raises(fm.ConfigError, match=r"velocity='observer' needs velocity_cutoff"):
        fm.Hardware(velocity="observer")
    with pytest.raises(fm.ConfigError, match="needs the controller's model"):
        HardwareLoop(fm.Hardware(velocity="observer", velocity_cutoff=50.0), load("paper_arm"), T)
    with pytest.raises(fm.ConfigError, match="'observer'"):
        fm.Hardware(velocity="kalman")


# ---------------------------------------------------------------------- delay compensation


def held_double_integrator(u, d, steps, phi0=0.002, rate0=-0.01):
    """phi, phi_dot of phi_dd = u[k] + d held over each period (exact)."""
    phi, rate = [phi0], [rate0]
    for k in range(steps):
        a = u[k] + d
        phi.append(phi[-1] + T * rate[-1] + 0.5 * T * T * a)
        rate.append(rate[-1] + T * a)
    return np.array(phi), np.array(rate)


@pytest.mark.parametrize("delay", [1, 2, 4])
def test_the_predictor_recovers_the_present_from_a_delayed_measurement(delay):
    stabilizer = fm.SampledSlidingModeStabilizer(10, 50, 10, T, delay_periods=delay)
    assert stabilizer.state_size == 2 + delay
    rng = np.random.default_rng(1)
    u, d = rng.uniform(-5, 5, 30), 0.7
    phi, rate = held_double_integrator(u, d, 30)
    k = 20
    # The commands sent since the measurement, newest first, then the one before it.
    commands = np.array([u[k - j] for j in range(1, delay + 2)])
    now_phi, now_rate = stabilizer.predict(
        np.array([phi[k - delay]]), np.array([rate[k - delay]]), commands, np.array([d])
    )
    assert now_phi[0] == pytest.approx(phi[k], abs=1e-15)
    assert now_rate[0] == pytest.approx(rate[k], abs=1e-14)


def closed_loop(stabilizer, delay, steps=600, d=2.0):
    """The stabilizer on the held double integrator, measuring ``delay`` periods late."""
    z = stabilizer.initial_state(1)
    phi, rate = [0.002], [0.0]
    for k in range(steps):
        j = max(0, k - delay)
        u, z_rate = stabilizer.evaluate(np.array([phi[j]]), np.array([rate[j]]), z)
        z = z + T * z_rate
        a = u[0] + d
        phi.append(phi[-1] + T * rate[-1] + 0.5 * T * T * a)
        rate.append(rate[-1] + T * a)
    return np.array(phi)


def test_with_three_periods_of_delay_the_plain_law_chatters_and_the_predicted_one_settles():
    plain = closed_loop(fm.SampledSlidingModeStabilizer(10, 50, 10, T), delay=3)
    predicted = closed_loop(
        fm.SampledSlidingModeStabilizer(10, 50, 10, T, delay_periods=3), delay=3
    )
    undelayed = closed_loop(fm.SampledSlidingModeStabilizer(10, 50, 10, T), delay=0)
    tail = slice(400, None)
    # Measured: the plain law oscillates (33 reversals of phi_dot in the last 0.2 s, |phi| up
    # to 5.6 mm); the predicted one slides down the surface as the undelayed law does, within
    # 4.7e-7 m of it after 0.4 s.
    reversals = int(np.sum(np.diff(np.sign(np.diff(plain)[400:])) != 0))
    assert reversals > 15
    assert np.abs(plain[tail]).max() > 2.8e-3
    assert np.all(np.diff(predicted[tail]) < 0)
    assert np.abs(predicted - undelayed)[tail].max() < 1e-6
    # With delay_periods = 0 it is the same law, bit for bit.
    again = closed_loop(fm.SampledSlidingModeStabilizer(10, 50, 10, T, delay_periods=0), delay=0)
    assert_bitwise_replay(again, undelayed)


def test_the_scenario_compensates_the_hardware_delay_and_refuses_it_elsewhere():
    base = {"hardware.delay_periods": 2, "stabilizer.kind": "sampled_sliding_mode"}
    chosen = study("paper_mirror", **{k.replace(".", "__"): v for k, v in base.items()})
    s = chosen.scenario.with_changes({"stabilizer.delay_periods": "hardware"})
    assert fm.studies.build_stabilizer(s).delay_periods == 2
    s = chosen.scenario.with_changes({"stabilizer.compensation": 0.0})
    built = fm.studies.build_stabilizer(s)
    assert (built.compensation, built.delay_periods) == (0.0, 0)
    # With no kind, the designed stabilizer takes the options.
    panda = study("panda_table_slide").scenario.with_changes({"stabilizer.delay_periods": 3})
    designed = fm.studies.build_stabilizer(panda)
    assert isinstance(designed, fm.SampledSlidingModeStabilizer)
    assert designed.delay_periods == 3
    assert fm.studies.build_stabilizer(study("panda_table_slide").scenario) is None
    # Baumgarte's method has no delay compensation: the file is refused at load.
    with pytest.raises(fm.ConfigError, match="'delay_periods' does not apply to kind 'baumgarte'"):
        chosen.scenario.with_changes(
            {"stabilizer.kind": "baumgarte", "stabilizer.delay_periods": 1}
        )
    with pytest.raises(fm.ConfigError, match="'hardware'"):
        chosen.scenario.with_changes({"stabilizer.delay_periods": "measured"})
    with pytest.raises(fm.ConfigError, match="delay_periods must be a whole number"):
        fm.SampledSlidingModeStabilizer(10, 50, 10, T, delay_periods=1.5)


# ---------------------------------------------------------------------- scales


def test_the_scales_multiply_the_presets_levels_and_need_something_to_scale():
    s = study("panda_table_slide", hardware__preset="panda").scenario
    preset = fm.studies.build_hardware(s)
    scaled = fm.studies.build_hardware(
        s.with_changes(
            {
                "hardware.friction_scale": 2.0,
                "hardware.torque_limit_scale": 0.5,
                "hardware.torque_rate_scale": 4.0,
            }
        )
    )
    np.testing.assert_allclose(scaled.coulomb_friction, 2 * np.asarray(preset.coulomb_friction))
    np.testing.assert_allclose(scaled.torque_limits, 0.5 * np.asarray(preset.torque_limits))
    np.testing.assert_allclose(scaled.torque_rate_limit, 4 * 1000.0)
    off = fm.studies.build_hardware(s.with_changes({"hardware.friction_scale": 0.0}))
    assert np.all(np.asarray(off.coulomb_friction) == 0.0)
    # 'urdf' limits are scaled too.
    urdf = fm.studies.build_hardware(
        s.with_changes({"hardware.torque_limits": "urdf", "hardware.torque_limit_scale": 0.25})
    )
    np.testing.assert_allclose(urdf.torque_limits, 0.25 * load("panda").torque_limits)
    bare = study("paper_mirror").scenario.with_changes({"hardware.delay_periods": 1})
    with pytest.raises(fm.ConfigError, match="torque_limit_scale scales the torque limits"):
        fm.studies.build_hardware(bare.with_changes({"hardware.torque_limit_scale": 2.0}))
    with pytest.raises(fm.ConfigError, match="torque_rate_scale scales the torque-rate limit"):
        fm.studies.build_hardware(bare.with_changes({"hardware.torque_rate_scale": 2.0}))


def test_a_run_through_the_hardware_costs_the_applied_torque_not_the_command():
    s = study("panda_table_slide", duration=0.2, hardware__preset="panda")
    result = fm.studies.run_one(s, "fine_motion")
    assert result.hardware_events["rate_limit"] > 0  # the command was changed on its way
    applied = np.sqrt(np.mean(result.tau_applied**2, axis=0))
    np.testing.assert_allclose(result.rms_torque(), applied)
    assert result.torque_variation() == pytest.approx(
        np.abs(np.diff(result.tau_applied, axis=0)).sum()
    )


def test_a_row_counts_what_the_actuators_changed_and_null_without_hardware(tmp_path):
    real = study("panda_table_slide", duration=0.1, hardware__preset="panda")
    real = real.with_changes({"hardware.torque_rate_scale": 0.25})
    result = fm.studies.run_study(real, executor="serial", progress=False, keep_results=True)
    row, run = result.row("fine_motion"), result.result("fine_motion")
    assert row["rate_limit_events"] == run.hardware_events["rate_limit"] > 0
    assert row["saturation_events"] == run.hardware_events["saturation"]
    written = fm.studies.write_run_outputs(result, tmp_path, figures=False, animation=False)
    report = (tmp_path / "report.md").read_text()
    assert (
        f"| nominal | fine_motion | {row['saturation_events']} | {row['rate_limit_events']} |"
        in (report)
    )
    assert written
    plain = fm.studies.run_study(
        study("panda_table_slide", duration=0.1), executor="serial", progress=False
    )
    assert plain.row("fine_motion")["rate_limit_events"] is None  # not measured: no hardware
