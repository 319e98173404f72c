"""The ``finemotion`` command line."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import os
import sys
from collections import Counter
from collections.abc import Mapping, Sequence

from finemotion._compiled import BACKENDS
from finemotion._strict_json import dumps
from finemotion.bench import (
    BUSY_WAIT,
    REALTIME_DURATION,
    REALTIME_RATE,
    REALTIME_ROBOT,
    STEP_STUDIES,
)
from finemotion.bench.process import PIN_LAST
from finemotion.errors import ConfigError, FinemotionError
from finemotion.plants import PLANT_NAMES
from finemotion.robot import Robot, paper_arm


def _load(args: argparse.Namespace) -> Robot:
    locked = _locks(getattr(args, "lock", None))
    if args.urdf is not None:
        return Robot.from_urdf(args.urdf, args.tool_frame, locked_joints=locked)
    if args.robot == "paper_arm":
        return paper_arm()
    return Robot.from_example(args.robot, tool_frame=args.tool_frame, locked_joints=locked)


def _locks(given: list[str] | None) -> dict[str, float] | None:
    """``--lock JOINT[=POSITION]`` options as ``locked_joints`` (no position: ``nan``, the
    reference posture's, or where a mimic joint's leader puts it)."""
    if not given:
        return None
    locked = {}
    for item in given:
        name, _, position = item.partition("=")
        try:
            locked[name] = float(position) if position else math.nan
        except ValueError:
            raise ConfigError(
                f"--lock takes JOINT or JOINT=POSITION (a number, rad or m), got {item!r}",
                name="lock",
                value=item,
            ) from None
    return locked


def _joint_limits(robot: Robot) -> dict[str, list[float] | str]:
    """Each joint's position limits [rad or m], read at its own ``idx_q``; continuous
    joints (``(cos, sin)`` coordinates) are ``"continuous"``."""
    model = robot.model
    lower, upper = robot.position_limits
    limits: dict[str, list[float] | str] = {}
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq == 1:
            limits[model.names[j]] = [float(lower[joint.idx_q]), float(upper[joint.idx_q])]
        else:
            limits[model.names[j]] = "continuous"
    return limits


def _info(args: argparse.Namespace) -> int:
    robot = _load(args)
    limits = _joint_limits(robot)
    out = {
        "name": robot.name,
        "urdf": str(robot.urdf_path),
        "nq": robot.nq,
        "nv": robot.nv,
        "joints": list(robot.joint_names),
        "joint_limits": limits,
        "frames": list(robot.frame_names),
        "tool_frame": robot.tool_frame,
        "tool_frame_reason": robot.tool_frame_reason,
        "reference_posture": robot.angles(robot.reference_configuration).tolist(),
        "masses_kg": robot.masses,
        "total_mass_kg": robot.total_mass,
        "damping": robot.damping.tolist(),
        "num_parameters": robot.num_parameters,
        "base_parameters": robot.base_parameters().count,
        "base_parameters_rigid_body": robot.base_parameters(include_damping=False).count,
        "locked_joints": robot.locked_joints,
    }
    if args.json:
        print(dumps(out, indent=2))
        return 0
    print(f"robot          {robot.name}  ({robot.urdf_path})")
    print(f"dof            nq = {robot.nq}, nv = {robot.nv}")
    print(
        "joints         "
        + ", ".join(
            f"{n} {lim}" if isinstance(lim, str) else f"{n} [{lim[0]:.3g}, {lim[1]:.3g}]"
            for n, lim in limits.items()
        )
    )
    print(f"frames         {', '.join(robot.frame_names)}")
    print(
        f"tool frame     {robot.tool_frame}  ({robot.tool_frame_reason})  "
        f"offset {robot.tool_offset.tolist()} m"
    )
    print(
        "reference      "
        + ", ".join(f"{a:.4g}" for a in robot.angles(robot.reference_configuration))
        + " (one angle per joint)"
    )
    print("masses         " + ", ".join(f"{n}: {m:.4g} kg" for n, m in robot.masses.items()))
    print(f"total mass     {robot.total_mass:.4g} kg")
    print(f"damping B0     {robot.damping.tolist()} N m s/rad")
    print(
        f"parameters     p = {robot.num_parameters} (10 per body + {robot.nv} viscous), "
        f"{out['base_parameters']} identifiable "
        f"({out['base_parameters_rigid_body']} rigid-body + {robot.nv} viscous)"
    )
    if robot.locked_joints:
        print(f"locked joints  {robot.locked_joints}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from finemotion.bench import (
        BENCH_ROBOTS,
        campaign_throughput,
        format_campaign_table,
        format_table,
        run_benchmarks,
    )

    if args.realtime:
        return _bench_realtime(args)
    given = [k for k in REALTIME_OPTIONS if getattr(args, k) is not None]
    if given:
        raise ConfigError(
            f"--{given[0].replace('_', '-')} is an option of `finemotion bench --realtime`",
            name=given[0],
        )
    if args.campaign:
        rates = campaign_throughput(samples=args.samples)
        print(dumps(rates, indent=2) if args.json else format_campaign_table(rates))
        return 0
    robots = tuple(args.robots) if args.robots else BENCH_ROBOTS
    results = run_benchmarks(robots, min_time=args.min_time)
    print(dumps(results, indent=2) if args.json else format_table(results))
    return 0


def _bench_realtime(args: argparse.Namespace) -> int:
    from finemotion.bench import format_realtime_table, realtime_loop

    for other, given in (("--campaign", args.campaign), ("--robots", args.robots is not None)):
        if given:
            raise ConfigError(
                f"--realtime and {other} are different benchmarks: give one (the arm of "
                "--realtime is --robot)",
                name=other[2:],
            )
    run = realtime_loop(
        REALTIME_ROBOT if args.robot is None else args.robot,
        rate=REALTIME_RATE if args.rate is None else args.rate,
        duration=REALTIME_DURATION if args.duration is None else args.duration,
        busy_wait=BUSY_WAIT if args.busy_wait is None else args.busy_wait,
        pin=None if args.pin is None else _cpu(args.pin),
        mlock=True if args.mlock is None else args.mlock,
        fifo=args.fifo,
        backend="auto" if args.backend is None else args.backend,
    )
    summary = run.summary()
    print(dumps(summary, indent=2) if args.json else format_realtime_table(summary))
    return 0


def _cpu(text: str) -> int | str | None:
    """``--pin``'s value: a CPU's number, ``last`` or ``none``."""
    if text.isdigit():
        return int(text)
    if text in (PIN_LAST, "none"):
        return None if text == "none" else text
    raise ConfigError(
        f"--pin must be a CPU's number, {PIN_LAST!r} or 'none', got {text!r}",
        name="pin",
        value=text,
    )


def _print_rows(rows: list[dict[str, object]], width: int) -> None:
    for r in rows:
        label = f"{r['variant']}/{r['controller']}" if r["variant"] else str(r["controller"])
        contact = r["first_contact_s"]
        shown = (
            "not measured"
            if r["contact"] is None
            else ("none" if contact is None else f"{float(contact):.3f} s")  # type: ignore[arg-type]
        )
        band = r["band_error_m"]
        band_text = "-" if band is None else f"{1e3 * float(band):8.3f} mm"  # type: ignore[arg-type]
        tracking = r.get("tracking_error_m")
        tracking_text = "-" if tracking is None else f"{1e3 * float(tracking):6.1f} mm"  # type: ignore[arg-type]
        verdict = "success" if r["success"] else f"fail ({r['reason']})"
        print(
            f"  {label:<{width}} contact {shown:>9}  band error {band_text:>11}  "
            f"tracking error {tracking_text:>9}  {verdict}"
        )


REALTIME_OPTIONS = ("robot", "duration", "rate", "backend", "busy_wait", "pin", "mlock", "fifo")
"""The options of ``finemotion bench`` that only ``--realtime`` takes."""

NONE_COMPLETED = 1
"""The exit status of ``finemotion run`` and ``campaign`` when not one run completed (every
row an ``error``, ``diverged``, ...): the outputs are written, and the status says that they
hold no completed run. Errors raised before or during the work exit with 2."""


def _completion(rows: Sequence[Mapping[str, object]], where: str) -> int:
    """0 if a row completed; else say on stderr how the runs ended, and `NONE_COMPLETED`."""
    statuses = Counter(str(r["status"]) for r in rows)
    if statuses["completed"]:
        return 0
    how = ", ".join(f"{n} {status}" for status, n in sorted(statuses.items()))
    print(
        f"finemotion: error: no run completed ({len(rows)} runs: {how}); the rows are in {where}",
        file=sys.stderr,
    )
    return NONE_COMPLETED


def _reproduce(args: argparse.Namespace) -> int:
    from finemotion.studies import output_folder, reproduce
    from finemotion.studies.journal import locked_folder
    from finemotion.studies.paper import MAIN_VARIANTS

    with locked_folder(output_folder(args.out)):
        summary = reproduce(
            args.out,
            quick=args.quick,
            progress=not args.json,
            workers=args.workers,
            executor=args.executor,
            plant=args.plant,
        )
    if args.json:
        print(dumps(summary, indent=2))
        return 0
    print(f"wrote {args.out}/summary.json, {args.out}/report.md and figures")
    _print_rows([r for r in summary["runs"] if r["variant"] in MAIN_VARIANTS], 44)
    for claim in summary["claims"]:
        print(f"  [{claim['verdict']}] {claim['claim']}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from finemotion.studies import (
        check_runs,
        load_study,
        output_folder,
        run_study,
        write_run_outputs,
    )
    from finemotion.studies.journal import locked_folder

    study = load_study(args.scenario)
    if study.drawn:
        raise FinemotionError(
            f"{args.scenario} draws its conditions ([vary]): run it with `finemotion campaign`"
        )
    check_runs(study)  # every run on its arm, before anything is written
    outputs = study.scenario.values["outputs"]
    with locked_folder(output_folder(args.out)) as folder:
        result = run_study(
            study,
            executor=args.executor,
            max_workers=args.workers,
            progress=not args.quiet,
            keep_results=outputs["figures"] or outputs["animation"],
        )
        write_run_outputs(
            result, folder, figures=outputs["figures"], animation=outputs["animation"]
        )
    print(f"wrote {args.out}/summary.json, {args.out}/report.md")
    _print_rows(result.rows, 30)
    return _completion(result.rows, f"{args.out}/summary.json")


def _drive(args: argparse.Namespace) -> int:
    from finemotion.drive import check_spec
    from finemotion.drivers import Driver, SimulatedDriver
    from finemotion.errors import SpecMismatchError
    from finemotion.studies import check_runs, load_study, output_folder
    from finemotion.studies.build import build_plant, build_setup, build_spec
    from finemotion.studies.driving import drive_study, study_run, write_drive_outputs
    from finemotion.studies.journal import locked_folder

    study = load_study(args.scenario)
    run = study_run(study, args.controller)  # before anything is written or connected
    check_runs(study)
    spec = build_spec(run.scenario)
    if spec is None:
        raise SpecMismatchError(
            f"{study.name} has no [spec]: driving an arm needs one that states it (e.g. "
            "[spec] arm = 'fr3', designed = true)",
            figure="spec",
        )
    driver: Driver
    if args.arm == "franka":
        from finemotion.drivers.franka import FrankaDriver

        if args.host is None:
            raise ConfigError("--arm franka needs --host (the arm's address)", name="host")
        driver = FrankaDriver(args.host, recover=args.recover)
    else:
        if args.host is not None:
            raise ConfigError("--host goes with --arm franka", name="host", value=args.host)
        from finemotion.drivers.franka import FRANKA_ARMS

        setup = build_setup(run.scenario)
        guess = run.scenario.values["robot"]["q_guess"]
        where = setup.q0 if guess is None else setup.model.as_configuration(guess, "q_guess")
        arm = setup.true_arm
        if spec.name in FRANKA_ARMS:  # a simulated Franka carries its rotors
            arm = arm.with_rotor_inertia(FRANKA_ARMS[spec.name]["rotor_inertia"])
        driver = SimulatedDriver(
            build_plant(run.scenario, dataclasses.replace(setup, true_arm=arm)),
            where,
            period=run.scenario.values[""]["control_period"],
            spec=spec,
            model=setup.model,
            compensates_gravity=True,
        )
    check_spec(driver, spec)
    out = args.out if args.out is not None else os.path.join("results", f"{study.name}-drive")
    with locked_folder(output_folder(out)) as folder:
        outcome = drive_study(study, driver, controller=args.controller)
        write_drive_outputs(outcome, folder, arm=args.arm)
    final, row = outcome.final
    print(f"wrote {out}/summary.json, {out}/report.md, {out}/drive.json")
    dry = outcome.dry_run
    print(f"dry run: {dry.status}, band error {_mm(outcome.dry_row['band_error_m'])} mm")
    if outcome.arm_run is None and args.arm != "simulated":
        print(
            "finemotion: error: the dry run did not succeed, so the arm was not driven: "
            f"{outcome.dry_row['reason'] or dry.message}",
            file=sys.stderr,
        )
        return NONE_COMPLETED
    timing = final.timing
    late = final.health.late_share if final.health is not None else None
    print(
        f"{args.arm}: {final.status}, band error {_mm(row['band_error_m'])} mm, "
        f"step p50 {_us(timing['step_s']['p50'])} us, p99 {_us(timing['step_s']['p99'])} us, "
        f"late ticks {'-' if late is None else f'{100 * late:.2f} %'}"
        + (f"; {final.message}" if final.message else "")
    )
    return 0 if final.status == "completed" else NONE_COMPLETED


def _mm(value: object) -> str:
    return "-" if not isinstance(value, float) else f"{1e3 * value:.4g}"


def _us(value: float | None) -> str:
    return "-" if value is None else f"{1e6 * value:.0f}"


def _campaign(args: argparse.Namespace) -> int:
    from finemotion.studies import (
        check_runs,
        load_study,
        output_folder,
        run_study,
        write_campaign_outputs,
    )
    from finemotion.studies.journal import locked_folder

    campaign = load_study(args.campaign)
    if args.samples is not None:
        campaign = campaign.with_samples(args.samples)
    check_runs(campaign)  # every condition on its arm, before anything is written
    out = args.out if args.out is not None else os.path.join("results", campaign.name)
    with locked_folder(output_folder(out)) as folder:
        result = run_study(
            campaign,
            executor=args.executor,
            max_workers=args.workers,
            progress=not args.quiet,
            out=folder,
            restart=args.restart,
        )
        written = write_campaign_outputs(
            result, folder, format=args.format, figures=not args.no_figures
        )
    print(f"wrote {', '.join(str(p) for p in written)}")
    for r in result.rates():
        print(
            f"  {r['controller']:<30} success {r['successes']:>5}/{r['runs']:<5} "
            f"{r['rate']:.3f} [{r['wilson_low']:.3f}, {r['wilson_high']:.3f}]  "
            f"contacts {r['contacts']}  out of the band {r['out_of_band']}  "
            f"off the path {r['off_path']}  "
            f"not completed {r['not_completed']} "
            f"(diverged {r['diverged']}, errors {r['errors']})"
        )
    return _completion(result.rows, f"{written[0]}")


def _scenarios(args: argparse.Namespace) -> int:
    from finemotion.studies import list_studies, load_study

    for kind in ("scenario", "campaign"):
        for name, path in list_studies(kind).items():
            print(f"{name:<24} {kind:<9} {load_study(path).description}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    import numpy as np

    from finemotion.identification import identify, prediction_rms, record_excitation

    true = _load(args)
    prior = true.perturbed(mass_scale=0.9, inertia_scale=0.9)
    center = true.reference_configuration if args.robot != "paper_arm" else np.array([-0.6, 1.2])
    data = record_excitation(
        true,
        amplitudes=args.amplitudes,
        frequencies=args.frequencies,
        duration=args.duration,
        q0=center,
        noise_std=args.noise,
        torque_noise_std=args.torque_noise,
        rng=np.random.default_rng(args.seed),
        plant=args.plant,
    )
    held_out = record_excitation(
        true,
        amplitudes=[0.8 * max(args.amplitudes)],
        frequencies=[1.7],
        duration=args.duration,
        q0=center,
        plant=args.plant,
    )
    ident = identify(prior, data, physically_consistent=args.physically_consistent)
    truth = ident.base.base_values(true.parameters)
    error = np.abs(ident.base_parameters - truth)
    out = {
        "robot": true.name,
        "samples": data.samples,
        "base_parameters": ident.base.count,
        "condition_number": ident.condition_number,
        "base_errors": dict(zip(ident.base.names, error.tolist(), strict=True)),
        "max_relative_base_error": float(error.max() / np.abs(truth).max()),
        "prediction_rms_identified_Nm": ident.prediction_rms(held_out).tolist(),
        "prediction_rms_nominal_minus_10pct_Nm": prediction_rms(
            prior, prior.parameters, held_out
        ).tolist(),
    }
    print(dumps(out, indent=2))
    return 0


def _workers(text: str) -> int:
    """``--workers``: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def _executor_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--executor",
        default="local",
        help="local (default: processes on this machine), serial (this process), dask (a "
        "LocalCluster on 127.0.0.1), or a Dask scheduler address tcp://host:port",
    )
    parser.add_argument(
        "--workers", type=_workers, default=None, help="processes (default: all cores)"
    )


def _plant_option(parser: argparse.ArgumentParser, more: str = "") -> None:
    parser.add_argument(
        "--plant",
        choices=PLANT_NAMES,
        default="pinocchio",
        help=f"the true arm's physics: Pinocchio (default) or MuJoCo{more}",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``finemotion`` command."""
    parser = argparse.ArgumentParser(
        prog="finemotion",
        description="Adaptive control of robot arms executing fine motion tasks.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    info = sub.add_parser(
        "info", help="load an arm and print its joints, frames, masses, parameters"
    )
    info.add_argument(
        "--robot", default="paper_arm", help="paper_arm (default) or an example-robot-data name"
    )
    info.add_argument("--urdf", default=None, help="a URDF file instead of --robot")
    info.add_argument(
        "--tool-frame",
        default=None,
        help="the frame carrying the tool (default: the end of the actuated chain)",
    )
    info.add_argument(
        "--lock",
        action="append",
        metavar="JOINT[=POSITION]",
        help="lock a joint (repeat for several; no position: the reference posture's, or a "
        "mimic joint's coupled one)",
    )
    info.add_argument("--json", action="store_true", help="print JSON")
    info.set_defaults(run=_info)

    repro = sub.add_parser(
        "reproduce", help="rerun the paper's study and report where it agrees and where not"
    )
    repro.add_argument("--out", default="results", help="output directory (default ./results)")
    repro.add_argument("--quick", action="store_true", help="a short sensitivity grid")
    repro.add_argument("--json", action="store_true", help="also print the summary as JSON")
    _executor_options(repro)
    _plant_option(repro, "; on MuJoCo the mirror is a body the tool hits")
    repro.set_defaults(run=_reproduce)

    run = sub.add_parser("run", help="run a scenario file (or a shipped scenario's name)")
    run.add_argument("scenario", help="a .toml file, or a name from `finemotion scenarios`")
    run.add_argument("--out", default="results", help="output directory (default ./results)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    _executor_options(run)
    run.set_defaults(run=_run)

    scenarios = sub.add_parser(
        "scenarios", help="list the scenario and campaign files shipped with finemotion"
    )
    scenarios.set_defaults(run=_scenarios)

    ident = sub.add_parser(
        "identify",
        help="excitation runs on the true arm, then least squares on the base parameters",
    )
    ident.add_argument(
        "--robot", default="paper_arm", help="paper_arm (default) or an example name"
    )
    ident.add_argument("--urdf", default=None, help="a URDF file instead of --robot")
    ident.add_argument("--tool-frame", default=None, help="the frame carrying the tool")
    ident.add_argument("--amplitudes", type=float, nargs="+", default=[0.3, 0.5], help="[rad]")
    ident.add_argument(
        "--frequencies", type=float, nargs="+", default=[1.1, 2.3, 3.7], help="[rad/s]"
    )
    ident.add_argument("--duration", type=float, default=3.0, help="per run [s]")
    ident.add_argument("--noise", type=float, default=0.0, help="position noise [rad]")
    ident.add_argument("--torque-noise", type=float, default=None, help="torque noise [N m]")
    ident.add_argument("--seed", type=int, default=0)
    ident.add_argument("--physically-consistent", action="store_true")
    _plant_option(ident)
    ident.set_defaults(run=_identify)

    drive = sub.add_parser(
        "drive",
        help="run a scenario's controller on an arm: a dry run against a simulated one, then "
        "the arm",
    )
    drive.add_argument("scenario", help="a .toml file, or a name from `finemotion scenarios`")
    drive.add_argument(
        "--arm",
        required=True,
        choices=("franka", "simulated"),
        help="franka: a Franka (FR3, Panda) through pylibfranka; simulated: the dry run only",
    )
    drive.add_argument("--host", default=None, help="the arm's address (--arm franka)")
    drive.add_argument(
        "--out", default=None, help="output directory (default ./results/SCENARIO-drive)"
    )
    drive.add_argument(
        "--controller", default="fine_motion", help="which of the scenario's controllers"
    )
    drive.add_argument(
        "--recover",
        action="store_true",
        help="clear a reflex the arm is stopped by before starting (only when asked)",
    )
    drive.set_defaults(run=_drive)

    camp = sub.add_parser(
        "campaign", help="a robustness campaign: a scenario under many drawn conditions"
    )
    camp.add_argument("campaign", help="a campaign .toml file, or a shipped campaign's name")
    camp.add_argument("--samples", type=int, default=None, help="conditions (default: the file's)")
    _executor_options(camp)
    camp.add_argument("--out", default=None, help="output directory (default ./results/NAME)")
    camp.add_argument(
        "--restart",
        action="store_true",
        help="discard the rows journaled in the output directory instead of resuming",
    )
    camp.add_argument("--format", choices=("parquet", "csv"), default="parquet")
    camp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    camp.add_argument("--quiet", action="store_true", help="no progress bar")
    camp.set_defaults(run=_campaign)

    bench = sub.add_parser("bench", help="time the hot calls beside the bare Pinocchio calls")
    bench.add_argument("--json", action="store_true", help="print JSON")
    bench.add_argument(
        "--campaign",
        action="store_true",
        help="instead: campaign conditions per minute, local pool and Dask, 1 and 2 workers",
    )
    bench.add_argument("--samples", type=int, default=24, help="conditions per --campaign timing")
    bench.add_argument("--robots", nargs="+", default=None, help="paper_arm, ur5, panda, ...")
    bench.add_argument("--min-time", type=float, default=0.05, help="seconds per timing repeat")
    bench.add_argument(
        "--realtime",
        action="store_true",
        help="instead: the fine-motion controller against the wall clock: step times (p50, "
        "p99, max), overruns, garbage collections, allocations, and the run's outcome",
    )
    others = ", ".join(r for r in STEP_STUDIES if r != REALTIME_ROBOT)
    bench.add_argument(
        "--robot",
        default=None,
        help=f"--realtime: the arm whose shipped scenario runs, {REALTIME_ROBOT} (default), "
        f"{others}",
    )
    bench.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"--realtime: wall-clock seconds (default {REALTIME_DURATION:g})",
    )
    bench.add_argument(
        "--rate",
        type=float,
        default=None,
        help=f"--realtime: control rate [Hz] (default {REALTIME_RATE:g})",
    )
    bench.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="--realtime: the step, compiled where built (auto, the default), python or compiled",
    )
    bench.add_argument(
        "--busy-wait",
        type=float,
        default=None,
        metavar="SECONDS",
        help="--realtime: spin this long before each release instead of sleeping (default inf: "
        "the whole period; 0: sleep only)",
    )
    bench.add_argument(
        "--pin",
        default=None,
        metavar="CPU",
        help=f"--realtime: the CPU the loop runs on, a number, {PIN_LAST} (the last one the "
        "process may use) or none (the default)",
    )
    bench.add_argument(
        "--mlock",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="--realtime: lock the process's memory in RAM during the loop (default: on)",
    )
    bench.add_argument(
        "--fifo",
        type=int,
        default=None,
        metavar="PRIORITY",
        help="--realtime: run the loop under SCHED_FIFO at this priority, 1 to 99, with "
        "--busy-wait 0.0002 or less than half the period (default: off, the time-sharing class)",
    )
    bench.set_defaults(run=_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``finemotion`` console script."""
    args = build_parser().parse_args(argv)
    _say_skipped_outputs()
    if args.run in (_run, _reproduce, _campaign, _bench, _identify, _drive):
        # Once, here, before any worker starts: without the compiled step, say so.
        from finemotion._compiled import note_python_path, step_backend

        if step_backend().startswith("python"):
            note_python_path()
    try:
        return int(args.run(args))
    except FinemotionError as e:
        print(f"finemotion: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader (e.g. `| head`) closed the pipe: stop quietly, like other Unix tools.
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - replaces the closed stream
        return 0


def _say_skipped_outputs() -> None:
    """Print the library's notes (an output skipped for want of an extra) as one line each."""
    logger = logging.getLogger("finemotion")
    if not any(getattr(h, "_finemotion_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("finemotion: note: %(message)s"))
        handler._finemotion_cli = True  # type: ignore[attr-defined]
        logger.addHandler(handler)
        logger.setLevel(logging.WARNING)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
