"""The "On real hardware" page quotes the stored table of `paper_claim_realistic`.

Every cell of the page's tables is recomputed here from ``results.parquet`` with pandas
(independently of the report's code), and the report beside the table is checked too.
Run this file as a script to print the tables the page should hold.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGE = REPO / "docs" / "real_hardware.md"
STORED = REPO / "docs" / "campaigns" / "paper_claim_realistic"
TOLERATED = 0.8

EFFECTS = {  # effect -> (column, the preset's level)
    "delay": ("hardware.delay_periods", 1),
    "quantization": ("hardware.counts_per_revolution", 2**20),
    "velocity_filter": ("hardware.velocity_cutoff", 100.0),
    "friction": ("hardware.friction_scale", 1.0),
    "saturation": ("hardware.torque_limit_scale", 1.0),
    "rate_limit": ("hardware.torque_rate_scale", 1.0),
}
LABELS = {
    "fine_motion_sliding": "paper",
    "fine_motion_sampled": "sampled",
    "slotine_li": "SL",
    "computed_torque": "CT",
    "fine_motion_predicted": "P",
    "fine_motion_observer": "O",
    "fine_motion_predicted_observer": "P+O",
    "fine_motion_predicted_observer_no_estimate": "P+O-d",
    "fine_motion_predicted_observer_robust": "P+O+R",
    "fine_motion_default": "default",
}
ARMS = {"paper": "the paper's arm", "panda": "the Panda"}


def table():
    import pandas as pd

    return pd.read_parquet(STORED / "results.parquet")


def wilson(wins: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    p = wins / n
    d = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * ((p * (1 - p) / n + z * z / (4 * n * n)) ** 0.5) / d
    return max(0.0, centre - half), min(1.0, centre + half)


def levels_cell(rows, column: str) -> str:
    if column not in rows or rows.empty:
        return "(not run)"
    ok = []
    for level, at in rows.groupby(column):
        if at["success"].mean() >= TOLERATED:
            ok.append(f"{int(level)}" if float(level).is_integer() else f"{level:g}")
    return ", ".join(ok) if ok else "none"


def tolerance_lines(t, arm: str, context: str) -> list[str]:
    """One row per effect: the levels each controller tolerates."""
    lines = []
    for effect, (column, _) in EFFECTS.items():
        name = f"{arm}_{effect}" + ("_alone" if context == "alone" else "")
        group = t[t["task"] == name]
        cells = [levels_cell(group[group["controller"] == c], column) for c in LABELS]
        lines.append(f"| {effect} (`{column.split('.')[1]}`) | " + " | ".join(cells) + " |")
    return lines


def at_preset(t, arm: str):
    """The rows of the preset groups at the preset's own level of their effect."""
    import pandas as pd

    parts = []
    for effect, (column, level) in EFFECTS.items():
        group = t[t["task"] == f"{arm}_{effect}"]
        parts.append(group[group[column] == level])
    return pd.concat(parts)


def preset_lines(t, arm: str) -> list[str]:
    rows = at_preset(t, arm)
    lines = []
    for controller, label in LABELS.items():
        mine = rows[rows["controller"] == controller]
        wins, n = int(mine["success"].sum()), len(mine)
        low, high = wilson(wins, n)
        won = mine[mine["success"].astype(bool)]
        rms = f"{won['rms_torque_Nm'].median():.1f}" if len(won) else "-"
        band = f"{1e3 * won['band_error_m'].median():.3f}" if len(won) else "-"
        lines.append(
            f"| {label} | {wins} / {n} | [{low:.2f}, {high:.2f}] | "
            f"{int((mine['contact'] == True).sum())} | {band} | {rms} |"  # noqa: E712
        )
    return lines


def nothing_holds_lines(t) -> list[str]:
    """The levels of the preset groups at which no controller succeeds in 80 %: the best one."""
    lines = []
    for arm in ARMS:
        for effect, (column, _) in EFFECTS.items():
            group = t[t["task"] == f"{arm}_{effect}"]
            for level, at in group.groupby(column):
                rates = at.groupby("controller", sort=False)["success"].agg(["sum", "count"])
                best = (rates["sum"] / rates["count"]).idxmax()
                wins, n = int(rates.loc[best, "sum"]), int(rates.loc[best, "count"])
                if wins / n < TOLERATED:
                    shown = f"{int(level)}" if float(level).is_integer() else f"{level:g}"
                    label = LABELS[best] if wins else "-"
                    lines.append(f"| {ARMS[arm]} | {effect} | {shown} | {label} | {wins} / {n} |")
    return lines


def reference_torque(t, arm: str) -> str:
    """The sampled controller's median rms torque with no effect at all (0 delay, alone)."""
    ideal = t[
        (t["task"] == f"{arm}_delay_alone")
        & (t["hardware.delay_periods"] == 0)
        & (t["controller"] == "fine_motion_sampled")
        & t["success"].astype(bool)
    ]
    return f"{ideal['rms_torque_Nm'].median():.1f} N m"


def page_lines() -> list[str]:
    t = table()
    out = []
    for arm in ARMS:
        out += tolerance_lines(t, arm, "alone")
        out += tolerance_lines(t, arm, "preset")
        out += preset_lines(t, arm)
        out.append(f"{reference_torque(t, arm)} on {ARMS[arm]}")
    return out + nothing_holds_lines(t) + prose_lines(t)


def prose_lines(t) -> list[str]:
    """The numbers the page's sentences quote."""
    paper, panda = at_preset(t, "paper"), at_preset(t, "panda")

    def of(rows, controller: str) -> str:
        mine = rows[rows["controller"] == controller]
        return f"{int(mine['success'].sum())} of {len(mine)}"

    def band(rows, controller: str) -> str:
        won = rows[(rows["controller"] == controller) & rows["success"].astype(bool)]
        return f"{1e3 * won['band_error_m'].median():.3f} mm"

    both, plain, robust = (
        "fine_motion_predicted_observer",
        "fine_motion_predicted_observer_no_estimate",
        "fine_motion_predicted_observer_robust",
    )

    def events(rows, controller: str, key: str) -> str:
        return f"{rows.loc[rows['controller'] == controller, key].median():g}"

    sampled = "fine_motion_sampled"
    default = "fine_motion_default"

    def interval(rows, controller: str) -> str:
        mine = rows[rows["controller"] == controller]
        low, high = wilson(int(mine["success"].sum()), len(mine))
        return f"[{low:.2f}, {high:.2f}]"

    return [
        f"it holds the band in {of(paper, default)} conditions on the paper's arm and "
        f"{of(panda, default)}",
        f"Wilson intervals {interval(paper, default)} and {interval(panda, default)}",
        f"median band error of {band(paper, default)} and {band(panda, default)}",
        f"rate-limited at a median {events(panda, sampled, 'rate_limit_events')} of its 1000 "
        f"control instants and saturated at {events(panda, sampled, 'saturation_events')}",
        f"P+O's at {events(panda, both, 'rate_limit_events')} and "
        f"{events(panda, both, 'saturation_events')}",
        f"rate-limited at a median {events(paper, both, 'rate_limit_events')} of its 1200",
        f"in {of(paper, both)} conditions on the paper's arm and {of(panda, both)} on the Panda",
        f"as well ({of(paper, plain)}), with a larger band error ({band(paper, plain)} median, "
        f"against {band(paper, both)})",
        f"the Panda succeeds in only {of(panda, plain)}",
        f"the paper's arm does worse ({of(paper, robust)})",
    ]


def test_the_page_quotes_the_stored_campaign():
    text = PAGE.read_text()
    missing = [line for line in page_lines() if line not in text]
    assert missing == [], f"docs/real_hardware.md does not quote the campaign: {missing}"
    t = table()
    assert f"{t['condition'].nunique()} conditions" in text
    assert f"{len(t)} runs" in text
    assert "finemotion campaign paper_claim_realistic" in text


def test_the_readme_quotes_the_campaign():
    t = table()
    paper, panda = at_preset(t, "paper"), at_preset(t, "panda")
    rates = {}
    for arm, rows in (("paper", paper), ("panda", panda)):
        for controller, mine in rows.groupby("controller"):
            rates[arm, controller] = (int(mine["success"].sum()), len(mine))
    for arm in ARMS:
        for plain in ("fine_motion_sliding", "fine_motion_sampled"):
            assert rates[arm, plain][0] == 0  # "in any condition"
    both = "fine_motion_predicted_observer"
    (a, n), (b, m) = rates["paper", both], rates["panda", both]
    readme = (REPO / "README.md").read_text()
    assert f"the band holds in {a} of {n} and {b} of {m}." in readme
    (a, n), (b, m) = rates["paper", "fine_motion_default"], rates["panda", "fine_motion_default"]
    assert f"holds the band in {a} of {n} and\n{b} of {m}." in readme


def test_the_stored_report_is_the_stored_tables():
    t = table()
    report = (STORED / "report.md").read_text()
    assert len(t) == t["condition"].nunique() * len(LABELS)
    assert set(t["task"]) == {
        f"{arm}_{e}{c}" for arm in ARMS for e in EFFECTS for c in ("", "_alone")
    }
    for name, group in t.groupby("task"):
        for controller, rows in group.groupby("controller"):
            wins, n = int(rows["success"].sum()), len(rows)
            low, high = wilson(wins, n)
            line = f"| {controller} | {n} | {wins} | {wins / n:.3f} | [{low:.3f}, {high:.3f}] |"
            assert line in report, (name, line)
    for figure in ("sweeps.png", "success_rates.png", "band_error.png"):
        assert (STORED / figure).stat().st_size > 10_000
        assert f"![{figure}]({figure})" in report


def test_the_campaign_file_is_the_one_the_table_answers():
    """The stored table is the shipped campaign's: its conditions and controllers."""
    from finemotion.studies import load_study

    campaign = load_study("paper_claim_realistic")
    t = table()
    assert sorted(t["condition"].unique().tolist()) == campaign.conditions()
    assert set(t["controller"]) == set(campaign.controllers) == set(LABELS)
    first = t[(t["condition"] == campaign.tasks[5].offset)].iloc[0]
    drawn = campaign.condition(campaign.tasks[5].offset)
    for key, value in drawn.items():
        if not isinstance(value, list):
            assert first[key] == pytest.approx(value), key


if __name__ == "__main__":  # print the page's tables
    t = table() if len(sys.argv) == 1 else __import__("pandas").read_json(sys.argv[1], lines=True)
    for arm in ARMS:
        for context in ("alone", "preset"):
            print(f"\n{arm} {context}")
            print("\n".join(tolerance_lines(t, arm, context)))
        print(f"\n{arm} at the preset")
        print("\n".join(preset_lines(t, arm)))
        print("reference", reference_torque(t, arm))
    print("\nnothing holds")
    print("\n".join(nothing_holds_lines(t)))
    print("\nprose")
    print("\n".join(prose_lines(t)))
