"""The object's surface and the desired tool path of a scenario: no arm involved.

The parser ([`finemotion.studies.scenario`][finemotion.studies.scenario]) builds them to
refuse a geometry their builders refuse (a direction normal to the plane, a start that no
growth surface holds), and the factory ([`finemotion.studies.build`][finemotion.studies.build])
plans the arm's trajectory on them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from finemotion.surfaces import (
    CylinderSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
    WaveSurface,
)
from finemotion.trajectory import (
    CartesianPath,
    SequencePath,
    arc_on_sphere,
    helix_on_cylinder,
    raster_on_plane,
    slide_on_plane,
    slide_on_wave,
)

__all__ = ["build_path", "build_surface"]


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
