"""The arm zoo: every fixed-base arm example-robot-data ships, and finemotion's awkward URDF,
on one standard table task with no gains given (docs: Arm zoo)."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest
from helpers import FRICTION, REPO
from quoting import same_output

import finemotion as fm
from finemotion.studies.zoo import (
    ADAPTATION_VARIANTS,
    ZOO_ARMS,
    ZOO_TASK,
    adaptation_table,
    run_zoo,
    zoo_table,
    zoo_toml,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

PAGE = (REPO / "docs" / "zoo.md").read_text()


def between(text: str, marker: str) -> str:
    return text.split(f"<!-- {marker} -->\n", 1)[1].split(f"<!-- end {marker} -->", 1)[0]


@pytest.fixture(scope="module")
def zoo_rows():
    return run_zoo(executor="local")


def test_the_zoo_has_every_fixed_base_arm_and_files_without_gains():
    names = [arm.name for arm in ZOO_ARMS]
    for needed in ("ur3", "ur5", "ur10", "panda", "kinova", "z1", "xarm7", "bravo7_no_ee"):
        assert needed in names
    assert "so100" in names  # its URDF is fixed-base (example-robot-data adds a free-flyer)
    assert "awkward_arm" in names
    for arm in ZOO_ARMS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", fm.UnmodelledFrictionWarning)
            text = zoo_toml(arm)
        # The z1's and the xArm's URDFs give Coulomb friction; loading says it is ignored.
        assert [type(w.message) for w in caught] == (
            [fm.UnmodelledFrictionWarning] if arm.name in FRICTION else []
        )
        data = tomllib.loads(text)
        assert "gains" not in data
        assert "stabilizer" not in data
        assert data["control_period"] == 1e-3
        assert data["duration"] == 1.5
        assert data["surface"]["clearance"] == 0.002
        assert data["model"] == {"mass_scale": 0.9, "inertia_scale": 0.9}
        assert data["truth"] == {"payload_mass": 0.3}
        assert 0.1 <= 0.08 * (1.5 - 0.5 * 0.3) <= 0.15  # a 10-15 cm slide at 0.08 m/s


@pytest.mark.slow
@pytest.mark.numerics
def test_every_zoo_arm_does_the_task_with_the_designed_gains(zoo_rows):
    rows = {(r["arm"], r["controller"]): r for r in zoo_rows}
    assert len(rows) == 3 * len(ZOO_ARMS)
    for arm in ZOO_ARMS:
        fine = rows[(arm.name, "fine_motion")]
        assert fine["status"] == "completed", (arm.name, fine["message"])
        assert fine["contact"] is False, arm.name
        assert fine["success"] is True, (arm.name, fine["reason"])
        # The issue asks for 0.5 mm; the largest measured is 1.4 um (bravo7, awkward_arm).
        assert fine["band_error_m"] <= 3e-6, (arm.name, fine["band_error_m"])
        for baseline in ("slotine_li", "computed_torque"):
            row = rows[(arm.name, baseline)]
            assert row["status"] == "completed", (arm.name, baseline, row["message"])
        assert ZOO_TASK["band"] == 5e-4
    # The page's table is the one these runs give, and so is what its text says of it.
    same_output(between(PAGE, "zoo table"), zoo_table(zoo_rows), "docs/zoo.md's zoo table")
    fine = max(rows[(a.name, "fine_motion")]["band_error_m"] for a in ZOO_ARMS)
    ct = max(rows[(a.name, "computed_torque")]["band_error_m"] for a in ZOO_ARMS)
    touched = sum(rows[(a.name, "slotine_li")]["contact"] for a in ZOO_ARMS)
    assert "stays within 1.4 um of the growth surface" in PAGE
    assert fine < 1.4e-6
    words = ["no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"]
    assert f"touches it on\n{words[touched]} of the ten arms" in PAGE
    assert f"stays within {1e3 * ct:.2f} mm" in PAGE


@pytest.mark.slow
def test_the_adaptation_defaults_are_the_ones_the_zoo_supports():
    rows = run_zoo(variants=ADAPTATION_VARIANTS, executor="local")
    by = {(r["arm"], r["variant"]): r for r in rows}
    for arm in ZOO_ARMS:
        for variant in ("designed", "no projection", "multiplier initial"):
            row = by[(arm.name, variant)]
            assert row["status"] == "completed", (arm.name, variant, row["message"])
            assert row["contact"] is False
    # A uniform Gamma does not carry over: the Kinova and the awkward arm lose the model.
    for name in ("kinova", "awkward_arm"):
        assert by[(name, "uniform Gamma 0.5, no projection")]["status"] == "indefinite_model"
        assert by[(name, "uniform Gamma 0.5")]["status"] == "diverged"
    same_output(
        between(PAGE, "adaptation table"), adaptation_table(rows), "docs/zoo.md's adaptation table"
    )


@pytest.mark.slow
def test_a_zoo_file_runs_from_the_command_line(tmp_path):
    """The awkward arm's scenario as a file, `finemotion run` on it: a missing mesh, a
    continuous joint and a mimic finger (locked) in one URDF, no gains."""
    arm = next(a for a in ZOO_ARMS if a.name == "awkward_arm")
    data = tomllib.loads(zoo_toml(arm))
    data["outputs"] = {"figures": True, "animation": True}
    text = zoo_toml(arm).replace(
        "[outputs]\nfigures = false\nanimation = false",
        "[outputs]\nfigures = true\nanimation = true",
    )
    assert tomllib.loads(text) == data
    scenario = tmp_path / "zoo_awkward_arm.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "finemotion", "run", str(scenario), "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    assert "MissingMeshWarning" in done.stderr
    assert "upper_arm.stl" in done.stderr
    for name in ("summary.json", "report.md", "clearance.png", "animation.html"):
        assert (out / name).is_file(), name
    report = (out / "report.md").read_text()
    assert "| fine_motion | Kd " in report
    assert "| Kd, Gamma, alpha, lambda_d, stabilizer |" in report
    assert fm.studies.load_study(scenario).name == "zoo_awkward_arm"
