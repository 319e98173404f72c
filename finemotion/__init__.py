"""finemotion: adaptive control of robot arms executing fine motion tasks.

An implementation, on Pinocchio, of "Adaptive Control for Robot Manipulators Executing
Fine Motion Tasks": a tool point slides along a growth surface at a clearance in front
of an object, under a passivity-based adaptive controller.

Importing the package starts no server, reads no environment variable and touches no
network.
"""

from importlib.metadata import PackageNotFoundError, version

from finemotion.constraint import DEFAULT_MAX_CONDITION, Constraint, ConstraintState
from finemotion.dynamics import (
    BaseParameters,
    joint_torque_regressor,
    model_parameters,
    slotine_li_regressor,
)
from finemotion.errors import (
    ConfigError,
    FinemotionError,
    FinemotionWarning,
    FloatingBaseError,
    FrameNotFoundError,
    IKError,
    InvalidArrayError,
    ModelLoadError,
    NumericalDerivativeWarning,
    ProjectionError,
    SingularConstraintError,
    SurfaceSingularityError,
    UnknownRobotError,
    URDFNotFoundError,
    URDFParseError,
)
from finemotion.robot import Payload, Robot, paper_arm
from finemotion.surfaces import (
    CylinderSurface,
    ImplicitSurface,
    IntersectionSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
)
from finemotion.trajectory import (
    CartesianPath,
    CurvePath,
    FunctionPath,
    JointSample,
    JointSamples,
    JointTrajectory,
    PathSample,
    RampedSpeed,
    RestToRest,
    SampledJointTrajectory,
    SequencePath,
    SinusoidalJointTrajectory,
    TimeLaw,
    arc_on_sphere,
    excitation_family,
    helix_on_cylinder,
    plan_on_surface,
    project_onto_surface,
    projected_path,
    raster_on_plane,
    slide_on_plane,
)

try:
    __version__ = version("finemotion")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "BaseParameters",
    "CartesianPath",
    "ConfigError",
    "Constraint",
    "ConstraintState",
    "CurvePath",
    "CylinderSurface",
    "FinemotionError",
    "FinemotionWarning",
    "FloatingBaseError",
    "FrameNotFoundError",
    "FunctionPath",
    "IKError",
    "ImplicitSurface",
    "IntersectionSurface",
    "InvalidArrayError",
    "JointSample",
    "JointSamples",
    "JointTrajectory",
    "ModelLoadError",
    "NumericalDerivativeWarning",
    "PathSample",
    "Payload",
    "PlaneSurface",
    "ProjectionError",
    "RampedSpeed",
    "RestToRest",
    "Robot",
    "SampledJointTrajectory",
    "SequencePath",
    "SingularConstraintError",
    "SinusoidalJointTrajectory",
    "SphereSurface",
    "Surface",
    "SurfaceSingularityError",
    "TimeLaw",
    "URDFNotFoundError",
    "URDFParseError",
    "UnknownRobotError",
    "__version__",
    "arc_on_sphere",
    "excitation_family",
    "helix_on_cylinder",
    "joint_torque_regressor",
    "model_parameters",
    "paper_arm",
    "plan_on_surface",
    "project_onto_surface",
    "projected_path",
    "raster_on_plane",
    "slide_on_plane",
    "slotine_li_regressor",
]
