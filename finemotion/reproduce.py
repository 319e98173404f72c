"""``finemotion reproduce``: the paper's study (§6) rerun, compared claim by claim.

The scenario's every assumption is a field of :class:`PaperScenario` and is written to
``summary.json``. :func:`reproduce` runs the four controllers of the paper (plus the
sampled-control stabilizer of this library) under continuous and sampled control, a
sensitivity grid, and writes ``summary.json``, ``report.md`` and PNG figures.
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.controllers import (
    ComputedTorqueController,
    Controller,
    FineMotionController,
    SlotineLiController,
)
from finemotion.errors import ConfigError
from finemotion.plants import PLANT_NAMES, Push, true_plant
from finemotion.results import SimulationResult
from finemotion.robot import Robot, paper_arm
from finemotion.simulation import simulate
from finemotion.stabilizers import (
    BaumgarteStabilizer,
    SampledSlidingModeStabilizer,
    SlidingModeStabilizer,
)
from finemotion.surfaces import PlaneSurface
from finemotion.trajectory import SampledJointTrajectory, plan_on_surface, slide_on_plane

__all__ = [
    "CONTROLLERS",
    "SENSITIVITY_VARIANTS",
    "PaperScenario",
    "reproduce",
    "run_paper_case",
]

CONTROLLERS = (
    "computed_torque",
    "slotine_li",
    "fine_motion_baumgarte",
    "fine_motion_sliding",
    "fine_motion_sampled_sliding",
)
"""The controllers of the study, by run name."""

L1, L2 = 1.0, 0.8


@dataclass(frozen=True, kw_only=True)
class PaperScenario:
    """Every assumption of the reproduction (DESIGN §9; the paper leaves the marked ones open).

    Attributes:
        mirror_x: the mirror is the plane ``x = mirror_x`` with free space at smaller x
            [m] (open in the paper).
        clearance: ``delta`` [m].
        elbow: ``"down"`` (``q2 > 0``) or ``"up"`` (open in the paper).
        tool_start_z: the tool starts at rest on the growth surface here [m].
        desired_start_z: the desired point starts here, 0.1 m ahead [m].
        speed, ramp_time: the desired point speeds up from rest to ``speed`` [m/s] along
            +Z with a smoothstep over ``ramp_time`` [s] (the profile is open in the paper).
        duration: [s].
        mass_scale, inertia_scale: the controllers' model is the nominal arm scaled so
            (-10 %: 0.9).
        payload_mass: an unknown point mass at the tool of the true arm [kg].
        push_force: an unmodelled force towards the mirror (+X) at the tool [N], from
            ``push_start`` to ``push_end`` [s].
        control_period: ``None`` for continuous control, else the sampling period [s].
        dt: the integration step [s]; 2.5e-4 keeps RK4 stable on the sliding mode's
            5000 1/s boundary layer.
        Kd, Gamma, alpha, lambda_d: the fine-motion gains (Gamma on every parameter).
        baumgarte: ``(a, b)``. sliding: ``(a, b, nu, boundary_layer)``.
        poles: of computed torque. slotine_li_lambda: Slotine–Li's ``Lambda``.
        sampled_loop_gain: of :class:`SampledSlidingModeStabilizer`.
        plant: the true arm's physics, one of :data:`~finemotion.plants.PLANT_NAMES`:
            Pinocchio's ABA, or MuJoCo with the mirror as a body the tool hits.
    """

    mirror_x: float = 1.2
    clearance: float = 0.001
    elbow: str = "down"
    tool_start_z: float = -0.3
    desired_start_z: float = -0.2
    speed: float = 0.16
    ramp_time: float = 0.5
    duration: float = 3.0
    mass_scale: float = 0.9
    inertia_scale: float = 0.9
    payload_mass: float = 0.0
    push_force: float = 0.0
    push_start: float = 1.0
    push_end: float = 1.5
    control_period: float | None = None
    dt: float = 2.5e-4
    Kd: tuple[float, float] = (50.0, 10.0)
    Gamma: float = 5.0
    alpha: float = 10.0
    lambda_d: float = 10.0
    baumgarte: tuple[float, float] = (10.0, 50.0)
    sliding: tuple[float, float, float, float] = (10.0, 50.0, 10.0, 0.01)
    poles: tuple[float, float] = (-240.0, -250.0)
    slotine_li_lambda: float = 10.0
    sampled_loop_gain: float = 0.5
    plant: str = "pinocchio"

    def __post_init__(self) -> None:
        if self.elbow not in ("down", "up"):
            raise ConfigError(f"elbow must be 'down' or 'up', got {self.elbow!r}", name="elbow")
        if self.plant not in PLANT_NAMES:
            raise ConfigError(
                f"plant must be one of {PLANT_NAMES}, got {self.plant!r}",
                name="plant",
                value=self.plant,
            )

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain JSON values."""
        return {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(self).items()
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> PaperScenario:
        """The inverse of :meth:`to_dict`."""
        fields = {f.name for f in dataclasses.fields(cls)}
        known: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in values.items() if k in fields
        }
        return cls(**known)


SENSITIVITY_VARIANTS: dict[str, dict[str, Any]] = {
    "inertia +10 %": {"mass_scale": 1.1, "inertia_scale": 1.1},
    "inertia -10 % (nominal)": {},
    "inertia +30 %": {"mass_scale": 1.3, "inertia_scale": 1.3},
    "inertia -30 %": {"mass_scale": 0.7, "inertia_scale": 0.7},
    "payload 0.5 kg": {"payload_mass": 0.5},
    "payload 1 kg": {"payload_mass": 1.0},
    "push 20 N towards the mirror": {"push_force": 20.0},
    "elbow up": {"elbow": "up"},
    "tool starts ahead": {"tool_start_z": -0.1},
    "mirror at x = 1.4 m": {"mirror_x": 1.4},
    "sampled 1 ms": {"control_period": 1e-3},
    "sampled 2 ms": {"control_period": 2e-3},
}
"""The sensitivity grid: variant name -> changes to the nominal scenario."""

QUICK_VARIANTS = ("inertia -30 %", "push 20 N towards the mirror", "sampled 2 ms")
"""The sensitivity grid of ``--quick``."""

_PLANT_MODELS = {
    "pinocchio": "free (the true arm, unconstrained), Pinocchio ABA, RK4; the mirror is only "
    "measured against",
    "mujoco": "free (the true arm, unconstrained), MuJoCo from the same URDF; continuous "
    "control: RK4 on mj_forward, sampled control: MuJoCo's RK4 per step dt; the mirror is "
    "a frictionless MuJoCo plane (solref 0.005 s, 1) the tool hits",
}

SMOOTH_FACTOR = 1.1
"""Torques count as smooth when their total variation is at most this times the smoothest
baseline's (the paper gives no number)."""


def _elbow_ik(x: float, z: float, elbow: str) -> FloatArray:
    """Closed-form inverse kinematics of the paper's arm (``q2 > 0`` for elbow down)."""
    c2 = (x * x + z * z - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if not -1.0 <= c2 <= 1.0:
        raise ConfigError(f"the point ({x}, {z}) is out of the arm's reach", name="scenario")
    q2 = math.acos(c2) * (1.0 if elbow == "down" else -1.0)
    q1 = math.atan2(z, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    return np.array([q1, q2])


@dataclass(frozen=True)
class _Setup:
    true_arm: Robot
    belief: Robot
    mirror: PlaneSurface
    constraint: Constraint
    trajectory: SampledJointTrajectory
    q0: FloatArray


@lru_cache(maxsize=32)
def _setup(key: str) -> _Setup:
    s = PaperScenario.from_dict(json.loads(key))
    nominal = paper_arm()
    true_arm = nominal.with_payload(s.payload_mass) if s.payload_mass > 0 else nominal
    belief = nominal.perturbed(mass_scale=s.mass_scale, inertia_scale=s.inertia_scale)
    mirror = PlaneSurface([s.mirror_x, 0.0, 0.0], [-1.0, 0.0, 0.0])
    constraint = Constraint(nominal, mirror, s.clearance)
    x = s.mirror_x - s.clearance
    path = slide_on_plane(
        mirror,
        s.clearance,
        [x, 0.0, s.desired_start_z],
        [0, 0, 1],
        speed=s.speed,
        ramp_time=s.ramp_time,
    )
    guess = _elbow_ik(x, s.desired_start_z, s.elbow)
    trajectory = plan_on_surface(constraint, path, duration=s.duration, q_guess=guess)
    q0 = constraint.project(_elbow_ik(x, s.tool_start_z, s.elbow))
    return _Setup(true_arm, belief, mirror, constraint, trajectory, q0)


def _controller(name: str, s: PaperScenario, setup: _Setup) -> Controller:
    belief, trajectory = setup.belief, setup.trajectory
    if name == "computed_torque":
        return ComputedTorqueController(belief, trajectory, poles=s.poles)
    if name == "slotine_li":
        return SlotineLiController(
            belief, trajectory, Kd=s.Kd, Gamma=s.Gamma, Lambda=s.slotine_li_lambda
        )
    if name == "fine_motion_baumgarte":
        stabilizer: Any = BaumgarteStabilizer(*s.baumgarte)
    elif name == "fine_motion_sliding":
        stabilizer = SlidingModeStabilizer(*s.sliding)
    elif name == "fine_motion_sampled_sliding":
        a, b, nu, _ = s.sliding
        period = s.control_period if s.control_period is not None else 1e-3
        stabilizer = SampledSlidingModeStabilizer(a, b, nu, period, loop_gain=s.sampled_loop_gain)
    else:
        raise ConfigError(
            f"controller must be one of {CONTROLLERS}, got {name!r}", name="controller"
        )
    return FineMotionController(
        belief,
        setup.constraint,
        trajectory,
        Kd=s.Kd,
        Gamma=s.Gamma,
        alpha=s.alpha,
        lambda_d=s.lambda_d,
        stabilizer=stabilizer,
    )


def _push(s: PaperScenario) -> Push | None:
    return None if s.push_force == 0.0 else Push([s.push_force, 0.0, 0.0], s.push_start, s.push_end)


def run_paper_case(scenario: dict[str, Any], controller: str) -> SimulationResult:
    """Run one controller on one scenario (a plain description, so it can cross processes)."""
    s = PaperScenario.from_dict(scenario)
    setup = _setup(json.dumps(s.to_dict(), sort_keys=True))
    plant = true_plant(s.plant, setup.true_arm, external_force=_push(s), obstacle=setup.mirror)
    return simulate(
        plant,
        _controller(controller, s, setup),
        duration=s.duration,
        dt=s.dt,
        q0=setup.q0,
        control_period=s.control_period,
        task=setup.constraint,
    )


def _run_summary(
    name: str, controller: str, s: PaperScenario, r: SimulationResult
) -> dict[str, Any]:
    stabilizer = r.config.get("controller", {}).get("stabilizer", {}).get("name")
    return {
        "controller": controller,
        "stabilizer": stabilizer,
        "control_period_s": s.control_period,
        "first_contact_s": r.first_contact_time(),
        "max_penetration_m": r.max_penetration(),
        "max_contact_force_N": r.max_contact_force(),
        "max_band_error_after_0p5s_m": r.max_band_error(after=0.5),
        "final_tracking_error_m": r.final_tracking_error(),
        "rms_torque_Nm": r.rms_torque().tolist(),
        "max_abs_phi_m": r.max_abs_phi(),
        "torque_variation_Nm": r.torque_variation(),
        "status": r.status,
    }


def _main_cases(nominal: PaperScenario) -> list[tuple[str, str, PaperScenario]]:
    cases = []
    for controller in CONTROLLERS:
        cases.append((controller, controller, nominal))
        cases.append(
            (f"{controller}_1khz", controller, dataclasses.replace(nominal, control_period=1e-3))
        )
    cases.append(
        (
            "fine_motion_sampled_sliding_2ms",
            "fine_motion_sampled_sliding",
            dataclasses.replace(nominal, control_period=2e-3),
        )
    )
    return cases


def _executor(workers: int | None) -> Executor:
    count = workers if workers is not None else (os.cpu_count() or 1)
    return ProcessPoolExecutor(
        max_workers=max(1, count), mp_context=multiprocessing.get_context("spawn")
    )


def _run_all(
    cases: Sequence[tuple[str, str, PaperScenario]], *, workers: int | None, progress: bool
) -> dict[str, SimulationResult]:
    results: dict[str, SimulationResult] = {}
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(cases), unit="run", desc="reproduce")
    with _executor(workers) as pool:
        futures = {
            pool.submit(run_paper_case, s.to_dict(), controller): name
            for name, controller, s in cases
        }
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return results


def _succeeds(r: SimulationResult, delta: float) -> bool:
    return r.completed and r.first_contact_time() is None and r.max_band_error(after=0.5) <= delta


def _claims(
    runs: dict[str, dict[str, Any]], sensitivity: list[dict[str, Any]], delta: float
) -> list[dict[str, Any]]:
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
        contact = runs[key]["first_contact_s"]
        if contact is None:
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
    fm_run = runs["fine_motion_sliding"]
    smoothest = min(runs[b]["torque_variation_Nm"] for b in ("computed_torque", "slotine_li"))
    within = fm_run["first_contact_s"] is None and fm_run["max_abs_phi_m"] <= delta
    smooth = fm_run["torque_variation_Nm"] <= SMOOTH_FACTOR * smoothest
    sampled = runs["fine_motion_sliding_1khz"]
    claims.append(
        {
            "claim": "The proposed controller stays within 1 mm with smooth torques",
            "paper": "within 1 mm, smooth control inputs (Figs. 3-4)",
            "measured": (
                f"continuous control: max |phi| = {1e3 * fm_run['max_abs_phi_m']:.3f} mm, "
                f"no contact, torque variation {fm_run['torque_variation_Nm']:.1f} N m "
                f"(smoothest baseline {smoothest:.1f} N m; smooth means at most "
                f"{SMOOTH_FACTOR:g} times that); sampled at 1 kHz the same law gives "
                f"max |phi| = {1e3 * sampled['max_abs_phi_m']:.3f} mm and torque variation "
                f"{sampled['torque_variation_Nm']:.0f} N m (it chatters)"
            ),
            "verdict": "agrees" if within and smooth else ("partly" if within else "disagrees"),
        }
    )
    continuous = [r for r in sensitivity if not r["sampled"]]
    held = [r for r in sensitivity if r["sampled"]]

    def failures(rows: list[dict[str, Any]], controller: str) -> list[str]:
        return [r["variant"] for r in rows if r["controller"] == controller and not r["success"]]

    sliding_fail = failures(continuous, "fine_motion_sliding")
    baumgarte_fail = failures(continuous, "fine_motion_baumgarte")
    sliding_sampled_fail = failures(held, "fine_motion_sliding")
    if not sliding_fail and baumgarte_fail and not sliding_sampled_fail:
        verdict = "agrees"
    elif not sliding_fail and baumgarte_fail:
        verdict = "partly"
    else:
        verdict = "disagrees"
    n_continuous = len({r["variant"] for r in continuous})
    claims.append(
        {
            "claim": "Sliding mode worked in every condition, Baumgarte failed in some",
            "paper": "sliding mode: all conditions; Baumgarte: fails in some",
            "measured": (
                f"success = no contact and |phi| <= {1e3 * delta:g} mm after 0.5 s. Over "
                f"{n_continuous} continuous-control conditions sliding mode fails in "
                f"{len(sliding_fail)} ({', '.join(sliding_fail) or 'none'}) and Baumgarte in "
                f"{len(baumgarte_fail)} ({', '.join(baumgarte_fail) or 'none'}); under sampled "
                f"control the paper's sliding mode fails in {len(sliding_sampled_fail)} "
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
    figures: bool = True,
    plant: str = "pinocchio",
) -> dict[str, Any]:
    """Rerun the paper's study, write ``summary.json``, ``report.md`` and figures to ``out``.

    Args:
        out: the output directory.
        quick: a short sensitivity grid (:data:`QUICK_VARIANTS`) instead of the full one.
        progress: show a progress bar.
        workers: processes to use (default: every core).
        figures: write the PNG figures.
        plant: the true arm's physics (:data:`~finemotion.plants.PLANT_NAMES`); on
            ``"mujoco"`` the mirror is a body, so the baselines' collisions meet a contact
            force (reported) instead of passing through.

    Returns:
        The summary (the content of ``summary.json``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    nominal = PaperScenario(plant=plant)
    main = _main_cases(nominal)
    names = QUICK_VARIANTS if quick else tuple(SENSITIVITY_VARIANTS)
    grid: list[tuple[str, str, PaperScenario]] = []
    for variant in names:
        changes = SENSITIVITY_VARIANTS[variant]
        if not changes:
            continue  # the nominal runs are the main runs
        s = dataclasses.replace(nominal, **changes)
        grid.extend((f"{variant}|{c}", c, s) for c in CONTROLLERS)
    results = _run_all(main + grid, workers=workers, progress=progress)
    runs = {name: _run_summary(name, controller, s, results[name]) for name, controller, s in main}
    sensitivity = []
    for variant in names:
        for controller in CONTROLLERS:
            key = f"{variant}|{controller}" if SENSITIVITY_VARIANTS[variant] else controller
            r = results[key]
            sensitivity.append(
                {
                    "variant": variant,
                    "controller": controller,
                    "contact": r.first_contact_time() is not None,
                    "first_contact_s": r.first_contact_time(),
                    "max_contact_force_N": r.max_contact_force(),
                    "band_error_after_0p5s_m": r.max_band_error(after=0.5),
                    "max_abs_phi_m": r.max_abs_phi(),
                    "status": r.status,
                    "sampled": SENSITIVITY_VARIANTS[variant].get("control_period") is not None,
                    "success": _succeeds(r, nominal.clearance),
                }
            )
    summary = {
        "scenario": {
            **nominal.to_dict(),
            "robot": "paper_arm (urdf/planar_2dof.urdf)",
            "plant_model": _PLANT_MODELS[plant],
            "controller_model": "nominal arm scaled by mass_scale and inertia_scale",
            "adaptation": "all 22 parameters (10 per link, 2 viscous) adapt with Gamma",
            "multiplier": "from the controller's current estimate (multiplier='estimate')",
            "sampled_control": "zero-order hold; runs '_1khz' at 1 ms, '_2ms' at 2 ms",
            "sensitivity_grid": "quick" if quick else "full",
        },
        "runs": runs,
        "sensitivity": sensitivity,
        "claims": _claims(runs, sensitivity, nominal.clearance),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    figure_names = _figures(results, out) if figures else []
    if figures:
        figure_names += _animation(results, out, nominal)
    (out / "report.md").write_text(_report(summary, figure_names))
    return summary


def _figures(results: dict[str, SimulationResult], out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from finemotion import plot

    written: list[str] = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        written.append(name)

    titles = {
        "computed_torque": "Fig. 1a: computed torque",
        "slotine_li": "Fig. 2a: Slotine-Li",
        "fine_motion_sliding": "Fig. 3: fine motion + sliding mode",
    }
    continuous = {k: results[k] for k in titles}
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    for ax, (name, r) in zip(axes, continuous.items(), strict=True):
        plot.plot_clearance({name: r}, ax=ax)
        ax.set_title(titles[name])
        ax.set_ylim(-5, 5)
    save(fig, "clearance.png")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    plot.plot_tracking_error(
        {**continuous, "fine_motion_baumgarte": results["fine_motion_baumgarte"]}, ax=ax
    )
    ax.set_title("tracking error along Z")
    save(fig, "tracking_z.png")
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
    for ax, name, title in (
        (axes[0], "fine_motion_sliding", "Fig. 4: control input, continuous"),
        (axes[1], "fine_motion_sliding_1khz", "the same law sampled at 1 kHz"),
    ):
        plot.plot_torques({name: results[name]}, ax=ax)
        ax.set_title(title)
    save(fig, "torques.png")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    plot.plot_joint_errors({"fine_motion_sliding": results["fine_motion_sliding"]}, ax=ax)
    ax.set_title("Fig. 5: joint tracking errors")
    save(fig, "joint_errors.png")
    fig, ax = plt.subplots(figsize=(7, 3.6))
    sampled = (
        "fine_motion_sliding_1khz",
        "fine_motion_sampled_sliding_1khz",
        "fine_motion_sampled_sliding_2ms",
    )
    plot.plot_clearance({k: results[k] for k in sampled}, ax=ax)
    ax.set_ylim(-0.5, 3.0)
    ax.set_title("sampled control: the paper's sliding mode and the sampled-control stabilizer")
    save(fig, "sampled.png")
    return written


def _animation(results: dict[str, SimulationResult], out: Path, s: PaperScenario) -> list[str]:
    """``animation.html`` (fine motion, computed torque ghosted) and, with a browser, a poster."""
    from finemotion import viz

    mirror = PlaneSurface([s.mirror_x, 0.0, 0.0], [-1.0, 0.0, 0.0])
    runs = {k: results[k] for k in ("fine_motion_sliding", "computed_torque")}
    html = viz.animate(runs, path=out / "animation.html", robot=paper_arm(), surface=mirror)
    try:
        frame = viz.render_frames(html, [1.5], out_dir=out / "poster")[0]
    except viz.BrowserNotFoundError:
        return []
    poster = out / "animation.png"
    frame.replace(poster)
    (out / "poster").rmdir()
    return [poster.name]


def _fmt(value: Any, scale: float = 1.0, digits: int = 3) -> str:
    if value is None:
        return "none"
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return f"{value * scale:.{digits}f}"


def _report(summary: dict[str, Any], figures: Iterable[str]) -> str:
    s = summary["scenario"]
    lines = [
        "# Reproduction of the paper's study (section 6)",
        "",
        "Generated by `finemotion reproduce`. Every number below comes from this run; the",
        "scenario's assumptions (those the paper leaves open are chosen here) are:",
        "",
    ]
    lines += [f"- `{k}`: {v}" for k, v in s.items()]
    lines += [
        "",
        "## Runs",
        "",
        "| run | stabilizer | period [s] | first contact [s] | max penetration [mm] "
        "| max contact force [N] | max abs(phi) [mm] | band error after 0.5 s [mm] "
        "| final tracking error [mm] | RMS torque [N m] | torque variation [N m] | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in summary["runs"].items():
        lines.append(
            f"| {name} | {r['stabilizer'] or '-'} | {r['control_period_s'] or 'continuous'} | "
            f"{_fmt(r['first_contact_s'])} | {_fmt(r['max_penetration_m'], 1e3)} | "
            f"{_fmt(r['max_contact_force_N'], digits=1)} | {_fmt(r['max_abs_phi_m'], 1e3)} | "
            f"{_fmt(r['max_band_error_after_0p5s_m'], 1e3)} | "
            f"{_fmt(r['final_tracking_error_m'], 1e3)} | "
            f"{', '.join(f'{x:.1f}' for x in r['rms_torque_Nm'])} | "
            f"{r['torque_variation_Nm']:.1f} | {r['status']} |"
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
        "Success: no contact with the mirror and |phi| within the clearance after 0.5 s.",
        "",
        "| condition | controller | contact | first contact [s] | max contact force [N] "
        "| band error after 0.5 s [mm] | status | success |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in summary["sensitivity"]:
        lines.append(
            f"| {row['variant']} | {row['controller']} | {'yes' if row['contact'] else 'no'} | "
            f"{_fmt(row['first_contact_s'])} | {_fmt(row['max_contact_force_N'], digits=1)} | "
            f"{_fmt(row['band_error_after_0p5s_m'], 1e3)} | "
            f"{row['status']} | "
            f"{'yes' if row['success'] else 'no'} |"
        )
    lines += ["", "## Figures", ""]
    lines += [f"![{name}]({name})" for name in figures]
    lines += ["", "The animation (fine motion, computed torque ghosted) is `animation.html`."]
    lines.append("")
    return "\n".join(lines)
