"""``finemotion reproduce``: the paper's study file run, and its claims judged one by one.

The study is the shipped scenario file ``paper_study`` (section 6 of the paper: the 2-DOF
arm, the mirror at 1 mm, the controllers' model 10 % light, the tool starting 0.1 m behind;
the choices the paper leaves open are written there). Its controllers (the paper's five,
and fine motion with the super-twisting stabilizer) run under every one of its variants:
the nominal conditions under continuous control, the same sampled at 1 and 2 ms, and a
sensitivity grid. This module only judges the paper's four claims from
the rows (each row's verdict is [`SimulationResult.outcome`][finemotion.SimulationResult.outcome])
and writes the report and the figures.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from finemotion.errors import ConfigError, FinemotionError, MissingDependencyError
from finemotion.results import SimulationResult
from finemotion.studies.loading import load_study
from finemotion.studies.outputs import output_folder, skip, write_figure, write_json, write_text
from finemotion.studies.report import fmt, outcome_cell, rates_lines
from finemotion.studies.runner import StudyResult, run_study
from finemotion.studies.study import Run, Study

__all__ = [
    "CONTROLLERS",
    "MAIN_VARIANTS",
    "NOMINAL",
    "PAPER_STUDY",
    "PAPER_TITLE",
    "QUICK_VARIANTS",
    "SMOOTH_FACTOR",
    "judge_claims",
    "paper_study",
    "reproduce",
]

PAPER_TITLE = "Adaptive Control for Robot Manipulators Executing Fine Motion Tasks"
"""The paper this library implements, by its title (the text at hand gives no authors,
venue or year, so none is cited)."""


PAPER_STUDY = "paper_study"
"""The shipped study file of the paper's section 6."""

NOMINAL = "nominal"
"""The variant of the paper's own conditions (continuous control)."""

MAIN_VARIANTS = (NOMINAL, "sampled 1 ms", "sampled 2 ms")
"""The variants whose runs the report shows in full and the figures draw."""

QUICK_VARIANTS = (*MAIN_VARIANTS, "inertia -30 %", "push 20 N towards the mirror")
"""The variants of ``--quick``."""

CONTROLLERS = (
    "computed_torque",
    "slotine_li",
    "fine_motion_baumgarte",
    "fine_motion_sliding",
    "fine_motion_sampled_sliding",
)
"""The study's controllers, by run name."""

SMOOTH_FACTOR = 1.1
"""Torques count as smooth when their total variation is at most this times the smoothest
baseline's (the paper gives no number)."""

_KEPT = {
    (NOMINAL, "computed_torque"): "computed_torque",
    (NOMINAL, "slotine_li"): "slotine_li",
    (NOMINAL, "fine_motion_baumgarte"): "fine_motion_baumgarte",
    (NOMINAL, "fine_motion_sliding"): "fine_motion_sliding",
    ("sampled 1 ms", "fine_motion_sliding"): "fine_motion_sliding_1khz",
    ("sampled 1 ms", "fine_motion_sampled_sliding"): "fine_motion_sampled_sliding_1khz",
    ("sampled 2 ms", "fine_motion_sampled_sliding"): "fine_motion_sampled_sliding_2ms",
}
"""The runs the figures need (variant, controller), and their label in the figures."""


def paper_study(*, quick: bool = False, plant: str = "pinocchio") -> Study:
    """The paper's study: the shipped ``paper_study`` file, its quick grid, another plant.

    Raises:
        ConfigError: an unknown plant (the options listed).
    """
    study = load_study(PAPER_STUDY)
    if plant != study.scenario.values[""]["plant"]:
        study = study.with_changes({"plant": plant})
    return study.select_variants(list(QUICK_VARIANTS)) if quick else study


def _sampled(study: Study, variant: str) -> bool:
    changed = study.scenario.with_changes(study.variants[variant])
    return changed.values[""]["control_period"] is not None


def judge_claims(result: StudyResult) -> list[dict[str, Any]]:
    """The paper's four claims, each with what this run measured and a verdict
    (``"agrees"``, ``"partly"`` or ``"disagrees"``), from the rows."""
    study = result.study
    band = study.band
    nominal = {c: result.row(c, NOMINAL) for c in CONTROLLERS}
    claims = []
    for key, paper_time, tolerance, text in (
        (
            "computed_torque",
            0.3,
            0.1,
            "Computed torque (poles -240, -250) makes the end-effector collide at t = 0.3 s",
        ),
        (
            "slotine_li",
            0.1,
            0.05,
            "Slotine and Li's controller collides during the transient, at t = 0.1 s",
        ),
    ):
        row = nominal[key]
        contact = row["first_contact_s"]
        if row["contact"] is None:
            verdict, measured = "disagrees", "contact was not measured"
        elif contact is None and row["status"] != "completed":
            verdict, measured = (
                "disagrees",
                f"the run did not complete ({row['status']}) and touched nothing before",
            )
        elif contact is None:
            verdict, measured = "disagrees", "no contact in the run"
        elif abs(contact - paper_time) <= tolerance:
            verdict, measured = "agrees", f"contact at {contact:.3f} s"
        else:
            verdict, measured = (
                "partly",
                f"contact, but at {contact:.3f} s instead of about {paper_time} s",
            )
        claims.append(
            {
                "claim": text,
                "paper": f"contact at about {paper_time} s",
                "measured": measured,
                "verdict": verdict,
            }
        )
    fm_run = nominal["fine_motion_sliding"]
    variations = [nominal[b]["torque_variation_Nm"] for b in ("computed_torque", "slotine_li")]
    smoothest = min(v for v in variations if v is not None) if any(variations) else None
    phi = fm_run["max_abs_phi_m"]
    within = bool(fm_run["success"]) and phi is not None and phi <= band
    smooth = (
        fm_run["torque_variation_Nm"] is not None
        and smoothest is not None
        and fm_run["torque_variation_Nm"] <= SMOOTH_FACTOR * smoothest
    )
    sampled = result.row("fine_motion_sliding", "sampled 1 ms")
    claims.append(
        {
            "claim": "The proposed controller stays within 1 mm with smooth torques",
            "paper": "within 1 mm, smooth control inputs (Figs. 3-4)",
            "measured": (
                f"continuous control: {outcome_cell(fm_run)}, max |phi| = "
                f"{fmt(phi, 1e3)} mm over the whole run, torque variation "
                f"{fmt(fm_run['torque_variation_Nm'], digits=1)} N m (smoothest baseline "
                f"{fmt(smoothest, digits=1)} N m; smooth means at most {SMOOTH_FACTOR:g} times "
                f"that); sampled at 1 kHz the same law gives {outcome_cell(sampled)}, max "
                f"|phi| = {fmt(sampled['max_abs_phi_m'], 1e3)} mm and torque variation "
                f"{fmt(sampled['torque_variation_Nm'], digits=0)} N m"
            ),
            "verdict": "agrees" if within and smooth else ("partly" if within else "disagrees"),
        }
    )
    continuous = [v for v in study.variants if not _sampled(study, v)]
    held = [v for v in study.variants if _sampled(study, v)]

    def failures(variants: list[str], controller: str) -> list[str]:
        return [v for v in variants if not result.row(controller, v)["success"]]

    sliding_fail = failures(continuous, "fine_motion_sliding")
    baumgarte_fail = failures(continuous, "fine_motion_baumgarte")
    sliding_sampled_fail = failures(held, "fine_motion_sliding")
    if not sliding_fail and baumgarte_fail and not sliding_sampled_fail:
        verdict = "agrees"
    elif not sliding_fail and baumgarte_fail:
        verdict = "partly"
    else:
        verdict = "disagrees"
    claims.append(
        {
            "claim": "Sliding mode worked in every condition, Baumgarte failed in some",
            "paper": "sliding mode: all conditions; Baumgarte: fails in some",
            "measured": (
                f"success = the run completed, no contact and |phi| <= {1e3 * band:g} mm after "
                f"{study.settle_time:g} s. Over {len(continuous)} continuous-control conditions "
                f"sliding mode fails in {len(sliding_fail)} ({', '.join(sliding_fail) or 'none'})"
                f" and Baumgarte in {len(baumgarte_fail)} "
                f"({', '.join(baumgarte_fail) or 'none'}); under sampled control the paper's "
                f"sliding mode fails in {len(sliding_sampled_fail)} of {len(held)} "
                f"({', '.join(sliding_sampled_fail) or 'none'})"
            ),
            "verdict": verdict,
        }
    )
    return claims


def reproduce(
    out: str | os.PathLike[str] = "results",
    *,
    quick: bool = False,
    progress: bool = True,
    workers: int | None = None,
    executor: Any = "local",
    figures: bool = True,
    plant: str = "pinocchio",
    study: Study | None = None,
) -> dict[str, Any]:
    """Rerun the paper's study and write ``summary.json``, ``report.md`` and figures to ``out``.

    ``summary.json`` and ``report.md`` are written as soon as the runs are done, then each
    figure, then the animation and its poster (the poster needs Playwright and Chromium;
    without them it is skipped with one line saying how to get it).

    Args:
        out: the output folder (checked before any run).
        quick: the variants of [`QUICK_VARIANTS`][finemotion.studies.paper.QUICK_VARIANTS] instead
            of the whole grid.
        progress: show a progress bar.
        workers: processes (default: every core).
        executor: where the runs execute ([`open_executor`][finemotion.studies.open_executor]).
        figures: write the PNG figures and the animation.
        plant: the true arm's physics, ``"pinocchio"`` or ``"mujoco"`` (on MuJoCo the
            mirror is a body, so the baselines' collisions meet a contact force).
        study: judge another study with the same controllers and main variants instead
            (e.g. [`paper_study`][finemotion.studies.paper_study] with changes); ``quick`` and
            ``plant`` then do not
            apply.

    Returns:
        The summary (the content of ``summary.json``).

    Raises:
        ConfigError: a bad output folder, plant, executor or worker count, before any run.
        ExecutorError: the executor lost runs.
    """
    folder = output_folder(out)
    if study is None:
        study = paper_study(quick=quick, plant=plant)
    _check_paper_like(study)

    def keep(run: Run) -> bool:
        return (run.variant, run.controller) in _KEPT

    result = run_study(
        study, executor=executor, max_workers=workers, progress=progress, keep_results=keep
    )
    summary = {
        "study": study.name,
        "description": study.description,
        "scenario": study.scenario.values,
        "choices": _choices(study),
        "controllers": study.controllers,
        "variants": study.variants,
        "settle_time_s": study.settle_time,
        "band_m": study.band,
        "runs": result.rows,
        "claims": judge_claims(result),
    }
    write_json(folder / "summary.json", summary)
    report = folder / "report.md"
    written: list[str] = []
    write_text(report, _report(result, summary, written))
    if figures:
        index = {variant: i for i, variant in enumerate(study.variants)}
        runs = {
            label: result.results[(index[variant], controller)]
            for (variant, controller), label in _KEPT.items()
            if (index.get(variant), controller) in result.results
        }
        for name, needs, draw in _FIGURES:
            missing = [label for label in needs if label not in runs]
            if missing:
                skip(name, f"the runs it draws could not be computed: {', '.join(missing)}")
                continue
            written.append(write_figure(folder, name, functools.partial(draw, runs=runs)))
            write_text(report, _report(result, summary, written))
        if all(label in runs for label in _ANIMATED):
            written += _animation(folder, study, runs)
        else:
            skip("animation.html", "the runs it shows could not be computed")
        write_text(report, _report(result, summary, written))
    return summary


def _check_paper_like(study: Study) -> None:
    """The claims need the five controllers and the three main variants."""
    missing = [c for c in CONTROLLERS if c not in study.controllers] + [
        v for v in MAIN_VARIANTS if v not in study.variants
    ]
    if missing:
        raise ConfigError(
            f"study '{study.name}' cannot be judged against the paper's claims: it lacks "
            f"{', '.join(missing)} (it needs the controllers {', '.join(CONTROLLERS)} and the "
            f"variants {', '.join(MAIN_VARIANTS)})",
            name="study",
            value=study.name,
        )


def _choices(study: Study) -> dict[str, str]:
    plant = study.scenario.values[""]["plant"]
    return {
        "plant_model": {
            "pinocchio": "free (the true arm, unconstrained), Pinocchio ABA, RK4; the mirror is "
            "only measured against",
            "mujoco": "free (the true arm, unconstrained), MuJoCo from the same URDF; continuous "
            "control: RK4 on mj_forward, sampled control: MuJoCo's RK4 per step dt; the mirror "
            "is a frictionless MuJoCo plane (solref 0.005 s, 1) the tool hits",
        }[plant],
        "controller_model": "the nominal arm with every mass and rotational inertia scaled by "
        "[model] (0.9: -10 %)",
        "adaptation": "all 22 parameters (10 per link, 2 viscous) adapt with Gamma",
        "multiplier": "from the controller's current estimate (multiplier = 'estimate')",
        "sampled_control": "zero-order hold at the variant's control_period",
        "sensitivity_grid": ", ".join(study.variants),
        "verdict": f"completed, no contact, |phi| <= {1e3 * study.band:g} mm after "
        f"{study.settle_time:g} s",
    }


def _report(result: StudyResult, summary: Mapping[str, Any], figures: Iterable[str]) -> str:
    study = result.study
    lines = [
        "# Reproduction of the paper's study (section 6)",
        "",
        f"The paper: *{PAPER_TITLE}*.",
        "",
        "Generated by `finemotion reproduce` from the study file `paper_study`. Every number "
        "below comes from this run. The scenario (the choices the paper leaves open are made "
        "in the study file):",
        "",
    ]
    lines += [f"- `{k}`: {v}" for k, v in summary["choices"].items()]
    lines += [
        "",
        "## Runs",
        "",
        f"The nominal conditions under continuous control, then sampled at 1 and 2 ms. "
        f"Outcome: completed, no contact and |phi| <= {1e3 * study.band:g} mm after "
        f"{study.settle_time:g} s; - marks what was not measured.",
        "",
        "| conditions | controller | outcome | first contact [s] | max penetration [mm] "
        "| max contact force [N] | max abs(phi) [mm] | band error after "
        f"{study.settle_time:g} s [mm] | tracking error after {study.settle_time:g} s [mm] "
        "| final tracking error [mm] | RMS torque [N m] | torque variation [N m] | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        if r["variant"] not in MAIN_VARIANTS:
            continue
        lines.append(
            f"| {r['variant']} | {r['controller']} | {outcome_cell(r)} | "
            f"{fmt(r['first_contact_s'])} | {fmt(r['max_penetration_m'], 1e3)} | "
            f"{fmt(r['max_contact_force_N'], digits=1)} | {fmt(r['max_abs_phi_m'], 1e3)} | "
            f"{fmt(r['band_error_m'], 1e3)} | {fmt(r['tracking_error_m'], 1e3)} | "
            f"{fmt(r['final_tracking_error_m'], 1e3)} | "
            f"{fmt(r['rms_torque_Nm'], digits=1)} | {fmt(r['torque_variation_Nm'], digits=1)} | "
            f"{r['status']} |"
        )
    lines += ["", "## The paper's claims", ""]
    for claim in summary["claims"]:
        lines += [
            f"### {claim['claim']}",
            "",
            f"- paper: {claim['paper']}",
            f"- this run: {claim['measured']}",
            f"- verdict: **{claim['verdict']}**",
            "",
        ]
    lines += [
        "## Sensitivity",
        "",
        "Every variant, every controller (the verdict as above).",
        "",
        "| conditions | controller | outcome | first contact [s] | max contact force [N] "
        f"| band error after {study.settle_time:g} s [mm] "
        f"| tracking error after {study.settle_time:g} s [mm] | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result.rows:
        lines.append(
            f"| {r['variant']} | {r['controller']} | {outcome_cell(r)} | "
            f"{fmt(r['first_contact_s'])} | {fmt(r['max_contact_force_N'], digits=1)} | "
            f"{fmt(r['band_error_m'], 1e3)} | {fmt(r['tracking_error_m'], 1e3)} | "
            f"{r['status']} |"
        )
    lines += ["", "## Success rates over the variants", "", *rates_lines(result)]
    lines += ["", "## Figures", ""]
    captions = _captions(study)
    for name in figures:
        if name.endswith(".png"):
            lines += [f"![{name}]({name})", "", f"*{captions[name]}*", ""]
    if "animation.html" in figures:
        lines += ["The animation (fine motion, computed torque ghosted) is `animation.html`.", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------- figures


def _clearance_figure(plt: Any, runs: Mapping[str, SimulationResult]) -> Any:
    from finemotion import plot

    titles = {
        "computed_torque": "Fig. 1a: computed torque",
        "slotine_li": "Fig. 2a: Slotine-Li",
        "fine_motion_sliding": "Fig. 3: fine motion + sliding mode",
    }
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 7.0), sharex=True, layout="constrained")
    shown: dict[str, Any] = {}
    for ax, (name, title) in zip(axes, titles.items(), strict=True):
        plot.plot_clearance({name: runs[name]}, ax=ax)
        ax.set_title(title)
        ax.set_ylim(-5, 5)
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            shown.setdefault(label, handle)
        ax.get_legend().remove()
        if ax is not axes[-1]:
            ax.set_xlabel("")
    # One legend for the three panels, above them: the runs, then the mirror and the band.
    order = [*titles, *(label for label in shown if label not in titles)]
    fig.legend(
        [shown[label] for label in order], order, loc="outside upper center", ncol=3, frameon=False
    )
    return fig


def _tracking_figure(plt: Any, runs: Mapping[str, SimulationResult]) -> Any:
    from finemotion import plot

    fig, ax = plt.subplots(figsize=(7.5, 3.6), layout="constrained")
    names = ("computed_torque", "slotine_li", "fine_motion_sliding", "fine_motion_baumgarte")
    plot.plot_tracking_error({k: runs[k] for k in names}, ax=ax)
    ax.set_title("tracking error along Z")
    return fig


def _torques_figure(plt: Any, runs: Mapping[str, SimulationResult]) -> Any:
    from finemotion import plot

    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True, layout="constrained")
    for ax, name, title in (
        (axes[0], "fine_motion_sliding", "Fig. 4: control input, continuous"),
        (axes[1], "fine_motion_sliding_1khz", "the same law sampled at 1 kHz"),
    ):
        plot.plot_torques({name: runs[name]}, ax=ax)
        ax.set_title(title)
    axes[0].set_xlabel("")
    return fig


def _joint_errors_figure(plt: Any, runs: Mapping[str, SimulationResult]) -> Any:
    from finemotion import plot

    fig, ax = plt.subplots(figsize=(7.5, 3.6), layout="constrained")
    plot.plot_joint_errors({"fine_motion_sliding": runs["fine_motion_sliding"]}, ax=ax)
    ax.set_title("Fig. 5: joint tracking errors")
    return fig


def _sampled_figure(plt: Any, runs: Mapping[str, SimulationResult]) -> Any:
    from finemotion import plot

    fig, ax = plt.subplots(figsize=(7.5, 3.6), layout="constrained")
    names = (
        "fine_motion_sliding_1khz",
        "fine_motion_sampled_sliding_1khz",
        "fine_motion_sampled_sliding_2ms",
    )
    plot.plot_clearance({k: runs[k] for k in names}, ax=ax)
    ax.set_ylim(-0.5, 3.0)
    ax.set_title("sampled control")
    return fig


_FIGURES = (
    ("clearance.png", ("computed_torque", "slotine_li", "fine_motion_sliding"), _clearance_figure),
    (
        "tracking_z.png",
        ("computed_torque", "slotine_li", "fine_motion_sliding", "fine_motion_baumgarte"),
        _tracking_figure,
    ),
    ("torques.png", ("fine_motion_sliding", "fine_motion_sliding_1khz"), _torques_figure),
    ("joint_errors.png", ("fine_motion_sliding",), _joint_errors_figure),
    (
        "sampled.png",
        (
            "fine_motion_sliding_1khz",
            "fine_motion_sampled_sliding_1khz",
            "fine_motion_sampled_sliding_2ms",
        ),
        _sampled_figure,
    ),
)
"""Each figure, the runs (labels of ``_KEPT``) it draws, and how."""


def _captions(study: Study) -> dict[str, str]:
    """The caption under each figure of the report."""
    delta = 1e3 * study.scenario.clearance
    return {
        "clearance.png": "Clearance of the tool to the mirror [mm] against time [s] under the "
        "nominal conditions (continuous control): computed torque (the paper's Fig. 1a), "
        "Slotine-Li (Fig. 2a) and fine motion with the sliding-mode stabilizer (Fig. 3). The "
        f"black line is the mirror, the grey band the growth surface ± {delta:g} mm; below "
        "zero the tool is in the mirror.",
        "tracking_z.png": "Tracking error of the tool point along Z [mm] against time [s] "
        "under the nominal conditions.",
        "torques.png": "Joint torques [N m] of fine motion with the sliding-mode stabilizer: "
        "under continuous control (the paper's Fig. 4) and the same law sampled at 1 kHz; "
        "joint 1 solid, joint 2 dashed.",
        "joint_errors.png": "Joint tracking errors q - q_d [rad] of fine motion with the "
        "sliding-mode stabilizer under the nominal conditions (the paper's Fig. 5); joint 1 "
        "solid, joint 2 dashed.",
        "sampled.png": "Clearance [mm] against time [s] under sampled control: the paper's "
        "sliding mode sampled at 1 kHz, and the sampled-control stabilizer at 1 kHz and at "
        f"2 ms; the grey band is the growth surface ± {delta:g} mm.",
        "animation.png": "A frame of `animation.html` at t = 1.5 s, seen from the free-space "
        "side of the mirror: fine motion (opaque) and computed torque (ghosted), with the "
        "desired and executed tool paths.",
    }


_ANIMATED = ("fine_motion_sliding", "computed_torque")


def _animation(folder: Path, study: Study, runs: Mapping[str, SimulationResult]) -> list[str]:
    """``animation.html`` (fine motion, computed torque ghosted) and, with a browser, a poster."""
    from finemotion import viz
    from finemotion.studies.build import build_setup

    nominal = list(study.variants).index(NOMINAL)
    run = next(r for r in study.runs() if r.condition == nominal)
    setup = build_setup(run.scenario)
    shown = {k: runs[k] for k in _ANIMATED}
    try:
        html = viz.animate(
            shown, path=folder / "animation.html", robot=setup.nominal, surface=setup.surface
        )
    except (FinemotionError, ValueError, OSError) as e:
        skip("animation.html", f"{type(e).__name__}: {e}")
        return []
    written = ["animation.html"]
    try:
        frame = viz.render_frames(html, [1.5], out_dir=folder / ".poster")[0]
    except MissingDependencyError as e:
        skip("animation.png (the animation's poster)", str(e))
        return written
    except Exception as e:  # an optional picture: whatever the browser did is said, not fatal
        skip("animation.png (the animation's poster)", f"{type(e).__name__}: {e}")
        return written
    poster = folder / "animation.png"
    frame.replace(poster)
    (folder / ".poster").rmdir()
    return [*written, poster.name]
