"""Every number in README.md and docs/ that comes from a run is checked against a run here.

The reproduction's numbers against the whole study run by the tests (``finemotion
reproduce``), the MuJoCo comparison against ``finemotion reproduce --quick --plant mujoco``,
and the campaigns' numbers against the tables their commands wrote (stored beside their
reports in ``docs/campaigns/``).
"""

from __future__ import annotations

import pytest
from helpers import REPO
from quoting import Quote, present

import finemotion as fm

DASH = "\N{EN DASH}"  # the docs' ranges and names (Slotine\N{EN DASH}Li) use it
README = (REPO / "README.md").read_text()
REPRODUCTION = (REPO / "docs" / "reproduction.md").read_text()
MUJOCO = (REPO / "docs" / "concepts" / "mujoco.md").read_text()


def rows_of(summary):
    return {(r["variant"], r["controller"]): r for r in summary["runs"]}


CHATTER = 0.10
"""The relative precision the reproduction page states for its chattering runs' numbers."""


@pytest.mark.slow
def test_the_reproduction_page_and_the_readme_quote_the_whole_study(reproduction):
    _, summary = reproduction
    row = rows_of(summary)
    ct, sl = row[("nominal", "computed_torque")], row[("nominal", "slotine_li")]
    sliding = row[("nominal", "fine_motion_sliding")]
    continuous = [v for v in summary["variants"] if not v.startswith("sampled")]
    baumgarte = [row[(v, "fine_motion_baumgarte")] for v in continuous]
    bands = [r["band_error_m"] for r in baumgarte]
    chatter = row[("sampled 1 ms", "fine_motion_sliding")]
    sampled = {v: row[(v, "fine_motion_sampled_sliding")] for v in ("sampled 1 ms", "sampled 2 ms")}
    assert all(row[(v, "fine_motion_sliding")]["success"] for v in continuous)
    assert not any(r["success"] for r in baumgarte)
    mm = 1e3  # the pages quote lengths in mm
    present(
        REPRODUCTION,
        [
            Quote("but at {:.3f} s, not at", ct["first_contact_s"]),
            Quote("({:.3f} mm deep)", mm * ct["max_penetration_m"]),
            Quote(
                "it does ({:.2f} mm deep), but at\n  {:.3f} s, not 0.1 s",
                mm * sl["max_penetration_m"],
                sl["first_contact_s"],
            ),
            Quote(
                "max |φ| = {:.3f} mm, no contact, torque variation {:.1f} N m against\n  "
                f"{{:.1f}} N m for Slotine{DASH}Li",
                mm * sliding["max_abs_phi_m"],
                sliding["torque_variation_Nm"],
                sl["torque_variation_Nm"],
            ),
            Quote(
                "over the\n  {} continuous-control conditions sliding mode succeeds "
                "in all {} and Baumgarte in none",
                len(continuous),
                len(continuous),
            ),
            Quote(
                f"{{:.2f}}{DASH}{{:.2f}} mm; it touches the mirror in {{}} of them",
                mm * min(bands),
                mm * max(bands),
                sum(bool(r["contact"]) for r in baumgarte),
            ),
            # The chattering runs: to 10 %, as the page says.
            Quote(
                "variation {:.2f} million N m), leaves the 1 mm band ({:.2f} mm after 0.5 s) and "
                "at 2 ms reaches\n  {:.1f} mm",
                1e-6 * chatter["torque_variation_Nm"],
                mm * chatter["band_error_m"],
                mm * row[("sampled 2 ms", "fine_motion_sliding")]["band_error_m"],
                rel=CHATTER,
            ),
            Quote(
                "at 1 ms, max |φ| = {:.3f} mm, {:.3f} mm after 0.5 s; at 2 ms,\n{:.3f} mm and "
                "{:.3f} mm",
                mm * sampled["sampled 1 ms"]["max_abs_phi_m"],
                mm * sampled["sampled 1 ms"]["band_error_m"],
                mm * sampled["sampled 2 ms"]["max_abs_phi_m"],
                mm * sampled["sampled 2 ms"]["band_error_m"],
            ),
            Quote(
                "Its torque variation is {:.1f} N m at 1 ms and\n{:.1f} N m at 2 ms against "
                "{:.1f} N m",
                sampled["sampled 1 ms"]["torque_variation_Nm"],
                sampled["sampled 2 ms"]["torque_variation_Nm"],
                sliding["torque_variation_Nm"],
            ),
            Quote(
                "(Baumgarte sampled at 1 ms: {:.1f} against\n{:.1f} continuous)",
                row[("sampled 1 ms", "fine_motion_baumgarte")]["torque_variation_Nm"],
                row[("nominal", "fine_motion_baumgarte")]["torque_variation_Nm"],
            ),
            Quote("the full run's (`finemotion reproduce`, {} runs)", len(summary["runs"])),
        ],
        "docs/reproduction.md",
    )
    present(
        README,
        [
            Quote(
                f"computed torque at {{:.3f}} s, not 0.3 s, and Slotine{DASH}Li at "
                "{:.2f} s, not 0.1 s",
                ct["first_contact_s"],
                sl["first_contact_s"],
            ),
            Quote("stays within {:.1f} mm with smooth torques", mm * sliding["max_abs_phi_m"]),
            Quote(
                "({:.3f} mm at 1 ms, {:.3f} mm at 2 ms)",
                mm * sampled["sampled 1 ms"]["max_abs_phi_m"],
                mm * sampled["sampled 2 ms"]["max_abs_phi_m"],
            ),
        ],
        "README.md",
    )
    assert [c["verdict"] for c in summary["claims"]] == ["partly", "partly", "agrees", "partly"]
    assert "*agrees*" in REPRODUCTION


@pytest.mark.slow
def test_the_mujoco_page_quotes_the_quick_study_on_both_plants(reproduction, mujoco_reproduction):
    pinocchio, mujoco = rows_of(reproduction[1]), rows_of(mujoco_reproduction[1])
    lines = []
    for variant in ("nominal", "sampled 1 ms", "sampled 2 ms"):
        for controller in ("computed_torque", "slotine_li"):
            a, b = pinocchio[(variant, controller)], mujoco[(variant, controller)]
            template = (
                f"| {variant} / {controller} | {{:.4f}} / {{:.4f}} | {{:.3f}} / {{:.3f}} | "
                "{:.0f} / {:.0f} | {:.3f} / {:.3f} | {:.1f} / {:.1f} |"
            )
            cells = [
                scale * r[key]
                for key, scale in (
                    ("first_contact_s", 1.0),
                    ("max_penetration_m", 1e3),
                    ("max_contact_force_N", 1.0),
                    ("band_error_m", 1e3),
                    ("torque_variation_Nm", 1.0),
                )
                for r in (a, b)
            ]
            lines.append(Quote(template, *cells))
    present(MUJOCO, lines, "docs/concepts/mujoco.md")
    verdicts = ", ".join(c["verdict"] for c in mujoco_reproduction[1]["claims"])
    assert f"are the same ({verdicts})" in MUJOCO


CAMPAIGNS = (REPO / "docs" / "concepts" / "campaigns.md").read_text()
NAMES = {
    "fine_motion_sliding": "fine motion + the paper's sliding mode",
    "fine_motion_baumgarte": "fine motion + Baumgarte",
    "fine_motion_sampled_sliding": "fine motion + the sampled-control stabilizer",
    "fine_motion_super_twisting": "fine motion + super-twisting",
    "slotine_li": f"Slotine{DASH}Li",
    "computed_torque": "computed torque",
}


def campaign_table(name: str):
    import pandas as pd

    return pd.read_parquet(REPO / "docs" / "campaigns" / name / "results.parquet")


def rates_of(table):
    from finemotion.studies import wilson_interval

    out = {}
    for controller, rows in table.groupby("controller", sort=False):
        wins, n = int(rows["success"].sum()), len(rows)
        out[controller] = (wins, n, wilson_interval(wins, n), int((rows["contact"] == True).sum()))  # noqa: E712
    return out


def campaign_lines(name: str) -> list[str]:
    """What the campaigns page and the README say of a shipped campaign's stored table."""
    table = campaign_table(name)
    rates = rates_of(table)
    lines = []
    for controller, (wins, n, (low, high), contacts) in rates.items():
        cells = [NAMES[controller], f"{wins} / {n}", f"[{low:.3f}, {high:.3f}]", str(contacts)]
        if name == "paper_claim_continuous":
            band = 1e3 * table.loc[table["controller"] == controller, "band_error_m"]
            cells.append(f"{band.min():.3g} {DASH} {band.max():.3g} (median {band.median():.2g})")
        lines.append("| " + " | ".join(cells) + " |")
    by = {c: rows for c, rows in table.groupby("controller")}
    elbow = table["robot.q_guess[1]"] > 0  # elbow down: q2 > 0
    if name == "paper_claim":
        sliding, sampled = by["fine_motion_sliding"], by["fine_motion_sampled_sliding"]
        twisting = by["fine_motion_super_twisting"]
        ct, baumgarte = by["computed_torque"], by["fine_motion_baumgarte"]
        rate = {
            p: 100 * sliding.loc[sliding["control_period"] == p, "success"].mean()
            for p in (1e-3, 2e-3)
        }
        ct_down = 100 * ct.loc[elbow[ct.index], "success"].mean()
        ct_up = 100 * ct.loc[~elbow[ct.index], "success"].mean()
        band = 1e3 * baumgarte["band_error_m"]
        ratio = table["tracking_error_m"] / table["path_length_m"]
        lines += [
            f"No run of this campaign left its path (its tracking error after 0.5 s is at most "
            f"{100 * ratio.max():.0f} % of the\npath's length, against the verdict's "
            f"{100 * fm.TRACKING_FRACTION:.0f} %)",
            f"(its band error is {band.min():.2g}{DASH}{band.max():.3g} mm, "
            f"median {band.median():.2g} mm)",
            f"{rate[1e-3]:.1f} % success at\n  1 ms and {rate[2e-3]:.0f} % at 2 ms",
            f"(band error at most {1e3 * sampled['band_error_m'].max():.3f} mm)",
            f"band error\n  at most {1e3 * twisting['band_error_m'].max():.3f} mm, median "
            f"{1e3 * twisting['band_error_m'].median():.3f} mm",
            f"(band error at most {1e3 * ct['band_error_m'].max():.2f} mm)",
            f"in {100 * ct['contact'].mean():.0f} % of the conditions",
            f"({ct_down:.0f} % success elbow down,\n  {ct_up:.0f} % elbow up)",
        ]
    else:
        baumgarte = by["fine_motion_baumgarte"]
        up = 100 * baumgarte.loc[~elbow[baumgarte.index], "contact"].mean()
        down = 100 * baumgarte.loc[elbow[baumgarte.index], "contact"].mean()
        sliding = rates["fine_motion_sliding"]
        assert not (table["tracking_error_m"] > table["tracking_bound_m"]).any()  # "nor any"
        lines += [
            f"it touched the mirror in {up:.0f} % of the\nelbow-up conditions and {down:.0f} % "
            "of the elbow-down ones",
            f"Baumgarte's method failed in {len(baumgarte) - int(baumgarte['success'].sum())}",
            f"With at most {sliding[1] - sliding[0]} failures in {sliding[1]}, the\nsliding mode's "
            f"failure rate in this population is below {100 * (1 - sliding[2][0]):.1f} % at 95 % "
            "confidence",
        ]
    return lines


@pytest.mark.parametrize("name", ["paper_claim", "paper_claim_continuous"])
def test_the_campaigns_page_quotes_the_stored_tables(name):
    present(CAMPAIGNS, campaign_lines(name), "docs/concepts/campaigns.md")
    report = (REPO / "docs" / "campaigns" / name / "report.md").read_text()
    for controller, (wins, n, (low, high), contacts) in rates_of(campaign_table(name)).items():
        assert (
            f"| {controller} | {n} | {wins} | {wins / n:.3f} | [{low:.3f}, {high:.3f}] | "
            f"{contacts} |" in report
        )
    assert f"`finemotion campaign {name}" in CAMPAIGNS


def test_the_readme_quotes_the_stored_campaigns():
    continuous = rates_of(campaign_table("paper_claim_continuous"))
    sampled = rates_of(campaign_table("paper_claim"))
    present(
        README,
        [
            f"paper's sliding mode keeps the tool in the band\nin "
            f"{continuous['fine_motion_sliding'][0]} of {continuous['fine_motion_sliding'][1]} and "
            f"Baumgarte in {continuous['fine_motion_baumgarte'][0]}",
            f"sampled at 1 or 2 ms the paper's sliding\nmode succeeds in "
            f"{sampled['fine_motion_sliding'][0]} "
            f"and the sampled-control stabilizer in {sampled['fine_motion_sampled_sliding'][0]}",
        ],
        "README.md",
    )


IDENTIFICATION = (REPO / "docs" / "concepts" / "identification.md").read_text()


@pytest.mark.slow
@pytest.mark.numerics
def test_the_consistent_adaptation_table_is_what_the_runs_give():
    import numpy as np
    from helpers import smallest_pseudo_inertia_eigenvalue, study

    import finemotion as fm

    scenario = study("paper_study", duration=1.5).scenario
    setup = fm.studies.build_setup(scenario)
    gains = scenario.section("gains")
    cells = {}
    for consistent in (False, True):
        controller = fm.FineMotionController(
            setup.model,
            setup.task,
            setup.trajectory,
            Kd=gains["Kd"],
            Gamma=gains["Gamma"],
            alpha=gains["alpha"],
            lambda_d=gains["lambda_d"],
            stabilizer=fm.BaumgarteStabilizer(10.0, 50.0),
            physically_consistent=consistent,
        )
        r = fm.simulate(
            fm.FreePlant(setup.true_arm), controller, duration=1.5, dt=2.5e-4, q0=setup.q0
        )
        assert r.status == "completed"
        eig = np.array([smallest_pseudo_inertia_eigenvalue(th, 2) for th in r.theta_hat])
        cells[consistent] = (eig, r.max_abs_phi(), np.abs(r.joint_error[-1]).max(), r.t)
    (eig, phi, error, t), (eig_c, phi_c, error_c, _) = cells[False], cells[True]
    minus = "\N{MINUS SIGN}"
    first = t[np.argmax(eig < 0.0)]
    page = IDENTIFICATION.replace(minus, "-")  # the page's minus sign is the typeset one
    present(
        page,
        [
            Quote(
                "| smallest pseudo-inertia eigenvalue | {:.2f} (below zero from {:.0f} ms) | "
                "{:.1e} |",
                eig.min(),
                1e3 * first,
                eig_c.min(),
            ),
            Quote(r"| $\max\lvert\varphi\rvert$ | {:.0f} mm | {:.1f} mm |", 1e3 * phi, 1e3 * phi_c),
            Quote(
                "| final joint error, max over the joints | {:.1e} rad | {:.1e} rad |",
                error,
                error_c,
            ),
        ],
        "docs/concepts/identification.md",
    )
    # The Panda pillar helix: no fixed partition is regular over 3 s; over the shipped 1 s
    # the UR5's gains complete with and without the option.
    three = study("panda_pillar_nozzle", duration=3.0).scenario
    with pytest.raises(fm.SingularConstraintError, match="every choice of q2 joints"):
        fm.studies.build_setup(three)
    scenario = study("panda_pillar_nozzle").scenario
    assert scenario.section("")["duration"] == 1.0
    setup = fm.studies.build_setup(scenario)
    peaks = {}
    for consistent in (False, True):
        controller = fm.FineMotionController(
            setup.model,
            setup.task,
            setup.trajectory,
            control_period=1e-3,
            Kd=10.0,
            Gamma=0.5,
            alpha=10.0,
            lambda_d=10.0,
            stabilizer=fm.SampledSlidingModeStabilizer(10.0, 50.0, 10.0, 1e-3),
            physically_consistent=consistent,
        )
        r = fm.simulate(
            fm.FreePlant(setup.true_arm),
            controller,
            duration=1.0,
            dt=5e-4,
            q0=setup.q0,
            control_period=1e-3,
        )
        assert r.completed, r.message
        peaks[consistent] = np.abs(r.phi).max()
    present(
        IDENTIFICATION,
        [
            Quote(
                r"$\max\lvert\varphi\rvert$ of {:.1f} um without the option and {:.1f} um with it",
                1e6 * peaks[False],
                1e6 * peaks[True],
            ),
        ],
        "docs/concepts/identification.md",
    )
