"""Campaign throughput: conditions per minute of a shipped campaign, per executor and number
of workers."""

from __future__ import annotations

import time
from typing import Any

__all__ = ["campaign_throughput", "format_campaign_table"]


def campaign_throughput(
    *,
    samples: int = 24,
    workers: tuple[int, ...] = (1, 2),
    executors: tuple[str, ...] = ("local", "dask"),
    campaign: str = "paper_claim",
) -> dict[str, Any]:
    """Conditions per minute of a shipped campaign, per executor and number of workers.

    Each executor is started and the ``samples`` conditions are run twice: the first pass
    warms the workers up (they import finemotion and plan each scenario once, the
    steady state of a long campaign), the second is timed. A condition is one run of each
    of the campaign's controllers.
    """
    from finemotion.studies import load_study, open_executor, run_study

    base = load_study(campaign)
    timed = base.with_samples(samples)
    out: dict[str, Any] = {
        "campaign": campaign,
        "samples": samples,
        "controllers": len(base.controllers),
        "rates": {},
    }
    for name in executors:
        for count in workers:
            with open_executor(name, count) as pool:
                started = time.perf_counter()
                run_study(timed, executor=pool, progress=False)
                warm_up = time.perf_counter() - started
                started = time.perf_counter()
                run_study(timed, executor=pool, progress=False)
                elapsed = time.perf_counter() - started
            out["rates"][f"{name}/{count}"] = {
                "conditions_per_minute": 60.0 * samples / elapsed,
                "elapsed_s": elapsed,
                "warm_up_s": warm_up,
            }
    rates = out["rates"]
    for name in executors:
        one, two = rates.get(f"{name}/1"), rates.get(f"{name}/2")
        if one and two:
            out[f"{name}_speedup_1_to_2"] = (
                two["conditions_per_minute"] / one["conditions_per_minute"]
            )
    if "local/2" in rates and "dask/2" in rates:
        out["dask_over_local_2_workers"] = (
            rates["dask/2"]["conditions_per_minute"] / rates["local/2"]["conditions_per_minute"]
        )
    return out


def format_campaign_table(results: dict[str, Any]) -> str:
    """The campaign throughput as a plain-text table."""
    lines = [
        f"campaign {results['campaign']}: {results['samples']} conditions x "
        f"{results['controllers']} controllers per timing",
        f"{'executor/workers':<18} {'conditions/min':>15} {'elapsed [s]':>12} {'warm-up [s]':>12}",
    ]
    for key, entry in results["rates"].items():
        lines.append(
            f"{key:<18} {entry['conditions_per_minute']:>15.1f} {entry['elapsed_s']:>12.2f} "
            f"{entry['warm_up_s']:>12.2f}"
        )
    for key in ("local_speedup_1_to_2", "dask_speedup_1_to_2", "dask_over_local_2_workers"):
        if key in results:
            lines.append(f"{key}: {results[key]:.3f}")
    return "\n".join(lines)
