"""Building Pinocchio models from URDF files and example-robot-data (private)."""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from finemotion.errors import (
    ConfigError,
    FloatingBaseError,
    ModelLoadError,
    UnknownRobotError,
    URDFNotFoundError,
    URDFParseError,
)

logger = logging.getLogger(__name__)

_FLOATING_JOINTS = {"JointModelFreeFlyer": "free-flyer", "JointModelPlanar": "planar"}

# A sensible tool frame per example robot; others fall back to the last body frame.
DEFAULT_TOOL_FRAMES = {
    "ur3": "tool0",
    "ur3_gripper": "tool0",
    "ur3_limited": "tool0",
    "ur5": "tool0",
    "ur5_gripper": "tool0",
    "ur5_limited": "tool0",
    "ur10": "tool0",
    "ur10_limited": "tool0",
    "panda": "panda_hand_tcp",
    "panda_collision": "panda_hand_tcp",
}

# Joints locked at the reference posture when an example robot is loaded (grippers).
LOCKED_EXAMPLE_JOINTS = {
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
    "panda_collision": ("panda_finger_joint1", "panda_finger_joint2"),
}


@dataclass(frozen=True)
class ModelSource:
    """Where a model came from: enough to rebuild it or write it back as URDF."""

    urdf_path: Path
    package_dirs: tuple[str, ...]
    locked_joints: tuple[tuple[str, float], ...]
    name: str


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom reports errors there)."""
    lines: list[str] = []
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = os.dup(2)
        try:
            os.dup2(sink.fileno(), 2)
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode(errors="replace").splitlines())


def _parser_reason(lines: Sequence[str], fallback: str) -> str:
    reasons = [line.split("Error:", 1)[1].strip() for line in lines if "Error:" in line]
    return "; ".join(reasons) if reasons else fallback


def build_urdf_model(
    path: str | os.PathLike[str],
    *,
    locked_joints: Mapping[str, float] | None = None,
    reference: str | None = None,
    srdf: Path | None = None,
    posture: str | None = None,
) -> tuple[pin.Model, dict[str, float], np.ndarray]:
    """Build a fixed-base model from a URDF file, optionally locking some joints.

    Args:
        path: the URDF file.
        locked_joints: joint name -> locked position; ``nan`` means the position of
            the reference configuration.
        reference: for error messages, what the user asked for (file or example name).
        srdf, posture: an SRDF file and the name of its reference posture; without
            them the reference configuration is the neutral one.

    Returns:
        The model, the joints actually locked with their positions, and the reference
        configuration of the returned model, shape (nq,).
    """
    path = Path(path)
    source = reference or str(path)
    if not path.is_file():
        raise URDFNotFoundError(str(path))
    with _captured_stderr() as lines:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (ValueError, RuntimeError) as e:
            failure: Exception | None = e
        else:
            failure = None
    if failure is not None:
        raise URDFParseError(str(path), _parser_reason(lines, str(failure))) from failure
    for line in lines:
        logger.debug("urdf parser: %s", line)
    for j in range(1, model.njoints):
        kind = _FLOATING_JOINTS.get(model.joints[j].shortname())
        if kind is not None:
            raise FloatingBaseError(source, model.names[j], kind)
    q_ref = reference_configuration(model, srdf, posture)
    locked = dict(locked_joints or {})
    if not locked:
        return model, {}, q_ref
    names = list(model.names)
    unknown = [n for n in locked if n not in names[1:]]
    if unknown:
        raise ConfigError(
            f"cannot lock joint(s) {unknown} of '{source}': joints are {names[1:]}",
            name="locked_joints",
            value=unknown,
        )
    ids = []
    positions = {}
    for name, value in locked.items():
        jid = model.getJointId(name)
        joint = model.joints[jid]
        if joint.nq != 1:
            raise ConfigError(
                f"joint '{name}' has {joint.nq} position coordinates; "
                "only 1-DOF joints can be locked",
                name="locked_joints",
                value=name,
            )
        if not np.isnan(value):
            q_ref[joint.idx_q] = float(value)
        positions[name] = float(q_ref[joint.idx_q])
        ids.append(jid)
    reduced = pin.buildReducedModel(model, ids, q_ref)
    q0 = np.concatenate(
        [
            q_ref[model.joints[model.getJointId(n)].idx_q :][: reduced.joints[k].nq]
            for k, n in enumerate(reduced.names)
            if k > 0
        ]
    )
    return reduced, positions, q0


def example_urdf(name: str) -> tuple[Path, tuple[str, ...], Path | None, str | None]:
    """Locate an example-robot-data robot: URDF path, package dirs, SRDF path, posture name."""
    try:
        from example_robot_data.robots_loader import ROBOTS
        from example_robot_data.utils import getModelPath
    except ImportError as e:  # pragma: no cover - a runtime dependency
        raise ModelLoadError(
            "example-robot-data loaders are missing: pip install example-robot-data-loaders"
        ) from e
    if name not in ROBOTS:
        raise UnknownRobotError(name, sorted(ROBOTS))
    loader = ROBOTS[name]
    if not loader.urdf_filename:
        raise ModelLoadError(
            f"example robot '{name}' is described by SDF only; finemotion reads URDF"
        )
    if loader.free_flyer:
        raise FloatingBaseError(name, "root_joint", "free-flyer")
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_path = loader.model_path or getModelPath(relative)
    urdf = Path(model_path, relative).resolve()
    package_dirs = (str(Path(model_path, "..", "..").resolve()),)
    srdf = None
    if loader.srdf_filename:
        srdf = Path(model_path, loader.path, loader.srdf_subpath, loader.srdf_filename).resolve()
    return urdf, package_dirs, srdf, loader.ref_posture


def reference_configuration(model: pin.Model, srdf: Path | None, posture: str | None) -> np.ndarray:
    """The SRDF's named posture of ``model`` if there is one, else the neutral configuration."""
    if srdf is None or posture is None or not srdf.is_file():
        return pin.neutral(model)
    with _captured_stderr():
        pin.loadReferenceConfigurations(model, str(srdf), False)
    if posture in model.referenceConfigurations:
        return np.array(model.referenceConfigurations[posture], dtype=float)
    return pin.neutral(model)
