"""``finemotion reproduce --quick``: the paper's study end to end, and the sampled stabilizer."""

from __future__ import annotations

import json

import numpy as np
import pytest

import finemotion as fm
from finemotion.reproduce import CONTROLLERS, PaperScenario

RUNS = {
    *CONTROLLERS,
    *(f"{c}_1khz" for c in CONTROLLERS),
    "fine_motion_sampled_sliding_2ms",
}


@pytest.fixture(scope="module")
def quick(quick_reproduction):
    return quick_reproduction


@pytest.mark.slow
def test_summary_has_every_run_and_assumption(quick):
    out, printed = quick
    summary = json.loads((out / "summary.json").read_text())
    assert printed == summary
    assert set(summary["runs"]) == RUNS
    scenario = summary["scenario"]
    for key, value in PaperScenario().to_dict().items():
        assert scenario[key] == value
    assert scenario["mirror_x"] == 1.2
    assert scenario["elbow"] == "down"
    for run in summary["runs"].values():
        assert set(run) >= {
            "controller",
            "stabilizer",
            "control_period_s",
            "first_contact_s",
            "max_penetration_m",
            "max_band_error_after_0p5s_m",
            "final_tracking_error_m",
            "rms_torque_Nm",
            "max_abs_phi_m",
            "status",
        }
        assert run["status"] == "completed"
        assert len(run["rms_torque_Nm"]) == 2
    assert summary["runs"]["computed_torque_1khz"]["control_period_s"] == 1e-3
    assert summary["runs"]["fine_motion_sampled_sliding_2ms"]["control_period_s"] == 2e-3


@pytest.mark.slow
def test_baselines_touch_and_fine_motion_with_sliding_mode_does_not(quick):
    _, summary = quick
    runs = summary["runs"]
    for baseline in ("computed_torque", "slotine_li"):
        assert runs[baseline]["first_contact_s"] is not None
        assert runs[baseline]["max_penetration_m"] > 0.0
    fm_sliding = runs["fine_motion_sliding"]
    assert fm_sliding["first_contact_s"] is None
    assert fm_sliding["max_penetration_m"] == 0.0
    assert fm_sliding["max_band_error_after_0p5s_m"] <= 1e-3


@pytest.mark.slow
def test_sampled_stabilizer_keeps_the_band_with_smooth_torques(quick):
    _, summary = quick
    runs = summary["runs"]
    continuous = runs["fine_motion_sliding"]["torque_variation_Nm"]
    for name in ("fine_motion_sampled_sliding_1khz", "fine_motion_sampled_sliding_2ms"):
        run = runs[name]
        assert run["first_contact_s"] is None
        assert run["max_abs_phi_m"] <= 1e-3
        assert run["max_band_error_after_0p5s_m"] <= 1e-3
        # The held torque's steps add about 1-2 % over the continuous run's variation ...
        assert run["torque_variation_Nm"] <= 1.03 * continuous
    # ... while the paper's law, sampled at 1 kHz, chatters.
    assert runs["fine_motion_sliding_1khz"]["torque_variation_Nm"] > 100 * continuous


@pytest.mark.slow
def test_report_states_each_claim_and_shows_the_figures(quick):
    out, summary = quick
    report = (out / "report.md").read_text()
    assert len(summary["claims"]) == 4
    for claim in summary["claims"]:
        assert claim["verdict"] in {"agrees", "partly", "disagrees"}
        assert claim["claim"] in report
        assert claim["measured"] in report
    assert "## Sensitivity" in report
    assert len(summary["sensitivity"]) == 3 * len(CONTROLLERS)
    import matplotlib.image

    for name in (
        "clearance.png",
        "tracking_z.png",
        "torques.png",
        "joint_errors.png",
        "sampled.png",
    ):
        assert f"]({name})" in report
        pixels = matplotlib.image.imread(out / name)
        assert pixels.shape[0] > 200
        assert pixels.shape[1] > 400
        assert pixels[..., :3].std() > 0.05  # not a blank image


def test_sampled_sliding_mode_law():
    stab = fm.SampledSlidingModeStabilizer(10.0, 50.0, 10.0, 1e-3)
    assert stab.boundary_layer == pytest.approx(0.1)
    phi, phi_dot = np.array([0.001]), np.array([0.02])
    state = np.array([0.015, -3.0])  # phi_dot and u one period ago
    u, rate = stab.evaluate(phi, phi_dot, state)
    d_hat = (0.02 - 0.015) / 1e-3 - (-3.0)
    s = (0.02 + 10 * 0.001) / 0.1
    expected = -10 * 0.02 - 50 * s - d_hat
    assert u[0] == pytest.approx(expected)
    np.testing.assert_allclose(rate, (np.array([0.02, expected]) - state) / 1e-3)
    # One Euler step of a period stores the new values exactly.
    np.testing.assert_allclose(state + 1e-3 * rate, [0.02, expected])
    big = stab.evaluate(phi, np.array([5.0]), np.array([0.0, 0.0]))[0]
    assert big[0] == pytest.approx(-10 * 5.0 - 50.0 - 50.0)  # d_hat clipped to b
    assert stab.initial_state(1).shape == (2,)
    assert stab.describe()["name"] == "sampled_sliding_mode"
    with pytest.raises(fm.ConfigError, match=r"loop_gain must be in \(0, 1\]"):
        fm.SampledSlidingModeStabilizer(10, 50, 10, 1e-3, loop_gain=2.0)
    with pytest.raises(fm.ConfigError, match=r"compensation must be in \[0, 1\]"):
        fm.SampledSlidingModeStabilizer(10, 50, 10, 1e-3, compensation=1.5)
    with pytest.raises(fm.ConfigError, match="period must be finite and > 0"):
        fm.SampledSlidingModeStabilizer(10, 50, 10, 0.0)


def test_scenario_round_trip_and_errors():
    s = PaperScenario(elbow="up", control_period=2e-3)
    assert PaperScenario.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    with pytest.raises(fm.ConfigError, match="elbow must be 'down' or 'up'"):
        PaperScenario(elbow="sideways")
    with pytest.raises(fm.ConfigError, match=r"plant must be one of \('pinocchio', 'mujoco'\)"):
        PaperScenario(plant="bullet")
    assert PaperScenario.from_dict(PaperScenario(plant="mujoco").to_dict()).plant == "mujoco"


@pytest.fixture(scope="module")
def quick_on_mujoco(tmp_path_factory):
    from finemotion.cli import main

    out = tmp_path_factory.mktemp("mujoco")
    assert main(["reproduce", "--quick", "--plant", "mujoco", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text()), (out / "report.md").read_text()


@pytest.mark.slow
def test_reproduce_on_mujoco_gives_the_same_table_but_for_what_contact_changes(
    quick, quick_on_mujoco
):
    _, pinocchio = quick
    mujoco, report = quick_on_mujoco
    assert mujoco["scenario"]["plant"] == "mujoco"
    assert pinocchio["scenario"]["plant"] == "pinocchio"
    assert [c["verdict"] for c in mujoco["claims"]] == [c["verdict"] for c in pinocchio["claims"]]
    for a, b in zip(pinocchio["sensitivity"], mujoco["sensitivity"], strict=True):
        assert (a["variant"], a["controller"]) == (b["variant"], b["controller"])
        assert (a["contact"], a["success"], a["status"]) == (
            b["contact"],
            b["success"],
            b["status"],
        )
    for name, a in pinocchio["runs"].items():
        b = mujoco["runs"][name]
        if a["first_contact_s"] is None:
            # No contact, nothing differs but rounding (the paper's law sampled at 1 kHz
            # chatters, and its rounding differences grow to micrometres).
            tolerance = 1e-4 if name == "fine_motion_sliding_1khz" else 1e-9
            assert b["first_contact_s"] is None
            assert b["max_contact_force_N"] == 0.0
            assert b["max_abs_phi_m"] == pytest.approx(a["max_abs_phi_m"], abs=tolerance)
        else:
            # The baselines hit the mirror at the same instant; on MuJoCo it pushes back.
            assert b["first_contact_s"] == pytest.approx(a["first_contact_s"], abs=1e-5)
            assert a["max_contact_force_N"] == 0.0
            assert b["max_contact_force_N"] > 50.0
            assert b["max_penetration_m"] < a["max_penetration_m"]
    slotine = pinocchio["runs"]["slotine_li"], mujoco["runs"]["slotine_li"]
    assert slotine[0]["max_penetration_m"] > 10e-3  # through thin air
    assert slotine[1]["max_penetration_m"] < 1e-3  # against the MuJoCo mirror
    assert "| max contact force [N] |" in report


def test_reproduce_cli_rejects_an_unknown_plant(capsys):
    from finemotion.cli import main

    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--plant", "bullet"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --plant: invalid choice: 'bullet'" in err
    assert "pinocchio" in err.split("choose from")[1]
    assert "mujoco" in err.split("choose from")[1]
