"""The super-twisting stabilizer: its law by hand, its designed gains, and the band it holds
where the paper's discontinuous law chatters."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import task_of

import finemotion as fm


def test_the_law_by_hand():
    stab = fm.SuperTwistingStabilizer(k1=30.0, k2=500.0, nu=10.0)
    phi = np.array([2e-4, -1e-3])
    phi_dot = np.array([-1e-3, 4e-3])
    w = np.array([0.3, -0.2])
    u, rate = stab.evaluate(phi, phi_dot, w)
    for i in range(2):
        sigma = phi_dot[i] + 10.0 * phi[i]
        expected = -30.0 * math.sqrt(abs(sigma)) * math.copysign(1.0, sigma) + w[i]
        assert u[i] == pytest.approx(expected, rel=1e-14)
        assert rate[i] == -500.0 * math.copysign(1.0, sigma)
    # On the sliding surface nothing switches: u is the integral term alone.
    u0, rate0 = stab.evaluate(np.array([1e-4]), np.array([-1e-3]), np.array([0.25]))
    assert (u0[0], rate0[0]) == (0.25, 0.0)
    assert stab.state_size == 1
    assert stab.initial_state(2).tolist() == [0.0, 0.0]
    assert stab.describe() == {"name": "super_twisting", "k1": 30.0, "k2": 500.0, "nu": 10.0}


def test_the_designed_gains():
    at_1ms = fm.SuperTwistingStabilizer.design(1e-3)
    assert at_1ms.k1 == pytest.approx(1.5 * math.sqrt(500.0), rel=1e-15)
    assert at_1ms.k2 == pytest.approx(1.1 * 500.0, rel=1e-15)
    assert at_1ms.nu == 10.0
    # A long period caps L so that k1 T = 0.1, and the slope follows 0.1 / T.
    at_20ms = fm.SuperTwistingStabilizer.design(2e-2)
    assert at_20ms.k1 * 2e-2 == pytest.approx(0.1, rel=1e-12)
    assert at_20ms.k2 == pytest.approx(1.1 * (at_20ms.k1 / 1.5) ** 2, rel=1e-12)
    assert at_20ms.nu == pytest.approx(5.0, rel=1e-15)
    assert fm.SuperTwistingStabilizer.design(None) == at_1ms
    with pytest.raises(fm.ConfigError, match="k1"):
        fm.SuperTwistingStabilizer(k1=0.0, k2=1.0, nu=1.0)


@pytest.mark.numerics
@pytest.mark.parametrize("period", [1e-3, 2e-3])
def test_it_holds_the_band_where_the_papers_law_chatters(period):
    task = task_of("paper_mirror")
    setup = task.setup
    plant = fm.FreePlant(setup.true_arm)
    kwargs = {"duration": 3.0, "dt": 5e-4, "q0": setup.q0, "control_period": period}
    runs = {}
    for name, stab in (
        ("super_twisting", fm.SuperTwistingStabilizer.design(period)),
        ("sliding_mode", fm.SlidingModeStabilizer(10.0, 50.0, 10.0, 0.01)),
    ):
        law = fm.FineMotionController(
            setup.model, task.constraint, task.trajectory, control_period=period, stabilizer=stab
        )
        result = fm.simulate(plant, law, **kwargs)
        runs[name] = (result, result.outcome(settle_time=1.0, band=1e-3))
    st, st_outcome = runs["super_twisting"]
    sm, sm_outcome = runs["sliding_mode"]
    assert st_outcome.success, st_outcome.reason
    assert not sm_outcome.success
    # The designed band bound on phi is 2.5e-3 / nu = 0.25 mm; the paper's law at the same
    # period chatters by its full switching gain.
    assert st_outcome.band_error_m < 2.5e-4
    late = st.t >= 1.0
    assert np.abs(np.diff(st.u_cs[late, 0])).max() < 0.1 * np.abs(np.diff(sm.u_cs[late, 0])).max()
