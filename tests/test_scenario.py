"""Scenario files: validation with clear errors, the shipped examples, ``finemotion run``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import finemotion as fm
from finemotion.cli import main
from finemotion.scenario import list_scenarios, load_scenario, parse_scenario, run_scenario

MINIMAL = {
    "name": "t",
    "duration": 0.5,
    "robot": {"paper_arm": True, "q_guess": [-0.88, 1.67]},
    "surface": {"kind": "plane", "point": [1.2, 0, 0], "normal": [-1, 0, 0], "clearance": 0.001},
    "path": {"kind": "slide", "start": [1.199, 0, -0.2], "direction": [0, 0, 1], "speed": 0.16},
}


def variant(**sections):
    data = json.loads(json.dumps(MINIMAL))
    for section, changes in sections.items():
        if section == "top":
            data.update(changes)
        elif changes is None:
            data.pop(section)
        else:
            data.setdefault(section, {}).update(changes)
    return data


def test_defaults_are_filled_in():
    s = parse_scenario(MINIMAL)
    assert s.name == "t"
    assert s.section("")["dt"] == 5e-4
    assert s.section("stabilizer")["kind"] == "sampled_sliding_mode"
    assert s.section("truth")["mass_scale"] == 1.0
    assert s.section("")["controllers"] == ["fine_motion", "slotine_li", "computed_torque"]


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            variant(surface={"radious": 1.0}),
            r"unknown key 'radious' in \[surface\]; allowed: .*radius",
        ),
        (variant(top={"duraton": 1.0}), r"unknown key 'duraton' in top level"),
        (variant(wheels={"n": 4}), r"unknown section \[wheels\]; sections are"),
        (variant(path=None), r"missing section \[path\]"),
        (
            variant(top={"name": "t", "duration": "long"}),
            r"top level key 'duration' must be a number > 0, got 'long'",
        ),
        (
            variant(surface={"clearance": -0.001}),
            r"\[surface\] key 'clearance' must be a number >= 0, got -0.001",
        ),
        (
            variant(surface={"kind": "torus"}),
            r"kind must be one of plane, sphere, cylinder, wave, got 'torus'",
        ),
        (variant(surface={"kind": "sphere"}), r"kind 'sphere' needs key 'center'"),
        (
            variant(path={"kind": "helix"}),
            r"\[path\] kind for a plane must be one of slide, raster, got 'helix'",
        ),
        (variant(path={"speed": 0}), r"\[path\] key 'speed' must be a number > 0, got 0"),
        (variant(surface={"normal": [0, 1]}), r"key 'normal' must be a list of 3 numbers"),
        (variant(gains={"poles": [-1, 2]}), r"'poles' must be two negative numbers"),
        (variant(gains={"multiplier": "true"}), r"multiplier must be 'estimate' or 'initial'"),
        (
            variant(top={"controllers": ["pid_only"]}),
            r"'controllers' must be a list of fine_motion, slotine_li",
        ),
        (
            variant(stabilizer={"kind": "magic"}),
            r"\[stabilizer\] kind must be one of sampled_sliding_mode",
        ),
        (
            variant(robot={"example": "ur5"}),
            r"exactly one of 'example', 'urdf' or 'paper_arm = true'",
        ),
        (
            variant(top={"control_period": "often"}),
            r"'control_period' must be a number > 0 \[s\], or \"continuous\", got 'often'",
        ),
        (
            variant(start={"off": "far"}),
            r"\[start\] key 'off' must be a number, got 'far'",
        ),
        (
            variant(truth={"link_scales": [1.0, 0.0]}),
            r"\[truth\] key 'link_scales' must be a list of numbers > 0",
        ),
        (
            variant(top={"plant": "bullet"}),
            r"top level key 'plant' must be one of pinocchio, mujoco, got 'bullet'",
        ),
        (
            variant(top={"control_period": 7e-4}),
            r"control_period \(0.0007\) must be a whole multiple of dt",
        ),
    ],
)
def test_every_mistake_names_the_key_the_value_and_what_is_allowed(data, message):
    with pytest.raises(fm.ConfigError, match=message):
        parse_scenario(data)


def test_file_errors(tmp_path):
    with pytest.raises(fm.ConfigError, match="scenario file not found"):
        load_scenario(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(fm.ConfigError, match="not valid TOML"):
        load_scenario(bad)


def test_shipped_scenarios_are_listed_and_valid(capsys):
    names = set(list_scenarios())
    assert names >= {
        "paper_mirror",
        "paper_unknown_camera",
        "ur5_dome_camera",
        "panda_pillar_nozzle",
        "ur5_wavy_panel",
    }
    for path in list_scenarios().values():
        assert load_scenario(path).name == path.stem
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in names:
        assert name in out


@pytest.mark.slow
def test_run_a_scenario_file(tmp_path, capsys):
    scenario = tmp_path / "short.toml"
    text = list_scenarios()["paper_mirror"].read_text().replace("duration = 3.0", "duration = 0.6")
    scenario.write_text(text)
    assert main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert set(summary["runs"]) == {"fine_motion", "slotine_li", "computed_torque"}
    fine = summary["runs"]["fine_motion"]
    assert fine["status"] == "completed"
    assert fine["first_contact_s"] is None
    assert fine["max_abs_phi_m"] < 1e-3
    assert summary["runs"]["computed_torque"]["first_contact_s"] is not None
    assert (tmp_path / "out" / "clearance.png").is_file()
    assert (tmp_path / "out" / "animation.html").stat().st_size > 500_000
    assert "| fine_motion | none |" in (tmp_path / "out" / "report.md").read_text()
    assert "computed_torque" in capsys.readouterr().out


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["ur5_dome_camera", "panda_pillar_nozzle", "ur5_wavy_panel", "paper_unknown_camera"]
)
def test_shipped_tasks_keep_the_tool_on_the_growth_surface(name, tmp_path):
    from finemotion.scenario import run_scenario

    text = list_scenarios()[name].read_text()
    short = tmp_path / f"{name}.toml"
    short.write_text(
        text.replace("duration = 4.0", "duration = 1.0").replace("duration = 3.0", "duration = 1.0")
    )
    scenario = load_scenario(short)
    summary = run_scenario(scenario, tmp_path / "out")
    fine = summary["runs"]["fine_motion"]
    assert fine["status"] == "completed"
    assert fine["first_contact_s"] is None
    assert fine["max_abs_phi_m"] < 0.5 * scenario.section("surface")["clearance"]


@pytest.mark.slow
def test_plant_key_switches_a_scenario_to_mujoco_with_the_object_as_a_body(tmp_path):
    shipped = list_scenarios()["paper_mirror"].read_text()
    runs = {}
    for plant in ("pinocchio", "mujoco"):
        path = tmp_path / f"{plant}.toml"
        text = shipped.replace("duration = 3.0", f'duration = 0.3\nplant = "{plant}"')
        path.write_text(text + "\n[outputs]\nfigures = false\nanimation = false\n")
        scenario = load_scenario(path)
        assert scenario.section("")["plant"] == plant
        runs[plant] = run_scenario(scenario, tmp_path / plant)["runs"]
    for name in ("fine_motion", "slotine_li", "computed_torque"):
        assert runs["mujoco"][name]["status"] == "completed"
    # The fine-motion run never touches: both engines give the same run.
    fine = runs["pinocchio"]["fine_motion"], runs["mujoco"]["fine_motion"]
    assert fine[0]["first_contact_s"] is None
    assert fine[1]["first_contact_s"] is None
    assert fine[1]["max_abs_phi_m"] == pytest.approx(fine[0]["max_abs_phi_m"], rel=1e-9)
    assert fine[1]["max_contact_force_N"] == 0.0
    # Computed torque hits the mirror: MuJoCo pushes back, Pinocchio lets it through.
    hit = runs["pinocchio"]["computed_torque"], runs["mujoco"]["computed_torque"]
    assert hit[0]["first_contact_s"] is not None
    assert hit[1]["first_contact_s"] == pytest.approx(hit[0]["first_contact_s"], abs=1e-5)
    assert hit[0]["max_contact_force_N"] == 0.0
    assert hit[1]["max_contact_force_N"] > 50.0
    assert hit[1]["max_penetration_m"] < hit[0]["max_penetration_m"]
    report = (tmp_path / "mujoco" / "report.md").read_text()
    assert "max contact force [N]" in report
    assert "Plant: mujoco." in report


def test_start_moves_along_and_off_the_growth_surface():
    from finemotion.scenario import build

    base = build(parse_scenario(MINIMAL))
    moved = build(parse_scenario(variant(start={"along": -0.05, "off": 2e-4})))
    robot, constraint = base.robot, base.constraint
    x0, x1 = robot.tool_position(base.q0), robot.tool_position(moved.q0)
    # The slide runs along +Z on the plane x = 1.2: 5 cm behind, 0.2 mm further from the mirror.
    np.testing.assert_allclose(x1 - x0, [-2e-4, 0.0, -0.05], atol=1e-9)
    assert constraint.phi(moved.q0)[0] == pytest.approx(2e-4, abs=1e-12)
    assert constraint.phi(base.q0)[0] == pytest.approx(0.0, abs=1e-12)
    assert (
        parse_scenario(variant(top={"control_period": "continuous"})).section("")["control_period"]
        is None
    )
