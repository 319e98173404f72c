"""The command line: ``finemotion info``, ``bench`` and ``run``, in-process and installed."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO

import finemotion as fm
from finemotion.cli import main
from finemotion.errors import MissingMeshWarning


def test_info_prints_the_paper_arm(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "planar_2dof" in out
    assert "joint1 [-3.14, 3.14], joint2 [-3.14, 3.14]" in out
    assert "joint1: 10 kg, joint2: 7 kg" in out
    assert "p = 22 (10 per body + 2 viscous), 8 identifiable (6 rigid-body + 2 viscous)" in out
    assert "tool" in out


def test_info_json_for_an_example_robot(capsys):
    assert main(["info", "--robot", "panda", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["nq"] == 7
    assert info["num_parameters"] == 77
    assert info["base_parameters"] == info["base_parameters_rigid_body"] + 7
    assert info["tool_frame"] == "panda_hand_tcp"
    assert sorted(info["locked_joints"]) == ["panda_finger_joint1", "panda_finger_joint2"]
    assert info["total_mass_kg"] == pytest.approx(sum(info["masses_kg"].values()))


def test_info_locks_the_mimic_fingers_of_a_urdf(capsys):
    urdf = str(fm.urdf_file("awkward_arm.urdf"))
    assert main(["info", "--urdf", urdf]) == 2
    assert "finger_2_joint" in capsys.readouterr().err  # a mimic joint, refused until locked
    lock = ["--lock", "finger_1_joint=0.01", "--lock", "finger_2_joint"]
    assert main(["info", "--urdf", urdf, *lock, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["locked_joints"] == {"finger_1_joint": 0.01, "finger_2_joint": 0.01}
    assert (info["nq"], info["nv"]) == (7, 6)  # the flange's continuous joint: nq != nv
    assert info["joint_limits"]["flange_roll"] == "continuous"
    assert info["joint_limits"]["wrist_bend"] == [-2.8, 2.8]
    assert info["tool_frame"] == "tool0"
    assert main(["info", "--urdf", urdf, "--lock", "finger_1_joint=open"]) == 2
    assert "--lock takes JOINT or JOINT=POSITION" in capsys.readouterr().err


def test_info_errors_name_the_options(capsys):
    assert main(["info", "--robot", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown example robot 'nope'" in err
    assert "ur5" in err
    assert main(["info", "--urdf", "missing.urdf"]) == 2
    assert "URDF file not found: 'missing.urdf'" in capsys.readouterr().err


def test_info_indexes_limits_by_joint_and_says_why_the_tool_frame(capsys):
    # Kinova has continuous joints (nq = 9, nv = 6): each limit belongs to its own joint.
    assert main(["info", "--robot", "kinova"]) == 0
    out = capsys.readouterr().out
    assert (
        "joints         j2s6s200_joint_1 continuous, j2s6s200_joint_2 [0.82, 5.46], "
        "j2s6s200_joint_3 [0.332, 5.95], j2s6s200_joint_4 continuous, "
        "j2s6s200_joint_5 [0.524, 5.76], j2s6s200_joint_6 continuous\n"
    ) in out
    assert (
        "tool frame     j2s6s200_end_effector  (default: the tool-like frame after the last "
        "actuated joint 'j2s6s200_joint_6')"
    ) in out
    assert "reference      0, 3.142, 3.142, 0, 3.142, 0 (one angle per joint)" in out
    assert main(["info", "--robot", "kinova", "--tool-frame", "j2s6s200_link_6", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["tool_frame"] == "j2s6s200_link_6"
    assert info["tool_frame_reason"] == "given"
    assert info["joint_limits"]["j2s6s200_joint_1"] == "continuous"
    assert info["joint_limits"]["j2s6s200_joint_5"] == pytest.approx([0.5235987756, 5.7595865316])
    assert len(info["reference_posture"]) == info["nv"] == 6


def test_info_on_a_urdf_without_a_tool_frame_uses_the_end_of_the_chain(capsys):
    from helpers import PAPER_URDF

    assert main(["info", "--urdf", str(PAPER_URDF), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["tool_frame"] == "tool"
    assert info["tool_frame_reason"].startswith("default: the tool-like frame")
    assert info["joint_limits"] == {
        "joint1": [-3.141592653589793, 3.141592653589793],
        "joint2": [-3.141592653589793, 3.141592653589793],
    }


def test_bench_json_reports_every_call_beside_pinocchio(capsys):
    assert main(["bench", "--json", "--robots", "paper_arm", "--min-time", "0.002"]) == 0
    results = json.loads(capsys.readouterr().out)
    entry = results["robots"]["paper_arm"]
    calls = {
        k: v for k, v in entry.items() if isinstance(v, dict) and k not in ("compiled", "hardware")
    }
    assert set(calls) == {
        "regressor",
        "slotine_li_regressor",
        "slotine_li_regressor_kernel",
        "mass_matrix",
        "control_step",
        "plant_step",
    }
    for timing in calls.values():
        assert timing["us"] > 0.0
        assert timing["pinocchio_us"] > 0.0
        assert timing["ratio"] == pytest.approx(timing["us"] / timing["pinocchio_us"])
    assert entry["step_us"] == pytest.approx(
        calls["control_step"]["us"] + calls["plant_step"]["us"]
    )
    assert entry["step_ratio"] == pytest.approx(entry["step_us"] / entry["pinocchio_floor_us"])
    assert entry["real_time_factor"] > 0.0
    # The compiled step beside the Python one, against the same floors.
    compiled = entry["compiled"]
    for name in ("control_step", "plant_step"):
        assert compiled[name]["pinocchio_us"] > 0.0
        assert compiled[name]["ratio"] == pytest.approx(
            compiled[name]["us"] / compiled[name]["pinocchio_us"]
        )
    assert compiled["step_us"] == pytest.approx(
        compiled["control_step"]["us"] + compiled["plant_step"]["us"]
    )
    assert compiled["real_time_factor"] > 0.0
    assert compiled["continuous_real_time_factor"] > 0.0
    # The same run through the hardware preset: its cost is the ratio of the two run times.
    for run in (entry, compiled):
        hardware = run["hardware"]
        assert hardware["preset"] == "panda"
        assert hardware["status"] in fm.STATUSES
        if hardware["status"] == "completed":
            ratio = run["real_time_factor"] / hardware["real_time_factor"]
            assert hardware["cost"] == pytest.approx(ratio)
        else:  # a run that ended early measures no cost
            assert hardware["cost"] is None
    assert entry["continuous_real_time_factor"] > 0.0
    assert results["step_backend"].startswith("compiled: ")


def test_bench_table(capsys):
    assert main(["bench", "--robots", "ur5", "--min-time", "0.002"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in lines if line.startswith("ur5") and "real-time" not in line]
    assert [row[1] for row in rows] == [
        "regressor",
        "slotine_li_regressor",
        "slotine_li_regressor_kernel",
        "mass_matrix",
        "control_step",
        "plant_step",
    ]
    for row in rows:
        assert float(row[4]) == pytest.approx(float(row[2]) / float(row[3]), rel=0.02)
    assert any("real-time factor" in line for line in lines)


def test_console_script_is_installed():
    beside_python = Path(sys.executable).with_name("finemotion")
    exe = str(beside_python) if beside_python.exists() else shutil.which("finemotion")
    assert exe is not None, "the finemotion console script is missing: pip install -e ."
    done = subprocess.run([exe, "info", "--json"], capture_output=True, text=True, check=True)
    assert json.loads(done.stdout)["joints"] == ["joint1", "joint2"]


def test_run_draws_an_arm_whose_mesh_is_missing(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        (REPO / "urdf" / "planar_2dof.urdf")
        .read_text()
        .replace(
            '<geometry><box size="1.0 0.05 0.05"/></geometry>',
            '<geometry><mesh filename="package://nowhere/x.stl"/></geometry>',
        )
    )
    scenario = tmp_path / "missing_mesh.toml"
    scenario.write_text(
        """name = "missing_mesh"
duration = 0.2
settle_time = 0.1
dt = 1e-3
controllers = ["computed_torque"]

[robot]
urdf = "arm.urdf"
tool_frame = "tool"
q_guess = [-0.88, 1.67]

[surface]
kind = "plane"
point = [1.2, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
clearance = 0.001

[path]
kind = "slide"
start = [1.199, 0.0, -0.2]
direction = [0.0, 0.0, 1.0]
speed = 0.16

[outputs]
figures = false
"""
    )
    out = tmp_path / "out"
    before = sorted(tmp_path.iterdir())
    with pytest.warns(MissingMeshWarning) as caught:
        code = main(["run", str(scenario), "--out", str(out), "--quiet", "--executor", "serial"])
    assert code == 0
    warned = [w.message for w in caught if isinstance(w.message, MissingMeshWarning)]
    assert len(warned) == 1
    assert warned[0].missing == ("package://nowhere/x.stl",)
    assert warned[0].fallback == "primitives between the joint frames"
    assert sorted(p.name for p in out.iterdir()) == ["animation.html", "report.md", "summary.json"]
    page = (out / "animation.html").read_text()
    assert "MeshCat.Viewer" in page
    assert "/robots/computed_torque/visuals/link_1_0" in "".join(
        base64.b64decode(c).decode("latin-1")
        for c in json.loads(re.search(r"var commands = (\[.*?\]);", page, re.S).group(1))
    )
    assert json.loads((out / "summary.json").read_text())["runs"][0]["status"] == "completed"
    assert sorted(tmp_path.iterdir()) == sorted([*before, out])  # nothing written elsewhere


def test_run_and_campaign_exit_1_when_no_run_completed_and_still_write_the_rows(
    tmp_path, monkeypatch, capsys
):
    from finemotion.studies import runner

    def refuse(scenario, kind):
        raise fm.ConfigError(f"{kind} refused here", name="controller")

    monkeypatch.setattr(runner, "_simulate", refuse)  # every run a row with status "error"
    out = tmp_path / "run"
    assert main(["run", "paper_mirror", "--out", str(out), "--quiet", "--executor", "serial"]) == 1
    said = capsys.readouterr().err.strip().splitlines()
    assert said == [
        f"finemotion: error: no run completed (3 runs: 3 error); the rows are in {out}/summary.json"
    ]
    runs = json.loads((out / "summary.json").read_text())["runs"]
    assert [r["status"] for r in runs] == ["error"] * 3
    assert "computed_torque refused here" in runs[2]["message"]
    campaign = tmp_path / "c.toml"
    campaign.write_text(
        'name = "c"\nscenario = "paper_mirror"\nsamples = 2\nseed = 1\n'
        '[vary]\n"truth.payload_mass" = { uniform = [0.0, 0.5] }\n'
    )
    folder = tmp_path / "campaign"
    args = ["campaign", str(campaign), "--out", str(folder), "--quiet", "--no-figures"]
    assert main([*args, "--executor", "serial", "--format", "csv"]) == 1
    err = capsys.readouterr().err
    assert f"no run completed (6 runs: 6 error); the rows are in {folder}/results.csv" in err
    assert (folder / "results.csv").is_file()
    assert len((folder / "rows.jsonl").read_text().splitlines()) == 1 + 6
    assert not (folder / ".finemotion.lock").exists()  # released when the command ended
