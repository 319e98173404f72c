"""Benchmarks: finemotion's hot calls beside the bare Pinocchio calls they need, campaign
throughput, and the fine-motion controller run against the wall clock.

Timing lives here, never in the tests. ``finemotion bench`` prints the table of the
micro-benchmarks ([`run_benchmarks`][finemotion.bench.run_benchmarks]); ``finemotion bench
--json`` prints the same numbers as JSON; ``finemotion bench --campaign`` times a campaign
([`campaign_throughput`][finemotion.bench.campaign_throughput]); ``finemotion bench
--realtime`` runs [`realtime_loop`][finemotion.bench.realtime_loop]: step times at p50,
p99 and max, overruns, garbage collections and allocations of a 1 kHz loop.

One module per benchmark: ``micro`` (the call and step tables), ``campaign``, ``realtime``;
``arms`` names the arms and their scenarios, ``timing`` times a call; ``realtime`` runs on
``ticked`` (the compiled step without allocation), ``process`` (the CPU, the memory lock,
the scheduler) and ``allocations`` (what a step allocates). None imports another but these.
"""

from finemotion.bench.arms import BENCH_ROBOTS, STEP_STUDIES, load_bench_robot
from finemotion.bench.campaign import campaign_throughput, format_campaign_table
from finemotion.bench.micro import format_table, run_benchmarks
from finemotion.bench.realtime import (
    ALLOCATION_STEPS,
    BUSY_WAIT,
    FIFO_SPIN,
    REALTIME_DURATION,
    REALTIME_RATE,
    REALTIME_ROBOT,
    RealtimeRun,
    format_realtime_table,
    realtime_loop,
)
from finemotion.bench.timing import time_call, time_pair

__all__ = [
    "ALLOCATION_STEPS",
    "BENCH_ROBOTS",
    "BUSY_WAIT",
    "FIFO_SPIN",
    "REALTIME_DURATION",
    "REALTIME_RATE",
    "REALTIME_ROBOT",
    "STEP_STUDIES",
    "RealtimeRun",
    "campaign_throughput",
    "format_campaign_table",
    "format_realtime_table",
    "format_table",
    "load_bench_robot",
    "realtime_loop",
    "run_benchmarks",
    "time_call",
    "time_pair",
]
