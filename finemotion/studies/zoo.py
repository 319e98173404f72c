"""The arm zoo: one standard table task on every arm, with no gains given.

Every fixed-base arm that example-robot-data ships, plus finemotion's own awkward URDF,
runs the same task: the tool 2 mm above a horizontal table, a 12 cm slide at 0.08 m/s,
the controllers' model 10 % light on every mass and inertia, an unknown 0.3 kg payload on
the true arm's tool, sampled control at 1 kHz for 1.5 s. The gains are designed
([`design_gains`][finemotion.design_gains]). The tests run `run_zoo` and the docs' "Arm zoo"
page is `zoo_table` of the same rows.

The slide is centred half the arm's reach in front of its first joint, at that joint's
height (`point_in_front`), across the arm
(perpendicular to the base-to-tool direction); the table is 2 mm below it and the planner
starts from the arm's reference posture.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from finemotion._validation import whole_multiple
from finemotion.controllers.design import RK4_BOUND, damping_loop_gain
from finemotion.errors import FinemotionWarning
from finemotion.robot import Robot, urdf_file
from finemotion.trajectory._reach import point_in_front

__all__ = [
    "ADAPTATION_VARIANTS",
    "HARDWARE_PRESETS",
    "ZOO_ARMS",
    "ZOO_TASK",
    "ZooArm",
    "adaptation_table",
    "hardware_zoo_scenario",
    "hardware_zoo_table",
    "run_hardware_zoo",
    "run_zoo",
    "zoo_scenario",
    "zoo_table",
    "zoo_toml",
]


@dataclass(frozen=True)
class ZooArm:
    """One arm of the zoo: an example-robot-data name, or a URDF shipped with finemotion.

    Attributes:
        name: what the table calls it.
        example: the example-robot-data name (or ``None``).
        urdf: a URDF file name in ``finemotion/urdf`` (or ``None``).
        tool_frame: the tool frame (``None``: the loader's default).
        locked_joints: joints locked for this arm (name -> position, ``nan``: reference).
    """

    name: str
    example: str | None = None
    urdf: str | None = None
    tool_frame: str | None = None
    locked_joints: Mapping[str, float] | None = None

    def load(self) -> Robot:
        """The arm, as the scenario loads it."""
        if self.example is not None:
            return Robot.from_example(self.example, tool_frame=self.tool_frame)
        return Robot.from_urdf(
            urdf_file(str(self.urdf)), tool_frame=self.tool_frame, locked_joints=self.locked_joints
        )


ZOO_ARMS: tuple[ZooArm, ...] = (
    ZooArm("ur3", example="ur3"),
    ZooArm("ur5", example="ur5"),
    ZooArm("ur10", example="ur10"),
    ZooArm("panda", example="panda"),
    ZooArm("kinova", example="kinova"),
    ZooArm("z1", example="z1"),
    ZooArm("xarm7", example="xarm7"),
    ZooArm("bravo7_no_ee", example="bravo7_no_ee"),
    ZooArm("so100", example="so100"),
    ZooArm(
        "awkward_arm",
        urdf="awkward_arm.urdf",
        locked_joints={"finger_1_joint": 0.01, "finger_2_joint": 0.01},
    ),
)
"""The zoo's arms, in the table's order."""

ZOO_TASK: dict[str, float] = {
    "clearance": 0.002,
    "length": 0.12,
    "speed": 0.08,
    "ramp_time": 0.3,
    "duration": 1.5,
    "dt": 5e-4,  # the longest plant step; shorter where the true arm's damping needs it
    "control_period": 1e-3,
    "model_scale": 0.9,
    "payload_mass": 0.3,
    "settle_time": 0.5,
    "band": 5e-4,
}
"""The standard task (SI units)."""


def zoo_scenario(
    arm: ZooArm,
    task: Mapping[str, float] = ZOO_TASK,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """The scenario file of ``arm`` on the standard task, as a mapping (no ``[gains]``).

    With ``variants`` (name -> dotted changes), a study of the fine-motion controller
    under each of them instead of the three controllers.
    """
    robot = arm.load()
    q_ref = robot.reference_configuration
    x0 = point_in_front(robot, 0.5)
    clearance = task["clearance"]
    radial = np.array([x0[0], x0[1], 0.0])
    if np.linalg.norm(radial) < 1e-3:
        radial = np.array([1.0, 0.0, 0.0])
    radial /= np.linalg.norm(radial)
    across = np.cross([0.0, 0.0, 1.0], radial)
    start = x0 - 0.5 * task["length"] * across
    start[2] = 0.0
    # The plant's RK4 step must resolve the true arm's damping (M^-1 B0 reaches 1.5e4 1/s on
    # the xArm's wrist): half the stable step, in whole divisions of the control period, and
    # at most the task's dt.
    period = task["control_period"]
    damping_rate = damping_loop_gain(robot, robot.damping, 1.0, q_ref[None])
    held = whole_multiple(period, task["dt"]) or math.ceil(period / task["dt"])
    substeps = max(held, math.ceil(period * damping_rate / (0.5 * RK4_BOUND)))
    robot_section: dict[str, Any] = {"q_guess": [float(a) for a in q_ref]}
    if arm.example is not None:
        robot_section["example"] = arm.example
    else:
        robot_section["urdf"] = str(urdf_file(str(arm.urdf)))
    if arm.locked_joints is not None:
        robot_section["locked_joints"] = dict(arm.locked_joints)
    if arm.tool_frame is not None:
        robot_section["tool_frame"] = arm.tool_frame
    return {
        "name": f"zoo_{arm.name}",
        "description": (
            f"{arm.name}: the tool {1e3 * clearance:g} mm above a table, a "
            f"{100 * task['length']:g} cm slide at {task['speed']:g} m/s, no gains given"
        ),
        "duration": task["duration"],
        "dt": period / substeps,
        "control_period": task["control_period"],
        "settle_time": task["settle_time"],
        "band": task["band"],
        "robot": robot_section,
        "surface": {
            "kind": "plane",
            "point": [0.0, 0.0, float(x0[2] - clearance)],  # the path at x0's height
            "normal": [0.0, 0.0, 1.0],
            "clearance": clearance,
        },
        "path": {
            "kind": "slide",
            "start": [float(c) for c in start],
            "direction": [float(c) for c in across],
            "speed": task["speed"],
            "ramp_time": task["ramp_time"],
        },
        "model": {"mass_scale": task["model_scale"], "inertia_scale": task["model_scale"]},
        "truth": {"payload_mass": task["payload_mass"]},
        "outputs": {"figures": False, "animation": False},
        **(
            {"controllers": ["fine_motion"], "variants": {k: dict(v) for k, v in variants.items()}}
            if variants
            else {}
        ),
    }


def zoo_toml(
    arm: ZooArm,
    task: Mapping[str, float] = ZOO_TASK,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
) -> str:
    """`zoo_scenario` as the text of a scenario file (``finemotion run`` reads it)."""

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else repr(v)

    def key(k: str) -> str:
        return k if k.replace("_", "").isalnum() else value(k)

    def table(name: str, entries: Mapping[str, Any]) -> list[str]:
        lines = [f"[{name}]"]
        lines += [
            f"{key(k)} = {value(v)}" for k, v in entries.items() if not isinstance(v, Mapping)
        ]
        for k, v in entries.items():
            if isinstance(v, Mapping):
                lines += ["", *table(f"{name}.{key(k)}", v)]
        return lines

    data = zoo_scenario(arm, task, variants)
    lines = [f"{key(k)} = {value(v)}" for k, v in data.items() if not isinstance(v, Mapping)]
    for k, v in data.items():
        if isinstance(v, Mapping):
            lines += ["", *table(key(k), v)]
    return "\n".join(lines) + "\n"


ADAPTATION_VARIANTS: dict[str, dict[str, Any]] = {
    "designed": {},
    "no projection": {"gains.physically_consistent": False},
    "multiplier initial": {"gains.multiplier": "initial"},
    "uniform Gamma 0.5": {"gains.Gamma": 0.5},
    "uniform Gamma 0.5, no projection": {
        "gains.Gamma": 0.5,
        "gains.physically_consistent": False,
    },
}
"""The adaptation options the defaults were chosen on (the docs' evidence table)."""


def run_zoo(
    arms: Sequence[ZooArm] = ZOO_ARMS,
    *,
    task: Mapping[str, float] = ZOO_TASK,
    variants: Mapping[str, Mapping[str, Any]] | None = None,
    executor: Any = "local",
    max_workers: int | None = None,
) -> list[dict[str, Any]]:
    """Run the standard task on every arm; one row per (arm, controller) or, with
    ``variants``, per (arm, variant) of the fine-motion controller.

    Each row is the study layer's row ([`ROW_COLUMNS`][finemotion.studies.ROW_COLUMNS]) plus
    ``arm``, ``nv`` and the designed ``Kd`` range.
    """
    from finemotion.studies.executors import open_executor

    rows: list[dict[str, Any]] = []
    with open_executor(executor, max_workers) as pool:  # one pool for every arm
        for arm in arms:
            rows += _arm_rows(arm, task, variants, pool)
    return rows


def _arm_rows(
    arm: ZooArm, task: Mapping[str, float], variants: Mapping[str, Any] | None, pool: Any
) -> list[dict[str, Any]]:
    """One arm's rows (see `run_zoo`), its runs on ``pool``."""
    from finemotion.controllers.design import design_gains
    from finemotion.studies.build import build_setup
    from finemotion.studies.loading import parse_study
    from finemotion.studies.runner import run_study

    # What loading says of an arm (friction it will ignore) goes into its rows.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FinemotionWarning)
        study = parse_study(tomllib.loads(zoo_toml(arm, task, variants)))
        setup = build_setup(study.scenario)
    said = sorted({f"{type(w.message).__name__}: {w.message}" for w in caught})
    design = design_gains(setup.model, setup.trajectory, control_period=task["control_period"])
    result = run_study(study, executor=pool, progress=False)
    return [
        {
            "arm": arm.name,
            "nv": setup.model.nv,
            "Kd_min": design.Kd_range[0],
            "Kd_max": design.Kd_range[1],
            "load_warnings": said,
            **row,
        }
        for row in result.rows
    ]


def adaptation_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The docs' evidence for the adaptation defaults: per arm and option, the band error
    after the settle time [um], or how the run ended."""
    by_arm: dict[str, dict[str, Mapping[str, Any]]] = {}
    for row in rows:
        by_arm.setdefault(str(row["arm"]), {})[str(row["variant"])] = row
    names = list(ADAPTATION_VARIANTS)
    lines = ["| arm | " + " | ".join(names) + " |", "|" + "---|" * (1 + len(names))]
    for arm, runs in by_arm.items():
        cells = [arm]
        for name in names:
            row = runs[name]
            if row["status"] != "completed":
                cells.append(f"{row['status']} at {row['duration_s']:.3g} s")
                continue
            cell = f"{1e6 * row['band_error_m']:.2f}"
            if row["contact"]:
                cell += ", contact"
            cells.append(cell)
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def zoo_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The docs' table: arm, nv, designed Kd range, then per controller its band error
    after the settle time [um] and its contacts (a run that did not complete says its
    status)."""
    by_arm: dict[str, dict[str, Mapping[str, Any]]] = {}
    for row in rows:
        by_arm.setdefault(str(row["arm"]), {})[str(row["controller"])] = row
    kinds = ("fine_motion", "slotine_li", "computed_torque")
    header = (
        "| arm | nv | designed Kd [N m s/rad] | "
        + " | ".join(f"{k}: band error [um] | {k}: contact" for k in kinds)
        + " |"
    )
    lines = [header, "|" + "---|" * (3 + 2 * len(kinds))]
    for arm, runs in by_arm.items():
        first = next(iter(runs.values()))
        cells = [arm, str(first["nv"]), f"{first['Kd_min']:.3g} to {first['Kd_max']:.3g}"]
        for kind in kinds:
            row = runs[kind]
            band = row["band_error_m"]
            shown = "-" if band is None else f"{1e6 * band:.2f}"
            if row["status"] != "completed":
                shown += f" ({row['status']})"
            contact = row["contact"]
            cells += [
                shown,
                "-" if contact is None else ("yes" if contact else "no"),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------- on hardware's terms

HARDWARE_PRESETS: dict[str, str] = {"panda": "panda", "ur3": "ur3e", "ur5": "ur5e", "ur10": "ur10e"}
"""The zoo arms a vendor preset states ([`ArmSpec.preset`][finemotion.ArmSpec.preset]); the
UR arms of example-robot-data have the e-Series' kinematics."""

SIZED_TORQUE = {"peak_factor": 3.0, "floor": 2.0, "rise_time": 12e-3, "coulomb_share": 5e-3}
"""How an arm without a preset is sized to the task: torque limits ``peak_factor`` times
the model's peak torque along the plan, at least ``floor`` [N m]; a rate limit that takes
each joint from 0 to its limit in ``rise_time`` [s] (the Panda's wrist: 12 N m at
1000 N m/s); unmodelled Coulomb friction of ``coulomb_share`` of the limit."""


def hardware_zoo_scenario(arm: ZooArm, task: Mapping[str, float] = ZOO_TASK) -> dict[str, Any]:
    """The standard task on ``arm`` on hardware's terms: the fine-motion controller with a
    ``[spec]`` and nothing else, against the ``[hardware]`` that spec's arm is.

    An arm with a vendor preset (`HARDWARE_PRESETS`) gets it, its control period with it;
    the others get the Panda's sensing (20-bit encoders, a 100 Hz filtered velocity, one
    period of delay, 0.05 N m torque noise, a 1.6 ms lag) and actuation sized to the task
    (`SIZED_TORQUE`).
    """
    import pinocchio as pin

    from finemotion.studies.build import build_setup
    from finemotion.studies.loading import parse_study

    data = zoo_scenario(arm, task)
    preset = HARDWARE_PRESETS.get(arm.name)
    spec: dict[str, Any] = {"arm": preset or "panda"}
    hardware: dict[str, Any] = {"preset": preset or "panda"}
    if preset is None:
        setup = build_setup(parse_study(data).scenario)
        model = setup.nominal.model
        samples = setup.trajectory.sample(np.linspace(0.0, setup.trajectory.duration, 201))
        pin_data = model.createData()
        peak = np.abs(
            [
                pin.rnea(model, pin_data, q, v, a)
                for q, v, a in zip(samples.q, samples.v, samples.a, strict=True)
            ]
        ).max(axis=0)
        limits = np.maximum(SIZED_TORQUE["peak_factor"] * peak, SIZED_TORQUE["floor"])
        sized = {
            "torque_limits": [float(x) for x in np.round(limits, 3)],
            "torque_rate_limit": [
                float(x) for x in np.round(limits / SIZED_TORQUE["rise_time"], 3)
            ],
        }
        spec |= sized
        hardware |= sized | {
            "coulomb_friction": [
                float(x) for x in np.round(SIZED_TORQUE["coulomb_share"] * limits, 6)
            ]
        }
    from finemotion.hardware import PRESETS

    period = PRESETS[preset or "panda"][0]
    substeps = max(1, round(period / data["dt"]))
    return data | {
        "name": f"zoo_hardware_{arm.name}",
        "description": data["description"] + f", on the {preset or 'sized'} arm's terms",
        "control_period": period,
        "dt": period / substeps,
        "controllers": ["fine_motion"],
        "spec": spec,
        "hardware": hardware,
    }


def run_hardware_zoo(
    arms: Sequence[ZooArm] = ZOO_ARMS,
    *,
    task: Mapping[str, float] = ZOO_TASK,
    executor: Any = "local",
    max_workers: int | None = None,
) -> list[dict[str, Any]]:
    """`hardware_zoo_scenario` on every arm: one row per arm (the study layer's row, plus
    ``arm``, ``nv``, the spec's ``preset`` and its control period)."""
    from finemotion.studies.executors import open_executor
    from finemotion.studies.loading import parse_study
    from finemotion.studies.runner import run_study

    rows: list[dict[str, Any]] = []
    with open_executor(executor, max_workers) as pool:
        for arm in arms:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FinemotionWarning)  # the ideal zoo reports them
                data = hardware_zoo_scenario(arm, task)
                study = parse_study(data)
                nv = arm.load().nv
            result = run_study(study, executor=pool, progress=False)
            for row in result.rows:
                rows.append(
                    {
                        "arm": arm.name,
                        "nv": nv,
                        "preset": HARDWARE_PRESETS.get(arm.name, "sized"),
                        "period_ms": 1e3 * data["control_period"],
                        **row,
                    }
                )
    return rows


def hardware_zoo_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """The docs' table of the hardware zoo: arm, its spec, and the fine-motion controller's
    status, contact, band error and tracking error after the settle time [um, mm], and the
    control instants at which the arm's rate limiter and saturation changed the command."""
    lines = [
        "| arm | nv | spec | period [ms] | status | contact | band error [um] "
        "| tracking error [mm] | rate-limited instants | saturated instants |",
        "|" + "---|" * 10,
    ]
    for row in rows:
        band, tracking = row["band_error_m"], row["tracking_error_m"]
        contact = row["contact"]
        lines.append(
            f"| {row['arm']} | {row['nv']} | {row['preset']} | {row['period_ms']:g} "
            f"| {row['status']} | {'-' if contact is None else ('yes' if contact else 'no')} "
            f"| {'-' if band is None else f'{1e6 * band:.1f}'} "
            f"| {'-' if tracking is None else f'{1e3 * tracking:.2f}'} "
            f"| {row['rate_limit_events']} | {row['saturation_events']} |"
        )
    return "\n".join(lines) + "\n"
