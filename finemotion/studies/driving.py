"""A study's controller on a real arm: the dry run, the run, and their files.

[`drive_study`][finemotion.studies.driving.drive_study] builds the study's controller (its
first condition; its ``[spec]`` states the arm), reads where the arm is, runs the whole drive
first against a [`SimulatedDriver`][finemotion.drivers.SimulatedDriver] from there (the
scenario's true arm with the rotor inertia the driver knows, the spec's hardware), and
drives the arm only when the dry run completed and succeeded.
[`write_drive_outputs`][finemotion.studies.driving.write_drive_outputs] writes the run as
``finemotion run`` writes a simulated one (``summary.json``, ``report.md``,
``clearance.png``, ``animation.html``), ``run.npz`` (the run's
[`SimulationResult`][finemotion.SimulationResult], every tick as the arm reported it), and
``drive.json`` with the timing, the arm's count of late ticks and the dry run.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from finemotion.drive import ArmRun, Envelope, check_spec, drive
from finemotion.drivers.base import Driver
from finemotion.drivers.simulated import SimulatedDriver
from finemotion.errors import ConfigError, SpecMismatchError
from finemotion.studies.build import build_controller, build_plant, build_setup, build_spec
from finemotion.studies.outputs import write_json, write_text
from finemotion.studies.report import fmt, write_run_outputs
from finemotion.studies.runner import StudyResult, _empty_row
from finemotion.studies.study import Run, Study

__all__ = ["DriveOutcome", "drive_study", "write_drive_outputs"]


@dataclass
class DriveOutcome:
    """A drive of a study: the dry run, and the run on the arm (``None`` when the dry run
    did not succeed, or when the arm is the simulated one: the dry run is then the run)."""

    study: Study
    run: Run
    dry_run: ArmRun
    dry_row: dict[str, Any]
    arm_run: ArmRun | None
    arm_row: dict[str, Any] | None

    @property
    def final(self) -> tuple[ArmRun, dict[str, Any]]:
        """The run that counts: on the arm when it ran, else the dry run."""
        if self.arm_run is not None and self.arm_row is not None:
            return self.arm_run, self.arm_row
        return self.dry_run, self.dry_row


def study_run(study: Study, controller: str) -> Run:
    """The study's run of ``controller`` under its first condition.

    Raises:
        ConfigError: a campaign (drawn conditions), or a controller the study does not have.
    """
    if study.drawn:
        raise ConfigError(
            f"{study.name} draws its conditions ([vary]): drive a scenario, not a campaign",
            name="scenario",
        )
    study.require_controller(controller)
    return study.run(0, controller)


def drive_study(
    study: Study,
    driver: Driver,
    *,
    controller: str = "fine_motion",
    envelope: Envelope | None = None,
    dry_paced: bool = True,
) -> DriveOutcome:
    """The dry run, then (when it succeeded, and the driver is not the simulated one) the run
    on ``driver``'s arm (see the module).

    Raises:
        SpecMismatchError: the scenario has no ``[spec]``, or its spec does not state the arm;
            before the arm moves.
        ConfigError: a campaign, an unknown controller, no compiled step.
    """
    run = study_run(study, controller)
    scenario = run.scenario
    spec = build_spec(scenario)
    if spec is None:
        raise SpecMismatchError(
            f"{study.name} has no [spec]: driving an arm needs one that states it (e.g. "
            "[spec] arm = 'fr3', designed = true)",
            figure="spec",
        )
    check_spec(driver, spec)
    setup = build_setup(scenario)
    law = build_controller(run.kind, scenario, setup)
    top = scenario.values[""]
    where = np.asarray(driver.connect().q, dtype=float)
    inertia = getattr(driver, "rotor_inertia", None)
    arm = setup.true_arm if inertia is None else setup.true_arm.with_rotor_inertia(inertia)
    dry = SimulatedDriver(
        build_plant(scenario, dataclasses.replace(setup, true_arm=arm)),
        where,
        period=driver.period,
        spec=spec,
        model=law.model,
        compensates_gravity=driver.compensates_gravity,
        paced=dry_paced,
    )
    options = {
        "duration": top["duration"],
        "task": setup.task,
        "band": study.band,
        "tracking_bound": study.tracking_bound,
        "envelope": envelope,
    }
    dry_run = drive(dry, law, **options)
    dry_row = _row(run, study, dry_run)
    if isinstance(driver, SimulatedDriver) or not dry_row["success"]:
        return DriveOutcome(study, run, dry_run, dry_row, None, None)
    arm_run = drive(driver, law, **options)
    return DriveOutcome(study, run, dry_run, dry_row, arm_run, _row(run, study, arm_run))


def _row(run: Run, study: Study, arm: ArmRun) -> dict[str, Any]:
    """The run's row, as a simulated run's: the outcome and the metrics; a drive whose run
    never started is an ``"error"`` row with the drive's message."""
    row = _empty_row(run)
    if arm.result is None:
        row.update(status=arm.status, message=arm.message, reason="the run did not start")
        return row
    summary = arm.result.summary(
        settle_time=study.settle_time, band=study.band, tracking_bound=study.tracking_bound
    )
    row.update({k: v for k, v in summary.items() if k in row})
    row["guard_clips"] = arm.guard_clips
    return row


def write_drive_outputs(outcome: DriveOutcome, folder: Path, *, arm: str) -> list[Path]:
    """``summary.json``, ``report.md``, ``clearance.png`` and ``animation.html`` of the run
    that counts, and ``drive.json``: both runs' status, timing and the arm's health."""
    final, row = outcome.final
    results = {} if final.result is None else {(0, outcome.run.controller): final.result}
    study_result = StudyResult(study=outcome.study, rows=[row], results=results)
    written = write_run_outputs(study_result, folder, figures=True, animation=True)
    drive_file = {
        "arm": arm,
        "ran_on_the_arm": outcome.arm_run is not None,
        "dry_run": {**outcome.dry_run.describe(), "row": outcome.dry_row},
        "run": None
        if outcome.arm_run is None
        else {**outcome.arm_run.describe(), "row": outcome.arm_row},
    }
    written.append(write_json(folder / "drive.json", drive_file))
    if final.result is not None:  # every logged tick, from what the arm reported
        written.append(final.result.save(folder / "run.npz"))
    report = folder / "report.md"
    text = report.read_text() + "\n" + "\n".join(_arm_lines(outcome, arm)) + "\n"
    write_text(report, text)
    return written


def _arm_lines(outcome: DriveOutcome, arm: str) -> list[str]:
    lines = ["## On the arm", ""]
    runs = [("dry run (simulated arm, the spec's hardware)", outcome.dry_run, outcome.dry_row)]
    if outcome.arm_run is not None and outcome.arm_row is not None:
        runs.append((f"the arm ({arm})", outcome.arm_run, outcome.arm_row))
    elif arm != "simulated":
        lines += [
            "The dry run did not succeed, so the arm was not driven: "
            f"{outcome.dry_row['reason'] or outcome.dry_run.message}.",
            "",
        ]
    lines += [
        "| run | status | ended in | band error [mm] | step p50 / p99 / max [us] | read to "
        "send p99 [us] | missed ticks | late (arm's count) | guard clips |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, arm_run, row in runs:
        timing = arm_run.timing
        step, compute = timing["step_s"], timing["compute_s"]
        health = arm_run.health
        late = "-" if health is None else f"{health.late} of {health.ticks}"
        lines.append(
            f"| {name} | {arm_run.status} | {arm_run.phase} | {fmt(row['band_error_m'], 1e3)} | "
            f"{_us(step['p50'])} / {_us(step['p99'])} / {_us(step['max'])} | "
            f"{_us(compute['p99'])} | {timing['missed']} | {late} | {arm_run.guard_clips} |"
        )
    lines.append("")
    for name, arm_run, _ in runs:
        if arm_run.message:
            lines += [f"- {name}: {arm_run.message}"]
    return lines


def _us(value: float | None) -> str:
    return "-" if value is None else f"{1e6 * value:.0f}"
