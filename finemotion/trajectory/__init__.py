"""Desired trajectories: Cartesian paths on the growth surface and joint trajectories (paper §6)."""

from finemotion.trajectory.joint import (
    JointSample,
    JointSamples,
    JointTrajectory,
    SampledJointTrajectory,
    SinusoidalJointTrajectory,
    excitation_family,
)
from finemotion.trajectory.paths import (
    CartesianPath,
    CurvePath,
    FunctionPath,
    PathSample,
    SequencePath,
    arc_on_sphere,
    helix_on_cylinder,
    project_onto_surface,
    projected_path,
    raster_on_plane,
    slide_on_plane,
    slide_on_wave,
)
from finemotion.trajectory.planning import plan_on_surface
from finemotion.trajectory.timing import RampedSpeed, RestToRest, TimeLaw

__all__ = [
    "CartesianPath",
    "CurvePath",
    "FunctionPath",
    "JointSample",
    "JointSamples",
    "JointTrajectory",
    "PathSample",
    "RampedSpeed",
    "RestToRest",
    "SampledJointTrajectory",
    "SequencePath",
    "SinusoidalJointTrajectory",
    "TimeLaw",
    "arc_on_sphere",
    "excitation_family",
    "helix_on_cylinder",
    "plan_on_surface",
    "project_onto_surface",
    "projected_path",
    "raster_on_plane",
    "slide_on_plane",
    "slide_on_wave",
]
