"""``finemotion reproduce``: the paper's study file end to end, its claims, and its cleanup."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

import finemotion as fm
from finemotion.cli import main
from finemotion.studies.paper import CONTROLLERS, MAIN_VARIANTS, QUICK_VARIANTS


def rows_of(summary):
    return {(r["variant"], r["controller"]): r for r in summary["runs"]}


@pytest.fixture(scope="module")
def full(reproduction):
    return reproduction


@pytest.mark.slow
def test_summary_has_every_run_and_assumption(full):
    out, printed = full
    summary = json.loads((out / "summary.json").read_text())
    assert printed == summary
    rows = rows_of(summary)
    study = fm.studies.paper_study()
    assert set(CONTROLLERS) < set(study.controllers)  # the claims' five, and super-twisting
    assert set(rows) == {(v, c) for v in study.variants for c in study.controllers}
    assert len(rows) == 12 * 6
    # Beyond the paper: the super-twisting stabilizer holds the band in the main variants.
    for variant in ("nominal", "sampled 1 ms", "sampled 2 ms"):
        row = rows[(variant, "fine_motion_super_twisting")]
        assert row["success"], (variant, row["reason"])
        assert row["band_error_m"] < 2.5e-4  # its designed bound on phi, 2.5e-3 / nu
    assert summary["study"] == "paper_study"
    scenario = summary["scenario"]
    assert scenario["surface"]["point"] == [1.2, 0.0, 0.0]
    assert scenario["model"] == {"mass_scale": 0.9, "inertia_scale": 0.9}
    assert scenario["robot"]["q_guess"] == [-0.88, 1.67]
    assert scenario[""]["control_period"] is None  # the paper's continuous control
    assert summary["variants"]["sampled 2 ms"] == {"control_period": 2e-3}
    assert summary["settle_time_s"] == 0.5
    assert summary["band_m"] == 0.001
    for row in rows.values():
        assert row["status"] == "completed"
        assert row["settle_time_s"] == 0.5
        assert row["band_m"] == 0.001
        assert row["rms_torque_Nm"] > 0.0
    assert "NaN" not in (out / "summary.json").read_text()


@pytest.mark.slow
def test_baselines_touch_and_fine_motion_with_sliding_mode_does_not(full):
    _, summary = full
    rows = rows_of(summary)
    for baseline in ("computed_torque", "slotine_li"):
        row = rows[("nominal", baseline)]
        assert row["contact"] is True
        assert row["max_penetration_m"] > 0.0
        assert row["success"] is False
        assert row["reason"].startswith("the tool touched the object at")
    sliding = rows[("nominal", "fine_motion_sliding")]
    assert sliding["contact"] is False
    assert sliding["max_penetration_m"] == 0.0
    assert sliding["band_error_m"] <= 1e-3
    assert sliding["success"] is True


@pytest.mark.slow
def test_sampled_stabilizer_keeps_the_band_with_smooth_torques(full):
    _, summary = full
    rows = rows_of(summary)
    continuous = rows[("nominal", "fine_motion_sliding")]["torque_variation_Nm"]
    for variant in ("sampled 1 ms", "sampled 2 ms"):
        row = rows[(variant, "fine_motion_sampled_sliding")]
        assert row["success"] is True
        assert row["max_abs_phi_m"] <= 1e-3
        # The held torque's steps add about 1-2 % over the continuous run's variation ...
        assert row["torque_variation_Nm"] <= 1.03 * continuous
    # ... while the paper's law, sampled at 1 kHz, chatters and leaves the band.
    chattering = rows[("sampled 1 ms", "fine_motion_sliding")]
    assert chattering["torque_variation_Nm"] > 100 * continuous
    assert chattering["success"] is False


@pytest.mark.slow
def test_report_states_each_claim_and_shows_the_figures(full):
    out, summary = full
    report = (out / "report.md").read_text()
    # The paper, cited by its title (no authors, venue or year: the text gives none).
    assert "The paper: *Adaptive Control for Robot Manipulators Executing Fine Motion Tasks*." in (
        report
    )
    assert [c["verdict"] for c in summary["claims"]] == ["partly", "partly", "agrees", "partly"]
    for claim in summary["claims"]:
        assert claim["claim"] in report
        assert claim["measured"] in report
    assert "## Sensitivity" in report
    sensitivity = report.split("## Sensitivity")[1].split("##")[0]
    assert sum(line.startswith("| ") for line in sensitivity.splitlines()) == 1 + 12 * 6
    for row in summary["runs"]:
        verdict = "success" if row["success"] else f"fail: {row['reason']}"
        assert f"| {row['variant']} | {row['controller']} | {verdict} |" in report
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
    assert (out / "animation.html").stat().st_size > 500_000
    assert (out / "animation.png").is_file()  # Chromium and Playwright are installed here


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


def test_the_paper_study_file_and_its_quick_grid():
    full = fm.studies.paper_study()
    assert list(full.controllers) == [*CONTROLLERS, "fine_motion_super_twisting"]
    assert list(full.variants)[:3] == list(MAIN_VARIANTS)
    assert full.samples == 12
    quick = fm.studies.paper_study(quick=True)
    assert list(quick.variants) == list(QUICK_VARIANTS)
    assert fm.studies.paper_study(plant="mujoco").scenario.section("")["plant"] == "mujoco"
    with pytest.raises(fm.ConfigError, match="key 'plant' must be one of pinocchio, mujoco"):
        fm.studies.paper_study(plant="bullet")
    with pytest.raises(fm.ConfigError, match="'sampled 5 ms' is not a variant"):
        full.select_variants(["sampled 5 ms"])
    lacking = dataclasses.replace(
        full, controllers={"computed_torque": full.controllers["computed_torque"]}
    )
    with pytest.raises(fm.ConfigError, match="lacks slotine_li, fine_motion_baumgarte"):
        fm.studies.reproduce("unused", study=lacking)


@pytest.mark.slow
def test_reproduce_judges_diverged_and_indefinite_runs_as_failures(tmp_path):
    base = fm.studies.paper_study(quick=True).with_changes({"duration": 0.6})
    controllers = dict(base.controllers)
    controllers["computed_torque"] = {
        "controller": "computed_torque",
        "set": {"gains.poles": [-1e9, -1.1e9]},
    }
    controllers["fine_motion_baumgarte"] = {
        "controller": "fine_motion",
        "set": {"stabilizer.kind": "baumgarte", "gains.Gamma": 2e4},
    }
    # (A settle time past the duration, whose band error would never be measured, is refused
    # at load: tests/test_studies.py.)
    broken = dataclasses.replace(base, controllers=controllers)
    summary = fm.studies.reproduce(tmp_path, study=broken, progress=False, workers=2)
    rows = rows_of(summary)
    report = (tmp_path / "report.md").read_text()
    for variant in QUICK_VARIANTS:
        diverged = rows[(variant, "computed_torque")]
        assert diverged["status"] == "diverged"
        assert diverged["success"] is False
        indefinite = rows[(variant, "fine_motion_baumgarte")]
        assert indefinite["status"] == "indefinite_model"
        assert indefinite["success"] is False
        for row in (diverged, indefinite):
            assert f"| {variant} | {row['controller']} | fail: the run did not complete" in report
    claim = summary["claims"][0]  # computed torque's: a diverged run proves no collision
    assert rows[("nominal", "computed_torque")]["contact"] is False
    assert claim["verdict"] == "disagrees"
    assert claim["measured"] == "the run did not complete (diverged) and touched nothing before"
    assert "NaN" not in (tmp_path / "summary.json").read_text()


@pytest.mark.slow
def test_a_killed_reproduce_leaves_no_process(tmp_path):
    command = [shutil.which("finemotion") or str(Path(sys.executable).with_name("finemotion"))]
    process = subprocess.Popen(
        [*command, "reproduce", "--quick", "--workers", "2", "--out", str(tmp_path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + 60
    children: list[psutil.Process] = []
    while time.monotonic() < deadline:
        children = parent.children(recursive=True)
        workers = [c for c in children if "resource_tracker" not in " ".join(c.cmdline())]
        if len(workers) >= 2:
            break
        assert process.poll() is None, "reproduce ended before it could be killed"
        time.sleep(0.05)
    assert len(children) >= 3  # two pool workers and multiprocessing's resource tracker
    time.sleep(1.0)  # the workers are inside their runs
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    _, alive = psutil.wait_procs(children, timeout=10)
    assert alive == [], f"left running after a killed reproduce: {alive}"


@pytest.mark.slow
def test_reproduce_on_mujoco_gives_the_same_table_but_for_what_contact_changes(
    full, mujoco_reproduction
):
    _, pinocchio = full
    out, mujoco = mujoco_reproduction
    report = (out / "report.md").read_text()
    assert mujoco["scenario"][""]["plant"] == "mujoco"
    assert pinocchio["scenario"][""]["plant"] == "pinocchio"
    assert [c["verdict"] for c in mujoco["claims"]] == [c["verdict"] for c in pinocchio["claims"]]
    on_mujoco = rows_of(mujoco)
    controllers = (*CONTROLLERS, "fine_motion_super_twisting")
    assert set(on_mujoco) == {(v, c) for v in QUICK_VARIANTS for c in controllers}
    for key, b in on_mujoco.items():
        a = rows_of(pinocchio)[key]
        assert (a["contact"], a["success"], a["status"]) == (
            b["contact"],
            b["success"],
            b["status"],
        )
        if not a["contact"]:
            assert b["max_contact_force_N"] == 0.0
            # No contact, nothing differs but rounding; the paper's law sampled at 1 and 2 ms
            # chatters, and its rounding differences grow (0.5 mm at 2 ms): compared by
            # outcome only (above).
            if not (key[1] == "fine_motion_sliding" and key[0].startswith("sampled")):
                assert b["max_abs_phi_m"] == pytest.approx(a["max_abs_phi_m"], abs=1e-9)
        else:
            # The baselines hit the mirror at the same instant; on MuJoCo it pushes back.
            assert b["first_contact_s"] == pytest.approx(a["first_contact_s"], abs=1e-5)
            assert a["max_contact_force_N"] == 0.0
            assert b["max_contact_force_N"] > (50.0 if key[0] in MAIN_VARIANTS else 10.0)
            assert b["max_penetration_m"] < a["max_penetration_m"]
    slotine = rows_of(pinocchio)[("nominal", "slotine_li")], on_mujoco[("nominal", "slotine_li")]
    assert slotine[0]["max_penetration_m"] > 10e-3  # through thin air
    assert slotine[1]["max_penetration_m"] < 1e-3  # against the MuJoCo mirror
    assert "| max contact force [N] |" in report


def test_reproduce_cli_rejects_an_unknown_plant(capsys):
    with pytest.raises(SystemExit) as info:
        main(["reproduce", "--plant", "bullet"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "argument --plant: invalid choice: 'bullet'" in err
    assert "pinocchio" in err.split("choose from")[1]
    assert "mujoco" in err.split("choose from")[1]
