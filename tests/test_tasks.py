"""Campaigns on several scenarios ([tasks]): numbering, draws, runs, journal and report."""

from __future__ import annotations

import copy
import sys
from dataclasses import replace
from pathlib import Path

import pytest

import finemotion as fm
from finemotion.cli import main
from finemotion.hardware import hardware_preset
from finemotion.studies import load_study, parse_study, run_study, write_campaign_outputs
from finemotion.studies.report import swept_keys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

FIXTURES = Path(__file__).parent / "fixtures"

TWO_TASKS = """
name = "two"
seed = 5
[vary]
"hardware.delay_periods" = { choice = [0, 2] }
[tasks.paper]
scenario = "paper_mirror"
samples = 3
[tasks.paper.set]
duration = 0.2
dt = 1e-3
settle_time = 0.1
"hardware.preset" = "panda"
"hardware.torque_limits" = [300.0, 100.0]
"hardware.coulomb_friction" = [1.5, 0.5]
[tasks.paper.vary]
"hardware.friction_scale" = { choice = [0.0, 4.0] }
[tasks.panda]
scenario = "panda_table_slide"
samples = 2
set = { duration = 0.1, settle_time = 0.05 }
[controllers.fine_motion]
controller = "fine_motion"
[controllers.predicted]
controller = "fine_motion"
set = { "stabilizer.kind" = "sampled_sliding_mode", "stabilizer.delay_periods" = "hardware" }
"""


def two(**changes):
    data = tomllib.loads(TWO_TASKS)
    data.update(changes)
    return parse_study(data)


def test_tasks_number_their_conditions_and_draw_their_own_entries():
    campaign = two()
    assert [(t.name, t.samples, t.offset, t.links) for t in campaign.tasks] == [
        ("paper", 3, 0, 2),
        ("panda", 2, 3, 7),
    ]
    assert campaign.samples == 5
    assert campaign.conditions() == [0, 1, 2, 3, 4]
    assert set(campaign.condition(0)) == {"hardware.delay_periods", "hardware.friction_scale"}
    assert set(campaign.condition(3)) == {"hardware.delay_periods"}
    runs = list(campaign.runs())
    assert len(runs) == 10
    assert runs[0].values["task"] == "paper"
    assert runs[6].values["task"] == "panda"
    assert "task" not in runs[6].changes  # a column, not a scenario key
    assert runs[6].scenario.values["robot"]["example"] == "panda"  # parsed once, here
    # A shorter run keeps each task's first conditions and their numbers.
    short = campaign.with_samples(1)
    assert short.conditions() == [0, 3]
    assert short.condition(3) == campaign.condition(3)
    with pytest.raises(fm.ConfigError, match=r"condition 7 is in no task of 'two': 0..2 \(paper\)"):
        campaign.condition(7)
    with pytest.raises(fm.ConfigError, match=r"0..0 \(paper\), 3..3 \(panda\)"):
        fm.studies.run_one(short, "fine_motion", 1)
    assert swept_keys(campaign.tasks[0]) == ["hardware.delay_periods", "hardware.friction_scale"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"samples": 3}, "a campaign with \\[tasks\\] takes 'samples' in each task"),
        ({"tasks": {}}, r"\[tasks\] needs at least one \[tasks.NAME\] table"),
        ({"tasks": {"a": {"scenario": "paper_mirror"}}}, r"\[tasks.a\] needs 'scenario' and"),
        (
            {"tasks": {"a": {"scenario": "paper_mirror", "samples": 2, "grid": 1}}},
            r"\[tasks.a\] unknown key 'grid'; allowed: scenario, samples, set, vary",
        ),
        ({"tasks": {"a/b": {"scenario": "paper_mirror", "samples": 2}}}, "plain folder name"),
    ],
)
def test_task_errors_name_the_key_and_the_options(change, message):
    with pytest.raises(fm.ConfigError, match=message):
        two(**change)


def test_hardware_sized_for_another_arm_is_refused_before_any_run(tmp_path, capsys):
    data = tomllib.loads(TWO_TASKS)
    data["tasks"]["paper"]["set"].pop("hardware.coulomb_friction")  # the Panda's 7 levels
    campaign = parse_study(data)  # reading loads no arm
    message = (
        r"two \(task paper, condition 0, fine_motion\): \[hardware\] on planar_2dof "
        r"\(nv = 2\): coulomb_friction must have shape \(2,\), got shape \(7,\)"
    )
    with pytest.raises(fm.ConfigError, match=message):
        fm.studies.check_runs(campaign)
    with pytest.raises(fm.ConfigError, match=message):
        run_study(campaign, executor="serial", progress=False, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()  # refused before the journal
    # The command refuses it before it writes anything.
    path = tmp_path / "two.toml"
    path.write_text(TWO_TASKS.replace('"hardware.coulomb_friction" = [1.5, 0.5]\n', ""))
    out = tmp_path / "cli"
    assert main(["campaign", str(path), "--out", str(out), "--quiet"]) == 2
    assert "coulomb_friction must have shape (2,), got shape (7,)" in capsys.readouterr().err
    assert not out.exists()


def test_a_task_campaign_runs_journals_and_reports_by_task(tmp_path):
    campaign = two()
    first = run_study(campaign.with_samples(1), executor="serial", progress=False, out=tmp_path)
    table = first.table
    assert table["task"].tolist() == ["paper", "paper", "panda", "panda"]
    assert table["condition"].tolist() == [0, 0, 3, 3]
    assert "error" not in table["status"].tolist()  # every run was built and ran
    assert set(table["status"]) <= set(fm.STATUSES)
    # The rest of the conditions reuse the journal's four rows.
    whole = run_study(campaign, executor="serial", progress=False, out=tmp_path)
    assert len(whole.rows) == 10
    for key in ((0, "fine_motion"), (3, "predicted")):
        assert whole.row(key[1], key[0]) == first.row(key[1], key[0])
    written = write_campaign_outputs(whole, tmp_path, format="csv")
    assert {p.name for p in written} >= {"results.csv", "report.md", "sweeps.png"}
    report = (tmp_path / "report.md").read_text()
    assert "## Task `paper`" in report
    assert "## Task `panda`" in report
    assert "### Success rate by `hardware.friction_scale`" in report
    assert "## Tolerated levels" in report
    # The levels each controller tolerates, recomputed: >= 80 % success at that level.
    rows = whole.table.query("task == 'paper' and controller == 'fine_motion'")
    tolerated = [
        f"{v:g}" for v, at in rows.groupby("hardware.friction_scale") if at["success"].mean() >= 0.8
    ]
    cell = ", ".join(tolerated) if tolerated else "none"
    assert f"| paper | `hardware.friction_scale` | {cell} |" in report
    paper = table[table["task"] == "paper"]
    wins = int(whole.table.query("task == 'panda' and controller == 'predicted'")["success"].sum())
    assert f"| predicted | 2 | {wins} |" in report
    assert len(paper) == 2


# What each effect's sweep may turn on, alone.
EFFECT_FIELDS = {
    "delay": {"delay_periods"},
    "quantization": {"counts_per_revolution"},
    "velocity_filter": {"velocity", "velocity_cutoff"},
    "friction": {"coulomb_friction"},
    "saturation": {"torque_limits"},
    "rate_limit": {"torque_rate_limit"},
}


def test_the_shipped_realistic_campaign_sweeps_one_effect_at_a_time():
    campaign = load_study("paper_claim_realistic")
    assert campaign.samples >= 1000
    names = {t.name for t in campaign.tasks}
    assert names == {
        f"{arm}_{effect}{context}"
        for arm in ("paper", "panda")
        for effect in EFFECT_FIELDS
        for context in ("", "_alone")
    }
    _, panda_preset = hardware_preset("panda")
    off = fm.Hardware()
    for task in campaign.tasks:
        arm, _, rest = task.name.partition("_")
        effect = rest.removesuffix("_alone")
        hardware_keys = [k for k in swept_keys(task) if k.startswith("hardware.")]
        assert len(hardware_keys) == 1, task.name  # one effect at a time
        levels = next(d.params for d in task.vary if d.key == hardware_keys[0])
        drawn = [campaign.condition(task.offset + i) for i in range(task.samples)]
        assert {d[hardware_keys[0]] for d in drawn} == set(levels)  # every level is drawn
        for values in drawn[:5]:
            hardware = fm.studies.build_hardware(task.scenario.with_changes(values))
            if task.name.endswith("_alone"):
                on = (
                    set()
                    if hardware is None
                    else {f for f in off.__dict__ if getattr(hardware, f) != getattr(off, f)}
                )
                assert on <= EFFECT_FIELDS[effect], (task.name, on)
            else:  # every other effect at the preset
                assert hardware.actuator_lag == panda_preset.actuator_lag
                assert hardware.torque_noise == panda_preset.torque_noise
                if effect != "delay":
                    assert hardware.delay_periods == 1
                if effect != "quantization":
                    assert hardware.counts_per_revolution == 2**20
        if arm == "panda" and not task.name.endswith("_alone") and effect == "delay":
            # The Panda's groups run the preset itself.
            assert fm.studies.build_hardware(task.scenario) == panda_preset
    assert {"fine_motion_sliding", "fine_motion_sampled", "fine_motion_predicted_observer"} <= set(
        campaign.controllers
    )


def test_a_task_campaign_fingerprint_covers_every_task():
    base = two().fingerprint("x")

    def changed(edit):
        data = tomllib.loads(TWO_TASKS)
        edit(data["tasks"])
        return parse_study(data).fingerprint("x")

    # Another scenario change in the second task is another question.
    assert changed(lambda t: t["panda"]["set"].update(duration=0.2)) != base
    # More conditions in the first task renumber the second's: another question too.
    assert changed(lambda t: t["paper"].update(samples=4)) != base
    # More conditions in the last task keep every number: the journal's rows still answer.
    assert changed(lambda t: t["panda"].update(samples=5)) == base


def test_shared_tables_give_the_campaign_written_out():
    """The shipped file shares its groups' settings in [shared] tables; the same campaign
    with every group written out in full is the same study: the same tasks, conditions and
    fingerprint (the journal's rows and the stored table still answer it)."""
    shared = load_study("paper_claim_realistic")
    written_out = load_study(FIXTURES / "paper_claim_realistic_written_out.toml")
    assert replace(shared, source=None) == replace(written_out, source=None)
    assert shared.definition() == written_out.definition()
    assert shared.fingerprint(fm.__version__) == written_out.fingerprint(fm.__version__)
    conditions = shared.conditions()
    assert conditions == written_out.conditions()
    assert [shared.condition(i) for i in conditions] == [
        written_out.condition(i) for i in conditions
    ]
    # A group's own sweep is drawn first, then the model error it extends, as written out.
    assert [d.key for d in shared.tasks[0].vary] == [
        "hardware.delay_periods",
        "truth.link_scales",
        "truth.payload_mass",
        "robot.q_guess",
    ]


SHARED = {
    "name": "shared",
    "seed": 1,
    "shared": {
        "base": {"scenario": "paper_mirror", "samples": 2, "set": {"duration": 1.0}},
        "sampled": {"extends": "base", "set": {"control_period": 1e-3}},
    },
    "tasks": {
        "a": {"extends": "sampled", "vary": {"truth.payload_mass": {"uniform": [0.0, 0.5]}}},
    },
    "controllers": {"fine_motion": {"controller": "fine_motion"}},
}


def shared_with(**edits):
    data = copy.deepcopy(SHARED)
    for path, value in edits.items():
        *parents, key = path.split("__")
        table = data
        for part in parents:
            table = table[part]
        table[key] = value
    return data


def test_a_task_extends_a_shared_table_which_may_extend_another():
    study = parse_study(SHARED)
    (task,) = study.tasks
    assert task.samples == 2
    assert task.scenario.values[""]["duration"] == 1.0
    assert task.scenario.values[""]["control_period"] == 1e-3
    assert [d.key for d in task.vary] == ["truth.payload_mass"]
    # The same task written out is the same study.
    written = copy.deepcopy(SHARED)
    del written["shared"]
    written["tasks"]["a"] = {
        "scenario": "paper_mirror",
        "samples": 2,
        "set": {"duration": 1.0, "control_period": 1e-3},
        "vary": {"truth.payload_mass": {"uniform": [0.0, 0.5]}},
    }
    assert parse_study(written).fingerprint("x") == study.fingerprint("x")


@pytest.mark.parametrize(
    ("edits", "message"),
    [
        (
            {"tasks__a__extends": "nope"},
            r"\[tasks.a\] extends 'nope', which is not a \[shared.NAME\] table \(the shared "
            r"tables: base, sampled\)",
        ),
        (
            {"tasks__a__set": {"duration": 0.4}},
            r"\[tasks.a.set\] gives 'duration', which \[shared.sampled\] \(that it extends\) "
            r"gives too: give each key in one of them",
        ),
        (
            {"tasks__a__set": {"control_period": 2e-3}},
            r"\[tasks.a.set\] gives 'control_period', which \[shared.sampled\]",
        ),
        (
            {"tasks__a__samples": 3},
            r"\[tasks.a\] gives 'samples', which \[shared.sampled\] \(that it extends\) gives too",
        ),
        (
            {"shared__base__extends": "sampled"},
            r"\[shared.base\] extends 'sampled', which extends it in turn \(sampled -> base -> "
            r"sampled\)",
        ),
        (
            {"shared__sampled__grid": 1},
            r"\[shared.sampled\] unknown key 'grid'; allowed: scenario, samples, set, vary, "
            r"extends",
        ),
        (
            {"shared": {}},
            r"\[tasks.a\] extends 'sampled', .* \(the shared tables: there are none\)",
        ),
    ],
)
def test_an_extends_that_names_no_shared_table_or_a_key_given_twice_is_refused(edits, message):
    with pytest.raises(fm.ConfigError, match=message) as info:
        parse_study(shared_with(**edits))
    assert info.value.name in {"extends", "duration", "control_period", "samples", "grid"}


def test_shared_tables_go_with_tasks():
    with pytest.raises(fm.ConfigError, match=r"\[shared\] holds settings that \[tasks.NAME\]"):
        parse_study({**tomllib.loads(TWO_TASKS.split("[tasks.paper]")[0]), "shared": {}})
