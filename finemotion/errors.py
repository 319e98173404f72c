"""Exceptions and warnings of finemotion.

Every error derives from [`FinemotionError`][finemotion.FinemotionError]; each subclass names one
cause.
The message holds the bad value and the valid options, and the exception keeps
the values that caused it as attributes, so that a caller can act on them. A message is
bounded (`MESSAGE_LIMIT` characters): a huge value is cut in its middle, where a marker says
how much was left out, and the whole value stays on the exception.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

__all__ = [
    "AmbiguousFrameError",
    "ArmConnectionError",
    "ArmError",
    "ArmReflexError",
    "ConfigError",
    "ExecutorError",
    "FinemotionError",
    "FinemotionWarning",
    "FloatingBaseError",
    "FolderLockedError",
    "FrameNotFoundError",
    "IKError",
    "ImmutableError",
    "IndefiniteModelError",
    "InfeasibleSpecWarning",
    "InvalidArrayError",
    "JournalMismatchError",
    "MetricNotMeasuredError",
    "MimicJointError",
    "MissingDependencyError",
    "MissingMeshWarning",
    "ModelLoadError",
    "NonPhysicalModelError",
    "NumericalDerivativeWarning",
    "ProjectionError",
    "RenderError",
    "RenderTimeoutError",
    "RoundingLevelInertiaWarning",
    "SimulationDivergedError",
    "SingularConstraintError",
    "SpecMismatchError",
    "SurfaceSingularityError",
    "URDFNotFoundError",
    "URDFParseError",
    "UnknownRobotError",
    "UnmodelledFrictionWarning",
    "UnstableGainWarning",
]


def _listing(options: Iterable[str], limit: int = 60) -> str:
    names = list(options)
    shown = ", ".join(names[:limit])
    if len(names) > limit:
        shown += f", ... ({len(names) - limit} more)"
    return shown


MESSAGE_LIMIT = 4000
"""The longest message of a finemotion error [characters]; a longer one keeps its first
3000 and its last 800 characters (where the valid options and the remedy are)."""


def bounded(message: str, limit: int = MESSAGE_LIMIT) -> str:
    """``message``, or its head and tail around a marker saying how much was cut when it is
    longer than ``limit`` characters."""
    if len(message) <= limit:
        return message
    head, tail = (3 * limit) // 4, limit // 5
    cut = len(message) - head - tail
    return f"{message[:head]} ... [{cut:,} characters left out] ... {message[-tail:]}"


class FinemotionError(Exception):
    """Base class of every error raised by finemotion.

    Its message is bounded to `MESSAGE_LIMIT` characters (a 2-million-entry array in it
    would otherwise make a 10 MB message); the values themselves are kept as attributes.
    """

    def __init__(self, *args: object) -> None:
        super().__init__(*args)
        if args and isinstance(args[0], str) and len(args[0]) > MESSAGE_LIMIT:
            self.args = (bounded(args[0]), *args[1:])

    def __str__(self) -> str:
        # Also bounds what ImportError and OSError bases format from their own fields.
        return bounded(super().__str__())


class FinemotionWarning(UserWarning):
    """Base class of every warning issued by finemotion."""


class ConfigError(FinemotionError, ValueError):
    """A configuration value or argument is invalid.

    Attributes:
        name: the name of the offending argument or key.
        value: the value that was given.
    """

    def __init__(self, message: str, *, name: str | None = None, value: object = None) -> None:
        super().__init__(message)
        self.name = name
        self.value = value


class ImmutableError(FinemotionError, dataclasses.FrozenInstanceError):
    """A field of a frozen object (a configuration, a ``Hardware``) was assigned or deleted.

    Such an object never changes after it is built; build a new one instead, e.g. with
    ``dataclasses.replace(obj, field=value)``. It is an ``AttributeError`` (and a
    ``dataclasses.FrozenInstanceError``), as for any frozen dataclass.

    Attributes:
        owner: the class's name.
        name: the attribute's name.
        value: the value that was to be assigned (``None`` for a deletion).
    """

    def __init__(self, message: str, *, owner: str, name: str, value: object = None) -> None:
        super().__init__(message)
        self.owner = owner
        self.name = name
        self.value = value


class InvalidArrayError(ConfigError):
    """An array has the wrong shape or holds non-finite values.

    Attributes:
        name: the argument's name.
        value: the array that was given.
        expected_shape: the shape that was expected.
    """

    def __init__(
        self,
        message: str,
        *,
        name: str,
        value: object,
        expected_shape: tuple[int, ...],
    ) -> None:
        super().__init__(message, name=name, value=value)
        self.expected_shape = expected_shape


class ModelLoadError(FinemotionError):
    """A robot model could not be loaded."""


class URDFNotFoundError(ModelLoadError, FileNotFoundError):
    """The URDF file does not exist.

    Attributes:
        path: the path that was given.
    """

    def __init__(self, path: str) -> None:
        super().__init__(f"URDF file not found: '{path}' (give the path of an existing .urdf file)")
        self.path = path


class URDFParseError(ModelLoadError):
    """The URDF file exists but could not be parsed.

    Attributes:
        path: the file.
        reason: what the parser said.
    """

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"could not parse URDF '{path}': {reason}")
        self.path = path
        self.reason = reason


class FloatingBaseError(ModelLoadError):
    """The model has a floating (free-flyer or planar) base, which finemotion refuses.

    Attributes:
        source: where the model came from (file or example name).
        joint: the name of the floating root joint.
    """

    def __init__(self, source: str, joint: str, kind: str) -> None:
        super().__init__(
            f"'{source}' has a floating base (root joint '{joint}' of type {kind}); "
            "finemotion supports fixed-base arms only: give a URDF whose root link is fixed "
            "to the world, or one of the fixed-base example robots"
        )
        self.source = source
        self.joint = joint


class NonPhysicalModelError(ModelLoadError):
    """A URDF whose inertias, joint axes or damping no physical arm can have.

    urdfdom reads a mass written as text or ``nan`` as 0 and accepts negative masses,
    zero joint axes and negative damping; Pinocchio then builds a model whose mass
    matrix is singular or indefinite. finemotion refuses such a model at load.

    Attributes:
        source: where the model came from (file or example name).
        link: the offending link (or the first link of the offending body), or ``None``.
        joint: the joint that moves it, or the offending joint, or ``None``.
        rule: the rule broken, in words.
        value: the value found.
    """

    def __init__(
        self,
        source: str,
        *,
        rule: str,
        value: object,
        link: str | None = None,
        joint: str | None = None,
    ) -> None:
        if link is not None and joint is not None:
            where = f"link '{link}' (moved by joint '{joint}')"
        elif link is not None:
            where = f"link '{link}'"
        elif joint is not None:
            where = f"joint '{joint}'"
        else:
            where = "the model"
        super().__init__(f"{where}: {rule}, got {value} (in '{source}')")
        self.source = source
        self.link = link
        self.joint = joint
        self.rule = rule
        self.value = value


class MimicJointError(ModelLoadError):
    """A ``<mimic>`` joint that is not locked: finemotion does not model joint couplings.

    Attributes:
        source: where the model came from (file or example name).
        joint: the mimic joint (the follower).
        leader: the joint it mimics.
    """

    def __init__(self, source: str, joint: str, leader: str) -> None:
        super().__init__(
            f"joint '{joint}' of '{source}' mimics joint '{leader}' (a <mimic> coupling), "
            "which finemotion does not model and will not treat as an independent joint: "
            f"lock it, e.g. locked_joints={{'{joint}': nan}} (at the reference posture, "
            f"coupled to '{leader}') or locked_joints={{'{joint}': 0.0, '{leader}': 0.0}}"
        )
        self.source = source
        self.joint = joint
        self.leader = leader


class UnknownRobotError(ModelLoadError, LookupError):
    """An example-robot-data name that does not exist.

    Attributes:
        name: the name given.
        available: the valid names.
    """

    def __init__(self, name: str, available: Sequence[str]) -> None:
        super().__init__(
            f"unknown example robot '{name}'; the example-robot-data names are: "
            f"{_listing(sorted(available), limit=200)}"
        )
        self.name = name
        self.available = tuple(available)


class FrameNotFoundError(FinemotionError, LookupError):
    """A frame name that the model does not have.

    Attributes:
        frame: the name given.
        available: the frames of the model.
    """

    def __init__(self, frame: str, available: Sequence[str]) -> None:
        super().__init__(f"frame '{frame}' not found; frames are: {_listing(available, limit=200)}")
        self.frame = frame
        self.available = tuple(available)


class AmbiguousFrameError(FinemotionError, LookupError):
    """A frame name shared by several frames of which none is a link's (body) frame.

    A name shared by a link and a joint (ROS files often do this) resolves to the link's
    body frame; other clashes have no natural choice.

    Attributes:
        frame: the name given.
        candidates: ``(type, parent joint)`` of each frame of that name.
        available: the frames of the model.
    """

    def __init__(
        self, frame: str, candidates: Sequence[tuple[str, str]], available: Sequence[str]
    ) -> None:
        listed = ", ".join(f"{kind} on joint '{joint}'" for kind, joint in candidates)
        super().__init__(
            f"frame name '{frame}' is shared by {len(candidates)} frames ({listed}) and none "
            "is a link's body frame; rename one of them in the URDF or choose another frame",
        )
        self.frame = frame
        self.candidates = tuple(candidates)
        self.available = tuple(available)


class NumericalDerivativeWarning(FinemotionWarning):
    """A derivative is computed by finite differences because none was given."""


class UnstableGainWarning(FinemotionWarning):
    """A gain, or a simulation step, beyond the stable bound of one of the law's loops.

    Attributes:
        gain: the gain's name (``'Kd'``, ``'alpha'``, ``'dt'``, ...).
        rho: the loop's discrete gain (``T mu`` for a held loop, ``dt mu`` for a step).
        largest_stable: the largest stable value of that gain (same shape as given).
    """

    def __init__(self, message: str, *, gain: str, rho: float, largest_stable: object) -> None:
        super().__init__(message)
        self.gain = gain
        self.rho = rho
        self.largest_stable = largest_stable


class InfeasibleSpecWarning(FinemotionWarning):
    """The arm an [`ArmSpec`][finemotion.ArmSpec] states may not do the task as asked: its
    encoders are coarser than the clearance, or its limits too low for the motion.

    Attributes:
        figure: the spec's figure that makes the task infeasible (``'counts_per_revolution'``,
            ``'torque_limits'``, ``'torque_rate_limit'``).
        needed: the value of that figure that would make the task feasible.
    """

    def __init__(self, message: str, *, figure: str, needed: object) -> None:
        super().__init__(message)
        self.figure = figure
        self.needed = needed


class MissingMeshWarning(FinemotionWarning):
    """Mesh files that a URDF names were not found: the arm is drawn with a fallback.

    Attributes:
        robot: the robot's name.
        urdf: the URDF file.
        missing: the mesh paths not found, as the URDF writes them.
        searched: the ``package_dirs`` that were searched.
        fallback: what is drawn instead (``"its collision geometry"`` or ``"primitives
            between the joint frames"``).
    """

    def __init__(
        self,
        *,
        robot: str,
        urdf: str,
        missing: Sequence[str],
        searched: Sequence[str],
        fallback: str,
    ) -> None:
        shown = ", ".join(missing[:3])
        if len(missing) > 3:
            shown += f", ... ({len(missing) - 3} more)"
        where = f"package_dirs {list(searched)}" if searched else "no package_dirs"
        hint = ""
        if any(m.startswith("package://") for m in missing):
            hint = (
                "; package://NAME/... paths resolve to DIR/NAME/... for each DIR of "
                "Robot.from_urdf(..., package_dirs=[DIR, ...])"
            )
        super().__init__(
            f"robot '{robot}' ({urdf}): {len(missing)} mesh file(s) not found: {shown} "
            f"(looked beside the URDF, and with {where}); drawing {fallback} instead{hint}"
        )
        self.robot = robot
        self.urdf = urdf
        self.missing = tuple(missing)
        self.searched = tuple(searched)
        self.fallback = fallback


class SurfaceSingularityError(FinemotionError):
    """A surface's gradient is undefined at the point (e.g. a sphere's centre).

    Attributes:
        surface: the surface.
        x: the point [m].
    """

    def __init__(self, surface: object, x: Iterable[float], reason: str) -> None:
        point = [float(c) for c in x]
        super().__init__(f"{surface!r} has no gradient at x = {point}: {reason}")
        self.surface = surface
        self.x = x


class SingularConstraintError(FinemotionError):
    """The joint-space decomposition is singular: ``J2`` is (near) singular.

    Attributes:
        q: the configuration.
        condition_number: ``|J_phi| |J2^-1|`` there (``inf`` if singular).
        threshold: the largest value allowed.
        partition: the q2 joints.
    """

    def __init__(
        self,
        message: str,
        *,
        q: object,
        condition_number: float,
        threshold: float,
        partition: tuple[int, ...] | None,
    ) -> None:
        super().__init__(message)
        self.q = q
        self.condition_number = condition_number
        self.threshold = threshold
        self.partition = partition


class ProjectionError(FinemotionError):
    """A configuration could not be projected onto the growth surface.

    Attributes:
        q: the last iterate.
        residual: ``|phi(q)|`` there [m].
    """

    def __init__(self, message: str, *, q: object, residual: float) -> None:
        super().__init__(message)
        self.q = q
        self.residual = residual


class IKError(FinemotionError):
    """Inverse kinematics failed: at the first posture or along a path.

    The reasons:

    - ``'unreachable'``: the target is farther from the arm's first joint than the arm
      reaches, or the residual stays large from every start;
    - ``'singular start'``: the best attempt started where the tool point's Jacobian is
      rank deficient (e.g. a stretched arm) and never left it;
    - ``'singular'``: the solve stalls close to the target where the Jacobian loses rank
      (the edge of the workspace, a singular posture on the path);
    - ``'joint limit'``: the solution lies outside a joint's limits (``joint``,
      ``value``, ``limits`` say which);
    - ``'no convergence'``: none of the above, the residual just did not reach the
      tolerance.

    Attributes:
        time: the path time where it failed [s].
        residual: the smallest Cartesian error left [m] (0 when only a limit failed).
        reason: one of `REASONS`.
        q: the last (best) iterate, shape (nq,).
        start: the start the best iterate came from, shape (nq,), or ``None``.
        joint: the joint whose limit failed, or ``None``.
        value: that joint's position [rad or m], or ``None``.
        limits: that joint's ``(lower, upper)`` limits [rad or m], or ``None``.
    """

    REASONS = ("unreachable", "singular start", "singular", "joint limit", "no convergence")

    def __init__(
        self,
        message: str,
        *,
        time: float,
        residual: float,
        reason: str,
        q: object,
        start: object = None,
        joint: str | None = None,
        value: float | None = None,
        limits: tuple[float, float] | None = None,
    ) -> None:
        super().__init__(message)
        self.time = time
        self.residual = residual
        self.reason = reason
        self.q = q
        self.start = start
        self.joint = joint
        self.value = value
        self.limits = limits


class IndefiniteModelError(FinemotionError):
    """A controller's model has a mass matrix that is not positive definite.

    Attributes:
        q: the configuration.
        pivots: the ``LDL^T`` pivots of the model's mass matrix there.
    """

    def __init__(self, message: str, *, q: object, pivots: object) -> None:
        super().__init__(message)
        self.q = q
        self.pivots = pivots


class SimulationDivergedError(FinemotionError):
    """A simulation's state became non-finite or ran away.

    Attributes:
        time: when [s].
        reason: what was seen.
    """

    def __init__(self, message: str, *, time: float, reason: str) -> None:
        super().__init__(message)
        self.time = time
        self.reason = reason

    @classmethod
    def joint_speed(cls, time: float, speed: float, limit: float) -> SimulationDivergedError:
        """The error of a joint speed ``speed`` beyond ``limit`` [rad/s] (or not finite) at
        ``time`` [s]: the simulation's divergence check, on either path."""
        return cls(
            f"the run diverged at t = {time:.6g} s: joint speed {speed:.3g} rad/s "
            f"(limit {limit:g} rad/s)",
            time=time,
            reason="runaway velocity" if math.isfinite(speed) else "non-finite state",
        )


class MetricNotMeasuredError(FinemotionError):
    """A metric was asked of a run that did not measure it (e.g. contact without a surface).

    Attributes:
        metric: the metric's name.
    """

    def __init__(self, message: str, *, metric: str) -> None:
        super().__init__(message)
        self.metric = metric


class JournalMismatchError(FinemotionError):
    """A study's output folder holds rows of another question: they are not reused.

    Attributes:
        path: the journal file.
        expected: the fingerprint of the study being run.
        found: the fingerprint in the file (``None`` when it has none).
    """

    def __init__(self, message: str, *, path: object, expected: str, found: str | None) -> None:
        super().__init__(message)
        self.path = path
        self.expected = expected
        self.found = found


class FolderLockedError(FinemotionError):
    """An output folder is in use by another command (it holds the folder's lock file).

    Attributes:
        folder: the output folder.
        pid: the process that holds it (``None`` if it could not be read).
    """

    def __init__(self, folder: object, pid: int | None) -> None:
        holder = "another process" if pid is None else f"process {pid}"
        super().__init__(
            f"the output folder {str(folder)!r} is in use by {holder}, which writes its "
            "results there: wait for it to finish, or choose another output folder (--out)"
        )
        self.folder = folder
        self.pid = pid


class ExecutorError(FinemotionError):
    """The executor lost runs (a worker died, the cluster went away, an address is
    unreachable); the rows it did finish are kept.

    Attributes:
        lost: how many runs were lost.
    """

    def __init__(self, message: str, *, lost: int = 0) -> None:
        super().__init__(message)
        self.lost = lost


class RenderError(FinemotionError):
    """The browser could not render an animation's page.

    Attributes:
        page: the page's URL.
    """

    def __init__(self, message: str, *, page: str) -> None:
        super().__init__(message)
        self.page = page


class RenderTimeoutError(RenderError, TimeoutError):
    """An animation's page did not finish loading in time.

    Attributes:
        page: the page's URL.
        timeout: how long it was given [s].
    """

    def __init__(self, *, page: str, timeout: float) -> None:
        super().__init__(
            f"the page {page} did not finish loading within timeout = {timeout:g} s "
            "(window.finemotion.ready never became true): give a longer timeout, or check "
            "that the file was written by finemotion.viz.animate",
            page=page,
        )
        self.timeout = timeout


class MissingDependencyError(FinemotionError, ImportError):
    """An optional package or program is missing; the message says how to install it.

    Attributes:
        install: the command that installs it.
    """

    def __init__(self, message: str, *, install: str) -> None:
        super().__init__(f"{message}: {install}")
        self.install = install


class UnmodelledFrictionWarning(FinemotionWarning):
    """The URDF gives joints Coulomb friction (``<dynamics friction=...>``) that no plant
    of finemotion applies: the Pinocchio plants have no friction model, and the MuJoCo
    plant sets MuJoCo's ``frictionloss`` to zero so that every plant simulates the same arm.

    Attributes:
        friction: joint name -> friction [N m or N], for the joints with friction > 0.
    """

    def __init__(self, message: str, *, friction: dict[str, float]) -> None:
        super().__init__(message)
        self.friction = dict(friction)


class RoundingLevelInertiaWarning(FinemotionWarning):
    """A URDF's inertial values break a physical rule (a mass >= 0, principal moments >= 0
    obeying the triangle inequality) only at the rounding level of the arm's own values, at
    most 1e-6 of its total mass or of its bodies' summed principal moments (vendors'
    placeholder links: Rethink's Sawyer writes 1e-8 for all six inertia entries of
    ``right_l1_2``). The arm loads with the nearest values that keep the rules; a larger
    breach raises a [`NonPhysicalModelError`][finemotion.NonPhysicalModelError].

    Attributes:
        source: where the model came from (file or example name).
        violations: ``(link, rule, size)`` of each rule broken; the size is by how much
            [kg for a mass, kg m^2 for an inertia].
        links: the links repaired, each once.
        mass_tolerance: the largest breach of a mass allowed [kg].
        inertia_tolerance: the largest breach of an inertia allowed [kg m^2].
    """

    def __init__(
        self,
        message: str,
        *,
        source: str,
        violations: Iterable[tuple[str, str, float]],
        mass_tolerance: float,
        inertia_tolerance: float,
    ) -> None:
        super().__init__(message)
        self.source = source
        self.violations = tuple(violations)
        self.links = tuple(dict.fromkeys(link for link, _, _ in self.violations))
        self.mass_tolerance = mass_tolerance
        self.inertia_tolerance = inertia_tolerance


# ---------------------------------------------------------------------- a real arm


class ArmError(FinemotionError):
    """Something a real arm (or its driver) did or refused
    ([`finemotion.drivers`][finemotion.drivers]).

    Attributes:
        arm: the driver's name (``"franka"``, ``"simulated"``).
    """

    def __init__(self, message: str, *, arm: str) -> None:
        super().__init__(message)
        self.arm = arm


class ArmConnectionError(ArmError):
    """The arm could not be reached, or the connection was lost (``host`` names it)."""

    def __init__(self, message: str, *, arm: str, host: str | None = None) -> None:
        super().__init__(message, arm=arm)
        self.host = host


class ArmReflexError(ArmError):
    """The arm stopped itself: one of its reflexes fired (a torque discontinuity, a torque or a
    speed beyond its limits, a communication gap). The arm is stopped; it moves again only
    after a recovery the user asks for (``driver.recover()``, ``finemotion drive --recover``).

    Attributes:
        reflexes: the reflexes' names, as the arm gives them (e.g.
            ``"controller_torque_discontinuity"``).
        detail: the vendor library's message, whole.
    """

    def __init__(self, message: str, *, arm: str, reflexes: Iterable[str], detail: str) -> None:
        super().__init__(message, arm=arm)
        self.reflexes = tuple(reflexes)
        self.detail = detail


class SpecMismatchError(ConfigError):
    """The spec given does not state the arm the driver drives (its period, its limits).

    Attributes:
        figure: the spec's field that does not match.
        arm_value: what the arm has.
    """

    def __init__(
        self, message: str, *, figure: str, value: object = None, arm_value: object = None
    ) -> None:
        super().__init__(message, name=figure, value=value)
        self.figure = figure
        self.arm_value = arm_value
