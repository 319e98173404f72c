"""Cartesian paths for the tool point, on the growth surface.

A path is a curve ``c(s)`` parametrized by arc length (by horizontal distance on a
wave), travelled with a time law ``s(t)``:
``xdot = c' sd``, ``xdd = c'' sd^2 + c' sdd``, ``xddd = c''' sd^3 + 3 c'' sd sdd + c' sddd``.
The builders put the curve on the growth surface ``Theta(x) = delta`` of a surface:

- [`slide_on_plane`][finemotion.slide_on_plane]: a straight slide (the paper's 0.16 m/s slide);
- [`raster_on_plane`][finemotion.raster_on_plane]: a lawnmower scan of a plane patch, rest-to-rest
per leg;
- [`arc_on_sphere`][finemotion.arc_on_sphere]: a great-circle arc;
- [`helix_on_cylinder`][finemotion.helix_on_cylinder]: a helix;
- [`slide_on_wave`][finemotion.slide_on_wave]: a horizontal slide lifted onto a wavy panel;
- [`projected_path`][finemotion.projected_path]: any user function ``x(t)``, projected onto the
growth surface.
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, NumericalDerivativeWarning, ProjectionError
from finemotion.kinematics import solve_newton
from finemotion.surfaces import CylinderSurface, PlaneSurface, SphereSurface, Surface, WaveSurface
from finemotion.trajectory.timing import RampedSpeed, RestToRest, TimeLaw

__all__ = [
    "CartesianPath",
    "CurvePath",
    "FunctionPath",
    "PathSample",
    "SequencePath",
    "arc_on_sphere",
    "helix_on_cylinder",
    "project_onto_surface",
    "projected_path",
    "raster_on_plane",
    "slide_on_plane",
    "slide_on_wave",
]


@dataclass(frozen=True)
class PathSample:
    """The desired tool point and its derivatives at one time.

    Attributes:
        x: position, shape (3,) [m]; xd: velocity [m/s]; xdd: acceleration [m/s^2];
        xddd: jerk [m/s^3].
    """

    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    xddd: FloatArray


class CartesianPath(ABC):
    """A C^3 desired path ``x(t)`` of the tool point."""

    @abstractmethod
    def evaluate(self, t: float) -> PathSample:
        """Position and derivatives at time ``t`` [s]."""

    @property
    @abstractmethod
    def duration(self) -> float | None:
        """When the path ends (and holds still) [s], or ``None`` if it goes on."""

    def position(self, t: float) -> FloatArray:
        """``x(t)``, shape (3,) [m]."""
        return self.evaluate(t).x


# ---------------------------------------------------------------- curves


class _Curve(ABC):
    """A curve ``c(s)`` by arc length with three derivatives."""

    @abstractmethod
    def evaluate(self, s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]: ...


class _Line(_Curve):
    def __init__(self, start: FloatArray, direction: FloatArray) -> None:
        self.start = start
        self.direction = direction
        self._zero = np.zeros(3)

    def evaluate(self, s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        return self.start + s * self.direction, self.direction, self._zero, self._zero


class _Helix(_Curve):
    """``c = p + r (cos th e1 + sin th e2) + b th a`` with ``th = s / k``, ``k = sqrt(r^2+b^2)``.

    ``b = 0`` is a circle.
    """

    def __init__(
        self,
        center: FloatArray,
        e1: FloatArray,
        e2: FloatArray,
        axis: FloatArray,
        radius: float,
        rise_per_radian: float,
    ) -> None:
        self.center, self.e1, self.e2, self.axis = center, e1, e2, axis
        self.r = radius
        self.b = rise_per_radian
        self.k = math.hypot(radius, rise_per_radian)

    def evaluate(self, s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        th = s / self.k
        c, sn = math.cos(th), math.sin(th)
        radial = c * self.e1 + sn * self.e2
        tangential = -sn * self.e1 + c * self.e2
        r, b, k = self.r, self.b, self.k
        return (
            self.center + r * radial + b * th * self.axis,
            (r * tangential + b * self.axis) / k,
            -r / (k * k) * radial,  # products, not powers: an overflow is inf, not an error
            -r / (k * k * k) * tangential,
        )


class _LineOnWave(_Curve):
    """A horizontal line lifted onto a wave's growth surface: ``c(s) = (p + s d, h(p + s d) +
    delta)``, ``s`` the horizontal distance."""

    def __init__(
        self, wave: WaveSurface, clearance: float, start: FloatArray, direction: FloatArray
    ) -> None:
        self.wave, self.clearance = wave, clearance
        self.start, self.direction = start, direction

    def evaluate(self, s: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        h, h1, h2, h3 = self.wave.height_along(self.start, self.direction, s)
        d = self.direction
        return (
            np.array([self.start[0] + s * d[0], self.start[1] + s * d[1], h + self.clearance]),
            np.array([d[0], d[1], h1]),
            np.array([0.0, 0.0, h2]),
            np.array([0.0, 0.0, h3]),
        )


class CurvePath(CartesianPath):
    """A curve travelled with a time law: the common form of the builders' paths."""

    def __init__(self, curve: _Curve, timing: TimeLaw) -> None:
        self._curve = curve
        self._timing = timing

    @property
    def timing(self) -> TimeLaw:
        """The time law ``s(t)``."""
        return self._timing

    @property
    def duration(self) -> float | None:
        return self._timing.duration

    def evaluate(self, t: float) -> PathSample:
        s, sd, sdd, sddd = self._timing.evaluate(t)
        c, c1, c2, c3 = self._curve.evaluate(s)
        return PathSample(
            x=c,
            xd=c1 * sd,
            xdd=c2 * sd * sd + c1 * sdd,
            xddd=c3 * (sd * sd * sd) + 3.0 * c2 * sd * sdd + c1 * sddd,
        )


class SequencePath(CartesianPath):
    """Paths one after the other, each starting where the previous one stopped.

    Every member but the last must have a finite duration; with rest-to-rest members
    the whole path is C^3.
    """

    def __init__(self, paths: Sequence[CartesianPath]) -> None:
        if not paths:
            raise ConfigError("a sequence needs at least one path", name="paths")
        starts = [0.0]
        for path in paths[:-1]:
            if path.duration is None:
                raise ConfigError(
                    f"only the last path of a sequence may go on forever; {path!r} does",
                    name="paths",
                )
            starts.append(starts[-1] + path.duration)
        self._paths = tuple(paths)
        self._starts = np.array(starts)

    @property
    def duration(self) -> float | None:
        last = self._paths[-1].duration
        return None if last is None else float(self._starts[-1] + last)

    def evaluate(self, t: float) -> PathSample:
        k = max(0, int(np.searchsorted(self._starts, t, side="right")) - 1)
        return self._paths[k].evaluate(t - float(self._starts[k]))


# ---------------------------------------------------------------- projection


def project_onto_surface(
    surface: Surface,
    clearance: float,
    x: ArrayLike,
    *,
    tolerance: float = 1e-13,
    max_iterations: int = 50,
) -> FloatArray:
    """The point of the growth surface ``Theta = clearance`` nearest to ``x`` (Gauss–Newton).

    Each step moves along the gradient rows: ``x -= G^T (G G^T)^{-1} (Theta(x) - delta)``,
    exact in one step for planes, spheres and cylinders.

    Raises:
        ProjectionError: no convergence.
    """
    point = check.vector(x, 3, "x").copy()

    def residual(p: FloatArray) -> tuple[FloatArray, FloatArray]:
        value, G, _ = surface.evaluate(p)
        return clearance - value, G

    solved = solve_newton(
        residual, point, np.add, tolerance=tolerance, max_iterations=max_iterations
    )
    if solved.converged:
        return solved.q
    raise ProjectionError(
        f"could not project {solved.q.tolist()} onto the growth surface of {surface!r} "
        f"(|Theta - delta| = {solved.error:.3g})",
        q=solved.q,
        residual=solved.error,
    )


# ---------------------------------------------------------------- builders


def _tangent(normal: FloatArray, direction: ArrayLike, name: str) -> FloatArray:
    d = check.vector(direction, 3, name)
    d = d - normal * normal.dot(d)
    norm = float(np.linalg.norm(d))
    if norm < 1e-9:
        raise ConfigError(
            f"{name} {np.asarray(direction).tolist()} is normal to the plane; "
            "give a direction along it",
            name=name,
            value=direction,
        )
    return d / norm


def slide_on_plane(
    plane: PlaneSurface,
    clearance: float,
    start: ArrayLike,
    direction: ArrayLike,
    *,
    speed: float,
    ramp_time: float = 0.0,
) -> CurvePath:
    """A straight slide on the growth plane: the paper's mirror task.

    Args:
        plane: the object's plane.
        clearance: ``delta`` [m].
        start: where the slide starts; projected onto the growth plane [m].
        direction: the slide direction; its component along the normal is removed.
        speed: cruise speed [m/s].
        ramp_time: smooth speed-up time from rest [s].
    """
    _require(plane, PlaneSurface, "plane")
    delta = check.positive(clearance, "clearance", allow_zero=True)
    x0 = project_onto_surface(plane, delta, start)
    d = _tangent(plane.normal, direction, "direction")
    return CurvePath(_Line(x0, d), RampedSpeed(speed, ramp_time))


def slide_on_wave(
    wave: WaveSurface,
    clearance: float,
    start: ArrayLike,
    direction: ArrayLike,
    *,
    speed: float,
    ramp_time: float = 0.0,
) -> CurvePath:
    """A straight horizontal slide lifted onto a wave's growth surface ``z = h(x, y) + delta``.

    The tool moves along ``direction`` (its vertical part removed) in the XY plane at
    ``speed`` [m/s] of horizontal distance, and follows the panel's height.

    Args:
        wave: the object's wavy panel.
        clearance: ``delta`` [m].
        start: where the slide starts; only its x and y count [m].
        direction: the slide direction; must not be vertical.
        speed: cruise speed of the horizontal motion [m/s].
        ramp_time: smooth speed-up time from rest [s].
    """
    _require(wave, WaveSurface, "wave")
    delta = check.positive(clearance, "clearance", allow_zero=True)
    p0 = check.vector(start, 3, "start").copy()
    d = check.vector(direction, 3, "direction").copy()
    d[2] = 0.0
    norm = float(np.linalg.norm(d))
    if norm < 1e-9:
        raise ConfigError(
            f"direction {np.asarray(direction).tolist()} of a slide on a wave must not be "
            "vertical: give a horizontal direction",
            name="direction",
            value=direction,
        )
    return CurvePath(_LineOnWave(wave, delta, p0, d / norm), RampedSpeed(speed, ramp_time))


def raster_on_plane(
    plane: PlaneSurface,
    clearance: float,
    origin: ArrayLike,
    along: ArrayLike,
    *,
    across: ArrayLike | None = None,
    length: float,
    width: float,
    lines: int,
    speed: float,
) -> SequencePath:
    """A lawnmower scan of a ``length x width`` patch of the growth plane.

    Legs of ``length`` along ``along`` alternate direction, joined by steps of
    ``width / (lines - 1)`` across; every leg and step is rest-to-rest with peak speed
    ``speed``, so the scan is C^3 and stops at each corner.

    Args:
        origin: the first corner (projected onto the growth plane) [m].
        along: the scan direction, tangent to the plane.
        across: the direction of the steps between legs (its parts along the normal and
            ``along`` are removed); default ``normal x along``.
        length: the patch's size along ``along`` [m].
        width: the patch's size across [m].
        lines: number of legs, >= 2.
        speed: peak speed of each leg [m/s].
    """
    _require(plane, PlaneSurface, "plane")
    delta = check.positive(clearance, "clearance", allow_zero=True)
    length = check.positive(length, "length")
    width = check.positive(width, "width")
    if not (isinstance(lines, int) and lines >= 2):
        raise ConfigError(
            f"lines must be an integer >= 2, got {lines!r}", name="lines", value=lines
        )
    u = _tangent(plane.normal, along, "along")
    w = np.cross(plane.normal, u) if across is None else _tangent(plane.normal, across, "across")
    w = w - u * u.dot(w)
    if np.linalg.norm(w) < 1e-9:
        raise ConfigError("across must not be parallel to along", name="across", value=across)
    w /= np.linalg.norm(w)
    corner = project_onto_surface(plane, delta, origin)
    step = width / (lines - 1)
    legs: list[CartesianPath] = []
    for k in range(lines):
        direction = u if k % 2 == 0 else -u
        legs.append(CurvePath(_Line(corner, direction), RestToRest.with_peak_speed(length, speed)))
        corner = corner + length * direction
        if k < lines - 1:
            legs.append(CurvePath(_Line(corner, w), RestToRest.with_peak_speed(step, speed)))
            corner = corner + step * w
    return SequencePath(legs)


def arc_on_sphere(
    sphere: SphereSurface,
    clearance: float,
    start_direction: ArrayLike,
    end_direction: ArrayLike,
    *,
    speed: float,
    ramp_time: float = 0.0,
    rest_to_rest: bool = False,
) -> CurvePath:
    """A great-circle arc at ``radius + clearance`` from one direction to another.

    Args:
        start_direction: direction from the centre to the start (not parallel to the end).
        end_direction: direction from the centre to the end.
        speed: cruise speed (or peak speed with ``rest_to_rest``) [m/s].
        ramp_time: speed-up time; the arc then goes on around the great circle.
        rest_to_rest: stop at the end direction instead.
    """
    _require(sphere, SphereSurface, "sphere")
    delta = check.positive(clearance, "clearance", allow_zero=True)
    a = _unit_vector(start_direction, "start_direction")
    b = _unit_vector(end_direction, "end_direction")
    normal = np.cross(a, b)
    sin_angle = float(np.linalg.norm(normal))
    if sin_angle < 1e-9:
        raise ConfigError(
            "start_direction and end_direction are parallel: the great circle is undefined",
            name="end_direction",
            value=end_direction,
        )
    normal /= sin_angle
    angle = math.atan2(sin_angle, float(a.dot(b)))
    radius = sphere.radius + delta
    e2 = np.cross(normal, a)
    curve = _Helix(sphere.center, a, e2, normal, radius, 0.0)
    timing: TimeLaw = (
        RestToRest.with_peak_speed(radius * angle, speed)
        if rest_to_rest
        else RampedSpeed(speed, ramp_time)
    )
    return CurvePath(curve, timing)


def helix_on_cylinder(
    cylinder: CylinderSurface,
    clearance: float,
    *,
    start_angle: float,
    start_height: float,
    pitch: float,
    speed: float,
    reference: ArrayLike = (1.0, 0.0, 0.0),
    ramp_time: float = 0.0,
) -> CurvePath:
    """A helix at ``radius + clearance`` around the cylinder's axis.

    The angle is measured about the axis from ``reference`` (projected perpendicular to
    the axis); the height along the axis from the cylinder's ``point``.

    Args:
        start_angle: [rad]. start_height: [m].
        pitch: rise per turn along the axis [m] (0: a circle; negative: going down).
        speed: cruise speed along the helix [m/s].
    """
    _require(cylinder, CylinderSurface, "cylinder")
    delta = check.positive(clearance, "clearance", allow_zero=True)
    axis = cylinder.axis
    e1 = _tangent(axis, reference, "reference")
    e2 = np.cross(axis, e1)
    c, s = math.cos(start_angle), math.sin(start_angle)
    e1, e2 = c * e1 + s * e2, -s * e1 + c * e2
    center = cylinder.point + float(start_height) * axis
    curve = _Helix(center, e1, e2, axis, cylinder.radius + delta, float(pitch) / (2.0 * math.pi))
    return CurvePath(curve, RampedSpeed(speed, ramp_time))


class FunctionPath(CartesianPath):
    """A user function ``x(t)`` projected onto a growth surface.

    Derivatives of the projected path are central differences in time (step
    ``time_step``; 5-point stencils for the velocity and acceleration, 4-point for the
    jerk); a [`NumericalDerivativeWarning`][finemotion.NumericalDerivativeWarning] says so once.

    Args:
        fn: ``x(t)``, returning shape (3,) [m].
        surface: the object's surface ``Theta``.
        clearance: the growth surface is ``Theta = clearance`` [m].
        duration: when the path ends, or ``None``.
        time_step: the differencing step [s].
    """

    def __init__(
        self,
        fn: Callable[[float], ArrayLike],
        surface: Surface,
        clearance: float,
        *,
        duration: float | None = None,
        time_step: float = 1e-3,
    ) -> None:
        if not callable(fn):
            raise ConfigError(f"fn must be callable, got {fn!r}", name="fn", value=fn)
        _require(surface, Surface, "surface")
        self._fn = fn
        self._surface = surface
        self._delta = check.positive(clearance, "clearance", allow_zero=True)
        self._duration = None if duration is None else check.positive(duration, "duration")
        self._h = check.positive(time_step, "time_step")
        warnings.warn(
            f"path derivatives by central differences in time (step {self._h:g} s)",
            NumericalDerivativeWarning,
            stacklevel=2,
        )

    @property
    def duration(self) -> float | None:
        return self._duration

    def position(self, t: float) -> FloatArray:
        x = check.vector(self._fn(t), 3, "fn(t)")
        return project_onto_surface(self._surface, self._delta, x)

    def evaluate(self, t: float) -> PathSample:
        h = self._h
        p = {k: self.position(t + k * h) for k in (-2, -1, 0, 1, 2)}
        xd = (p[-2] - 8 * p[-1] + 8 * p[1] - p[2]) / (12 * h)
        xdd = (-p[-2] + 16 * p[-1] - 30 * p[0] + 16 * p[1] - p[2]) / (12 * h * h)
        xddd = (-p[-2] + 2 * p[-1] - 2 * p[1] + p[2]) / (2 * h**3)
        return PathSample(x=p[0], xd=xd, xdd=xdd, xddd=xddd)


def projected_path(
    fn: Callable[[float], ArrayLike],
    surface: Surface,
    clearance: float,
    *,
    duration: float | None = None,
    time_step: float = 1e-3,
) -> FunctionPath:
    """Any user path ``x(t)`` projected onto the growth surface; see
    [`FunctionPath`][finemotion.FunctionPath]."""
    return FunctionPath(fn, surface, clearance, duration=duration, time_step=time_step)


def _unit_vector(v: ArrayLike, name: str) -> FloatArray:
    a = check.vector(v, 3, name)
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise ConfigError(f"{name} must be non-zero, got {a.tolist()}", name=name, value=v)
    return a / n


def _require(obj: object, kind: type, name: str) -> None:
    if not isinstance(obj, kind):
        raise ConfigError(f"{name} must be a {kind.__name__}, got {obj!r}", name=name, value=obj)
