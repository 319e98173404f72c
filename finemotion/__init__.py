"""finemotion: adaptive control of robot arms executing fine motion tasks.

An implementation, on Pinocchio, of "Adaptive Control for Robot Manipulators Executing
Fine Motion Tasks": a tool point slides along a growth surface at a clearance in front
of an object, under a passivity-based adaptive controller.

Importing the package starts no server, reads no environment variable and touches no
network.
"""

from importlib.metadata import PackageNotFoundError, version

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
    InvalidArrayError,
    ModelLoadError,
    UnknownRobotError,
    URDFNotFoundError,
    URDFParseError,
)
from finemotion.robot import Payload, Robot, paper_arm

try:
    __version__ = version("finemotion")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

__all__ = [
    "BaseParameters",
    "ConfigError",
    "FinemotionError",
    "FinemotionWarning",
    "FloatingBaseError",
    "FrameNotFoundError",
    "InvalidArrayError",
    "ModelLoadError",
    "Payload",
    "Robot",
    "URDFNotFoundError",
    "URDFParseError",
    "UnknownRobotError",
    "__version__",
    "joint_torque_regressor",
    "model_parameters",
    "paper_arm",
    "slotine_li_regressor",
]
