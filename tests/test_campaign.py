"""Robustness campaigns: reproducible conditions, every executor, failures, resume, cleanup."""

from __future__ import annotations

import concurrent.futures as cf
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
from finemotion.campaign import (
    _executor,
    list_campaigns,
    load_campaign,
    parse_campaign,
    run_campaign,
    wilson_interval,
)
from finemotion.cli import main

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
    campaign = load_campaign(small(tmp_path, samples=50))
    again = load_campaign(small(tmp_path, samples=5))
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
    tasks = again.tasks()
    assert [(t["condition"], t["controller"]) for t in tasks[:3]] == [
        (0, "fine_motion_sampled_sliding"),
        (0, "computed_torque"),
        (1, "fine_motion_sampled_sliding"),
    ]
    assert len(tasks) == 10


def test_shipped_campaign_is_the_papers_claim():
    campaign = load_campaign("paper_claim")
    assert set(list_campaigns()) >= {"paper_claim"}
    assert campaign.samples >= 1000
    assert set(campaign.controllers) == {
        "fine_motion_sliding",
        "fine_motion_baumgarte",
        "fine_motion_sampled_sliding",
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
    sampled, continuous = load_campaign("paper_claim"), load_campaign("paper_claim_continuous")
    assert continuous.scenario["control_period"] == "continuous"
    assert set(continuous.controllers) == {"fine_motion_sliding", "fine_motion_baumgarte"}
    for i in (0, 1, 517, 999):
        drawn = sampled.condition(i)
        drawn.pop("control_period")
        assert continuous.condition(i) == drawn


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"samples": 0}, "'samples' must be an integer >= 1, got 0"),
        ({"scenario": "nowhere"}, "scenario 'nowhere' is neither a shipped scenario"),
        ({"speed": 3}, "unknown key 'speed'; allowed:"),
        ({"grid": {}}, r"unknown section \[grid\]"),
        ({"vary": {"truth.mass_scale": {"uniform": [1.2, 0.8]}}}, "uniform needs"),
        ({"vary": {"truth.mass_scale": {"gamma": [1, 2]}}}, "needs exactly one of uniform"),
        ({"vary": {"truth.mass_scale": 1.0}}, "must be a table such as"),
        ({"vary": {"truth.mass_scal": {"uniform": [0.8, 1.2]}}}, "unknown key 'mass_scal'"),
        ({"vary": {"push.direction": {"direction": [[1, 0, 0], [1, 0, 0]]}}}, "orthonormal"),
        ({"controllers": {"x": {"controller": "pid"}}}, r"\[controllers.x\] needs controller"),
    ],
)
def test_campaign_errors_name_the_key_and_the_options(change, message):
    data = {
        "name": "bad",
        "scenario": "paper_mirror",
        "samples": 3,
        "controllers": {"ct": {"controller": "computed_torque"}},
        **change,
    }
    with pytest.raises(fm.ConfigError, match=message):
        parse_campaign(data)


def test_wilson_interval():
    low, high = wilson_interval(5, 10)
    assert (low, high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert all(math.isnan(x) for x in wilson_interval(0, 0))


# ---------------------------------------------------------------- running


@pytest.mark.slow
def test_same_table_through_every_executor_with_loopback_only(tmp_path):
    campaign = load_campaign(small(tmp_path, samples=3))
    before = {p.pid for p in our_processes()}
    scratch_before = scratch_dirs()
    local = run_campaign(campaign, executor="local", max_workers=2, progress=False).table
    with _executor("dask", 2) as pool:
        pids = {os.getpid()} | {p.pid for p in our_processes()}
        sockets = listening(pids)
        dask = run_campaign(campaign, executor=pool, progress=False).table
    assert sockets, "the Dask cluster listens somewhere"
    assert {ip for _, ip in sockets} == {"127.0.0.1"}
    with cf.ThreadPoolExecutor(max_workers=2) as threads:
        plain = run_campaign(campaign, executor=threads, progress=False).table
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
        remote = run_campaign(campaign, executor=address, progress=False).table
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
    campaign = load_campaign(small(tmp_path, samples=2))
    before = {p.pid for p in our_processes()}
    with _executor("local", 2) as pool:
        result = run_campaign(campaign, executor=pool, progress=False)
        workers = {p.pid for p in our_processes()} - before
        assert len(workers) == 2
        assert listening(workers | {os.getpid()}) == []
    assert len(result.rows) == 4
    _, alive = psutil.wait_procs([psutil.Process(p) for p in workers if psutil.pid_exists(p)], 10)
    assert alive == []


def test_a_failing_or_diverging_condition_is_a_row(tmp_path):
    extra = (
        '"gains.Kd" = { choice = [[50.0, 10.0], [50.0, 10.0, 3.0]] }\n'
        '"gains.poles" = { choice = [[-240.0, -250.0], [-1e9, -1.1e9]] }'
    )
    campaign = load_campaign(small(tmp_path, samples=8, extra=extra))
    with cf.ThreadPoolExecutor(max_workers=2) as threads:
        result = run_campaign(campaign, executor=threads, progress=False)
    table = result.table
    assert len(table) == 16
    for i in range(8):
        values = campaign.condition(i)
        rows = table[table["condition"] == i].set_index("controller")
        fine, ct = rows.loc["fine_motion_sampled_sliding"], rows.loc["computed_torque"]
        if len(values["gains.Kd"]) == 3:
            assert fine["status"] == "error"
            assert "Kd" in fine["message"]
            assert not fine["success"]
        else:
            assert fine["status"] == "completed"
        if values["gains.poles"][0] < -1e6:
            assert ct["status"] == "diverged"
            assert "diverged" in ct["message"]
        else:
            assert ct["status"] in ("completed", "error")
    assert (table["status"] == "error").any()
    assert (table["status"] == "diverged").any()
    assert (table["status"] == "completed").any()
    rates = result.success_rates().set_index("controller")
    assert rates.loc["computed_torque", "diverged"] == int((table["status"] == "diverged").sum())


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
    campaign = load_campaign(small(tmp_path, samples=1))
    with pytest.raises(fm.ConfigError, match=r"executor must be one of \('local', 'dask'\)"):
        run_campaign(campaign, executor="cloud", progress=False)


@pytest.mark.slow
def test_campaign_benchmark_reports_every_executor_and_worker_count(capsys):
    import json

    assert main(["bench", "--campaign", "--samples", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["rates"]) == {"local/1", "local/2", "dask/1", "dask/2"}
    for entry in out["rates"].values():
        assert entry["conditions_per_minute"] == pytest.approx(60.0 / entry["elapsed_s"])
    assert out["controllers"] == 5
    assert out["local_speedup_1_to_2"] == pytest.approx(
        out["rates"]["local/2"]["conditions_per_minute"]
        / out["rates"]["local/1"]["conditions_per_minute"]
    )
    assert "dask_over_local_2_workers" in out
