"""Surfaces in Cartesian space: ``Theta(x)`` with gradient and Hessians (paper §2)."""

from finemotion.surfaces.cylinder import CylinderSurface
from finemotion.surfaces.implicit import ImplicitSurface
from finemotion.surfaces.intersection import IntersectionSurface
from finemotion.surfaces.plane import PlaneSurface
from finemotion.surfaces.sphere import SphereSurface
from finemotion.surfaces.surface import Surface
from finemotion.surfaces.wave import WaveSurface

__all__ = [
    "CylinderSurface",
    "ImplicitSurface",
    "IntersectionSurface",
    "PlaneSurface",
    "SphereSurface",
    "Surface",
    "WaveSurface",
]
