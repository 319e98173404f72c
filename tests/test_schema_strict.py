"""A study file means what it says or is refused before any work (issue 26's probes).

Each probe is a change to a shipped file that used to load and then be ignored, fail every
run, or raise a raw traceback; each must be a typed error whose message names the bad key or
value and what is allowed: at load for what the file writes, before any run for what it
draws or what depends on the arm.
"""

from __future__ import annotations

import copy

import pytest

import finemotion as fm
from finemotion.studies import list_studies, load_study, parse_scenario, parse_study, run_study
from finemotion.studies.build import build_path, build_stabilizer, build_surface
from finemotion.studies.files import read_toml
from finemotion.studies.schema import (
    PATH_KEYS,
    PATH_KINDS,
    STABILIZER_KEYS,
    SURFACE_KEYS,
    Scenario,
)

SLIDE = "panda_table_slide"


def changed(name: str, section: str | None = None, **keys) -> dict:
    data = copy.deepcopy(read_toml(list_studies()[name]))
    (data if section is None else data.setdefault(section, {})).update(keys)
    return data


def refused(data: dict, match: str, name: str = SLIDE) -> fm.ConfigError:
    with pytest.raises(fm.ConfigError, match=match) as info:
        parse_study(data, source=list_studies()[name])
    return info.value


def refused_before_any_run(data: dict, match: str, name: str, monkeypatch) -> fm.ConfigError:
    """Read (what is drawn is not checked then), and refused by the runner before any run."""
    study = parse_study(data, source=list_studies()[name])

    def no_run(*args, **kwargs):
        raise AssertionError("a run started")

    monkeypatch.setattr(fm.studies.runner, "simulate", no_run)
    with pytest.raises(fm.ConfigError, match=match) as info:
        run_study(study, executor="serial", progress=False)
    return info.value


@pytest.mark.parametrize(
    ("section", "keys", "match"),
    [
        ("stabilizer", {"a": 5.0}, r"key 'a' needs a kind: .* takes only delay_periods, "
         r"compensation; give kind = 'sampled_sliding_mode' or 'baumgarte' or 'sliding_mode'"),
        ("stabilizer", {"b": 5.0}, r"\[stabilizer\] key 'b' needs a kind"),
        ("stabilizer", {"boundary_layer": 0.1}, r"give kind = 'sliding_mode' to set"),
        ("stabilizer", {"kp": 5.0}, r"give kind = 'pid' to set 'kp'"),
        ("stabilizer", {"kind": "pid", "a": 5.0},
         r"key 'a' does not apply to kind 'pid', which takes: kind, kp, ki, kd"),
        ("stabilizer", {"kind": "sampled_sliding_mode", "period": 2e-3},
         r"'period' is the sampled sliding mode's period under continuous control; under "
         r"sampled control \(control_period = 0.001 s\)"),
        ("surface", {"radius": 0.3},
         r"\[surface\] key 'radius' does not apply to kind 'plane', which takes: kind, "
         r"clearance, point, normal; 'radius' is a key of kind sphere, cylinder"),
        ("path", {"lines": 3}, r"\[path\] key 'lines' does not apply to kind 'slide', which "
         r"takes: kind, speed, start, direction, ramp_time; 'lines' is a key of kind raster"),
        ("path", {"pitch": 0.1}, r"'pitch' is a key of kind helix"),
    ],
)  # fmt: skip
def test_a_key_that_does_not_apply_to_the_kind_is_refused(section, keys, match):
    error = refused(changed(SLIDE, section, **keys), match)
    assert error.name in keys


@pytest.mark.parametrize(
    ("section", "keys", "match"),
    [
        ("surface", {"normal": [0.0, 0.0, 0.0]}, r"\[surface\] key 'normal' must be a direction"
         r": 3 numbers, each in \[-1000, 1000\], not all zero, got \[0.0, 0.0, 0.0\]"),
        ("path", {"direction": [0.0, 0.0, 0.0]}, r"\[path\] key 'direction' must be a direction"),
        ("path", {"direction": [0.0, 0.0, 1.0]}, r"\[path\] direction .* is normal to the plane"),
        ("surface", {"point": [1e300, 0.0, 0.0]},
         r"'point' must be a list of 3 coordinates, each in \[-1000, 1000\] \[m\], got \[1e\+300"),
        ("path", {"start": [0.0, 1e300, 0.0]}, r"'start' must be a list of 3 coordinates"),
        (None, {"control_period": 1e12}, r"'control_period' must be a number > 0 and <= 1000"),
        (None, {"control_period": 2.0}, r"the control period cannot exceed the duration"),
        (None, {"dt": 1e-10, "control_period": 1.5e-10, "duration": 1e-9},
         r"control_period \(1.5e-10 s\) must be a whole multiple of dt \(1e-10 s\).*relative"),
        ("surface", {"clearance": 0.0}, r"'clearance' must be a length > 0 and <= 1000 \[m\]"),
        ("truth", {"mass_scale": 1.8e308}, r"'mass_scale' must be a factor in \[1e-6, 1e6\]"),
        ("truth", {"inertia_scale": 1e30}, r"'inertia_scale' must be a factor in \[1e-6, 1e6\]"),
        ("gains", {"Kd": True}, r"'Kd' must be a number > 0 or a list of them, got True"),
        ("gains", {"Kd": "50"}, r"'Kd' must be a number > 0 or a list of them, got '50'"),
        (None, {"dt": True}, r"'dt' must be a number > 0"),
        ("robot", {"q_guess": [0.0] * 2_000}, r"'q_guess' must be a list of numbers, each in"),
        ("robot", {"q_guess": [0.0] * 2_000_000}, r"more than 100,000 values, lists and tables"),
    ],
)  # fmt: skip
def test_every_number_and_direction_is_checked_at_load(section, keys, match):
    data = changed(SLIDE, section, **keys) if section else {**changed(SLIDE), **keys}
    error = refused(data, match)
    assert len(str(error)) < 500  # values shown in short


def test_a_drawn_value_out_of_range_is_refused_naming_the_distribution(monkeypatch):
    data = changed("paper_claim", "vary", **{"truth.payload_mass": {"uniform": [-0.5, 1.0]}})
    data["samples"] = 20
    refused(
        data,
        r"\[vary\] 'truth.payload_mass' = \{'uniform': \[-0.5, 1.0\]\} can draw -0.5, which "
        r"\[truth\] key 'payload_mass' refuses: it must be a mass in \[0, 1000\] \[kg\]",
        "paper_claim",
    )
    data["vary"]["truth.payload_mass"] = {"normal": [0.5, 0.2]}  # mean - 6 std < 0
    refused(data, r"can draw -0.7\d* \(a normal is checked over mean \+- 6 std\)", "paper_claim")
    data["vary"]["truth.payload_mass"] = {"normal": [0.5, 0.05]}
    assert parse_study(data, source=list_studies()["paper_claim"]).samples == 20
    data["vary"]["surface.radius"] = {"uniform": [0.1, 0.2]}  # a plane has no radius
    refused_before_any_run(
        data,
        r"condition 0, .*key 'radius' does not apply to kind 'plane'",
        "paper_claim",
        monkeypatch,
    )
    # A draw of one value per moving body is checked on the arm's number of them.
    data = changed("paper_claim", "vary", **{"truth.link_scales": {"uniform": [0.0, 1.0],
                                                                  "size": "links"}})  # fmt: skip
    data["samples"] = 2
    refused_before_any_run(
        data, r"'truth.link_scales' .* can draw \[0.0, 0.0\], which", "paper_claim", monkeypatch
    )


def test_every_condition_is_checked_not_only_the_first(monkeypatch):
    periods = {"choice": [1e-3, 1e-3, 1e-3, 2e-3, 7e-4]}  # 0.7 ms: not a multiple of dt
    data = changed("paper_claim", "vary", control_period=periods)
    data["samples"] = 40
    error = refused_before_any_run(
        data,
        r"condition \d+, .*control_period \(0.0007 s\) must be a whole multiple",
        "paper_claim",
        monkeypatch,
    )
    assert "drawn: control_period = 0.0007 from [vary]" in str(error)
    assert "condition 0," not in str(error)


def test_nesting_is_bounded_at_read_and_on_a_mapping(tmp_path):
    deep = {}
    table = deep
    for _ in range(600):
        table["x"] = {}
        table = table["x"]
    refused({**changed(SLIDE), "robot": deep}, r"nested more than 32 deep")
    nested: list = [0.0]
    for _ in range(40):
        nested = [nested]
    with pytest.raises(fm.ConfigError, match="nested more than 32 deep"):
        parse_scenario({**changed(SLIDE), "path": {"start": nested}})
    text = list_studies()[SLIDE].read_text()
    for nested in ("[" * 600 + "]" * 600, "{a = " * 600 + "1" + "}" * 600):
        path = tmp_path / "deep.toml"
        path.write_text(text + f"\n[outputs]\nfigures = {nested}\n")
        with pytest.raises(fm.ConfigError, match="nested"):
            load_study(path)
    path.write_text(text + "\n[outputs" + ".x" * 600 + "]\n")
    with pytest.raises(fm.ConfigError, match="nested more than 32 deep"):
        load_study(path)


def test_each_kind_reads_every_key_it_holds():
    """The kind tables match the factory: every key a kind holds is read when it is built."""

    class Reads(dict):
        def __init__(self, items):
            super().__init__(items)
            self.read = set()

        def __getitem__(self, key):
            self.read.add(key)
            return super().__getitem__(key)

    examples = {
        "plane": {"point": [0, 0, 0.33], "normal": [0, 0, 1]},
        "sphere": {"center": [0.45, 0.1, 0.0], "radius": 0.25},
        "cylinder": {"point": [0.5, 0, 0], "axis": [0, 0, 1], "radius": 0.08},
        "wave": {"amplitude": 0.02, "wavelength_x": 0.4, "wavelength_y": 0.6},
    }
    paths = {
        "slide": {"start": [0.5, 0.0, 0.3], "direction": [0, 1, 0]},
        "raster": {"origin": [0.5, 0, 0.3], "along": [1, 0, 0], "length": 0.1, "width": 0.05,
                   "lines": 3},
        "arc": {"directions": [[0, 0, 1], [0, 1, 0]]},
        "arcs": {"directions": [[0, 0, 1], [0, 1, 0], [1, 0, 0]]},
        "helix": {},
    }  # fmt: skip
    base = changed(SLIDE)
    for surface, kinds in PATH_KINDS.items():
        for path in kinds:
            data = {**base, "surface": {"kind": surface, "clearance": 0.01, **examples[surface]},
                    "path": {"kind": path, "speed": 0.1, **paths[path]}}  # fmt: skip
            v = parse_scenario(data).values
            assert set(v["surface"]) == {"kind", "clearance", *SURFACE_KEYS[surface]}
            assert set(v["path"]) == {"kind", "speed", *PATH_KEYS[path]}
            s, p = Reads(v["surface"]), Reads(v["path"])
            build_path({"surface": s, "path": p}, build_surface(s))
            assert s.read == set(v["surface"]), (surface, path)
            assert p.read == set(v["path"]), (surface, path)
    for kind in STABILIZER_KEYS:
        for period in ("continuous", 1e-3):
            stabilizer = {} if kind is None else {"kind": kind}
            if kind is None:
                stabilizer["compensation"] = 0.5  # an option: the designed one is built
            scenario = parse_scenario({**base, "control_period": period, "stabilizer": stabilizer})
            v = scenario.values
            reads = Reads(v["stabilizer"])
            build_stabilizer(Scenario({**v, "stabilizer": reads}, scenario.raw, scenario.source))
            assert reads.read == set(v["stabilizer"]), (kind, period)
            assert ("period" in v["stabilizer"]) == (kind == "sampled_sliding_mode" and
                                                     period == "continuous")  # fmt: skip


def test_degenerate_urdfs_are_refused(tmp_path):
    fixed = tmp_path / "fixed.urdf"
    fixed.write_text(
        '<robot name="fixed_only"><link name="base"/><link name="tool"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<joint name="j" type="fixed"><parent link="base"/><child link="tool"/></joint></robot>'
    )
    with pytest.raises(fm.ModelLoadError, match=r"has no actuated joint \(joints: j \(fixed\)\)"):
        fm.Robot.from_urdf(fixed)
    with pytest.raises(fm.ModelLoadError, match=r"no actuated joint .*locked: joint1, joint2"):
        fm.Robot.from_urdf(
            fm.urdf_file("planar_2dof.urdf"), "tool", locked_joints={"joint1": 0.0, "joint2": 0.0}
        )
    text = fm.urdf_file("planar_2dof.urdf").read_text()
    inverted = tmp_path / "inverted.urdf"
    start = text.index('lower="') + len('lower="')
    lower = text[start : text.index('"', start)]
    upper_at = text.index('upper="', start) + len('upper="')
    upper = text[upper_at : text.index('"', upper_at)]
    inverted.write_text(
        text[:start] + upper + text[start + len(lower) : upper_at] + lower
        + text[upper_at + len(upper) :]
    )  # fmt: skip
    assert float(upper) > float(lower)  # so the swapped file is inverted
    with pytest.raises(fm.NonPhysicalModelError, match="lower position limit must not exceed"):
        fm.Robot.from_urdf(inverted, "tool")


def test_overflowing_scales_are_named_where_they_arise():
    with pytest.raises(fm.ConfigError, match=r"mass_scale = 1e\+300 .* non-finite") as info:
        fm.paper_arm().perturbed(mass_scale=1e300, link_scales=[1e10, 1.0])
    assert info.value.name == "mass_scale"


def test_a_derived_file_may_change_a_kind_and_hears_of_the_new_kind_only():
    # paper_mirror's surface is a plane (point, normal) and its path a slide (start, ...):
    # a study that makes the surface a sphere is told what a sphere's path needs, not that
    # the plane's 'point' does not apply.
    sphere = {"kind": "sphere", "center": [1.5, 0.0, 0.0], "radius": 0.3, "clearance": 0.001}
    with pytest.raises(fm.ConfigError, match="kind for a sphere must be one of arc, arcs"):
        parse_study({"scenario": "paper_mirror", "surface": sphere})
    with pytest.raises(fm.ConfigError, match="kind 'raster' needs key 'origin'") as info:
        load_study("paper_mirror").with_changes({"path.kind": "raster"})
    assert "start" not in str(info.value)
    # The keys common to every kind carry over: the clearance stays the base's.
    from finemotion.studies.schema import apply_changes

    raw = apply_changes(load_study("paper_mirror").scenario.raw, {"surface.kind": "sphere"})
    assert raw["surface"] == {"kind": "sphere", "clearance": 0.001}


def test_a_controller_named_twice_is_refused():
    with pytest.raises(fm.ConfigError, match="a list of distinct fine_motion"):
        load_study("paper_mirror").with_changes({"controllers": ["fine_motion", "fine_motion"]})
