"""finemotion: adaptive control of robot arms executing fine motion tasks.

An implementation, on Pinocchio, of "Adaptive Control for Robot Manipulators Executing
Fine Motion Tasks": a tool point slides along a growth surface at a clearance in front
of an object, under a passivity-based adaptive controller.

Importing the package starts no server, reads no environment variable and touches no
network.
"""

from importlib.metadata import PackageNotFoundError, version

from finemotion import studies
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
    constrained_multiplier,
    joint_torque_regressor,
    model_parameters,
    slotine_li_regressor,
)
from finemotion.errors import (
    ConfigError,
    ExecutorError,
    FinemotionError,
    FinemotionWarning,
    FloatingBaseError,
    FrameNotFoundError,
    IKError,
    IndefiniteModelError,
    InvalidArrayError,
    JournalMismatchError,
    MetricNotMeasuredError,
    MissingDependencyError,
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
from finemotion.kinematics import ToolKinematics, solve_newton
from finemotion.plants import ConstrainedPlant, FreePlant, MujocoPlant, Plant, PlantStep, Push
from finemotion.results import STATUSES, Outcome, SimulationResult
from finemotion.robot import Payload, Robot, paper_arm
from finemotion.simulation import INTEGRATORS, MAX_STEPS, simulate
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
    WaveSurface,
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
    slide_on_wave,
)

try:
    __version__ = version("finemotion")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "DEFAULT_MAX_CONDITION",
    "INTEGRATORS",
    "MAX_STEPS",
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
    "ExecutorError",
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
    "JournalMismatchError",
    "MetricNotMeasuredError",
    "MissingDependencyError",
    "ModelLoadError",
    "MujocoPlant",
    "NoStabilizer",
    "NumericalDerivativeWarning",
    "Outcome",
    "PIDStabilizer",
    "PathSample",
    "Payload",
    "PlaneSurface",
    "Plant",
    "PlantStep",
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
    "ToolKinematics",
    "URDFNotFoundError",
    "URDFParseError",
    "UnknownRobotError",
    "WaveSurface",
    "__version__",
    "arc_on_sphere",
    "constrained_multiplier",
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
    "slide_on_wave",
    "slotine_li_regressor",
    "solve_newton",
    "studies",
]
