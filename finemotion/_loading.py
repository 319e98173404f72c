"""Building Pinocchio models from URDF files and example-robot-data (private).

Everything a URDF file can get wrong that urdfdom lets through is checked here, once,
for [`Robot.from_urdf`][finemotion.Robot.from_urdf] and
[`Robot.from_example`][finemotion.Robot.from_example] alike: the inertial values
are read from the XML (urdfdom reads a mass written as text or ``nan`` as 0), each moving
body (fixed links merged) must be physical, joint axes non-zero, damping non-negative,
``<mimic>`` joints locked, and the mass matrix positive definite at the reference posture.
An inertial value that breaks a physical rule only at the rounding level of the arm's own
values (`INERTIA_TOLERANCE`) loads, repaired, with a
[`RoundingLevelInertiaWarning`][finemotion.RoundingLevelInertiaWarning].
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion.errors import (
    AmbiguousFrameError,
    ConfigError,
    FloatingBaseError,
    FrameNotFoundError,
    MimicJointError,
    ModelLoadError,
    NonPhysicalModelError,
    RoundingLevelInertiaWarning,
    UnknownRobotError,
    UnmodelledFrictionWarning,
    URDFNotFoundError,
    URDFParseError,
)

logger = logging.getLogger(__name__)

_FLOATING_JOINTS = {"JointModelFreeFlyer": "free-flyer", "JointModelPlanar": "planar"}

# A tool frame per example robot where the end of the actuated chain is not the one wanted;
# the others get default_tool_frame's choice.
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

# Joints locked at the reference posture when an example robot is loaded (grippers), so
# that the arm is the arm. Kinova's fingers are fixed joints in its URDF already.
LOCKED_EXAMPLE_JOINTS = {
    "panda": ("panda_finger_joint1", "panda_finger_joint2"),
    "panda_collision": ("panda_finger_joint1", "panda_finger_joint2"),
    "z1": ("jointGripper",),
    "bravo7_gripper": ("bravo_finger1_joint", "bravo_finger2_joint"),
    "so100": ("gripper",),
}

# Examples that example-robot-data loads with a free-flyer although they are desk arms
# whose URDF has no floating joint: finemotion bolts their root link to the world.
FIXED_BASE_EXAMPLES = frozenset({"so100"})

INERTIA_TOLERANCE = 1e-6
"""Relative tolerance of the physical rules on inertial values: a mass >= 0, principal
moments >= 0 that obey the triangle inequality.

Values may miss a rule by this fraction of their own scale (the sum of their absolute
principal moments) unremarked, and by this fraction of the arm's scale (`ArmScale`: the
moving bodies' total mass [kg] and summed principal moments [kg m^2]) with a
[`RoundingLevelInertiaWarning`][finemotion.RoundingLevelInertiaWarning], repaired; beyond,
the model is refused.

Why 1e-6: URDF files write inertial values with 5 to 7 significant digits (Rethink's Sawyer:
``ixx="0.022398"``), a rounding of 5e-7 to 5e-5 of each value, so a breach below 1e-6 of the
arm's own values is below the precision the arm is described with, and its repair moves no
principal moment by more than that. Vendors' placeholder links are of this kind: Sawyer's
``right_l1_2`` (1e-8 kg, all six inertia entries 1e-8 kg m^2) misses the triangle inequality
by 3e-8 kg m^2, 9e-8 of Sawyer's 0.33 kg m^2. Double-precision rounding (2.2e-16 per
operation, a few hundred of them in the products of rotations and the sums that merge links)
is far inside, so numerical noise always passes; a value 10 % off on any link that carries
more than 1e-5 of the arm's inertia, or a sign error, is far outside."""

MASS_MATRIX_TOLERANCE = 1e-12
"""The smallest eigenvalue of ``M`` at the reference posture must exceed this times its
largest one."""

MASS_RULE = "mass must be finite and > 0"
DAMPING_RULE = "viscous damping must be finite and >= 0"


@dataclass(frozen=True)
class ModelSource:
    """Where a model came from: enough to rebuild it or write it back as URDF."""

    urdf_path: Path
    package_dirs: tuple[str, ...]
    locked_joints: tuple[tuple[str, float], ...]
    name: str


# ---------------------------------------------------------------------- rules


def mass_ok(mass: float) -> bool:
    """Whether a body's mass is physical: finite and > 0 [kg]."""
    return math.isfinite(mass) and mass > 0.0


def damping_ok(damping: float) -> bool:
    """Whether a viscous damping coefficient is physical: finite and >= 0."""
    return math.isfinite(damping) and damping >= 0.0


LINK_MASS_RULE = "mass must be a finite number >= 0"
SEMI_DEFINITE_RULE = "rotational inertia must be positive semi-definite"
TRIANGLE_RULE = (
    "principal moments must obey the triangle inequality (Ixx + Iyy >= Izz and the like)"
)


@dataclass(frozen=True)
class ArmScale:
    """The size of an arm, against which a breach of a physical rule is judged.

    Attributes:
        mass: the moving bodies' total mass (absolute values, finite ones) [kg].
        inertia: the sum of the moving bodies' absolute principal moments about their
            centres of mass (finite ones) [kg m^2].
    """

    mass: float
    inertia: float

    @classmethod
    def of(cls, model: pin.Model) -> ArmScale:
        """The scale of ``model``'s moving bodies (fixed links merged), as loaded."""
        masses, moments = [], []
        for j in range(1, model.njoints):
            body = model.inertias[j]
            inertia = np.array(body.inertia)
            if math.isfinite(float(body.mass)):
                masses.append(abs(float(body.mass)))
            if np.isfinite(inertia).all():
                moments.append(float(np.abs(np.linalg.eigvalsh(inertia)).sum()))
        return cls(mass=math.fsum(masses), inertia=math.fsum(moments))


@dataclass(frozen=True)
class Breach:
    """A physical rule that inertial values break, and by how much.

    Attributes:
        rule: the rule, in words.
        value: the values found, in words.
        size: by how much they miss the rule [``unit``].
        allowed: the largest breach at the arm's rounding level, `INERTIA_TOLERANCE` times
            its scale [``unit``].
        unit: ``"kg"`` or ``"kg m^2"``.
    """

    rule: str
    value: str
    size: float
    allowed: float
    unit: str

    def rounding_level(self) -> bool:
        """Whether the breach is at the arm's rounding level: ``size <= allowed``."""
        return self.size <= self.allowed


@dataclass(frozen=True)
class InertialVerdict:
    """What the physical rules say of one link's or body's inertial values.

    Attributes:
        refused: the first rule broken beyond the arm's rounding level, or ``None``.
        breaches: the rules broken at the rounding level, repaired in ``mass`` and
            ``inertia``.
        mass: the mass that keeps the rules [kg] (the given one unless it was below 0).
        inertia: the rotational inertia about the centre of mass that keeps them, shape
            (3, 3) [kg m^2] (the given one, unchanged, unless a moment was repaired).
        repaired: what the repair changed, in words (empty without breaches).
    """

    refused: Breach | None
    breaches: tuple[Breach, ...]
    mass: float
    inertia: np.ndarray
    repaired: str


def _listed(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.6g}" for v in values) + "]"


def judge_inertial(
    mass: float,
    inertia: np.ndarray,
    *,
    definite: bool,
    arm: ArmScale,
    mass_text: str | None = None,
) -> InertialVerdict:
    """The physical rules applied to a mass and a rotational inertia about the centre of mass.

    The rules: a finite inertia; a mass ``m >= 0``; principal moments ``I1 <= I2 <= I3``
    with ``I1 >= 0`` and ``I1 + I2 >= I3`` (the triangle inequality); with ``definite``
    (a moving body), also ``I1 > INERTIA_TOLERANCE (|I1| + |I2| + |I3|)``. A breach of
    one of the ``>=`` rules has a size: ``-m``, ``-I1`` or ``I3 - I1 - I2``. Up to
    `INERTIA_TOLERANCE` of the values' own scale ``|I1| + |I2| + |I3|`` it passes
    unremarked (for a mass, whose own scale is ``|m|``, never). Up to `INERTIA_TOLERANCE`
    of the arm's scale it is repaired to the nearest values that keep the rule, in the
    same principal axes: ``m`` or ``I1`` raised to 0, and a triangle deficit
    ``d = I3 - I1 - I2`` shared as ``(I1 + d/3, I2 + d/3, I3 - d/3)`` (the nearest moments
    with ``I1 + I2 >= I3``). Beyond, or for the strict rules, the values are refused.

    Args:
        mass: finite [kg].
        inertia: shape (3, 3) [kg m^2].
        definite: require positive definiteness (a moving body); else semi-definiteness
            (a link, which may be a point mass).
        arm: the scale of the arm the values belong to.
        mass_text: how the mass is written, for the messages (default: the number).
    """
    if not np.isfinite(inertia).all():
        shown = str(np.asarray(inertia).tolist())
        return _refused(Breach("rotational inertia must be finite", shown, math.inf, 0.0, ""))
    breaches = []
    kept_mass = mass
    if mass < 0.0:
        shown = mass_text or f"{mass:g} kg"
        breach = Breach(LINK_MASS_RULE, shown, -mass, INERTIA_TOLERANCE * arm.mass, "kg")
        if not breach.rounding_level():
            return _refused(breach)
        breaches.append(breach)
        kept_mass = 0.0
    given, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    moments, shown = given, f"principal moments {_listed(given)} kg m^2"
    own, allowed = INERTIA_TOLERANCE * float(np.abs(given).sum()), INERTIA_TOLERANCE * arm.inertia
    if moments[0] < -own:
        breach = Breach(SEMI_DEFINITE_RULE, shown, -float(moments[0]), allowed, "kg m^2")
        if not breach.rounding_level():
            return _refused(breach)
        breaches.append(breach)
        moments = np.maximum(moments, 0.0)
    deficit = float(moments[2] - moments[0] - moments[1])
    if deficit > own:
        breach = Breach(TRIANGLE_RULE, shown, deficit, allowed, "kg m^2")
        if not breach.rounding_level():
            return _refused(breach)
        breaches.append(breach)
        moments = moments + deficit / 3.0 * np.array([1.0, 1.0, -1.0])
    if definite and not moments[0] > INERTIA_TOLERANCE * float(np.abs(moments).sum()):
        strict = Breach("rotational inertia must be positive definite", shown, math.inf, 0.0, "")
        return _refused(strict)
    changes = [f"mass {mass:.6g} -> 0 kg"] if kept_mass != mass else []
    kept = inertia
    if moments is not given:
        changes.append(f"principal moments {_listed(given)} -> {_listed(moments)} kg m^2")
        kept = (axes * moments) @ axes.T
    return InertialVerdict(None, tuple(breaches), kept_mass, kept, ", ".join(changes))


def _refused(breach: Breach) -> InertialVerdict:
    return InertialVerdict(breach, (), math.nan, np.full((3, 3), math.nan), "")


@dataclass(frozen=True)
class Repair:
    """A link's or body's inertial values repaired: the breaches, and the change of its body.

    Attributes:
        link: the link, or the first link of the body.
        joint: the joint that moves it.
        breaches: the rules broken at the arm's rounding level.
        repaired: what the repair changed, in words.
        body: the index of that joint, whose body changes.
        change: what the body's dynamic parameters gain, shape (10,) (Pinocchio's
            ``(m, m c, I)``, ``I`` about the joint frame).
    """

    link: str
    joint: str
    breaches: tuple[Breach, ...]
    repaired: str
    body: int
    change: np.ndarray


def apply_repairs(model: pin.Model, repairs: Sequence[Repair]) -> None:
    """Add each repair's change to its body of ``model`` (which the loader owns)."""
    for repair in repairs:
        params = model.inertias[repair.body].toDynamicParameters() + repair.change
        model.inertias[repair.body] = pin.Inertia.FromDynamicParameters(params)


def warn_rounding_level(repairs: Sequence[Repair], source: str, arm: ArmScale) -> None:
    """Warn once ([`RoundingLevelInertiaWarning`][finemotion.RoundingLevelInertiaWarning])
    if any link's or body's inertial values were repaired, naming each with its breaches."""
    if not repairs:
        return
    listed = "; ".join(
        f"link '{r.link}' (moved by joint '{r.joint}'): "
        + ", ".join(f"{b.rule}, missed by {b.size:.3g} {b.unit}" for b in r.breaches)
        + f" ({r.repaired})"
        for r in repairs
    )
    warnings.warn(
        RoundingLevelInertiaWarning(
            f"'{source}': {listed}. Each breach is at most {INERTIA_TOLERANCE:g} of the "
            f"arm's own values (its moving bodies' {arm.mass:.4g} kg, their principal moments' "
            f"sum {arm.inertia:.4g} kg m^2), the rounding level of a URDF's numbers: the model "
            "is loaded with the nearest values that keep the rules (a mass or principal "
            "moment below 0 raised to 0, a triangle inequality's largest moment lowered and "
            "the other two raised by a third of its deficit)",
            source=source,
            violations=[(r.link, b.rule, b.size) for r in repairs for b in r.breaches],
            mass_tolerance=INERTIA_TOLERANCE * arm.mass,
            inertia_tolerance=INERTIA_TOLERANCE * arm.inertia,
        ),
        stacklevel=4,
    )


# ---------------------------------------------------------------------- the URDF text


@dataclass(frozen=True)
class _Link:
    mass: str | None  # the text of <mass value>, None without <inertial>
    inertia: dict[str, str]
    origin: dict[str, str] = field(default_factory=dict)  # <inertial><origin xyz rpy>


@dataclass(frozen=True)
class _Joint:
    kind: str
    parent: str
    child: str
    axis: str | None
    damping: str | None
    mimic: tuple[str, float, float] | None  # leader, multiplier, offset


@dataclass(frozen=True)
class UrdfText:
    """What the URDF's XML says, as written (before urdfdom turns text into 0)."""

    links: dict[str, _Link] = field(default_factory=dict)
    joints: dict[str, _Joint] = field(default_factory=dict)


def _number(text: str | None, default: float = 0.0) -> float:
    if text is None:
        return default
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_urdf_text(path: Path) -> UrdfText:
    """The links' inertials and the joints' axes, dynamics and mimic tags of a URDF file."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise URDFParseError(str(path), f"XML: {e}") from e
    links = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        mass = None if inertial is None else inertial.find("mass")
        moments = None if inertial is None else inertial.find("inertia")
        origin = None if inertial is None else inertial.find("origin")
        links[link.get("name", "")] = _Link(
            mass=None if inertial is None else ("0" if mass is None else mass.get("value", "")),
            inertia={} if moments is None else dict(moments.attrib),
            origin={} if origin is None else dict(origin.attrib),
        )
    joints = {}
    for joint in root.findall("joint"):
        axis, dynamics, mimic = joint.find("axis"), joint.find("dynamics"), joint.find("mimic")
        parent, child = joint.find("parent"), joint.find("child")
        joints[joint.get("name", "")] = _Joint(
            kind=joint.get("type", ""),
            parent="" if parent is None else parent.get("link", ""),
            child="" if child is None else child.get("link", ""),
            axis=None if axis is None else axis.get("xyz"),
            damping=None if dynamics is None else dynamics.get("damping"),
            mimic=None
            if mimic is None
            else (
                mimic.get("joint", ""),
                _number(mimic.get("multiplier"), 1.0),
                _number(mimic.get("offset"), 0.0),
            ),
        )
    return UrdfText(links, joints)


# ---------------------------------------------------------------------- frames


def resolve_frame(model: pin.Model, name: str) -> int:
    """The id of the frame called ``name``.

    A name shared by a link and a joint (ROS files, e.g. Sawyer's ``right_hand``)
    resolves to the link's body frame.

    Raises:
        FrameNotFoundError: no frame has that name (the frames are listed).
        AmbiguousFrameError: several frames have it and none is a body frame.
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise FrameNotFoundError(name, _frame_listing(model))
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    if len(bodies) == 1:
        return bodies[0]
    candidates = [
        (str(model.frames[i].type).rsplit(".", 1)[-1], model.names[model.frames[i].parentJoint])
        for i in matches
    ]
    raise AmbiguousFrameError(name, candidates, _frame_listing(model))


def _frame_listing(model: pin.Model) -> list[str]:
    return list(dict.fromkeys(f.name for f in model.frames))


_TOOL_WORDS = ("tool0", "tcp", "flange", "end_effector", "eef", "ee", "tool", "grasp", "hand")
_GRIPPER_WORDS = ("finger", "jaw", "knuckle", "claw", "pad", "mover")


def _words(name: str) -> list[str]:
    return [w for w in re.split(r"[^a-z0-9]+", name.lower()) if w]


def _tool_rank(name: str) -> int | None:
    lowered, words = name.lower(), _words(name)
    for rank, word in enumerate(_TOOL_WORDS):
        if word in words or ("_" in word and word in lowered):
            return rank
    return None


def default_tool_frame(model: pin.Model) -> tuple[str, str]:
    """The frame at the end of the actuated chain, and why it was chosen.

    The last actuated joint is the one with the most moving ancestors (the end of the
    longest serial chain; the last such joint in model order). Among the body frames it
    carries (its child link and the links fixed to it, those of locked joints included),
    frames named like gripper parts (finger, jaw, knuckle, claw, pad, mover) are left
    out; a tool-like name wins (``tool0``, ``tcp``,
    ``flange``, ``end_effector``, ``eef``, ``ee``, ``tool``, ``grasp``, ``hand``, in
    that order), else the last fixed child, else the joint's child link.

    Returns:
        The frame's name and a sentence saying why.
    """
    depth = [0] * model.njoints
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + 1
    last = max(range(1, model.njoints), key=lambda j: (depth[j], j))
    joint = model.names[last]
    bodies = [
        f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == last
    ]
    kept = [n for n in bodies if not any(w in n.lower() for w in _GRIPPER_WORDS)] or bodies
    ranked = [(rank, -k, n) for k, n in enumerate(kept) if (rank := _tool_rank(n)) is not None]
    if ranked:
        name = min(ranked)[2]
        return name, f"default: the tool-like frame after the last actuated joint '{joint}'"
    if len(kept) > 1:
        return kept[-1], f"default: the last fixed frame after the last actuated joint '{joint}'"
    return kept[0], f"default: the link moved by the last actuated joint '{joint}'"


# ---------------------------------------------------------------------- postures


def mid_range_configuration(model: pin.Model) -> np.ndarray:
    """Mid-range of the finite joint limits; 0 for unlimited and continuous joints, shape (nq,)."""
    q = np.array(pin.neutral(model))
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1:
            continue
        lo = model.lowerPositionLimit[joint.idx_q]
        hi = model.upperPositionLimit[joint.idx_q]
        if math.isfinite(lo) and math.isfinite(hi):
            q[joint.idx_q] = 0.5 * (lo + hi)
        else:
            q[joint.idx_q] = float(np.clip(0.0, lo, hi))
    return q


def outside_limits(model: pin.Model, q: np.ndarray) -> list[str]:
    """The 1-DOF joints of ``model`` whose position in ``q`` is outside its limits."""
    outside = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1:
            continue
        i = joint.idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not lo - 1e-9 <= q[i] <= hi + 1e-9:
            outside.append(f"{model.names[j]} = {q[i]:.6g} not in [{lo:.6g}, {hi:.6g}]")
    return outside


def reference_configuration(model: pin.Model, srdf: Path | None, posture: str | None) -> np.ndarray:
    """The SRDF's named posture of ``model`` if it lies within the joint limits, else the
    mid-range posture (`mid_range_configuration`), shape (nq,)."""
    if srdf is None or posture is None or not srdf.is_file():
        return mid_range_configuration(model)
    with _captured_stderr():
        pin.loadReferenceConfigurations(model, str(srdf), False)
    if posture not in model.referenceConfigurations:
        return mid_range_configuration(model)
    q = np.array(model.referenceConfigurations[posture], dtype=float)
    outside = outside_limits(model, q)
    if outside:
        logger.info(
            "the SRDF posture '%s' of %s is outside the joint limits (%s); the reference "
            "posture is the mid-range one instead",
            posture,
            srdf.name,
            "; ".join(outside),
        )
        return mid_range_configuration(model)
    return q


# ---------------------------------------------------------------------- building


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


@dataclass(frozen=True)
class LoadedModel:
    """A checked model and what the loader decided.

    Attributes:
        model: the fixed-base model, locked joints removed.
        locked: the joints locked, name -> position [rad or m].
        q_ref: the reference posture, shape (nq,).
    """

    model: pin.Model
    locked: dict[str, float]
    q_ref: np.ndarray


def _parse(path: Path) -> pin.Model:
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
    return model


def build_urdf_model(
    path: str | os.PathLike[str],
    *,
    locked_joints: Mapping[str, float] | None = None,
    reference: str | None = None,
    srdf: Path | None = None,
    posture: str | None = None,
) -> LoadedModel:
    """Build and check a fixed-base model from a URDF file, optionally locking joints.

    ``<mimic>`` joints must be locked ([`MimicJointError`][finemotion.MimicJointError] otherwise);
    their leader may stay free, and a mimic joint locked at ``nan`` is placed at
    ``multiplier * leader + offset`` of the reference posture.

    Args:
        path: the URDF file.
        locked_joints: joint name -> locked position; ``nan`` means the position of
            the reference configuration.
        reference: for error messages, what the user asked for (file or example name).
        srdf, posture: an SRDF file and the name of its reference posture; without
            them, or when it lies outside the limits, the reference posture is mid-range.

    Returns:
        The model, the joints locked with their positions and the reference posture
        (nq,) of the returned model.

    Raises:
        URDFNotFoundError, URDFParseError, FloatingBaseError, ConfigError (unknown or
        multi-DOF locked joints), MimicJointError, NonPhysicalModelError.

    Warns:
        RoundingLevelInertiaWarning: inertial values repaired (see `judge_inertial`).
    """
    path = Path(path)
    source = reference or str(path)
    if not path.is_file():
        raise URDFNotFoundError(str(path))
    model = _parse(path)
    text = read_urdf_text(path)
    for j in range(1, model.njoints):
        kind = _FLOATING_JOINTS.get(model.joints[j].shortname())
        if kind is not None:
            raise FloatingBaseError(source, model.names[j], kind)
    q_ref = reference_configuration(model, srdf, posture)
    locked = dict(locked_joints or {})
    names = list(model.names)
    unknown = [n for n in locked if n not in names[1:]]
    if unknown:
        raise ConfigError(
            f"cannot lock joint(s) {unknown} of '{source}': joints are {names[1:]}",
            name="locked_joints",
            value=unknown,
        )
    for name, joint in text.joints.items():
        if joint.mimic is not None and name in names[1:] and name not in locked:
            raise MimicJointError(source, name, joint.mimic[0])
    ids = []
    positions = {}
    for name, value in sorted(locked.items(), key=lambda item: _is_mimic(text, item[0])):
        jid = model.getJointId(name)
        joint = model.joints[jid]
        if joint.nq != 1:
            raise ConfigError(
                f"joint '{name}' has {joint.nq} position coordinates; "
                "only 1-DOF joints can be locked",
                name="locked_joints",
                value=name,
            )
        mimic = text.joints[name].mimic if name in text.joints else None
        if not np.isnan(value):
            q_ref[joint.idx_q] = float(value)
        elif mimic is not None and model.existJointName(mimic[0]):
            leader = model.joints[model.getJointId(mimic[0])]
            q_ref[joint.idx_q] = mimic[1] * q_ref[leader.idx_q] + mimic[2]
        positions[name] = float(q_ref[joint.idx_q])
        ids.append(jid)
    reduced = _reduced(model, ids, q_ref) if ids else model
    check_joints(reduced, text, source, set(locked))
    if ids:
        q0 = np.concatenate(
            [
                q_ref[model.joints[model.getJointId(n)].idx_q :][: reduced.joints[k].nq]
                for k, n in enumerate(reduced.names)
                if k > 0
            ]
        )
    else:
        q0 = q_ref
    arm = ArmScale.of(reduced)
    repairs = check_urdf_text(reduced, text, source, set(locked), arm)
    apply_repairs(reduced, repairs)
    body_repairs = check_bodies(reduced, source, arm)
    apply_repairs(reduced, body_repairs)
    warn_rounding_level([*repairs, *body_repairs], source, arm)
    return LoadedModel(reduced, positions, q0)


def check_joints(model: pin.Model, text: UrdfText, source: str, locked: set[str]) -> None:
    """The model moves: at least one actuated joint is left, and every position limit
    has its lower bound at or below its upper bound.

    Raises:
        ModelLoadError: no actuated joint (naming the joints the URDF has, and those locked).
        NonPhysicalModelError: a joint whose lower limit exceeds its upper limit.
    """
    if model.nv == 0:
        joints = ", ".join(f"{n} ({j.kind})" for n, j in list(text.joints.items())[:20])
        raise ModelLoadError(
            f"'{source}' has no actuated joint (joints: {joints or 'none'}"
            f"{'; locked: ' + ', '.join(sorted(locked)[:20]) if locked else ''}): finemotion "
            "needs an arm with at least one revolute, continuous or prismatic joint left free"
        )
    for j in range(1, model.njoints):
        joint = model.joints[j]
        for i in range(joint.idx_q, joint.idx_q + joint.nq):
            lower, upper = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if not lower <= upper:
                raise NonPhysicalModelError(
                    source,
                    joint=model.names[j],
                    rule="the lower position limit must not exceed the upper one",
                    value=f"lower = {lower:g}, upper = {upper:g}",
                )


_RENAMED = "#finemotion-locked"


def _reduced(model: pin.Model, ids: Sequence[int], q: np.ndarray) -> pin.Model:
    """``pin.buildReducedModel``, also for a locked joint named like a link (which
    Pinocchio refuses: "Several frames match"): such a joint is renamed for the
    reduction and its fixed frame named back."""
    model = model.copy()
    renamed = []
    for jid in ids:
        name = model.names[jid]
        clashing = [k for k, f in enumerate(model.frames) if f.name == name]
        if len(clashing) < 2:
            continue
        for k in clashing:
            frame = model.frames[k]
            if frame.type == pin.FrameType.JOINT:
                frame.name = name + _RENAMED
                model.frames[k] = frame
        model.names[jid] = name + _RENAMED
        renamed.append(name)
    reduced = pin.buildReducedModel(model, list(ids), q)
    for k, frame in enumerate(reduced.frames):
        if frame.name.endswith(_RENAMED) and frame.name[: -len(_RENAMED)] in renamed:
            frame.name = frame.name[: -len(_RENAMED)]
            reduced.frames[k] = frame
    return reduced


def _is_mimic(text: UrdfText, name: str) -> bool:
    """Sort key: leaders before mimic joints, so a follower at ``nan`` sees its leader."""
    joint = text.joints.get(name)
    return joint is not None and joint.mimic is not None


def check_urdf_text(
    model: pin.Model, text: UrdfText, source: str, locked: set[str], arm: ArmScale
) -> list[Repair]:
    """The rules urdfdom does not enforce, on the URDF as written.

    Every link that moves has numbers for its mass and inertia, and keeps the physical rules
    of `judge_inertial` (a mass >= 0, a rotational inertia positive semi-definite that obeys
    the triangle inequality); every moving or locked joint has a non-zero axis; every moving
    joint has a damping >= 0.

    Returns:
        The links whose values break a rule at the rounding level of ``arm``, with the
        change of their body (in ``model``) that repairs them.

    Raises:
        NonPhysicalModelError: the first rule broken beyond it, with the link or joint.
    """
    repairs = []
    for frame in model.frames:
        if frame.type != pin.FrameType.BODY or frame.parentJoint == 0:
            continue  # a link fixed to the world does not move
        link, joint = str(frame.name), model.names[frame.parentJoint]
        facts = text.links.get(link)
        if facts is None or facts.mass is None:
            continue
        mass = _number(facts.mass)
        if not math.isfinite(mass):
            raise NonPhysicalModelError(
                source, link=link, joint=joint, rule=LINK_MASS_RULE, value=repr(facts.mass)
            )
        values = {}
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            raw = facts.inertia.get(key, "0")
            values[key] = _number(raw)
            if not math.isfinite(values[key]):
                raise NonPhysicalModelError(
                    source,
                    link=link,
                    joint=joint,
                    rule=f"inertia {key} must be a finite number",
                    value=repr(raw),
                )
        inertia = np.array(
            [
                [values["ixx"], values["ixy"], values["ixz"]],
                [values["ixy"], values["iyy"], values["iyz"]],
                [values["ixz"], values["iyz"], values["izz"]],
            ]
        )
        verdict = judge_inertial(mass, inertia, definite=False, arm=arm, mass_text=repr(facts.mass))
        _refuse_if_refused(verdict, source, link, joint)
        if verdict.breaches:
            # Pinocchio merged the link as written into its body: add what the repair changes.
            xyz = [_number(x) for x in facts.origin.get("xyz", "0 0 0").split()]
            rpy = [_number(x) for x in facts.origin.get("rpy", "0 0 0").split()]
            rotation = pin.rpy.rpyToMatrix(*rpy)
            written = pin.Inertia(mass, np.array(xyz), rotation @ inertia @ rotation.T)
            kept = pin.Inertia(verdict.mass, np.array(xyz), rotation @ verdict.inertia @ rotation.T)
            change = (
                frame.placement.act(kept).toDynamicParameters()
                - frame.placement.act(written).toDynamicParameters()
            )
            repairs.append(
                Repair(link, joint, verdict.breaches, verdict.repaired, frame.parentJoint, change)
            )
    moving = set(model.names[1:])
    for name, facts_j in text.joints.items():
        if facts_j.kind in ("fixed", "floating", "planar") or name not in moving | locked:
            continue
        if facts_j.axis is not None:
            axis = np.array([_number(x) for x in facts_j.axis.split()] or [math.nan])
            if axis.shape != (3,) or not np.isfinite(axis).all() or not axis.any():
                raise NonPhysicalModelError(
                    source,
                    joint=name,
                    rule="axis must be three finite numbers, not all zero",
                    value=repr(facts_j.axis),
                )
        if name not in moving:
            continue
        # urdfdom refuses non-numbers and Pinocchio a negative friction; not a negative damping.
        if not damping_ok(_number(facts_j.damping)):
            raise NonPhysicalModelError(
                source,
                joint=name,
                rule="<dynamics damping> must be finite and >= 0",
                value=repr(facts_j.damping),
            )
    return repairs


def _refuse_if_refused(verdict: InertialVerdict, source: str, link: str, joint: str) -> None:
    if verdict.refused is not None:
        raise NonPhysicalModelError(
            source, link=link, joint=joint, rule=verdict.refused.rule, value=verdict.refused.value
        )


def _body_link(model: pin.Model, j: int) -> str:
    """The child link of joint ``j`` (the first body frame it carries)."""
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == j:
            return str(f.name)
    return model.names[j]


def check_bodies(model: pin.Model, source: str, arm: ArmScale) -> list[Repair]:
    """Each moving body (fixed links merged) is physical: its mass finite and > 0, its
    rotational inertia about the centre of mass positive definite and keeping the rules of
    `judge_inertial` (the damping was checked on the URDF text).

    Returns:
        The bodies whose inertia breaks a rule at the rounding level of ``arm``, with the
        change that repairs them.

    Raises:
        NonPhysicalModelError: the first rule broken beyond it, with the body's link and joint.
    """
    repairs = []
    for j in range(1, model.njoints):
        body = model.inertias[j]
        link, joint = _body_link(model, j), model.names[j]
        if not mass_ok(float(body.mass)):
            raise NonPhysicalModelError(
                source,
                link=link,
                joint=joint,
                rule=MASS_RULE + " (the links it moves, fixed ones merged, need an <inertial>)",
                value=float(body.mass),
            )
        verdict = judge_inertial(float(body.mass), np.array(body.inertia), definite=True, arm=arm)
        _refuse_if_refused(verdict, source, link, joint)
        if verdict.breaches:
            kept = pin.Inertia(body.mass, body.lever, verdict.inertia)
            change = kept.toDynamicParameters() - body.toDynamicParameters()
            repairs.append(Repair(link, joint, verdict.breaches, verdict.repaired, j, change))
    return repairs


def check_mass_matrix(model: pin.Model, q: np.ndarray, source: str) -> None:
    """``M(q)`` is positive definite: its smallest eigenvalue exceeds
    `MASS_MATRIX_TOLERANCE` times its largest.

    Raises:
        NonPhysicalModelError: naming the joint that moves most along the weakest direction.
    """
    M = pin.crba(model, model.createData(), q)
    eigenvalues, vectors = np.linalg.eigh(0.5 * (M + M.T))
    if np.isfinite(eigenvalues).all() and eigenvalues[0] > MASS_MATRIX_TOLERANCE * max(
        eigenvalues[-1], 0.0
    ):
        return
    k = int(np.argmax(np.abs(vectors[:, 0])))
    joint = next(
        model.names[j]
        for j in range(1, model.njoints)
        if model.joints[j].idx_v <= k < model.joints[j].idx_v + model.joints[j].nv
    )
    raise NonPhysicalModelError(
        source,
        joint=joint,
        rule=(
            "the mass matrix at the reference posture must be positive definite "
            f"(smallest eigenvalue > {MASS_MATRIX_TOLERANCE:g} x largest)"
        ),
        value=f"eigenvalues from {eigenvalues[0]:.3g} to {eigenvalues[-1]:.3g}",
    )


def warn_friction(model: pin.Model, source: str) -> None:
    """Warn once ([`UnmodelledFrictionWarning`][finemotion.UnmodelledFrictionWarning]) if any
    joint has Coulomb
    friction, which no plant of finemotion applies."""
    friction = {
        model.names[j]: float(model.friction[model.joints[j].idx_v])
        for j in range(1, model.njoints)
        if model.joints[j].nv and model.friction[model.joints[j].idx_v] > 0.0
    }
    if friction:
        listed = ", ".join(f"{n} ({f:g})" for n, f in friction.items())
        warnings.warn(
            UnmodelledFrictionWarning(
                f"'{source}' gives joints Coulomb friction in <dynamics friction=...>: "
                f"{listed} [N m or N]; finemotion's plants do not model it (Pinocchio has "
                "no friction model and the MuJoCo plant sets frictionloss to 0, so every "
                "plant simulates the same arm): it is ignored",
                friction=friction,
            ),
            stacklevel=4,
        )


# ---------------------------------------------------------------------- example-robot-data


@dataclass(frozen=True)
class ExampleFiles:
    """Where an example-robot-data robot's files are."""

    urdf: Path
    package_dirs: tuple[str, ...]
    srdf: Path | None
    posture: str | None


def _matching_ur_loader(name: str, loader: Any, module: object) -> Any:
    """The loader of ``name`` in the UR family, fixing example-robot-data 5.0.0's table
    (``ROBOTS['ur3']`` is the UR5's loader): the URDF must be the named arm's."""
    match = re.fullmatch(r"(ur\d+)(_[a-z]+)?", name)
    if match is None or loader.urdf_filename.startswith(match.group(1) + "_"):
        return loader
    suffix = (match.group(2) or "").strip("_")
    fixed = getattr(module, f"{match.group(1).upper()}{suffix.title()}Loader", None)
    if fixed is None or not str(fixed.urdf_filename).startswith(match.group(1) + "_"):
        raise ModelLoadError(
            f"example-robot-data maps '{name}' to {loader.__name__} "
            f"('{loader.urdf_filename}'), the file of another arm, and has no loader of "
            f"its own for it; give the URDF with Robot.from_urdf instead"
        )
    logger.info(
        "example-robot-data maps '%s' to %s ('%s'); loading %s ('%s')",
        name,
        loader.__name__,
        loader.urdf_filename,
        fixed.__name__,
        fixed.urdf_filename,
    )
    return fixed


def example_urdf(name: str) -> ExampleFiles:
    """Locate an example-robot-data robot: URDF path, package dirs, SRDF path, posture name.

    Raises:
        UnknownRobotError: no such example (names listed).
        FloatingBaseError: a legged or mobile robot (example-robot-data adds a free-flyer),
            except the desk arms of `FIXED_BASE_EXAMPLES`.
        ModelLoadError: an SDF-only example, or an example mapped to another arm's file.
    """
    try:
        from example_robot_data import robots_loader
        from example_robot_data.utils import getModelPath
    except ImportError as e:  # pragma: no cover - a runtime dependency
        raise ModelLoadError(
            "example-robot-data loaders are missing: pip install example-robot-data-loaders"
        ) from e
    robots = robots_loader.ROBOTS
    if name not in robots:
        raise UnknownRobotError(name, sorted(robots))
    loader = _matching_ur_loader(name, robots[name], robots_loader)
    if not loader.urdf_filename:
        raise ModelLoadError(
            f"example robot '{name}' is described by SDF only; finemotion reads URDF"
        )
    if loader.free_flyer and name not in FIXED_BASE_EXAMPLES:
        raise FloatingBaseError(name, "root_joint", "free-flyer")
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    model_path = loader.model_path or getModelPath(relative)
    urdf = Path(model_path, relative).resolve()
    package_dirs = (str(Path(model_path, "..", "..").resolve()),)
    srdf = None
    if loader.srdf_filename:
        srdf = Path(model_path, loader.path, loader.srdf_subpath, loader.srdf_filename).resolve()
    return ExampleFiles(urdf, package_dirs, srdf, loader.ref_posture)
