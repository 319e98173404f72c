"""Robustness campaigns: reproducible conditions, every executor, failures, resume, cleanup."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
import psutil
import pytest
from distributed import LocalCluster

import finemotion as fm
from finemotion.cli import main
from finemotion.studies import (
    list_studies,
    load_study,
    open_executor,
    parse_study,
    run_study,
    wilson_interval,
)

SMALL = """
name = "small"
scenario = "paper_mirror"
samples = {samples}
seed = 7
settle_time = 0.2

[set]
duration = 0.4
dt = 1e-3
control_period = 1e-3
"truth.mass_scale" = 1.0
"truth.inertia_scale" = 1.0

[vary]
"truth.link_scales" = {{ uniform = [0.8, 1.2], size = "links" }}
"truth.payload_mass" = {{ uniform = [0.0, 0.5] }}
"push.magnitude" = {{ uniform = [0.0, 20.0] }}
"push.direction" = {{ direction = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] }}
"truth.push_start" = {{ uniform = [0.1, 0.2] }}
{extra}

[controllers.fine_motion_sampled_sliding]
controller = "fine_motion"

[controllers.computed_torque]
controller = "computed_torque"
"""


def small(tmp_path: Path, samples: int = 3, extra: str = "") -> Path:
    path = tmp_path / "small.toml"
    path.write_text(SMALL.format(samples=samples, extra=extra))
    return path


def our_processes() -> list[psutil.Process]:
    """Children of this test process, but multiprocessing's resource tracker."""
    return [
        p
        for p in psutil.Process().children(recursive=True)
        if "resource_tracker" not in " ".join(p.cmdline())
    ]


def scratch_dirs() -> set[Path]:
    return set(Path(tempfile.gettempdir()).glob("finemotion-dask-*"))


def listening(pids: set[int]) -> list[tuple[int, str]]:
    return [
        (c.pid, c.laddr.ip)
        for c in psutil.net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN and c.pid in pids
    ]


# ---------------------------------------------------------------- the description


def test_conditions_are_drawn_from_their_index(tmp_path):
    campaign = load_study(small(tmp_path, samples=50))
    again = load_study(small(tmp_path, samples=5))
    for i in range(5):
        assert campaign.condition(i) == again.condition(i)
    values = [campaign.condition(i) for i in range(50)]
    scales = np.array([v["truth.link_scales"] for v in values])
    assert scales.shape == (50, 2)  # the paper arm has two links
    assert scales.min() >= 0.8
    assert scales.max() <= 1.2
    assert len({tuple(s) for s in scales}) == 50
    directions = np.array([v["push.direction"] for v in values])
    np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(directions[:, 1], 0.0)  # in the X-Z plane
    assert campaign.condition(3) != campaign.condition(4)
    runs = list(again.runs())
    assert [(r.condition, r.controller) for r in runs[:3]] == [
        (0, "fine_motion_sampled_sliding"),
        (0, "computed_torque"),
        (1, "fine_motion_sampled_sliding"),
    ]
    assert len(runs) == 10
    assert runs[2].values == again.condition(1)
    assert (
        runs[2].scenario.values["truth"]["link_scales"] == again.condition(1)["truth.link_scales"]
    )


def test_a_study_runs_some_of_its_conditions_with_the_same_fingerprint(tmp_path):
    campaign = load_study(small(tmp_path, samples=5))
    some = campaign.select_conditions([3, 1])
    assert some.conditions() == [1, 3]  # in the study's order
    assert some.fingerprint("x") == campaign.fingerprint("x")  # the same question
    assert [r.condition for r in some.runs()] == [1, 1, 3, 3]
    assert some.condition(3) == campaign.condition(3)
    with pytest.raises(fm.ConfigError, match=r"conditions must be some of 0..4, got 7"):
        campaign.select_conditions([1, 7])
    with pytest.raises(fm.ConfigError, match=r"conditions must be some of 1, 3, got 0"):
        some.select_conditions([0])


def test_shipped_campaign_is_the_papers_claim():
    campaign = load_study("paper_claim")
    assert set(list_studies("campaign")) >= {"paper_claim", "paper_claim_continuous"}
    assert campaign.samples >= 1000
    assert set(campaign.controllers) == {
        "fine_motion_sliding",
        "fine_motion_baumgarte",
        "fine_motion_sampled_sliding",
        "fine_motion_super_twisting",
        "slotine_li",
        "computed_torque",
    }
    drawn = [campaign.condition(i) for i in range(200)]
    assert {v["control_period"] for v in drawn} == {1e-3, 2e-3}
    assert {v["robot.q_guess"][1] > 0 for v in drawn} == {True, False}  # both elbows
    assert max(v["truth.payload_mass"] for v in drawn) <= 1.0
    assert max(v["push.magnitude"] for v in drawn) <= 20.0
    scales = np.array([v["truth.link_scales"] for v in drawn])
    assert scales.min() >= 0.7
    assert scales.max() <= 1.3


def test_continuous_campaign_draws_the_same_conditions_without_a_period():
    sampled, continuous = load_study("paper_claim"), load_study("paper_claim_continuous")
    assert continuous.scenario.section("")["control_period"] is None
    assert set(continuous.controllers) == {"fine_motion_sliding", "fine_motion_baumgarte"}
    for i in (0, 1, 517, 999):
        drawn = sampled.condition(i)
        drawn.pop("control_period")
        assert continuous.condition(i) == drawn


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"samples": 0}, "'samples' must be an integer from 1 to 20000, got 0"),
        ({"samples": 10**9}, "'samples' must be an integer from 1 to 20000"),
        ({"scenario": "nowhere"}, "scenario 'nowhere' is neither a shipped scenario"),
        ({"speed": 3}, "unknown key 'speed' in top level; allowed:"),
        ({"grid": {}}, r"unknown section \[grid\]"),
        ({"name": "../x"}, r"'name' must be a plain folder name .* got '\.\./x'"),
        ({"name": "a/b"}, r"'name' must be a plain folder name"),
        ({"name": "/tmp/x"}, r"'name' must be a plain folder name"),
        ({"name": "x\0y"}, r"'name' must be a plain folder name"),
        ({"name": ".."}, r"'name' must be a plain folder name"),
        ({"vary": {"truth.mass_scale": {"uniform": [1.2, 0.8]}}}, "uniform needs"),
        ({"vary": {"truth.mass_scale": {"gamma": [1, 2]}}}, "needs exactly one of uniform"),
        ({"vary": {"truth.mass_scale": 1.0}}, "must be a table such as"),
        ({"vary": {"truth.mass_scal": {"uniform": [0.8, 1.2]}}}, "unknown key 'mass_scal'"),
        ({"vary": {"push.direction": {"direction": [[1, 0, 0], [1, 0, 0]]}}}, "orthonormal"),
        ({"controllers": {"x": {"controller": "pid"}}}, r"\[controllers.x\] needs controller"),
        (
            {"vary": {"truth.mass_scale": {"uniform": [0.8, 1.2], "size": 10**6}}},
            "size must be 'links' or an integer 1..1000",
        ),
    ],
)
def test_campaign_errors_name_the_key_and_the_options(change, message):
    data = {
        "name": "bad",
        "scenario": "paper_mirror",
        "samples": 3,
        "controllers": {"ct": {"controller": "computed_torque"}},
        "vary": {"truth.mass_scale": {"uniform": [0.8, 1.2]}},
        **change,
    }
    with pytest.raises(fm.ConfigError, match=message):
        parse_study(data)


def test_wilson_interval():
    low, high = wilson_interval(5, 10)
    assert (low, high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


# ---------------------------------------------------------------- running


@pytest.mark.slow
def test_the_dask_cluster_leaves_nothing_in_the_temporary_folder(tmp_path, monkeypatch):
    # Its workers and nannies (processes of their own) read TMPDIR; this process, tempfile's.
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with open_executor("dask", 1) as pool:
        assert pool.submit(sum, [1, 2]).result() == 3
        assert list(tmp_path.iterdir())  # its scratch is there while it runs
    assert list(tmp_path.iterdir()) == []  # no dask-scratch-space/*.lock left behind


@pytest.mark.slow
def test_same_table_through_every_executor_with_loopback_only(tmp_path):
    campaign = load_study(small(tmp_path, samples=3))
    before = {p.pid for p in our_processes()}
    scratch_before = scratch_dirs()
    local = run_study(campaign, executor="local", max_workers=2, progress=False).table
    with open_executor("dask", 2) as pool:
        pids = {os.getpid()} | {p.pid for p in our_processes()}
        sockets = listening(pids)
        dask = run_study(campaign, executor=pool, progress=False).table
    assert sockets, "the Dask cluster listens somewhere"
    assert {ip for _, ip in sockets} == {"127.0.0.1"}
    with cf.ThreadPoolExecutor(max_workers=2) as threads:
        plain = run_study(campaign, executor=threads, progress=False).table
    # An existing cluster, reached by its address as a user's would be.
    with (
        tempfile.TemporaryDirectory() as scratch,
        LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            local_directory=scratch,
        ) as cluster,
    ):
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        remote = run_study(campaign, executor=address, progress=False).table
    pd.testing.assert_frame_equal(local, dask)
    pd.testing.assert_frame_equal(local, remote)
    pd.testing.assert_frame_equal(local, plain)
    assert len(local) == 6
    assert set(local["status"]) == {"completed"}
    assert local["band_error_m"].notna().all()
    # The table says something: the baseline touches, the fine-motion run does not.
    fine = local[local["controller"] == "fine_motion_sampled_sliding"]
    assert not fine["contact"].any()
    assert (fine["band_error_m"] < 1e-3).all()
    assert local.loc[local["controller"] == "computed_torque", "contact"].any()
    time.sleep(0.5)
    assert {p.pid for p in our_processes()} <= before  # every worker is gone
    assert scratch_dirs() <= scratch_before  # the Dask scratch space is removed


@pytest.mark.slow
def test_the_local_pool_opens_no_port_and_leaves_no_worker(tmp_path):
    campaign = load_study(small(tmp_path, samples=2))
    before = {p.pid for p in our_processes()}
    with open_executor("local", 2) as pool:
        result = run_study(campaign, executor=pool, progress=False)
        workers = {p.pid for p in our_processes()} - before
        assert len(workers) == 2
        assert listening(workers | {os.getpid()}) == []
    assert len(result.rows) == 4
    _, alive = psutil.wait_procs([psutil.Process(p) for p in workers if psutil.pid_exists(p)], 10)
    assert alive == []


def test_a_failing_or_diverging_condition_is_a_row(tmp_path):
    wrong_size = '"gains.Kd" = { choice = [[50.0, 10.0, 3.0], [50.0, 10.0]] }'
    refused = load_study(small(tmp_path, samples=8, extra=wrong_size))  # reading loads no arm
    with pytest.raises(fm.ConfigError, match=r"'Kd' has 3 entries.*drawn: gains.Kd"):
        run_study(refused, executor="serial", progress=False)  # every condition, before any run
    extra = (
        '"start.along" = { choice = [0.0, 5.0] }\n'  # 5 m: the arm cannot reach its start
        '"gains.poles" = { choice = [[-240.0, -250.0], [-1e9, -1.1e9]] }'
    )
    campaign = load_study(small(tmp_path, samples=8, extra=extra))
    with cf.ThreadPoolExecutor(max_workers=2) as threads:
        result = run_study(campaign, executor=threads, progress=False)
    table = result.table
    assert len(table) == 16
    wrong_size = 0
    for i in range(8):
        values = campaign.condition(i)
        rows = table[table["condition"] == i].set_index("controller")
        fine, ct = rows.loc["fine_motion_sampled_sliding"], rows.loc["computed_torque"]
        if values["start.along"] == 5.0:
            wrong_size += 1
            assert fine["status"] == "error"
            assert "[start] the tool cannot reach" in fine["message"]
            assert not fine["success"]
            assert ct["status"] == "error"  # the scenario itself cannot start
        else:
            assert fine["status"] == "completed"
            if values["gains.poles"][0] < -1e6:
                assert ct["status"] == "diverged"
                assert "diverged" in ct["message"]
                assert not ct["success"]
                assert "did not complete (diverged)" in ct["reason"]
            else:
                assert ct["status"] == "completed"
    assert wrong_size >= 1
    assert (table["status"] == "diverged").any()
    assert (table["status"] == "completed").any()
    rates = result.success_rates().set_index("controller")
    assert rates.loc["computed_torque", "diverged"] == int(
        ((table["status"] == "diverged") & (table["controller"] == "computed_torque")).sum()
    )
    assert rates.loc["fine_motion_sampled_sliding", "errors"] == wrong_size
    assert rates.loc["computed_torque", "not_completed"] == int(
        (table.loc[table["controller"] == "computed_torque", "status"] != "completed").sum()
    )
    bad = small(tmp_path, samples=8, extra='"gains.Kd" = { choice = [[50.0, 10.0, 3.0]] }')
    with pytest.raises(fm.ConfigError, match="'Kd' has 3 entries; planar_2dof needs 2"):
        fm.studies.check_runs(load_study(bad))


@pytest.mark.slow
def test_interrupted_campaign_resumes_to_the_same_table(tmp_path):
    path = small(tmp_path, samples=16)
    command = [shutil.which("finemotion") or str(Path(sys.executable).with_name("finemotion"))]
    args = [str(path), "--workers", "2", "--quiet", "--format", "csv"]
    stopped = tmp_path / "stopped"
    process = subprocess.Popen(
        [*command, "campaign", *args, "--out", str(stopped), "--no-figures"],
        start_new_session=True,
    )
    journal = stopped / "rows.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if journal.is_file() and len(journal.read_text().splitlines()) >= 4:
            break
        assert process.poll() is None, "the campaign ended before it could be interrupted"
        time.sleep(0.02)
    workers = psutil.Process(process.pid).children(recursive=True)
    os.kill(process.pid, signal.SIGKILL)  # the parent dies without a word to its workers
    process.wait()
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert alive == [], "pool workers outlived their parent"
    done = len(journal.read_text().splitlines())
    assert 4 <= done < 32
    assert main(["campaign", *args, "--out", str(stopped)]) == 0
    resumed = pd.read_csv(stopped / "results.csv")
    whole = tmp_path / "whole"
    assert main(["campaign", *args, "--out", str(whole), "--no-figures"]) == 0
    pd.testing.assert_frame_equal(resumed, pd.read_csv(whole / "results.csv"))
    assert len(resumed) == 32
    report = (stopped / "report.md").read_text()
    assert "| fine_motion_sampled_sliding | 16 |" in report
    for figure in ("success_rates.png", "outcomes.png", "band_error.png"):
        assert (stopped / figure).stat().st_size > 5_000


def test_unknown_executor_lists_the_options(tmp_path):
    campaign = load_study(small(tmp_path, samples=1))
    with pytest.raises(
        fm.ConfigError,
        match=r"executor must be one of \('local', 'serial', 'dask'\), an address tcp://host:port",
    ):
        run_study(campaign, executor="cloud", progress=False)


@pytest.mark.slow
def test_campaign_benchmark_reports_every_executor_and_worker_count(capsys):
    import json

    assert main(["bench", "--campaign", "--samples", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["rates"]) == {"local/1", "local/2", "dask/1", "dask/2"}
    for entry in out["rates"].values():
        assert entry["conditions_per_minute"] == pytest.approx(60.0 / entry["elapsed_s"])
    assert out["controllers"] == len(load_study("paper_claim").controllers) == 6
    assert out["local_speedup_1_to_2"] == pytest.approx(
        out["rates"]["local/2"]["conditions_per_minute"]
        / out["rates"]["local/1"]["conditions_per_minute"]
    )
    assert "dask_over_local_2_workers" in out


# ---------------------------------------------------------------- the verdict and the journal


BROKEN = """
name = "broken_campaign"
scenario = "paper_mirror"
samples = 3
seed = 1
settle_time = 0.1
tracking_bound = 0.2  # 0.3 s: the tool, 90 mm behind at first, is judged on the band

[set]
duration = 0.3
dt = 1e-3

[vary]
"truth.payload_mass" = { uniform = [0.0, 0.3] }

[controllers.good]
controller = "fine_motion"

[controllers.diverging]
controller = "computed_torque"
set = { "gains.poles" = [-1e9, -1.1e9] }

[controllers.indefinite]
controller = "fine_motion"
set = { "gains.Gamma" = 2e4, "stabilizer.kind" = "sliding_mode" }

[controllers.later]
controller = "fine_motion"
set = { settle_time = 0.2 }
"""


def test_a_campaign_says_no_for_a_diverged_and_an_indefinite_run(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text(BROKEN)
    out = tmp_path / "out"
    assert main(["campaign", str(path), "--out", str(out), "--quiet", "--workers", "2",
                 "--format", "csv", "--no-figures"]) == 0  # fmt: skip
    table = pd.read_csv(out / "results.csv")
    by = table.set_index(["condition", "controller"])
    for i in range(3):
        assert by.loc[(i, "good"), "success"]
        assert by.loc[(i, "diverging"), "status"] == "diverged"
        assert by.loc[(i, "indefinite"), "status"] == "indefinite_model"
        later = by.loc[(i, "later")]  # the good run, judged from 0.2 s on
        assert later["success"]
        assert later["settle_time_s"] == 0.2
        # The diverged run ended before the settle time: its band error was never measured.
        assert math.isnan(by.loc[(i, "diverging"), "band_error_m"])
        assert "band error after 0.1 s not measured" in by.loc[(i, "diverging"), "reason"]
    assert table.loc[~table["controller"].isin(["good", "later"]), "success"].sum() == 0
    report = (out / "report.md").read_text()
    assert "| good | 3 | 3 | 1.000 |" in report
    assert "| diverging | 3 | 0 | 0.000 | [0.000, 0.561] | 0 | 0 | 0 | 3 | 3 | 0 |" in report
    assert "| indefinite | 3 | 0 | 0.000 | [0.000, 0.561] | 0 | 0 | 0 | 3 | 0 | 0 |" in report
    assert "| later | 3 | 3 | 1.000 |" in report
    journal = (out / "rows.jsonl").read_text()
    assert "NaN" not in journal
    assert '"band_error_m": null' in journal


def test_a_stale_or_foreign_journal_is_refused(tmp_path, capsys):
    path = small(tmp_path, samples=2)
    out = tmp_path / "out"
    args = ["campaign", str(path), "--out", str(out), "--quiet", "--no-figures", "--format", "csv"]
    assert main([*args, "--executor", "serial"]) == 0
    rows = (out / "rows.jsonl").read_text().splitlines()
    assert len(rows) == 1 + 4  # the header and the rows
    # The same study with another [set]: not the same question.
    path.write_text(path.read_text().replace("duration = 0.4", "duration = 0.6"))
    assert main([*args, "--executor", "serial"]) == 2
    err = capsys.readouterr().err
    assert "written by another definition" in err
    assert "--restart" in err
    # --restart discards it and runs again.
    assert main([*args, "--executor", "serial", "--restart"]) == 0
    assert pd.read_csv(out / "results.csv")["duration_s"].max() == pytest.approx(0.6)
    # A hand-written journal that claims success for nothing that was run.
    forged = tmp_path / "forged"
    forged.mkdir()
    (forged / "rows.jsonl").write_text(
        '{"condition": 0, "controller": "computed_torque", "success": true}\n'
    )
    with pytest.raises(fm.JournalMismatchError, match="has no finemotion header"):
        run_study(load_study(path), executor="serial", out=forged, progress=False)
    # Another shipped campaign into paper_claim's folder.
    claim = tmp_path / "claim"
    run_study(load_study("paper_claim").with_samples(1), executor="serial", out=claim,
              progress=False)  # fmt: skip
    with pytest.raises(fm.JournalMismatchError, match="study 'paper_claim'"):
        run_study(load_study("paper_claim_continuous").with_samples(1), executor="serial",
                  out=claim, progress=False)  # fmt: skip


def test_a_torn_last_line_is_repaired_and_its_run_runs_again(tmp_path):
    campaign = load_study(small(tmp_path, samples=2))
    out = tmp_path / "out"
    whole = run_study(campaign, executor="serial", out=out, progress=False)
    journal = out / "rows.jsonl"
    lines = journal.read_text().splitlines(keepends=True)
    journal.write_text("".join(lines[:-1]) + lines[-1][: len(lines[-1]) // 2])  # cut mid-row
    again = run_study(campaign, executor="serial", out=out, progress=False)
    assert again.rows == whole.rows
    repaired = journal.read_text().splitlines()
    assert len(repaired) == len(lines)
    assert all(json.loads(line) for line in repaired)
    damaged = journal.read_text().replace('"controller"', '"contr', 1)
    journal.write_text(damaged)
    with pytest.raises(fm.JournalMismatchError, match="line 2 of the journal is damaged"):
        run_study(campaign, executor="serial", out=out, progress=False)


def test_campaign_names_that_are_not_folder_names_are_refused(tmp_path):
    for name in ("../x", "/abs/x", "a/b", "a\\\\b", "..", ".hidden", "x\\u0000y"):
        path = tmp_path / "c.toml"
        path.write_text(small(tmp_path).read_text().replace('name = "small"', f'name = "{name}"'))
        with pytest.raises(fm.ConfigError, match="'name' must be a plain folder name"):
            load_study(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml", "small.toml"]


SCRIPT = """
from finemotion.studies import load_study, run_study

campaign = load_study({path!r})
result = run_study(campaign, executor="local", max_workers=2, progress=False)
print(result.rates())
"""


@pytest.mark.slow
def test_a_campaign_whose_pool_loses_its_workers_raises(tmp_path):
    # The docs' example pasted into a file without the __main__ guard: every spawned worker
    # imports the script, which starts a pool of its own, and dies.
    script = tmp_path / "study.py"
    script.write_text(SCRIPT.format(path=str(small(tmp_path, samples=2))))
    done = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert done.returncode != 0
    assert "ExecutorError: the executor lost 4 of 4 runs: BrokenProcessPool" in done.stderr
    assert 'if __name__ == "__main__":' in done.stderr
    assert "rates" not in done.stdout


@pytest.mark.slow
def test_a_short_continuous_campaign_holds_the_papers_claim(tmp_path):
    # The first 3 conditions of paper_claim_continuous, with every controller.
    shipped = load_study("paper_claim_continuous")
    data = {
        "name": "short_continuous",
        "scenario": "paper_mirror",
        "samples": 3,
        "seed": shipped.seed,
        "settle_time": shipped.settle_time,
        "set": {
            "duration": 2.0,
            "dt": 2.5e-4,
            "control_period": "continuous",
            "truth.mass_scale": 1.0,
            "truth.inertia_scale": 1.0,
            "start.offset": [0.0, 0.0],
            "start.along": -0.1,
        },
        "vary": {d.key: d.spec() for d in shipped.vary},
        "controllers": {
            **{
                f"fine_motion_{name}": {
                    "controller": "fine_motion",
                    "set": {"stabilizer.kind": kind},
                }
                for name, kind in (
                    ("sliding", "sliding_mode"),
                    ("baumgarte", "baumgarte"),
                    ("sampled_sliding", "sampled_sliding_mode"),
                )
            },
            "slotine_li": {"controller": "slotine_li"},
            "computed_torque": {"controller": "computed_torque"},
        },
    }
    campaign = parse_study(data)
    for i in range(3):
        assert campaign.condition(i) == shipped.condition(i)
    result = run_study(campaign, executor="local", max_workers=2, progress=False)
    table = result.table.set_index(["condition", "controller"])
    rates = {r["controller"]: r for r in result.rates()}
    # The paper's claim under continuous control: sliding mode in every condition ...
    assert rates["fine_motion_sliding"]["successes"] == 3
    assert (table.xs("fine_motion_sliding", level="controller")["band_error_m"] < 1e-3).all()
    # ... Baumgarte not (the shipped campaign: 2 of 1000), the baselines touch the mirror.
    assert rates["fine_motion_baumgarte"]["successes"] == 0
    assert rates["slotine_li"]["contacts"] == 3
    assert set(table["status"]) == {"completed"}
    # Fine motion's rows equal those of the shipped campaign's first conditions.
    shipped_rows = run_study(shipped.with_samples(1), executor="serial", progress=False).rows
    for row in shipped_rows:
        mine = table.loc[(row["condition"], row["controller"])]
        assert mine["success"] == row["success"]
        assert mine["band_error_m"] == pytest.approx(row["band_error_m"], rel=1e-12)


@pytest.mark.slow
def test_an_unreachable_dask_address_is_a_clear_error(tmp_path, capsys):
    campaign = load_study(small(tmp_path, samples=1))
    started = time.monotonic()
    with pytest.raises(
        fm.ExecutorError, match=r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1:9"
    ):
        run_study(campaign, executor="tcp://127.0.0.1:9", progress=False)
    assert time.monotonic() - started < 30  # within the 5 s connect timeout and its retries
    args = ["campaign", str(small(tmp_path, samples=1)), "--executor", "tcp://127.0.0.1:9"]
    assert main([*args, "--out", str(tmp_path / "out"), "--quiet", "--no-figures"]) == 2
    assert "start one (dask scheduler) or use --executor local" in capsys.readouterr().err


STORED_CAMPAIGNS = Path(__file__).resolve().parents[1] / "docs" / "campaigns"


@pytest.mark.parametrize("name", ["paper_claim", "paper_claim_continuous", "paper_claim_realistic"])
def test_a_stored_report_shows_every_figure_it_has_with_a_caption(name):
    folder = STORED_CAMPAIGNS / name
    lines = (folder / "report.md").read_text().splitlines()
    shown = [line[2:].split("]")[0] for line in lines if line.startswith("![")]
    assert sorted(shown) == sorted(p.name for p in folder.glob("*.png"))
    assert {"success_rates.png", "band_error.png"} <= set(shown)
    for figure in shown:
        at = lines.index(f"![{figure}]({figure})")
        caption = lines[at + 2]
        assert lines[at + 1] == "", figure
        assert caption.startswith("*"), figure
        assert caption.endswith("*"), figure
        assert len(caption) > 40, figure


def test_a_stored_campaign_report_is_rewritten_from_its_table(tmp_path):
    """The stored report and figures are what the code draws from the stored table."""
    from matplotlib.testing.compare import compare_images

    from finemotion.studies.report import read_campaign_result, write_campaign_report

    name = "paper_claim_continuous"
    stored = STORED_CAMPAIGNS / name
    result = read_campaign_result(stored, load_study(name))
    assert len(result.rows) == 2000
    assert all(
        r["first_contact_s"] is None or math.isfinite(r["first_contact_s"]) for r in result.rows
    )
    written = write_campaign_report(result, tmp_path)
    assert [p.name for p in written] == [
        "report.md",
        "success_rates.png",
        "band_error.png",
        "outcomes.png",
    ]
    assert (tmp_path / "report.md").read_text() == (stored / "report.md").read_text()
    for figure in written[1:]:
        assert compare_images(str(stored / figure.name), str(figure), tol=1) is None, figure.name
    # A table that is not the campaign's is refused, and so is a folder without one.
    with pytest.raises(fm.ConfigError, match="runs of campaign 'paper_claim'"):
        read_campaign_result(stored, load_study("paper_claim"))
    with pytest.raises(fm.ConfigError, match=r"holds no results\.parquet or results\.csv"):
        read_campaign_result(tmp_path, load_study(name))
    # The same rows from the table written as CSV.
    result.table.to_csv(tmp_path / "results.csv", index=False)
    again = read_campaign_result(tmp_path, load_study(name))
    assert again.rates() == result.rates()


RERUN = {
    "paper_claim": (0, 1, 2),
    "paper_claim_continuous": (0, 1, 2),
    "paper_claim_realistic": (2, 150, 450),  # the paper's arm: alone, alone, with the preset
}
"""The stored conditions rerun: the first of each campaign (the cheapest: the paper's arm),
each with a different effect in the realistic one, none with a run that diverged."""

AMPLIFYING = {
    "paper_claim": {"fine_motion_sliding", "fine_motion_super_twisting"},
    "paper_claim_continuous": set(),
    "paper_claim_realistic": {"fine_motion_sliding", "fine_motion_predicted_observer_robust"},
}
"""The runs that amplify rounding: the paper's sliding mode sampled at 1-2 ms chatters, the
super-twisting stabilizer integrates sign(sigma) about sigma = 0, and the robust adaptation's
dead zone switches on a threshold. Under the arithmetic of another machine
(tests/perturbed_arithmetic.py: OpenBLAS's Haswell or SSE kernels, numpy's AVX2 or baseline
SIMD) their metrics move by up to 40 % (super-twisting's band error by 0.12 %), those of every
other run by at most 2e-8."""

REL = 1e-6
"""Floats of the other runs: within a relative 1e-6 of the stored ones (50 times the largest
change another machine's arithmetic gave), or `ABS` absolute about zero."""

ABS = 1e-10
"""Absolute, for values near zero. The realistic campaign's runs go through 20-bit encoders
(a count is 6e-6 rad, some 3 um at the tool), and its stored rows were written on the Python
path: rerun on the compiled step built with FMA contraction, the default controller's band
error of 2.8 um moves by 3e-12 m (1.1e-6 relative), its final tracking error by 9e-12 m; on
the default build, every value of the rerun conditions moves by at most 2.2e-9 relative."""


def _stored_rows(name):
    frame = pd.read_parquet(STORED_CAMPAIGNS / name / "results.parquet")
    frame = frame[frame["condition"].isin(RERUN[name])]
    rows = {}
    for r in frame.to_dict("records"):
        rows[(int(r["condition"]), r["controller"])] = {
            k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()
        }
    return rows


def _near(a, b):
    return a is not None and b is not None and math.isclose(a, b, rel_tol=1e-6)


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.parametrize("name", list(RERUN))
def test_stored_rows_rerun_identically(name):
    """A few stored conditions of each shipped campaign, run again, give the stored rows: the
    same statuses and verdicts, and the same numbers to the precision another machine keeps
    (the verdict of a run that amplifies rounding only where it is far from a tie)."""
    campaign = load_study(name).select_conditions(list(RERUN[name]))
    stored = _stored_rows(name)
    result = run_study(campaign, executor="serial", progress=False)
    assert [(r["condition"], r["controller"]) for r in result.rows] == list(stored)
    for row in result.rows:
        old = stored[(row["condition"], row["controller"])]
        where = (name, row["condition"], row["controller"])
        # The table has a column for every task's drawn values, empty where not drawn.
        assert set(row) <= set(old), where
        assert all(old[k] is None for k in set(old) - set(row)), where
        assert row["status"] == old["status"], where
        band, bound = old["band_m"], old["tracking_bound_m"]
        if row["controller"] in AMPLIFYING[name]:
            # Only a verdict no chatter can turn: every metric far from its threshold.
            error = old["band_error_m"]
            if error is not None and not 0.5 * band <= error <= 2.0 * band:
                assert row["success"] == old["success"], where
            continue
        for key, value in row.items():
            if key in ("reason", "message"):  # words around the numbers compared below
                continue
            if isinstance(old[key], float) and value is not None:
                assert math.isclose(value, old[key], rel_tol=REL, abs_tol=ABS), (*where, key)
            elif key == "success":
                tie = _near(row["band_error_m"], band) or _near(row["tracking_error_m"], bound)
                assert tie or value == old[key], where
            else:
                assert value == old[key], (*where, key)


# ---------------------------------------------------------------- bounded executors


class _QuietHTTPHandler(__import__("http.server").server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # the Dask handshake is a bad request; say nothing
        pass


def test_an_address_that_is_not_a_dask_scheduler_is_an_executor_error_within_5_s():
    """The docs promise an ExecutorError within 5 s (DASK_CONNECT_TIMEOUT). Timing belongs
    in `finemotion bench`, but this is a bound of the API: the bound asserted, 15 s, leaves
    a loaded CI machine room and still catches the hang it guards against (an HTTP server
    held `distributed.Client` for 627 s, until it was killed)."""
    import http.server
    import socket
    import threading

    from finemotion.studies.executors import DASK_CONNECT_TIMEOUT

    assert DASK_CONNECT_TIMEOUT == 5.0
    http_server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _QuietHTTPHandler)
    garbage = socket.create_server(("127.0.0.1", 0))

    def answer_garbage():
        while True:
            try:
                peer, _ = garbage.accept()
            except OSError:
                return  # closed: the test is over
            # Eight 0xff bytes: read by Dask as a frame length of 2**64 - 1 bytes.
            peer.sendall(b"\xff" * 64 + b"not dask" * 64)
            peer.close()

    threads = [
        threading.Thread(target=http_server.serve_forever, daemon=True),
        threading.Thread(target=answer_garbage, daemon=True),
    ]
    for thread in threads:
        thread.start()
    seen = {}
    try:
        for kind, port, why in (
            (
                "http",
                http_server.server_address[1],
                "it accepted the connection but gave no Dask handshake",
            ),
            ("garbage", garbage.getsockname()[1], "it answered, but not as a Dask scheduler"),
        ):
            address = f"tcp://127.0.0.1:{port}"
            started = time.monotonic()
            with pytest.raises(fm.ExecutorError) as caught, open_executor(address):
                pytest.fail("an executor was opened")
            seen[kind] = time.monotonic() - started
            assert str(caught.value).startswith(
                f"cannot reach the Dask scheduler at {address} within 5 s ({why}"
            )
            assert str(caught.value).endswith("start one (dask scheduler) or use --executor local")
    finally:
        http_server.shutdown()
        http_server.server_close()
        garbage.close()
    assert seen["http"] < 15.0, seen
    assert seen["garbage"] < 15.0, seen


def test_workers_are_capped_at_the_usable_cpus_and_the_tasks_and_the_cap_is_said(caplog):
    from finemotion.studies.executors import usable_cpus, usable_workers

    cpus = len(os.sched_getaffinity(0))
    assert usable_cpus() == cpus
    with caplog.at_level("WARNING", logger="finemotion.studies.executors"):
        assert usable_workers(1000) == cpus
        assert usable_workers(1000, tasks=1) == 1
        assert usable_workers(None, tasks=1) == 1  # not asked for: lowered without a word
        assert usable_workers(1) == 1
    assert [r.getMessage() for r in caplog.records] == [
        f"workers (--workers) 1000 capped at {cpus} (the CPUs this process may use)",
        "workers (--workers) 1000 capped at 1 (the 1 task to run)",
    ]
    with open_executor("local", 1000, tasks=3) as pool:
        assert pool._max_workers == min(cpus, 3)  # no process is started before a submit
    with pytest.raises(fm.ConfigError, match="workers must be an integer >= 1"):
        usable_workers(0)


def test_a_second_command_into_one_out_folder_is_refused_at_once(tmp_path):
    """Two real processes: the first holds the folder (as every command does, for its whole
    life), the second `finemotion campaign` into it stops at once, naming the holder."""
    folder = tmp_path / "out"
    folder.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys\n"
            "from finemotion.studies.journal import locked_folder\n"
            "with locked_folder(sys.argv[1]):\n"
            "    print('held', flush=True)\n"
            "    sys.stdin.readline()\n",
            str(folder),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline() == "held\n"
        assert (folder / ".finemotion.lock").read_text() == f"{holder.pid}\n"
        started = time.monotonic()
        second = subprocess.run(
            [
                sys.executable,
                "-m",
                "finemotion",
                "campaign",
                str(small(tmp_path, samples=1)),
                "--out",
                str(folder),
                "--quiet",
                "--executor",
                "serial",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        took = time.monotonic() - started
    finally:
        holder.stdin.write("\n")
        holder.stdin.close()
        holder.wait(timeout=30)
        holder.stdout.close()
    assert second.returncode == 2
    assert second.stderr.strip().splitlines()[-1] == (
        f"finemotion: error: the output folder '{folder}' is in use by process {holder.pid}, "
        "which writes its results there: wait for it to finish, or choose another output "
        "folder (--out)"
    )
    assert sorted(p.name for p in folder.iterdir()) == []  # no row, and the lock is gone
    assert took < 60  # refused before any run (loading the package is most of it)
    # Released: the folder takes a command again (here the API's journal).
    from finemotion.errors import FolderLockedError
    from finemotion.studies.journal import locked_folder

    with locked_folder(folder), locked_folder(folder):  # re-entrant in one process
        assert (folder / ".finemotion.lock").read_text() == f"{os.getpid()}\n"
    assert not (folder / ".finemotion.lock").exists()
    assert issubclass(FolderLockedError, fm.FinemotionError)
