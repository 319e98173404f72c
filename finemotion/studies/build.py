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
import threading
from collections import ChainMap
from collections.abc import Callable
from dataclasses import dataclass, replace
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
from finemotion.controllers.design import design_stabilizer
from finemotion.errors import ConfigError
from finemotion.hardware import Hardware
from finemotion.kinematics import solve_newton
from finemotion.plants import Plant, Push, true_plant
from finemotion.robot import Robot
from finemotion.spec import SPEC_FIELDS, ArmSpec
from finemotion.stabilizers import KINDS, Stabilizer
from finemotion.studies.arms import build_robot, moving_bodies
from finemotion.studies.devices import given_keys, section_hardware
from finemotion.studies.geometry import build_path, build_surface
from finemotion.studies.scenario import Scenario
from finemotion.studies.values import PLANNING_PERIOD
from finemotion.surfaces import Surface
from finemotion.trajectory import SampledJointTrajectory, plan_on_surface

__all__ = [
    "PLANNING_PERIOD",
    "Setup",
    "build_controller",
    "build_hardware",
    "build_path",
    "build_plant",
    "build_robot",
    "build_setup",
    "build_spec",
    "build_stabilizer",
    "build_surface",
    "check_against_robot",
    "moving_bodies",
    "robot_check_key",
]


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


# ---------------------------------------------------------------------- what needs the arm


def check_against_robot(scenario: Scenario, where: str) -> None:
    """What a scenario asks of its arm, checked on the arm (no run built): the sizes of
    ``q_guess`` (nq, or nv angles), ``[start] offset`` (nv), ``[truth] link_scales`` (one per
    moving body), vector gains (nv, or p for Gamma), and the ``[hardware]`` levels given per
    joint (nv; the breakaway friction at least the Coulomb friction on every joint).

    [`build_setup`][finemotion.studies.build_setup] checks its scenario so, and
    [`run_study`][finemotion.studies.run_study] checks each of a study's scenarios before any
    run. The arm is loaded once per process.

    Raises:
        ConfigError: naming the key, its length and the length the arm needs.
        ModelLoadError: the arm cannot be loaded.
    """
    v = scenario.values
    robot = build_robot(v, scenario.source)
    q_guess = v["robot"]["q_guess"]
    if isinstance(q_guess, list) and len(q_guess) not in (robot.nq, robot.nv):
        needs = f"{robot.nq}" if robot.nq == robot.nv else f"{robot.nq} or {robot.nv}"
        raise ConfigError(
            f"{where}: [robot] 'q_guess' has {len(q_guess)} entries; "
            f"{robot.name} needs {needs} (a configuration, nq = {robot.nq}, or one angle per "
            f"joint, nv = {robot.nv})",
            name="q_guess",
            value=q_guess,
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
        try:
            hardware.joint_levels(robot.nv)
        except ConfigError as e:
            raise ConfigError(
                f"{where}: [hardware] on {robot.name} (nv = {robot.nv}): {e}",
                name=e.name,
                value=e.value,
            ) from e


def robot_check_key(scenario: Scenario) -> str:
    """What [`check_against_robot`][finemotion.studies.build.check_against_robot] depends on,
    as text: two scenarios with equal keys pass or fail it alike (a study checks each
    distinct key once)."""
    v = scenario.values
    sized = {
        f"{section}.{key}": len(value) if isinstance(value, list) else None
        for section, key in (
            ("robot", "q_guess"),
            ("start", "offset"),
            ("truth", "link_scales"),
            ("gains", "Kd"),
            ("gains", "Lambda"),
            ("gains", "Gamma"),
        )
        for value in [v[section][key]]
    }
    return json.dumps(
        {
            "robot": {k: r for k, r in v["robot"].items() if k != "q_guess"},
            "source": str(scenario.source or ""),
            "sized": sized,
            "hardware": v["hardware"],
            "given": sorted(given_keys(scenario.raw)),
        },
        sort_keys=True,
        default=repr,
    )


# ---------------------------------------------------------------------- the setup


def build_setup(scenario: Scenario) -> Setup:
    """The nominal arm, the model, the truth, the surface, the task, the trajectory, the start.

    What the scenario asks of the arm is checked first, on the arm
    ([`check_against_robot`][finemotion.studies.build.check_against_robot]). The nominal arm,
    the surface and the planned trajectory depend on the robot, surface and path sections and
    the duration only; they are cached per process and thread, so the conditions of a
    campaign plan each task once.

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
    # The planned trajectory's task: the same surface, with the partition planned along it.
    return robot, surface, trajectory.task or task, trajectory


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


def build_stabilizer(scenario: Scenario) -> Stabilizer | None:
    """The scenario's constraint stabilizer (the sampled one at the control period, or at
    ``[stabilizer] period`` under continuous control); ``None`` when the scenario names
    no kind and no option, for the controller to design it.

    The schema keeps in ``[stabilizer]`` only the keys of its kind
    ([`STABILIZER_KEYS`][finemotion.studies.sections.STABILIZER_KEYS]), and this reads each.
    """
    s = scenario.values["stabilizer"]
    period = scenario.values[""]["control_period"]
    if "delay_periods" not in s:  # a kind without the sampled sliding mode's options
        return KINDS[s["kind"]].from_study(s, period)
    delay = s["delay_periods"]
    if delay == "hardware":
        hardware = build_hardware(scenario)
        delay = 0 if hardware is None else hardware.delay_periods
    options = {"compensation": s["compensation"], "delay_periods": delay}
    if s["kind"] is None:
        # The designed stabilizer, with the options given (None: the controller designs it).
        changed = options != {"compensation": 1.0, "delay_periods": 0}
        return design_stabilizer(period, **options) if changed else None
    return KINDS[s["kind"]].from_study(ChainMap(options, s), period)


_ADAPTATION_KEYS = ("physically_consistent", "dead_zone", "leakage", "leakage_kind")


def _adaptation_options(gains: dict[str, Any]) -> dict[str, Any]:
    """The ``[gains]`` keys both adaptive controllers take about their adaptation law."""
    return {key: gains[key] for key in _ADAPTATION_KEYS}


_SPEC_OVERRIDES = tuple(name for name in SPEC_FIELDS if not name.endswith("_friction"))
"""The ``[spec]`` keys beside ``arm``: the spec's figures (a scenario states no friction)."""


def build_spec(scenario: Scenario) -> ArmSpec | None:
    """The scenario's ``[spec]``: ``arm = "hardware"`` states the arm its ``[hardware]``
    simulates ([`ArmSpec.from_hardware`][finemotion.ArmSpec.from_hardware]), ``arm`` a
    preset's name its figures; the keys beside it replace those figures, and with no
    ``arm`` they are the spec (at the scenario's control period). ``None``: no ``[spec]``.

    Raises:
        ConfigError: a figure [`ArmSpec`][finemotion.ArmSpec] refuses.
    """
    values = scenario.values["spec"]
    changes = {k: values[k] for k in _SPEC_OVERRIDES if values[k] is not None}
    arm = values["arm"]
    period = scenario.values[""]["control_period"]
    if arm is None and not changes:
        return None
    if arm == "hardware":
        hardware = build_hardware(scenario) or Hardware()
        return replace(ArmSpec.from_hardware(hardware, period), **changes)
    if arm is not None:
        return ArmSpec.preset(arm, **changes)
    return ArmSpec(control_period=period, **changes)


def _designed(scenario: Scenario) -> bool:
    """Whether the controller takes the spec and nothing else (``[spec] designed``)."""
    return bool(scenario.values["spec"]["designed"])


def _fine_motion(scenario: Scenario, setup: Setup) -> Controller:
    g = scenario.values["gains"]
    spec = build_spec(scenario)
    if _designed(scenario):
        return FineMotionController(setup.model, setup.task, setup.trajectory, spec=spec)
    return FineMotionController(
        setup.model,
        setup.task,
        setup.trajectory,
        control_period=None if spec is not None else scenario.values[""]["control_period"],
        Kd=g["Kd"],
        Gamma=g["Gamma"],
        alpha=g["alpha"],
        lambda_d=g["lambda_d"],
        stabilizer=build_stabilizer(scenario),
        multiplier=g["multiplier"],
        spec=spec,
        **_adaptation_options(g),
    )


def _slotine_li(scenario: Scenario, setup: Setup) -> Controller:
    g = scenario.values["gains"]
    spec = build_spec(scenario)
    if _designed(scenario):
        return SlotineLiController(setup.model, setup.trajectory, spec=spec)
    return SlotineLiController(
        setup.model,
        setup.trajectory,
        control_period=None if spec is not None else scenario.values[""]["control_period"],
        Kd=g["Kd"],
        Gamma=g["Gamma"],
        Lambda=g["Lambda"],
        spec=spec,
        **_adaptation_options(g),
    )


def _computed_torque(scenario: Scenario, setup: Setup) -> Controller:
    spec = build_spec(scenario)
    return ComputedTorqueController(
        setup.model,
        setup.trajectory,
        control_period=None if spec is not None else scenario.values[""]["control_period"],
        poles=None if _designed(scenario) else scenario.values["gains"]["poles"],
        spec=spec,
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


def build_hardware(scenario: Scenario) -> Hardware | None:
    """The scenario's ``[hardware]`` (sensing, actuation, unmodelled friction), or ``None``
    when it turns no effect on. With ``preset``, the preset's fields, then the keys the
    scenario gives; ``friction_scale`` then multiplies the friction levels,
    ``torque_limit_scale`` the torque limits (the URDF's, from the arm) and
    ``torque_rate_scale`` the torque-rate limit
    ([`section_hardware`][finemotion.studies.devices.section_hardware])."""
    return section_hardware(
        scenario.values["hardware"],
        given_keys(scenario.raw),
        lambda: build_robot(scenario.values, scenario.source).torque_limits,
    )


def build_plant(scenario: Scenario, setup: Setup) -> Plant:
    """The true plant of a scenario: its ``plant`` engine on the true arm, with the push;
    on MuJoCo the object is a body the tool hits when MuJoCo has a geom for it."""
    return true_plant(
        scenario.values[""]["plant"],
        setup.true_arm,
        external_force=setup.push,
        obstacle=setup.surface,
    )
