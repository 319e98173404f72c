"""Scenario files: a whole study in TOML, validated, and run by ``finemotion run``.

A scenario names the robot (an example-robot-data name or a URDF), the object's surface
and the clearance, the path on the growth surface, the controllers and their gains, the
stabilizer, how the true arm differs from the controllers' model, the times, and the
outputs. Every key is checked: an unknown key, a wrong type, a missing field or an
impossible value raises :class:`~finemotion.ConfigError` naming the key, the value and
what is allowed. See ``finemotion scenarios`` for the shipped examples.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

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
    NoStabilizer,
    PIDStabilizer,
    SampledSlidingModeStabilizer,
    SlidingModeStabilizer,
    Stabilizer,
)
from finemotion.surfaces import (
    CylinderSurface,
    ImplicitSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
)
from finemotion.trajectory import (
    CartesianPath,
    SequencePath,
    arc_on_sphere,
    helix_on_cylinder,
    plan_on_surface,
    raster_on_plane,
    slide_on_plane,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["CONTROLLER_NAMES", "Scenario", "list_scenarios", "load_scenario", "run_scenario"]

CONTROLLER_NAMES = ("fine_motion", "slotine_li", "computed_torque")

# ---------------------------------------------------------------------- the schema

Number = (int, float)


def _number(value: Any) -> bool:
    return isinstance(value, Number) and not isinstance(value, bool) and math.isfinite(value)


def _vector(size: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, list) and len(v) == size and all(_number(x) for x in v)


_CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "str": (lambda v: isinstance(v, str) and bool(v), "a non-empty string"),
    "number": (_number, "a number"),
    "positive": (lambda v: _number(v) and v > 0, "a number > 0"),
    "non_negative": (lambda v: _number(v) and v >= 0, "a number >= 0"),
    "int>=2": (
        lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 2,
        "an integer >= 2",
    ),
    "vector3": (_vector(3), "a list of 3 numbers"),
    "bool": (lambda v: isinstance(v, bool), "true or false"),
    "gain": (
        lambda v: (
            (_number(v) and v > 0)
            or (isinstance(v, list) and bool(v) and all(_number(x) and x > 0 for x in v))
        ),
        "a number > 0 or a list of them",
    ),
    "gain0": (
        lambda v: (
            (_number(v) and v >= 0)
            or (isinstance(v, list) and bool(v) and all(_number(x) and x >= 0 for x in v))
        ),
        "a number >= 0 or a list of them",
    ),
    "poles": (
        lambda v: isinstance(v, list) and len(v) == 2 and all(_number(x) and x < 0 for x in v),
        "two negative numbers",
    ),
    "controllers": (
        lambda v: isinstance(v, list) and bool(v) and all(x in CONTROLLER_NAMES for x in v),
        f"a list of {', '.join(CONTROLLER_NAMES)}",
    ),
    "period": (
        lambda v: v == "continuous" or (_number(v) and v > 0),
        'a number > 0 [s], or "continuous"',
    ),
    "plant": (lambda v: v in PLANT_NAMES, f"one of {', '.join(PLANT_NAMES)}"),
    "vector_any": (
        lambda v: isinstance(v, list) and bool(v) and all(_number(x) for x in v),
        "a list of numbers",
    ),
    "vector_positive": (
        lambda v: isinstance(v, list) and bool(v) and all(_number(x) and x > 0 for x in v),
        "a list of numbers > 0",
    ),
    "directions": (
        lambda v: isinstance(v, list) and len(v) >= 2 and all(_vector(3)(x) for x in v),
        "a list of at least 2 directions [x, y, z]",
    ),
}

# section -> key -> (check, required, default)
_SECTIONS: dict[str, dict[str, tuple[str, bool, Any]]] = {
    "": {
        "name": ("str", True, None),
        "description": ("str", False, ""),
        "duration": ("positive", True, None),
        "dt": ("positive", False, 5e-4),
        "control_period": ("period", False, None),
        "controllers": ("controllers", False, list(CONTROLLER_NAMES)),
        "plant": ("plant", False, "pinocchio"),
    },
    "robot": {
        "example": ("str", False, None),
        "urdf": ("str", False, None),
        "tool_frame": ("str", False, None),
        "tool_offset": ("vector3", False, [0.0, 0.0, 0.0]),
        "q_guess": ("vector_any", False, None),
        "paper_arm": ("bool", False, False),
    },
    "surface": {
        "kind": ("str", True, None),
        "clearance": ("non_negative", True, None),
        "point": ("vector3", False, None),
        "normal": ("vector3", False, None),
        "center": ("vector3", False, None),
        "radius": ("positive", False, None),
        "axis": ("vector3", False, None),
        "height": ("number", False, 0.0),
        "amplitude": ("number", False, None),
        "wavelength_x": ("positive", False, None),
        "wavelength_y": ("positive", False, None),
    },
    "path": {
        "kind": ("str", True, None),
        "start": ("vector3", False, None),
        "direction": ("vector3", False, None),
        "speed": ("positive", True, None),
        "ramp_time": ("non_negative", False, 0.0),
        "origin": ("vector3", False, None),
        "along": ("vector3", False, None),
        "across": ("vector3", False, None),
        "length": ("positive", False, None),
        "width": ("positive", False, None),
        "lines": ("int>=2", False, None),
        "directions": ("directions", False, None),
        "start_angle": ("number", False, 0.0),
        "start_height": ("number", False, 0.0),
        "pitch": ("number", False, 0.0),
        "reference": ("vector3", False, [1.0, 0.0, 0.0]),
    },
    "gains": {
        "Kd": ("gain", False, 10.0),
        "Gamma": ("gain0", False, 1.0),
        "alpha": ("gain", False, 10.0),
        "lambda_d": ("number", False, 10.0),
        "multiplier": ("str", False, "estimate"),
        "Lambda": ("gain", False, 10.0),
        "poles": ("poles", False, [-240.0, -250.0]),
    },
    "stabilizer": {
        "kind": ("str", False, "sampled_sliding_mode"),
        "a": ("non_negative", False, 10.0),
        "b": ("positive", False, 50.0),
        "nu": ("positive", False, 10.0),
        "boundary_layer": ("positive", False, 0.01),
        "kp": ("positive", False, 100.0),
        "ki": ("non_negative", False, 0.0),
        "kd": ("non_negative", False, 20.0),
        "period": ("positive", False, 1e-3),
    },
    "truth": {
        "mass_scale": ("positive", False, 1.0),
        "inertia_scale": ("positive", False, 1.0),
        "payload_mass": ("non_negative", False, 0.0),
        "payload_com": ("vector3", False, [0.0, 0.0, 0.0]),
        "link_scales": ("vector_positive", False, None),
        "push": ("vector3", False, [0.0, 0.0, 0.0]),
        "push_start": ("non_negative", False, 1.0),
        "push_end": ("non_negative", False, 1.5),
    },
    "start": {
        "offset": ("vector_any", False, None),
        "along": ("number", False, 0.0),
        "off": ("number", False, 0.0),
    },
    "outputs": {
        "figures": ("bool", False, True),
        "animation": ("bool", False, True),
    },
}
_REQUIRED_SECTIONS = ("robot", "surface", "path")
SURFACE_KINDS = ("plane", "sphere", "cylinder", "wave")
PATH_KINDS = {
    "plane": ("slide", "raster"),
    "sphere": ("arc", "arcs"),
    "cylinder": ("helix",),
    "wave": ("slide",),
}
STABILIZER_KINDS = ("sampled_sliding_mode", "sliding_mode", "baumgarte", "pid", "none")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: plain sections of checked values, and where it came from."""

    values: dict[str, dict[str, Any]]
    source: Path | None

    @property
    def name(self) -> str:
        """The scenario's name."""
        return str(self.values[""]["name"])

    def section(self, name: str) -> dict[str, Any]:
        """One section's values (defaults filled in)."""
        return self.values[name]


def _fail(where: str, message: str, key: str, value: Any = None) -> ConfigError:
    return ConfigError(f"{where}: {message}", name=key, value=value)


def parse_scenario(data: Mapping[str, Any], *, source: str = "scenario") -> Scenario:
    """Validate a scenario given as a mapping (the parsed TOML).

    Raises:
        ConfigError: the first problem found, with the key, the value and what is allowed.
    """
    values: dict[str, dict[str, Any]] = {}
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    sections = {k: v for k, v in data.items() if isinstance(v, dict)}
    unknown = [k for k in sections if k not in _SECTIONS]
    if unknown:
        raise _fail(
            source,
            f"unknown section [{unknown[0]}]; sections are {sorted(s for s in _SECTIONS if s)}",
            unknown[0],
        )
    for needed in _REQUIRED_SECTIONS:
        if needed not in sections:
            raise _fail(source, f"missing section [{needed}]", needed)
    for section, schema in _SECTIONS.items():
        given = top if section == "" else sections.get(section, {})
        label = "top level" if section == "" else f"[{section}]"
        for key in given:
            if key not in schema:
                raise _fail(
                    source,
                    f"unknown key '{key}' in {label}; allowed: {', '.join(sorted(schema))}",
                    key,
                    given[key],
                )
        checked: dict[str, Any] = {}
        for key, (check, required, default) in schema.items():
            if key not in given:
                if required:
                    raise _fail(source, f"missing key '{key}' in {label}", key)
                checked[key] = default
                continue
            test, allowed = _CHECKS[check]
            if not test(given[key]):
                raise _fail(
                    source,
                    f"{label} key '{key}' must be {allowed}, got {given[key]!r}",
                    key,
                    given[key],
                )
            checked[key] = given[key]
        values[section] = checked
    _cross_check(values, source)
    return Scenario(values=values, source=None)


def _cross_check(v: dict[str, dict[str, Any]], source: str) -> None:
    robot = v["robot"]
    chosen = [k for k in ("example", "urdf") if robot[k] is not None] + (
        ["paper_arm"] if robot["paper_arm"] else []
    )
    if len(chosen) != 1:
        raise _fail(
            source,
            "[robot] needs exactly one of 'example', 'urdf' or 'paper_arm = true'",
            "robot",
            chosen,
        )
    if robot["urdf"] is not None and robot["tool_frame"] is None:
        raise _fail(source, "[robot] with 'urdf' needs 'tool_frame'", "tool_frame")
    kind = v["surface"]["kind"]
    if kind not in SURFACE_KINDS:
        raise _fail(
            source,
            f"[surface] kind must be one of {', '.join(SURFACE_KINDS)}, got {kind!r}",
            "kind",
            kind,
        )
    needed = {
        "plane": ("point", "normal"),
        "sphere": ("center", "radius"),
        "cylinder": ("point", "axis", "radius"),
        "wave": ("amplitude", "wavelength_x", "wavelength_y"),
    }[kind]
    for key in needed:
        if v["surface"][key] is None:
            raise _fail(source, f"[surface] kind '{kind}' needs key '{key}'", key)
    path_kind = v["path"]["kind"]
    if path_kind not in PATH_KINDS[kind]:
        raise _fail(
            source,
            f"[path] kind for a {kind} must be one of {', '.join(PATH_KINDS[kind])}, "
            f"got {path_kind!r}",
            "kind",
            path_kind,
        )
    path_needs = {
        "slide": ("start", "direction"),
        "raster": ("origin", "along", "length", "width", "lines"),
        "arc": ("directions",),
        "arcs": ("directions",),
        "helix": (),
    }[path_kind]
    for key in path_needs:
        if v["path"][key] is None:
            raise _fail(source, f"[path] kind '{path_kind}' needs key '{key}'", key)
    stab = v["stabilizer"]["kind"]
    if stab not in STABILIZER_KINDS:
        raise _fail(
            source,
            f"[stabilizer] kind must be one of {', '.join(STABILIZER_KINDS)}, got {stab!r}",
            "kind",
            stab,
        )
    if v["gains"]["multiplier"] not in ("estimate", "initial"):
        raise _fail(
            source,
            f"[gains] multiplier must be 'estimate' or 'initial', got {v['gains']['multiplier']!r}",
            "multiplier",
        )
    top = v[""]
    if top["control_period"] == "continuous":
        top["control_period"] = None
    if top["control_period"] is not None:
        ratio = top["control_period"] / top["dt"]
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise _fail(
                source,
                f"control_period ({top['control_period']}) must be a whole multiple of "
                f"dt ({top['dt']})",
                "control_period",
            )


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises:
        ConfigError: the file is missing, not TOML, or not a valid scenario.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"scenario file not found: '{path}'", name="path", value=str(path))
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}", name="path", value=str(path)) from e
    scenario = parse_scenario(data, source=str(path))
    return Scenario(values=scenario.values, source=path.resolve())


def list_scenarios() -> dict[str, Path]:
    """The scenarios shipped with finemotion, by name."""
    folder = resources.files("finemotion") / "scenarios"
    with resources.as_file(folder) as directory:
        return {p.stem: p for p in sorted(Path(directory).glob("*.toml"))}


# ---------------------------------------------------------------------- building


def _wave_surface(s: dict[str, Any]) -> ImplicitSurface:
    """``Theta = z - (height + A sin(kx x) cos(ky y))``, with analytic derivatives."""
    A, z0 = float(s["amplitude"]), float(s["height"])
    kx, ky = 2 * math.pi / float(s["wavelength_x"]), 2 * math.pi / float(s["wavelength_y"])

    def fn(x: Any) -> float:
        return float(x[2] - z0 - A * math.sin(kx * x[0]) * math.cos(ky * x[1]))

    def gradient(x: Any) -> Any:
        return np.array(
            [
                -A * kx * math.cos(kx * x[0]) * math.cos(ky * x[1]),
                A * ky * math.sin(kx * x[0]) * math.sin(ky * x[1]),
                1.0,
            ]
        )

    def hessian(x: Any) -> Any:
        sx, cx, sy, cy = (
            math.sin(kx * x[0]),
            math.cos(kx * x[0]),
            math.sin(ky * x[1]),
            math.cos(ky * x[1]),
        )
        return np.array(
            [
                [A * kx * kx * sx * cy, A * kx * ky * cx * sy, 0.0],
                [A * kx * ky * cx * sy, A * ky * ky * sx * cy, 0.0],
                [0.0, 0.0, 0.0],
            ]
        )

    return ImplicitSurface(fn, gradient=gradient, hessian=hessian, name="wavy panel")


def build_surface(s: dict[str, Any]) -> Surface:
    """The object's surface of a scenario's [surface] section."""
    kind = s["kind"]
    if kind == "plane":
        return PlaneSurface(s["point"], s["normal"])
    if kind == "sphere":
        return SphereSurface(s["center"], s["radius"])
    if kind == "cylinder":
        return CylinderSurface(s["point"], s["axis"], s["radius"])
    return _wave_surface(s)


class _LiftedSlide(CartesianPath):
    """A straight slide in the XY plane lifted onto a wave surface ``z = h(x, y) + delta``."""

    def __init__(
        self,
        surface: dict[str, Any],
        delta: float,
        start: Any,
        direction: Any,
        speed: float,
        ramp: float,
    ) -> None:
        from finemotion.trajectory import RampedSpeed

        self._A, self._z0 = float(surface["amplitude"]), float(surface["height"]) + delta
        self._kx = 2 * math.pi / float(surface["wavelength_x"])
        self._ky = 2 * math.pi / float(surface["wavelength_y"])
        d = np.array(direction, dtype=float)
        d[2] = 0.0
        if np.linalg.norm(d) < 1e-9:
            raise ConfigError(
                "[path] direction of a slide on a wave must not be vertical",
                name="direction",
                value=direction,
            )
        self._d = d / np.linalg.norm(d)
        self._p0 = np.array(start, dtype=float)
        self._law = RampedSpeed(speed, ramp)

    @property
    def duration(self) -> float | None:
        return None

    def evaluate(self, t: float) -> Any:
        from finemotion.trajectory import PathSample

        s, sd, sdd, sddd = self._law.evaluate(t)
        x, y = self._p0[0] + s * self._d[0], self._p0[1] + s * self._d[1]
        xd, yd = sd * self._d[0], sd * self._d[1]
        xdd, ydd = sdd * self._d[0], sdd * self._d[1]
        xddd, yddd = sddd * self._d[0], sddd * self._d[1]
        A, kx, ky = self._A, self._kx, self._ky
        # h = A sin(u) cos(w), u = kx x, w = ky y; derivatives by the chain rule.
        u, w = kx * x, ky * y
        ud, wd, udd, wdd, uddd, wddd = kx * xd, ky * yd, kx * xdd, ky * ydd, kx * xddd, ky * yddd
        su, cu, sw, cw = math.sin(u), math.cos(u), math.sin(w), math.cos(w)
        h = A * su * cw
        h1 = A * (cu * cw * ud - su * sw * wd)
        h2 = A * (
            -su * cw * ud * ud
            - 2 * cu * sw * ud * wd
            - su * cw * wd * wd
            + cu * cw * udd
            - su * sw * wdd
        )
        h3 = A * (
            -cu * cw * ud**3
            + 3 * su * sw * ud * ud * wd
            + 3 * (-cu * cw) * ud * wd * wd
            + su * sw * wd**3
            - 3 * su * cw * ud * udd
            - 3 * cu * sw * (udd * wd + ud * wdd)
            - 3 * su * cw * wd * wdd
            + cu * cw * uddd
            - su * sw * wddd
        )
        return PathSample(
            x=np.array([x, y, self._z0 + h]),
            xd=np.array([xd, yd, h1]),
            xdd=np.array([xdd, ydd, h2]),
            xddd=np.array([xddd, yddd, h3]),
        )


def build_path(v: dict[str, dict[str, Any]], surface: Surface) -> CartesianPath:
    """The desired tool path of a scenario, on its growth surface."""
    p, s = v["path"], v["surface"]
    delta = float(s["clearance"])
    kind = p["kind"]
    if kind == "slide" and s["kind"] == "wave":
        return _LiftedSlide(s, delta, p["start"], p["direction"], p["speed"], p["ramp_time"])
    if kind == "slide":
        return slide_on_plane(
            surface,  # type: ignore[arg-type]
            delta,
            p["start"],
            p["direction"],
            speed=p["speed"],
            ramp_time=p["ramp_time"],
        )
    if kind == "raster":
        return raster_on_plane(
            surface,  # type: ignore[arg-type]
            delta,
            p["origin"],
            p["along"],
            across=p["across"],
            length=p["length"],
            width=p["width"],
            lines=p["lines"],
            speed=p["speed"],
        )
    if kind == "arc":
        a, b = p["directions"][:2]
        return arc_on_sphere(surface, delta, a, b, speed=p["speed"], ramp_time=p["ramp_time"])  # type: ignore[arg-type]
    if kind == "arcs":
        legs: list[CartesianPath] = [
            arc_on_sphere(surface, delta, a, b, speed=p["speed"], rest_to_rest=True)  # type: ignore[arg-type]
            for a, b in zip(p["directions"][:-1], p["directions"][1:], strict=True)
        ]
        return SequencePath(legs)
    return helix_on_cylinder(
        surface,  # type: ignore[arg-type]
        delta,
        start_angle=p["start_angle"],
        start_height=p["start_height"],
        pitch=p["pitch"],
        speed=p["speed"],
        reference=p["reference"],
        ramp_time=p["ramp_time"],
    )


def build_robot(v: dict[str, dict[str, Any]], base: Path | None) -> Robot:
    """The nominal arm of a scenario (the controllers' model before its errors)."""
    r = v["robot"]
    if r["paper_arm"]:
        return paper_arm()
    if r["example"] is not None:
        return Robot.from_example(
            r["example"], tool_frame=r["tool_frame"], tool_offset=r["tool_offset"]
        )
    urdf = Path(r["urdf"])
    if not urdf.is_absolute() and base is not None:
        urdf = base.parent / urdf
    return Robot.from_urdf(urdf, r["tool_frame"], tool_offset=r["tool_offset"])


def build_stabilizer(v: dict[str, dict[str, Any]]) -> Stabilizer:
    """The scenario's constraint stabilizer."""
    s = v["stabilizer"]
    kind = s["kind"]
    if kind == "sampled_sliding_mode":
        period = v[""]["control_period"] or s["period"]
        return SampledSlidingModeStabilizer(s["a"], s["b"], s["nu"], period)
    if kind == "sliding_mode":
        return SlidingModeStabilizer(s["a"], s["b"], s["nu"], s["boundary_layer"])
    if kind == "baumgarte":
        return BaumgarteStabilizer(s["a"], s["b"])
    if kind == "pid":
        return PIDStabilizer(s["kp"], s["ki"], s["kd"])
    return NoStabilizer()


@dataclass(frozen=True)
class _Built:
    robot: Robot
    true_arm: Robot
    surface: Surface
    constraint: Constraint
    trajectory: Any
    q0: Any


def build(scenario: Scenario) -> _Built:
    """Robot, truth, surface, constraint, desired trajectory and start of a scenario.

    The nominal robot, the surface and the planned trajectory depend on the robot, surface
    and path sections and the duration only; they are cached per process and thread, so the
    conditions of a campaign plan each task once.
    """
    v = scenario.values
    task = {k: v[k] for k in ("robot", "surface", "path")}
    key = json.dumps(
        {**task, "duration": v[""]["duration"], "source": str(scenario.source or "")},
        sort_keys=True,
    )
    robot, surface, constraint, trajectory = _planned(key, threading.get_ident())
    truth = v["truth"]
    true_arm = robot.perturbed(
        mass_scale=truth["mass_scale"],
        inertia_scale=truth["inertia_scale"],
        link_scales=truth["link_scales"],
    )
    if truth["payload_mass"] > 0:
        true_arm = true_arm.with_payload(truth["payload_mass"], com=truth["payload_com"])
    start = v["start"]
    q0 = trajectory.evaluate(0.0).q
    if start["offset"] is not None:
        q0 = constraint.project(robot.integrate(q0, np.broadcast_to(start["offset"], (robot.nv,))))
    if start["along"] != 0.0 or start["off"] != 0.0:
        q0 = _moved_start(constraint, trajectory, q0, start["along"], start["off"])
    return _Built(robot, true_arm, surface, constraint, trajectory, q0)


@lru_cache(maxsize=16)
def _planned(key: str, thread: int) -> tuple[Robot, Surface, Constraint, Any]:
    """The nominal robot, surface, constraint and planned trajectory of a task (cached)."""
    values = json.loads(key)
    source = Path(values["source"]) if values["source"] else None
    robot = build_robot(values, source)
    surface = build_surface(values["surface"])
    constraint = Constraint(robot, surface, values["surface"]["clearance"])
    path = build_path(values, surface)
    guess = values["robot"]["q_guess"]
    trajectory = plan_on_surface(
        constraint,
        path,
        duration=values["duration"],
        q_guess=None if guess is None else np.broadcast_to(guess, (robot.nq,)),
    )
    return robot, surface, constraint, trajectory


def _moved_start(constraint: Constraint, trajectory: Any, q0: Any, along: float, off: float) -> Any:
    """The start moved ``along`` the path's first direction on the growth surface, then
    ``off`` it along its normal (positive away from the object) [m]."""
    robot = constraint.robot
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
    q = constraint.project(q)
    if off != 0.0:
        x = robot.tool_position(q)
        gradient = constraint.surface.gradient(x)[0]
        q = _reach(robot, q, x + off * gradient / np.linalg.norm(gradient))
    return q


def _reach(robot: Robot, q: Any, target: Any) -> Any:
    """Newton steps of the tool point onto ``target`` from ``q`` (minimum-norm steps)."""
    for _ in range(100):
        error = target - robot.tool_position(q)
        if np.linalg.norm(error) < 1e-12:
            return q
        J = robot.tool_jacobian(q)
        q = robot.integrate(q, np.linalg.lstsq(J, error, rcond=None)[0])
    raise ConfigError(
        f"[start] the tool cannot reach {np.round(target, 6).tolist()} m from the desired start "
        f"(left {np.linalg.norm(target - robot.tool_position(q)):.3g} m away)",
        name="start",
        value=target.tolist(),
    )


def _controller(name: str, v: dict[str, dict[str, Any]], b: _Built) -> Controller:
    g = v["gains"]
    if name == "computed_torque":
        return ComputedTorqueController(b.robot, b.trajectory, poles=g["poles"])
    if name == "slotine_li":
        return SlotineLiController(
            b.robot, b.trajectory, Kd=g["Kd"], Gamma=g["Gamma"], Lambda=g["Lambda"]
        )
    return FineMotionController(
        b.robot,
        b.constraint,
        b.trajectory,
        Kd=g["Kd"],
        Gamma=g["Gamma"],
        alpha=g["alpha"],
        lambda_d=g["lambda_d"],
        stabilizer=build_stabilizer(v),
        multiplier=g["multiplier"],
    )


def _run(v: dict[str, dict[str, Any]], b: _Built, controller: str) -> SimulationResult:
    truth = v["truth"]
    push = np.array(truth["push"], dtype=float)
    force = Push(push, truth["push_start"], truth["push_end"]) if np.any(push != 0.0) else None
    plant = true_plant(v[""]["plant"], b.true_arm, external_force=force, obstacle=b.surface)
    return simulate(
        plant,
        _controller(controller, v, b),
        duration=v[""]["duration"],
        dt=v[""]["dt"],
        q0=b.q0,
        control_period=v[""]["control_period"],
        task=b.constraint,
    )


def run_built(scenario: Scenario, controller: str) -> SimulationResult:
    """Run one controller (one of :data:`CONTROLLER_NAMES`) of a scenario, nothing written."""
    if controller not in CONTROLLER_NAMES:
        raise ConfigError(
            f"controller must be one of {CONTROLLER_NAMES}, got {controller!r}",
            name="controller",
            value=controller,
        )
    return _run(scenario.values, build(scenario), controller)


def run_scenario(scenario: Scenario, out: str | os.PathLike[str] = "results") -> dict[str, Any]:
    """Run every controller of a scenario; write summary, report, figures and animation."""
    v = scenario.values
    b = build(scenario)
    results = {name: _run(v, b, name) for name in v[""]["controllers"]}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    delta = float(v["surface"]["clearance"])
    summary = {
        "scenario": {k if k else "run": val for k, val in v.items()},
        "runs": {
            name: {
                **r.summary(),
                "max_band_error_after_0p5s_m": r.max_band_error(after=0.5),
                "within_band": bool(r.first_contact_time() is None and r.max_abs_phi() <= delta),
            }
            for name, r in results.items()
        },
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    figures = []
    if v["outputs"]["figures"]:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from finemotion import plot

        fig, ax = plt.subplots(figsize=(8, 3.6))
        plot.plot_clearance(results, ax=ax)
        ax.set_ylim(-3 * 1e3 * delta - 1, 6 * 1e3 * delta + 1)
        ax.set_title(scenario.name)
        fig.tight_layout()
        fig.savefig(out / "clearance.png", dpi=110)
        plt.close(fig)
        figures.append("clearance.png")
    if v["outputs"]["animation"]:
        from finemotion import viz

        viz.animate(results, path=out / "animation.html", robot=b.robot, surface=b.surface)
    lines = [
        f"# {scenario.name}",
        "",
        str(v[""]["description"]),
        "",
        f"Plant: {v['']['plant']}.",
        "",
        "| controller | first contact [s] | max contact force [N] | max abs(phi) [mm] "
        "| within the band | status |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in summary["runs"].items():
        contact = r["first_contact_s"]
        lines.append(
            f"| {name} | {'none' if contact is None else f'{contact:.3f}'} | "
            f"{r['max_contact_force_N']:.1f} | {1e3 * r['max_abs_phi_m']:.3f} | "
            f"{'yes' if r['within_band'] else 'no'} | {r['status']} |"
        )
    lines += ["", *[f"![{f}]({f})" for f in figures], ""]
    (out / "report.md").write_text("\n".join(lines))
    return summary
