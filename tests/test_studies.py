"""Study files: the one schema, its errors, the shipped studies, ``finemotion run``, the verdict."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from helpers import study as shipped_study

import finemotion as fm
from finemotion.cli import main
from finemotion.studies import list_studies, load_study, parse_scenario, parse_study

MINIMAL = {
    "name": "t",
    "duration": 1.0,
    "robot": {"paper_arm": True, "q_guess": [-0.88, 1.67]},
    "surface": {"kind": "plane", "point": [1.2, 0, 0], "normal": [-1, 0, 0], "clearance": 0.001},
    "path": {"kind": "slide", "start": [1.199, 0, -0.2], "direction": [0, 0, 1], "speed": 0.16},
}


RASTER = {
    "kind": "raster",
    "speed": 0.1,
    "origin": [1.199, 0.0, -0.2],
    "along": [0.0, 0.0, 1.0],
    "length": 0.1,
    "width": 0.05,
    "lines": 3,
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


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# ---------------------------------------------------------------- the schema


def test_defaults_are_filled_in():
    s = parse_scenario(MINIMAL)
    assert s.name == "t"
    assert s.section("")["dt"] == 5e-4
    assert s.section("")["settle_time"] == 0.5
    assert s.band == 0.001  # the clearance
    assert s.section("stabilizer")["kind"] is None  # designed by the controller
    assert s.section("gains")["Kd"] is None
    assert s.section("gains")["physically_consistent"] is True
    assert s.section("truth")["mass_scale"] == 1.0
    assert s.section("model")["mass_scale"] == 1.0
    assert s.section("")["controllers"] == ["fine_motion", "slotine_li", "computed_torque"]
    study = parse_study(MINIMAL)
    assert study.samples == 1
    assert list(study.controllers) == ["fine_motion", "slotine_li", "computed_torque"]
    assert [r.variant for r in study.runs()] == ["nominal"] * 3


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
            r"top level key 'duration' must be a number > 0 and <= 1000 \[s\], got 'long'",
        ),
        (variant(top={"duration": 3e6}), r"'duration' must be a number > 0 and <= 1000"),
        (variant(top={"duration": 2**70}), r"'duration' must be a number > 0 and <= 1000"),
        (variant(top={"dt": 1e-300}), r"duration / dt = 1e\+300 steps exceeds the bound"),
        (
            variant(surface={"clearance": -0.001}),
            r"\[surface\] key 'clearance' must be a length > 0 and <= 1000 \[m\], got -0.001",
        ),
        (
            variant(surface={"kind": "torus"}),
            r"\[surface\] key 'kind' must be one of plane, sphere, cylinder, wave, got 'torus'",
        ),
        (
            {**variant(), "surface": {"kind": "sphere", "radius": 0.3, "clearance": 0.001}},
            r"kind 'sphere' needs key 'center'",
        ),
        (
            variant(surface={"kind": "sphere"}),
            r"key 'point' does not apply to kind 'sphere', which takes: kind, clearance, center, "
            r"radius; 'point' is a key of kind plane, cylinder",
        ),
        (
            variant(path={"kind": "helix"}),
            r"\[path\] kind for a plane must be one of slide, raster, got 'helix'",
        ),
        (
            variant(path={"speed": 0}),
            r"\[path\] key 'speed' must be a speed > 0 and <= 100 \[m/s\], got 0",
        ),
        (
            variant(surface={"normal": [0, 1]}),
            r"key 'normal' must be a direction: 3 numbers, each in \[-1000, 1000\], not all zero",
        ),
        (variant(gains={"poles": [-1, 2]}), r"'poles' must be two negative numbers"),
        (
            variant(gains={"multiplier": "true"}),
            r"\[gains\] key 'multiplier' must be 'estimate' or 'initial'",
        ),
        (
            variant(top={"controllers": ["pid_only"]}),
            r"'controllers' must be a list of distinct fine_motion, slotine_li",
        ),
        (
            variant(stabilizer={"kind": "magic"}),
            r"\[stabilizer\] key 'kind' must be one of sampled_sliding_mode",
        ),
        (
            variant(robot={"example": "ur5"}),
            r"exactly one of 'example', 'urdf' or 'paper_arm = true'",
        ),
        (
            variant(top={"control_period": "often"}),
            r"'control_period' must be a number > 0 and <= 1000 \[s\], or \"continuous\", "
            r"got 'often'",
        ),
        (
            variant(start={"off": "far"}),
            r"\[start\] key 'off' must be a number in \[-1000, 1000\] \[m\], got 'far'",
        ),
        (
            variant(truth={"link_scales": [1.0, 0.0]}),
            r"\[truth\] key 'link_scales' must be a list of factors, each in \[1e-6, 1e6\]",
        ),
        (
            variant(top={"plant": "bullet"}),
            r"top level key 'plant' must be one of pinocchio, mujoco, got 'bullet'",
        ),
        (
            variant(top={"control_period": 7e-4}),
            r"control_period \(0.0007 s\) must be a whole multiple of dt",
        ),
        (
            variant(truth={"push": [5.0, 0, 0], "push_start": 1.0, "push_end": 0.5}),
            r"\[truth\] push_end \(0.5 s\) must be after push_start \(1.0 s\)",
        ),
        (
            {**variant(), "path": {**RASTER, "lines": 10**9}},
            r"\[path\] key 'lines' must be an integer from 2",
        ),
        (variant(top={"settle_time": -1.0}), r"'settle_time' must be a time in \[0, 1000\] \[s\]"),
        (variant(top={"name": "../up"}), r"'name' must be a plain folder name"),
    ],
)
def test_every_mistake_names_the_key_the_value_and_what_is_allowed(data, message):
    with pytest.raises(fm.ConfigError, match=message):
        parse_study(data)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"robot": {"q_guess": [-0.88, 1.67, 0.0]}}, r"\[robot\] 'q_guess' has 3 entries"),
        ({"start": {"offset": [0.1]}}, r"\[start\] 'offset' has 1 entries; planar_2dof needs 2"),
        ({"gains": {"Kd": [50.0, 10.0, 1.0]}}, r"\[gains\] 'Kd' has 3 entries"),
        ({"truth": {"link_scales": [1.0]}}, r"\[truth\] 'link_scales' has 1 entries"),
    ],
)
def test_sizes_that_do_not_fit_the_arm_are_refused_before_any_run(changes, message, monkeypatch):
    study = parse_study(variant(**changes))  # reading loads no arm: nothing to refuse yet
    with pytest.raises(fm.ConfigError, match=message):
        fm.studies.build_setup(study.scenario)
    refused_before_any_run(study, message, monkeypatch)


def refused_before_any_run(study, message, monkeypatch, error=fm.ConfigError):
    def no_run(*args, **kwargs):
        raise AssertionError("a run started")

    monkeypatch.setattr(fm.studies.runner, "simulate", no_run)
    with pytest.raises(error, match=message):
        fm.studies.run_study(study, executor="serial", progress=False)


def test_reading_a_study_loads_no_arm(monkeypatch):
    from finemotion.studies import arms

    def no_arm(*args, **kwargs):
        raise AssertionError("an arm was loaded")

    monkeypatch.setattr(arms, "_robot", no_arm)
    for name in list_studies():
        study = load_study(name)
        study.fingerprint("x")
        assert study.scenario.values["robot"]  # the scenario is there, its arm is not


def test_file_errors(tmp_path):
    with pytest.raises(fm.ConfigError, match="neither a file nor a shipped study; the shipped"):
        load_study(tmp_path / "none.toml")
    bad = write(tmp_path, "bad.toml", "name = \n")
    with pytest.raises(fm.ConfigError, match="not valid TOML"):
        load_study(bad)
    latin = tmp_path / "latin.toml"
    latin.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    with pytest.raises(fm.ConfigError, match="not UTF-8 text"):
        load_study(latin)
    with pytest.raises(fm.ConfigError, match="paper_mirror"):
        load_study("paper_mirrror")


def test_campaign_and_scenario_share_the_schema(tmp_path):
    path = write(
        tmp_path,
        "c.toml",
        'name = "c"\nscenario = "paper_mirror"\nsamples = 2\n'
        "[set]\nduration = 0.4\nsettle_time = 0.2\n"
        '[vary]\ntruth.link_scales = { uniform = [0.9, 1.1], size = "links" }\n'
        "[truth]\npayload_mass = 0.2\n",
    )
    campaign = load_study(path)
    assert campaign.drawn
    assert campaign.scenario.section("truth")["payload_mass"] == 0.2  # own section, merged
    assert campaign.scenario.section("")["duration"] == 0.4
    assert campaign.scenario.section("path")["speed"] == 0.16  # from the base
    assert len(campaign.condition(0)["truth.link_scales"]) == 2  # nested TOML keys flattened
    with pytest.raises(fm.ConfigError, match=r"'samples' needs a \[vary\] table"):
        parse_study({**MINIMAL, "samples": 3})
    with pytest.raises(fm.ConfigError, match=r"\[vary\] .* or \[variants\], not both"):
        parse_study(
            {
                **MINIMAL,
                "samples": 2,
                "vary": {"truth.mass_scale": {"uniform": [1, 2]}},
                "variants": {"a": {}},
            }
        )


def test_shipped_studies_are_listed_and_valid(capsys):
    scenarios, campaigns = list_studies("scenario"), list_studies("campaign")
    assert set(scenarios) >= {
        "paper_mirror",
        "paper_study",
        "paper_unknown_camera",
        "ur5_dome_camera",
        "panda_pillar_nozzle",
        "ur5_wavy_panel",
    }
    assert set(campaigns) >= {"paper_claim", "paper_claim_continuous"}
    for name, path in {**scenarios, **campaigns}.items():
        assert load_study(path).name == name
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in (*scenarios, *campaigns):
        assert name in out
    with pytest.raises(fm.ConfigError, match="kind must be 'scenario', 'campaign' or None"):
        list_studies("notebook")


def test_wave_surface_and_its_slide_are_the_analytic_geometry():
    wave = fm.WaveSurface(amplitude=0.02, wavelength_x=0.4, wavelength_y=0.6, height=0.1)
    kx, ky = 2 * math.pi / 0.4, 2 * math.pi / 0.6
    x = np.array([0.31, -0.17, 0.25])
    value, gradient, hessian = wave.evaluate(x)
    assert value[0] == pytest.approx(0.25 - 0.1 - 0.02 * math.sin(kx * 0.31) * math.cos(ky * -0.17))
    h = 1e-6
    for i in range(3):
        e = np.eye(3)[i] * h
        fd = (wave.evaluate(x + e)[0] - wave.evaluate(x - e)[0]) / (2 * h)
        assert gradient[0, i] == pytest.approx(fd[0], abs=1e-8)
        fd_g = (wave.evaluate(x + e)[1] - wave.evaluate(x - e)[1]) / (2 * h)
        np.testing.assert_allclose(hessian[0, i], fd_g[0], atol=1e-6)
    path = fm.slide_on_wave(wave, 0.005, [0.45, -0.15, 0.0], [0.3, 1.0, 0.2], speed=0.1)
    for t in (0.3, 1.7):
        sample = path.evaluate(t)
        assert wave.evaluate(sample.x)[0][0] == pytest.approx(0.005, abs=1e-15)
        fd = (path.evaluate(t + 1e-5).x - path.evaluate(t - 1e-5).x) / 2e-5
        np.testing.assert_allclose(sample.xd, fd, atol=1e-9)
        fd = (path.evaluate(t + 1e-5).xdd - path.evaluate(t - 1e-5).xdd) / 2e-5
        np.testing.assert_allclose(sample.xddd, fd, atol=1e-7)
        assert sample.xd[:2] @ [1.0, -0.3] == pytest.approx(0.0, abs=1e-15)  # horizontal line
    with pytest.raises(fm.ConfigError, match="must not be vertical"):
        fm.slide_on_wave(wave, 0.005, [0, 0, 0], [0, 0, 1], speed=0.1)


def test_start_moves_along_and_off_the_growth_surface():
    base = fm.studies.build_setup(parse_scenario(MINIMAL))
    moved = fm.studies.build_setup(parse_scenario(variant(start={"along": -0.05, "off": 2e-4})))
    robot, task = base.nominal, base.task
    x0, x1 = robot.tool_position(base.q0), robot.tool_position(moved.q0)
    # The slide runs along +Z on the plane x = 1.2: 5 cm behind, 0.2 mm further from the mirror.
    np.testing.assert_allclose(x1 - x0, [-2e-4, 0.0, -0.05], atol=1e-9)
    assert task.phi(moved.q0)[0] == pytest.approx(2e-4, abs=1e-12)
    assert task.phi(base.q0)[0] == pytest.approx(0.0, abs=1e-12)
    assert (
        parse_scenario(variant(top={"control_period": "continuous"})).section("")["control_period"]
        is None
    )


def test_model_and_truth_scale_the_nominal_arm():
    setup = fm.studies.build_setup(
        parse_scenario(variant(model={"mass_scale": 0.9}, truth={"inertia_scale": 1.2}))
    )
    nominal = setup.nominal.parameters
    assert setup.model.parameters[0] == pytest.approx(0.9 * nominal[0])  # mass of link 1
    assert setup.true_arm.parameters[0] == pytest.approx(nominal[0])
    assert setup.true_arm.total_mass == pytest.approx(setup.nominal.total_mass)
    assert setup.model.total_mass == pytest.approx(0.9 * setup.nominal.total_mass)


# ---------------------------------------------------------------- finemotion run


BROKEN = """
name = "broken"
description = "one good run, one that diverges, one whose model turns indefinite"
scenario = "paper_mirror"
settle_time = 0.1
# 0.3 s: the tool, started about 90 mm behind, has not caught up with its 11 mm of path yet;
# the bound is stated, so that the good run is judged on the band.
tracking_bound = 0.2

[set]
duration = 0.3
dt = 1e-3
control_period = 1e-3

[outputs]
animation = false

[controllers.good]
controller = "fine_motion"

[controllers.diverging]
controller = "computed_torque"
set = {{ "gains.poles" = [-1e9, -1.1e9] }}

[controllers.indefinite]
controller = "fine_motion"
set = {{ "gains.Gamma" = 2e4, "stabilizer.kind" = "sliding_mode" }}

[variants.settled]

[variants.unsettled]
settle_time = {unsettled}
"""


@pytest.mark.slow
def test_run_says_no_for_a_diverged_and_an_indefinite_run(tmp_path, capsys):
    path = write(tmp_path, "broken.toml", BROKEN.format(unsettled=0.2))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--workers", "2"]) == 0
    summary = json.loads((out / "summary.json").read_text())  # strict JSON: no NaN in it
    rows = {(r["variant"], r["controller"]): r for r in summary["runs"]}
    good = rows[("settled", "good")]
    assert good["success"] is True
    assert good["contact"] is False
    assert good["band_error_m"] < 1e-3
    diverged = rows[("settled", "diverging")]
    assert diverged["status"] == "diverged"
    assert diverged["success"] is False
    assert "did not complete (diverged)" in diverged["reason"]
    indefinite = rows[("settled", "indefinite")]
    assert indefinite["status"] == "indefinite_model"
    assert indefinite["success"] is False
    # The same good run, judged from 0.2 s on: a later settle time, a smaller band error.
    later = rows[("unsettled", "good")]
    assert later["success"] is True
    assert later["settle_time_s"] == 0.2
    assert later["band_error_m"] <= good["band_error_m"]
    assert later["tracking_error_m"] <= good["tracking_error_m"]
    assert [r["successes"] for r in summary["rates"]] == [2, 0, 0]
    report = (out / "report.md").read_text()
    assert "| settled | good | success |" in report
    assert "| settled | diverging | fail: the run did not complete (diverged)" in report
    assert "| settled | indefinite | fail: the run did not complete (indefinite_model)" in report
    assert "| unsettled | good | success |" in report
    assert "![clearance.png](clearance.png)" in report
    printed = capsys.readouterr().out
    assert "settled/good" in printed
    assert "fail (the run did not complete (diverged)" in printed
    assert "NaN" not in (out / "summary.json").read_text()


def test_a_settle_time_the_run_never_reaches_is_refused_before_any_work(tmp_path, capsys):
    path = write(tmp_path, "broken.toml", BROKEN.format(unsettled=1.0))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 2
    error = capsys.readouterr().err
    assert "settle_time (1 s) must be shorter than the duration (0.3 s)" in error
    assert not out.exists()  # refused before any work: nothing written


@pytest.mark.slow
def test_run_a_shipped_scenario_file(tmp_path, capsys):
    scenario = tmp_path / "short.toml"
    text = list_studies()["paper_mirror"].read_text().replace("duration = 3.0", "duration = 1.2")
    scenario.write_text(text)
    assert main(["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    rows = {r["controller"]: r for r in summary["runs"]}
    assert set(rows) == {"fine_motion", "slotine_li", "computed_torque"}
    fine = rows["fine_motion"]
    assert fine["status"] == "completed"
    assert fine["success"] is True
    assert fine["first_contact_s"] is None
    assert fine["max_abs_phi_m"] < 1e-3
    assert rows["computed_torque"]["first_contact_s"] is not None
    assert rows["computed_torque"]["success"] is False
    assert (tmp_path / "out" / "clearance.png").is_file()
    assert (tmp_path / "out" / "animation.html").stat().st_size > 500_000
    assert (
        "| nominal | fine_motion | success | none |" in (tmp_path / "out" / "report.md").read_text()
    )
    assert "computed_torque" in capsys.readouterr().out


def test_run_errors_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "no_such_scenario"]) == 2
    err = capsys.readouterr().err
    assert "is neither a file nor a shipped study; the shipped ones are:" in err
    assert "paper_mirror" in err
    existing = write(tmp_path, "taken", "a file")
    assert main(["run", "paper_mirror", "--out", str(existing)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert main(["run", "paper_mirror", "--out", "/proc/finemotion-results"]) == 2
    assert "cannot be written to" in capsys.readouterr().err
    assert main(["run", "paper_claim"]) == 2
    assert "run it with `finemotion campaign`" in capsys.readouterr().err
    for workers in ("0", "-3", "many"):
        with pytest.raises(SystemExit) as info:
            main(["run", "paper_mirror", "--workers", workers])
        assert info.value.code == 2
        assert "argument --workers: must be an integer >= 1" in capsys.readouterr().err
    with pytest.raises(fm.ConfigError, match="workers must be an integer >= 1"):
        fm.studies.run_study(parse_study(MINIMAL), max_workers=0)
    assert sorted(os.listdir(tmp_path)) == ["taken"]  # nothing written by the refused commands


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["ur5_dome_camera", "panda_pillar_nozzle", "ur5_wavy_panel", "paper_unknown_camera"]
)
def test_shipped_tasks_keep_the_tool_on_the_growth_surface(name):
    # 1.5 s for the paper arm: its path is then long enough for its start behind.
    study = shipped_study(name, duration=1.5 if name.startswith("paper") else 1.0)
    result = fm.studies.run_one(study, "fine_motion")
    # On its path from 0.5 s on (the paper arm starts 0.1 rad behind its desired posture),
    # and on the growth surface from the start.
    outcome = result.outcome(settle_time=0.5)
    assert outcome.success, outcome.reason
    clearance = study.scenario.clearance
    assert result.max_band_error(after=0.0) < 0.5 * clearance


@pytest.mark.slow
def test_plant_key_switches_a_scenario_to_mujoco_with_the_object_as_a_body():
    rows = {}
    for plant in ("pinocchio", "mujoco"):
        study = shipped_study("paper_mirror", duration=0.3, plant=plant, settle_time=0.0)
        assert study.scenario.section("")["plant"] == plant
        result = fm.studies.run_study(study, executor="serial", progress=False)
        rows[plant] = {r["controller"]: r for r in result.rows}
    for name in ("fine_motion", "slotine_li", "computed_torque"):
        assert rows["mujoco"][name]["status"] == "completed"
    # The fine-motion run never touches: both engines give the same run.
    fine = rows["pinocchio"]["fine_motion"], rows["mujoco"]["fine_motion"]
    assert fine[0]["contact"] is False
    assert fine[1]["contact"] is False
    assert fine[1]["max_abs_phi_m"] == pytest.approx(fine[0]["max_abs_phi_m"], rel=1e-9)
    assert fine[1]["max_contact_force_N"] == 0.0
    # Computed torque hits the mirror: MuJoCo pushes back, Pinocchio lets it through.
    hit = rows["pinocchio"]["computed_torque"], rows["mujoco"]["computed_torque"]
    assert hit[0]["contact"] is True
    assert hit[1]["first_contact_s"] == pytest.approx(hit[0]["first_contact_s"], abs=1e-5)
    assert hit[0]["max_contact_force_N"] == 0.0
    assert hit[1]["max_contact_force_N"] > 50.0
    assert hit[1]["max_penetration_m"] < hit[0]["max_penetration_m"]


def test_an_arm_whose_mesh_is_missing_is_animated_with_a_fallback_after_the_results(tmp_path):
    from helpers import PAPER_URDF

    urdf = tmp_path / "arm.urdf"
    text = PAPER_URDF.read_text()
    missing = '<visual><geometry><mesh filename="package://nowhere/link2.stl"/></geometry></visual>'
    urdf.write_text(text.replace("</inertial>", "</inertial>" + missing, 1))
    scenario = tmp_path / "arm.toml"
    scenario.write_text(
        list_studies()["paper_mirror"]
        .read_text()
        .replace("paper_arm = true", 'urdf = "arm.urdf"\ntool_frame = "tool"')
        .replace("duration = 3.0", "duration = 0.2\nsettle_time = 0.1")
    )
    out = tmp_path / "out"
    with pytest.warns(fm.MissingMeshWarning, match="package://nowhere/link2.stl") as caught:
        assert (
            main(["run", str(scenario), "--out", str(out), "--executor", "serial", "--quiet"]) == 0
        )
    assert len(caught) == 1
    assert "primitives between the joint frames" in str(caught[0].message)
    assert sorted(p.name for p in out.iterdir()) == [
        "animation.html",
        "clearance.png",
        "report.md",
        "summary.json",
    ]
    rows = json.loads((out / "summary.json").read_text())["runs"]
    assert [r["status"] for r in rows] == ["completed"] * 3


# ---------------------------------------------------------------- [robot] loading keys


def _urdf_scenario(tmp_path, text=None, **robot):
    from helpers import PAPER_URDF

    (tmp_path / "arms").mkdir(exist_ok=True)
    (tmp_path / "arms" / "arm.urdf").write_text(text or PAPER_URDF.read_text())
    data = variant(robot={"paper_arm": False, "urdf": "arms/arm.urdf", **robot})
    return parse_study(data, source=tmp_path / "study.toml").scenario


def test_robot_section_locks_joints_resolves_package_dirs_and_sets_the_posture(tmp_path):
    from finemotion.studies.build import build_robot

    scenario = _urdf_scenario(
        tmp_path,
        tool_frame="tool",
        locked_joints={"joint2": 0.5},
        package_dirs=["meshes", "/abs/dir"],
        reference_posture=[0.3],
        q_guess=[-0.9],
    )
    arm = build_robot(scenario.values, scenario.source)
    assert arm.joint_names == ("joint1",)
    assert arm.locked_joints == {"joint2": 0.5}
    assert arm.package_dirs == (str(tmp_path / "meshes"), "/abs/dir")
    np.testing.assert_array_equal(arm.reference_configuration, [0.3])
    # A list of names locks them at the reference posture (mid-range: 0 here).
    listed = _urdf_scenario(tmp_path, locked_joints=["joint2"], q_guess=[-0.9])
    arm = build_robot(listed.values, listed.source)
    assert arm.locked_joints == {"joint2": 0.0}
    assert arm.tool_frame == "tool"  # no tool_frame: the end of the chain


def test_q_guess_and_reference_posture_accept_angles_on_continuous_joints(tmp_path):
    from helpers import PAPER_URDF

    text = PAPER_URDF.read_text().replace('type="revolute"', 'type="continuous"')
    angles = _urdf_scenario(
        tmp_path, text=text, q_guess=[-0.88, 1.67], reference_posture=[0.1, 0.2]
    )
    setup = fm.studies.build_setup(angles)
    assert (setup.nominal.nq, setup.nominal.nv) == (4, 2)
    np.testing.assert_allclose(
        setup.nominal.reference_configuration,
        [np.cos(0.1), np.sin(0.1), np.cos(0.2), np.sin(0.2)],
        atol=1e-15,
    )
    pairs = [np.cos(-0.88), np.sin(-0.88), np.cos(1.67), np.sin(1.67)]
    configured = fm.studies.build_setup(_urdf_scenario(tmp_path, text=text, q_guess=pairs))
    np.testing.assert_allclose(configured.q0, setup.q0, atol=1e-12)
    np.testing.assert_allclose(setup.nominal.angles(setup.q0), [-0.88, 1.67], atol=0.05)
    with pytest.raises(fm.ConfigError, match=r"\[robot\] 'q_guess' has 3 entries; .* needs 4 or 2"):
        fm.studies.build_setup(_urdf_scenario(tmp_path, text=text, q_guess=[0.0, 0.0, 0.0]))


@pytest.mark.parametrize(
    ("robot", "message"),
    [
        (
            {"locked_joints": 5},
            r"\[robot\] key 'locked_joints' must be a table of joint name = position",
        ),
        ({"locked_joints": {"joint2": "half"}}, r"key 'locked_joints' must be a table"),
        ({"package_dirs": ["ok", 3]}, r"key 'package_dirs' must be a list of directory paths"),
        ({"reference_posture": "up"}, r"key 'reference_posture' must be a list of numbers"),
        ({"reference_posture": [0.1]}, r"goes with 'example' or 'urdf', not with 'paper_arm"),
        ({"locked_joints": ["joint2"]}, r"'locked_joints' goes with 'example' or 'urdf'"),
        (
            {"paper_arm": False, "example": "ur5", "package_dirs": ["x"]},
            r"'package_dirs' goes with 'urdf' \(example robots know their own\)",
        ),
    ],
)
def test_robot_loading_keys_are_checked(robot, message):
    with pytest.raises(fm.ConfigError, match=message) as info:
        parse_study(variant(robot=robot))
    assert info.value.name in robot


def test_robot_loading_values_the_arm_refuses_are_named(tmp_path, monkeypatch):
    build = fm.studies.build_setup
    with pytest.raises(
        fm.ConfigError, match=r"\[robot\] 'reference_posture': .* shape \(2,\), got shape \(3,\)"
    ) as info:
        build(_urdf_scenario(tmp_path, reference_posture=[0.0, 0.0, 0.0]))
    assert info.value.name == "reference_posture"
    with pytest.raises(fm.ConfigError, match=r"cannot lock joint\(s\) \['elbow'\]"):
        build(_urdf_scenario(tmp_path, locked_joints={"elbow": 0.0}))
    with pytest.raises(fm.ConfigError, match=r"'reference_posture': .* must lie within"):
        build(_urdf_scenario(tmp_path, reference_posture=[4.0, 0.0]))
    mimic = parse_study(
        variant(robot={"paper_arm": False, "example": "panda", "locked_joints": {}})
    )
    refused_before_any_run(mimic, "panda_finger_joint2", monkeypatch, error=fm.MimicJointError)
