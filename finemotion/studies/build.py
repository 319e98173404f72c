"""The one factory of the study layer: a validated scenario into the objects of a run.

[`build_setup`][finemotion.studies.build_setup] gives the nominal arm, the controllers' model, the
true arm, the
object's surface, the task (the constraint on the growth surface), the planned desired
trajectory, the start and the push; [`build_controller`][finemotion.studies.build_controller] and
[`build_plant`][finemotion.studies.build_plant] give
the controller of a kind and the true plant. Nothing else in the package turns a
description into these objects.
"""

from __future__ import annotations

import json
import math
import threading
from collections import ChainMap
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.controllers import (
    ComputedTorqueController,
    Controller,
    FineMotionController,
    SlotineLiController,
)
from finemotion.controllers.design import design_stabilizer
from finemotion.errors import ConfigError
from finemotion.hardware import Hardware, HardwareLoop, hardware_preset
from finemotion.kinematics import solve_newton
from finemotion.plants import Plant, Push, true_plant
from finemotion.robot import Robot, paper_arm
from finemotion.stabilizers import (
    BaumgarteStabilizer,
    NoStabilizer,
    PIDStabilizer,
    SampledSlidingModeStabilizer,
    SlidingModeStabilizer,
    Stabilizer,
)
from finemotion.surfaces import (
    CylinderSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
    WaveSurface,
)
from finemotion.trajectory import (
    CartesianPath,
    SampledJointTrajectory,
    SequencePath,
    arc_on_sphere,
    helix_on_cylinder,
    plan_on_surface,
    raster_on_plane,
    slide_on_plane,
    slide_on_wave,
)

if TYPE_CHECKING:
    from finemotion.studies.schema import Scenario

__all__ = [
    "PLANNING_PERIOD",
    "Setup",
    "build_controller",
    "build_hardware",
    "build_plant",
    "build_setup",
    "build_stabilizer",
    "check_against_robot",
    "moving_bodies",
    "resolve_path",
    "robot_check_key",
]

PLANNING_PERIOD = 1e-3
"""The sample period at which a study's desired trajectory is planned [s]."""


def resolve_path(path: str, source: Path | None) -> Path:
    """``path`` relative to the study file ``source`` (absolute paths unchanged)."""
    p = Path(path).expanduser()
    if not p.is_absolute() and source is not None:
        p = source.parent / p
    return p


@dataclass(frozen=True)
class Setup:
    """The objects of a scenario, before any controller.

    Attributes:
        nominal: the arm as loaded (URDF parameters).
        model: the controllers' belief: ``nominal`` scaled by ``[model]``.
        true_arm: the plant's arm: ``nominal`` scaled by ``[truth]``, with its payload.
        surface: the real object's surface.
        task: the constraint ``phi = Theta(p(q)) - delta`` on ``nominal``'s kinematics.
        trajectory: the desired joint trajectory, planned on ``task``.
        q0: the start, shape (nq,).
        push: the unmodelled push at the tool, or ``None``.
    """

    nominal: Robot
    model: Robot
    true_arm: Robot
    surface: Surface
    task: Constraint
    trajectory: SampledJointTrajectory
    q0: FloatArray
    push: Push | None


# ---------------------------------------------------------------------- geometry


def _plane(s: dict[str, Any]) -> Surface:
    return PlaneSurface(s["point"], s["normal"])


def _sphere(s: dict[str, Any]) -> Surface:
    return SphereSurface(s["center"], s["radius"])


def _cylinder(s: dict[str, Any]) -> Surface:
    return CylinderSurface(s["point"], s["axis"], s["radius"])


def _wave(s: dict[str, Any]) -> Surface:
    return WaveSurface(
        amplitude=s["amplitude"],
        wavelength_x=s["wavelength_x"],
        wavelength_y=s["wavelength_y"],
        height=s["height"],
    )


_SURFACES: dict[str, Callable[[dict[str, Any]], Surface]] = {
    "plane": _plane,
    "sphere": _sphere,
    "cylinder": _cylinder,
    "wave": _wave,
}


def build_surface(section: dict[str, Any]) -> Surface:
    """The object's surface of a ``[surface]`` section."""
    return _SURFACES[section["kind"]](section)


def _slide(surface: Any, delta: float, p: dict[str, Any]) -> CartesianPath:
    builder = slide_on_wave if isinstance(surface, WaveSurface) else slide_on_plane
    return builder(
        surface, delta, p["start"], p["direction"], speed=p["speed"], ramp_time=p["ramp_time"]
    )


def _raster(surface: Any, delta: float, p: dict[str, Any]) -> CartesianPath:
    return raster_on_plane(
        surface,
        delta,
        p["origin"],
        p["along"],
        across=p["across"],
        length=p["length"],
        width=p["width"],
        lines=p["lines"],
        speed=p["speed"],
    )


def _arc(surface: Any, delta: float, p: dict[str, Any]) -> CartesianPath:
    a, b = p["directions"][:2]
    return arc_on_sphere(surface, delta, a, b, speed=p["speed"], ramp_time=p["ramp_time"])


def _arcs(surface: Any, delta: float, p: dict[str, Any]) -> CartesianPath:
    legs: list[CartesianPath] = [
        arc_on_sphere(surface, delta, a, b, speed=p["speed"], rest_to_rest=True)
        for a, b in zip(p["directions"][:-1], p["directions"][1:], strict=True)
    ]
    return SequencePath(legs)


def _helix(surface: Any, delta: float, p: dict[str, Any]) -> CartesianPath:
    return helix_on_cylinder(
        surface,
        delta,
        start_angle=p["start_angle"],
        start_height=p["start_height"],
        pitch=p["pitch"],
        speed=p["speed"],
        reference=p["reference"],
        ramp_time=p["ramp_time"],
    )


_PATHS: dict[str, Callable[[Any, float, dict[str, Any]], CartesianPath]] = {
    "slide": _slide,
    "raster": _raster,
    "arc": _arc,
    "arcs": _arcs,
    "helix": _helix,
}


def build_path(values: dict[str, dict[str, Any]], surface: Surface) -> CartesianPath:
    """The desired tool path of a scenario, on its growth surface."""
    p = values["path"]
    return _PATHS[p["kind"]](surface, float(values["surface"]["clearance"]), p)


# ---------------------------------------------------------------------- arms


def build_robot(values: dict[str, dict[str, Any]], source: Path | None) -> Robot:
    """The nominal arm of a scenario (URDF parameters).

    ``[robot]`` gives ``example``, ``urdf`` (relative to the study file) or
    ``paper_arm``; with ``urdf``, ``package_dirs`` (relative to the study file too);
    with ``example`` or ``urdf``, ``locked_joints`` (a table name -> position, or a list
    of names locked at the reference posture; for an example it replaces the default
    gripper locks) and ``reference_posture`` (shape (nq,) or one angle per joint, (nv,)).
    """
    return _robot(json.dumps(values["robot"], sort_keys=True), str(source or ""))


@lru_cache(maxsize=16)
def _robot(robot_json: str, source: str) -> Robot:
    r = json.loads(robot_json)
    try:
        return _load_robot(r, Path(source) if source else None)
    except ConfigError as e:
        if e.name != "reference_configuration":
            raise
        raise ConfigError(
            f"[robot] 'reference_posture': {e}", name="reference_posture", value=e.value
        ) from e


def _load_robot(r: dict[str, Any], study: Path | None) -> Robot:
    if r["paper_arm"]:
        return paper_arm()
    locked = r["locked_joints"]
    if isinstance(locked, list):
        locked = dict.fromkeys(locked, math.nan)
    if r["example"] is not None:
        return Robot.from_example(
            r["example"],
            tool_frame=r["tool_frame"],
            tool_offset=r["tool_offset"],
            locked_joints=locked,
            reference_configuration=_posture(r["reference_posture"]),
        )
    return Robot.from_urdf(
        resolve_path(r["urdf"], study),
        r["tool_frame"],
        tool_offset=r["tool_offset"],
        package_dirs=[str(resolve_path(p, study)) for p in r["package_dirs"] or ()],
        locked_joints=locked,
        reference_configuration=_posture(r["reference_posture"]),
    )


def _posture(value: list[float] | None) -> FloatArray | None:
    return None if value is None else np.array(value, dtype=float)


def moving_bodies(scenario: Scenario) -> int:
    """The number of moving bodies of a scenario's arm (one ``link_scales`` entry each)."""
    return build_robot(scenario.values, scenario.source).model.njoints - 1


def check_against_robot(scenario: Scenario, where: str) -> None:
    """The sizes that depend on the arm: ``q_guess`` (nq, or nv angles), ``[start] offset``
    (nv),
    ``[truth] link_scales`` (one per moving body), vector gains (nv, or p for Gamma).

    Raises:
        ConfigError: naming the key, its length and the length the arm needs.
    """
    v = scenario.values
    robot = build_robot(v, scenario.source)
    if isinstance(v["robot"]["q_guess"], list) and len(v["robot"]["q_guess"]) not in (
        robot.nq,
        robot.nv,
    ):
        needs = f"{robot.nq}" if robot.nq == robot.nv else f"{robot.nq} or {robot.nv}"
        raise ConfigError(
            f"{where}: [robot] 'q_guess' has {len(v['robot']['q_guess'])} entries; "
            f"{robot.name} needs {needs} (a configuration, nq = {robot.nq}, or one angle per "
            f"joint, nv = {robot.nv})",
            name="q_guess",
            value=v["robot"]["q_guess"],
        )
    sizes = {
        ("start", "offset"): robot.nv,
        ("truth", "link_scales"): robot.model.njoints - 1,
        ("gains", "Kd"): robot.nv,
        ("gains", "Lambda"): robot.nv,
        ("gains", "Gamma"): robot.num_parameters,
    }
    for (section, key), size in sizes.items():
        value = v[section][key]
        if isinstance(value, list) and len(value) != size:
            raise ConfigError(
                f"{where}: [{section}] '{key}' has {len(value)} entries; {robot.name} needs "
                f"{size} (nq = {robot.nq}, nv = {robot.nv}, {robot.model.njoints - 1} moving "
                "bodies)",
                name=key,
                value=value,
            )
    hardware = build_hardware(scenario)
    if hardware is not None:
        period = v[""]["control_period"] or 1e-3  # simulate refuses hardware without one
        try:
            HardwareLoop(hardware, robot, period, model=robot)
        except ConfigError as e:
            raise ConfigError(
                f"{where}: [hardware] on {robot.name} (nv = {robot.nv}): {e}",
                name=e.name,
                value=e.value,
            ) from e


def robot_check_key(scenario: Scenario) -> str:
    """What [`check_against_robot`][finemotion.studies.build.check_against_robot] depends on,
    as text: two scenarios with equal keys pass or fail it alike (a campaign checks each
    distinct key once)."""
    v = scenario.values
    sized = {
        f"{section}.{key}": len(value) if isinstance(value, list) else None
        for section, key in (("start", "offset"), ("truth", "link_scales"))
        for value in [v[section][key]]
    }
    sized.update(
        {
            f"gains.{key}": len(g) if isinstance(g := v["gains"][key], list) else None
            for key in ("Kd", "Lambda", "Gamma")
        }
    )
    robot = dict(v["robot"])
    q_guess = robot["q_guess"]
    robot["q_guess"] = len(q_guess) if isinstance(q_guess, list) else None
    return json.dumps(
        {
            "robot": robot,
            "source": str(scenario.source or ""),
            "sized": sized,
            "hardware": v["hardware"],
            "given": scenario.raw.get("hardware"),
            "period": v[""]["control_period"],
        },
        sort_keys=True,
        default=repr,
    )


# ---------------------------------------------------------------------- the setup


def build_setup(scenario: Scenario) -> Setup:
    """The nominal arm, the model, the truth, the surface, the task, the trajectory, the start.

    The nominal arm, the surface and the planned trajectory depend on the robot, surface
    and path sections and the duration only; they are cached per process and thread, so
    the conditions of a campaign plan each task once.

    Raises:
        ConfigError, IKError, ModelLoadError: the scenario cannot be built on this arm.
    """
    v = scenario.values
    check_against_robot(scenario, scenario.name)
    geometry = {k: v[k] for k in ("robot", "surface", "path")}
    key = json.dumps(
        {**geometry, "duration": v[""]["duration"], "source": str(scenario.source or "")},
        sort_keys=True,
    )
    nominal, surface, task, trajectory = _planned(key, threading.get_ident())
    model_scales = v["model"]
    truth = v["truth"]
    try:
        model = nominal.perturbed(
            mass_scale=model_scales["mass_scale"], inertia_scale=model_scales["inertia_scale"]
        )
    except ConfigError as e:
        raise ConfigError(f"[model] {e}", name=f"model.{e.name}", value=e.value) from e
    try:
        true_arm = nominal.perturbed(
            mass_scale=truth["mass_scale"],
            inertia_scale=truth["inertia_scale"],
            link_scales=truth["link_scales"],
        )
    except ConfigError as e:
        raise ConfigError(f"[truth] {e}", name=f"truth.{e.name}", value=e.value) from e
    if truth["payload_mass"] > 0:
        true_arm = true_arm.with_payload(truth["payload_mass"], com=truth["payload_com"])
    push = np.array(truth["push"], dtype=float)
    force = Push(push, truth["push_start"], truth["push_end"]) if np.any(push != 0.0) else None
    start = v["start"]
    q0 = trajectory.evaluate(0.0).q
    if start["offset"] is not None:
        q0 = task.project(nominal.integrate(q0, start["offset"]))
    if start["along"] != 0.0 or start["off"] != 0.0:
        q0 = _moved_start(task, trajectory, q0, start["along"], start["off"])
    return Setup(nominal, model, true_arm, surface, task, trajectory, q0, force)


@lru_cache(maxsize=16)
def _planned(key: str, thread: int) -> tuple[Robot, Surface, Constraint, SampledJointTrajectory]:
    """The nominal robot, surface, task and planned trajectory of a scenario (cached)."""
    values = json.loads(key)
    source = Path(values["source"]) if values["source"] else None
    robot = build_robot(values, source)
    surface = build_surface(values["surface"])
    task = Constraint(robot, surface, values["surface"]["clearance"])
    path = build_path(values, surface)
    q_guess = values["robot"]["q_guess"]
    trajectory = plan_on_surface(
        task,
        path,
        duration=values["duration"],
        sample_period=PLANNING_PERIOD,
        q_guess=None if q_guess is None else robot.as_configuration(q_guess, "q_guess"),
    )
    return robot, surface, task, trajectory


def _moved_start(
    task: Constraint, trajectory: SampledJointTrajectory, q0: FloatArray, along: float, off: float
) -> FloatArray:
    """The start moved ``along`` the path's first direction on the growth surface, then
    ``off`` it along its normal (positive away from the object) [m]."""
    robot = task.robot
    x0 = robot.tool_position(q0)
    direction = np.zeros(3)
    for t in np.linspace(0.0, trajectory.duration, 201)[1:]:
        direction = robot.tool_position(trajectory.evaluate(float(t)).q) - x0
        if np.linalg.norm(direction) > 1e-6:
            break
    if not np.linalg.norm(direction) > 1e-6:
        raise ConfigError(
            "[start] 'along' needs a path that moves; this one stays at its start",
            name="along",
            value=along,
        )
    q = _reach(robot, q0, x0 + along * direction / np.linalg.norm(direction))
    q = task.project(q)
    if off != 0.0:
        x = robot.tool_position(q)
        gradient = task.surface.gradient(x)[0]
        q = _reach(robot, q, x + off * gradient / np.linalg.norm(gradient))
    return q


def _reach(robot: Robot, q: FloatArray, target: FloatArray) -> FloatArray:
    """The tool point onto ``target`` from ``q``, by minimum-norm Newton steps."""
    kinematics = robot.tool_kinematics()

    def residual(q_k: FloatArray) -> tuple[FloatArray, FloatArray]:
        x, J = kinematics.jacobian(q_k)
        return target - x, J

    solved = solve_newton(residual, q, kinematics.integrate, tolerance=1e-12, max_iterations=100)
    if not solved.converged:
        raise ConfigError(
            f"[start] the tool cannot reach {np.round(target, 6).tolist()} m from the desired "
            f"start (left {solved.error:.3g} m away)",
            name="start",
            value=target.tolist(),
        )
    return solved.q


# ---------------------------------------------------------------------- controllers, plant


def _sampled_sliding_mode(s: Mapping[str, Any], period: float | None) -> Stabilizer:
    return SampledSlidingModeStabilizer(
        s["a"],
        s["b"],
        s["nu"],
        s["period"] if period is None else period,
        loop_gain=s["loop_gain"],
        compensation=s["compensation"],
        delay_periods=s["delay_periods"],
    )


_STABILIZERS: dict[str, Callable[[Mapping[str, Any], float | None], Stabilizer]] = {
    "sampled_sliding_mode": _sampled_sliding_mode,
    "sliding_mode": lambda s, _: SlidingModeStabilizer(
        s["a"], s["b"], s["nu"], s["boundary_layer"]
    ),
    "baumgarte": lambda s, _: BaumgarteStabilizer(s["a"], s["b"]),
    "pid": lambda s, _: PIDStabilizer(s["kp"], s["ki"], s["kd"]),
    "none": lambda s, _: NoStabilizer(),
}


def build_stabilizer(scenario: Scenario) -> Stabilizer | None:
    """The scenario's constraint stabilizer (the sampled one at the control period, or at
    ``[stabilizer] period`` under continuous control); ``None`` when the scenario names
    no kind and no option, for the controller to design it.

    The schema keeps in ``[stabilizer]`` only the keys of its kind
    ([`STABILIZER_KEYS`][finemotion.studies.schema.STABILIZER_KEYS]), and this reads each.
    """
    s = scenario.values["stabilizer"]
    period = scenario.values[""]["control_period"]
    if "delay_periods" not in s:  # a kind without the sampled sliding mode's options
        return _STABILIZERS[s["kind"]](s, period)
    delay = s["delay_periods"]
    if delay == "hardware":
        hardware = build_hardware(scenario)
        delay = 0 if hardware is None else hardware.delay_periods
    options = {"compensation": s["compensation"], "delay_periods": delay}
    if s["kind"] is None:
        # The designed stabilizer, with the options given (None: the controller designs it).
        changed = options != {"compensation": 1.0, "delay_periods": 0}
        return design_stabilizer(period, **options) if changed else None
    return _STABILIZERS[s["kind"]](ChainMap(options, s), period)


_ADAPTATION_KEYS = ("physically_consistent", "dead_zone", "leakage", "leakage_kind")


def _adaptation_options(gains: dict[str, Any]) -> dict[str, Any]:
    """The ``[gains]`` keys both adaptive controllers take about their adaptation law."""
    return {key: gains[key] for key in _ADAPTATION_KEYS}


def _fine_motion(scenario: Scenario, setup: Setup) -> Controller:
    g = scenario.values["gains"]
    return FineMotionController(
        setup.model,
        setup.task,
        setup.trajectory,
        control_period=scenario.values[""]["control_period"],
        Kd=g["Kd"],
        Gamma=g["Gamma"],
        alpha=g["alpha"],
        lambda_d=g["lambda_d"],
        stabilizer=build_stabilizer(scenario),
        multiplier=g["multiplier"],
        **_adaptation_options(g),
    )


def _slotine_li(scenario: Scenario, setup: Setup) -> Controller:
    g = scenario.values["gains"]
    return SlotineLiController(
        setup.model,
        setup.trajectory,
        control_period=scenario.values[""]["control_period"],
        Kd=g["Kd"],
        Gamma=g["Gamma"],
        Lambda=g["Lambda"],
        **_adaptation_options(g),
    )


def _computed_torque(scenario: Scenario, setup: Setup) -> Controller:
    return ComputedTorqueController(
        setup.model,
        setup.trajectory,
        control_period=scenario.values[""]["control_period"],
        poles=scenario.values["gains"]["poles"],
    )


_CONTROLLERS: dict[str, Callable[[Scenario, Setup], Controller]] = {
    "fine_motion": _fine_motion,
    "slotine_li": _slotine_li,
    "computed_torque": _computed_torque,
}


def build_controller(kind: str, scenario: Scenario, setup: Setup) -> Controller:
    """The controller ``kind`` ([`CONTROLLER_KINDS`][finemotion.studies.CONTROLLER_KINDS]) of a
    scenario,
    on the controllers' model.

    Raises:
        ConfigError: an unknown kind (the kinds listed), or gains the controller refuses.
    """
    builder = _CONTROLLERS.get(kind)
    if builder is None:
        raise ConfigError(
            f"controller must be one of {', '.join(_CONTROLLERS)}, got {kind!r}",
            name="controller",
            value=kind,
        )
    return builder(scenario, setup)


_HARDWARE_SCALES = ("preset", "friction_scale", "torque_limit_scale", "torque_rate_scale")


def build_hardware(scenario: Scenario) -> Hardware | None:
    """The scenario's ``[hardware]`` (sensing, actuation, unmodelled friction), or ``None``
    when it turns no effect on. With ``preset``, the preset's fields, then the keys the
    scenario gives; ``friction_scale`` then multiplies the friction levels,
    ``torque_limit_scale`` the torque limits and ``torque_rate_scale`` the torque-rate
    limit."""
    values = dict(scenario.values["hardware"])
    preset = values.pop("preset")
    friction_scale = values.pop("friction_scale")
    limit_scale = values.pop("torque_limit_scale")
    rate_scale = values.pop("torque_rate_scale")
    if preset is not None:
        given = {
            key.split(".", 1)[1]
            for key in _dotted(scenario.raw.get("hardware", {}), "hardware")
            if key.split(".", 1)[1] not in _HARDWARE_SCALES
        }
        _, hardware = hardware_preset(preset, **{k: values[k] for k in given})
    else:
        hardware = Hardware(**values)
    changes: dict[str, Any] = {}
    if friction_scale != 1.0:
        for name in ("coulomb_friction", "viscous_friction", "stribeck_friction"):
            level = getattr(hardware, name)
            if level is not None:
                changes[name] = (friction_scale * np.asarray(level, dtype=float)).tolist()
    if limit_scale != 1.0:
        limits = hardware.torque_limits
        if limits is None:
            raise ConfigError(
                "[hardware] torque_limit_scale scales the torque limits, but there are none: "
                "give torque_limits ('urdf' or values) or a preset",
                name="hardware.torque_limit_scale",
                value=limit_scale,
            )
        if isinstance(limits, str):
            limits = build_robot(scenario.values, scenario.source).torque_limits
        changes["torque_limits"] = (limit_scale * np.asarray(limits, dtype=float)).tolist()
    if rate_scale != 1.0:
        if hardware.torque_rate_limit is None:
            raise ConfigError(
                "[hardware] torque_rate_scale scales the torque-rate limit, but there is none: "
                "give torque_rate_limit or a preset",
                name="hardware.torque_rate_scale",
                value=rate_scale,
            )
        rate = rate_scale * np.asarray(hardware.torque_rate_limit, dtype=float)
        changes["torque_rate_limit"] = rate.tolist()
    if changes:
        hardware = replace(hardware, **changes)
    return hardware if hardware.active else None


def _dotted(table: Any, prefix: str) -> dict[str, Any]:
    return {f"{prefix}.{k}": v for k, v in table.items()} if isinstance(table, dict) else {}


def build_plant(scenario: Scenario, setup: Setup) -> Plant:
    """The true plant of a scenario: its ``plant`` engine on the true arm, with the push;
    on MuJoCo the object is a body the tool hits when MuJoCo has a geom for it."""
    return true_plant(
        scenario.values[""]["plant"],
        setup.true_arm,
        external_force=setup.push,
        obstacle=setup.surface,
    )
