"""finemotion: adaptive control of robot arms executing fine motion tasks.

An implementation, on Pinocchio, of "Adaptive Control for Robot Manipulators Executing
Fine Motion Tasks": a tool point slides along a growth surface at a clearance in front
of an object, under a passivity-based adaptive controller.

Importing the package starts no server, reads no environment variable and touches no
network.
"""

from importlib.metadata import PackageNotFoundError, version

from finemotion.constraint import DEFAULT_MAX_CONDITION, Constraint, ConstraintState
from finemotion.controllers import (
    Command,
    ComputedTorqueController,
    Controller,
    FineMotionConfig,
    FineMotionController,
    SlotineLiConfig,
    SlotineLiController,
    gains_from_poles,
)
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
    IndefiniteModelError,
    InvalidArrayError,
    ModelLoadError,
    NumericalDerivativeWarning,
    ProjectionError,
    SimulationDivergedError,
    SingularConstraintError,
    SurfaceSingularityError,
    UnknownRobotError,
    URDFNotFoundError,
    URDFParseError,
)
from finemotion.identification import ExcitationData, Identification, identify, record_excitation
from finemotion.plants import ConstrainedPlant, FreePlant, MujocoPlant, Plant, Push
from finemotion.results import STATUSES, SimulationResult
from finemotion.robot import Payload, Robot, paper_arm
from finemotion.simulation import INTEGRATORS, simulate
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
    "INTEGRATORS",
    "STATUSES",
    "BaseParameters",
    "BaumgarteStabilizer",
    "CartesianPath",
    "Command",
    "ComputedTorqueController",
    "ConfigError",
    "ConstrainedPlant",
    "Constraint",
    "ConstraintState",
    "Controller",
    "CurvePath",
    "CylinderSurface",
    "ExcitationData",
    "FineMotionConfig",
    "FineMotionController",
    "FinemotionError",
    "FinemotionWarning",
    "FloatingBaseError",
    "FrameNotFoundError",
    "FreePlant",
    "FunctionPath",
    "IKError",
    "Identification",
    "ImplicitSurface",
    "IndefiniteModelError",
    "IntersectionSurface",
    "InvalidArrayError",
    "JointSample",
    "JointSamples",
    "JointTrajectory",
    "ModelLoadError",
    "MujocoPlant",
    "NoStabilizer",
    "NumericalDerivativeWarning",
    "PIDStabilizer",
    "PathSample",
    "Payload",
    "PlaneSurface",
    "Plant",
    "ProjectionError",
    "Push",
    "RampedSpeed",
    "RestToRest",
    "Robot",
    "SampledJointTrajectory",
    "SampledSlidingModeStabilizer",
    "SequencePath",
    "SimulationDivergedError",
    "SimulationResult",
    "SingularConstraintError",
    "SinusoidalJointTrajectory",
    "SlidingModeStabilizer",
    "SlotineLiConfig",
    "SlotineLiController",
    "SphereSurface",
    "Stabilizer",
    "Surface",
    "SurfaceSingularityError",
    "TimeLaw",
    "URDFNotFoundError",
    "URDFParseError",
    "UnknownRobotError",
    "__version__",
    "arc_on_sphere",
    "excitation_family",
    "gains_from_poles",
    "helix_on_cylinder",
    "identify",
    "joint_torque_regressor",
    "model_parameters",
    "paper_arm",
    "plan_on_surface",
    "project_onto_surface",
    "projected_path",
    "raster_on_plane",
    "record_excitation",
    "simulate",
    "slide_on_plane",
    "slotine_li_regressor",
]
