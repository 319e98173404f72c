"""The arm: a Pinocchio model that finemotion owns, plus the tool point.

A [`Robot`][finemotion.Robot] is immutable from the outside: every change of parameters
(``with_parameters``, ``perturbed``, ``with_payload``, ``with_damping``) returns a new
``Robot`` with its own ``pin.Model``, so that the true arm of a plant and the belief of a
controller never share state. A Robot's methods compute in a ``pin.Data`` of the calling
thread's own, so that a plant, a controller and a design routine running at once on one
Robot never write into the same Data either.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._loading import (
    DAMPING_RULE,
    DEFAULT_TOOL_FRAMES,
    LOCKED_EXAMPLE_JOINTS,
    MASS_RULE,
    LoadedModel,
    ModelSource,
    build_urdf_model,
    check_mass_matrix,
    damping_ok,
    default_tool_frame,
    example_urdf,
    mass_ok,
    mid_range_configuration,
    outside_limits,
    resolve_frame,
    warn_friction,
)
from finemotion._validation import FloatArray
from finemotion.dynamics import (
    BaseParameters,
    compute_base_parameters,
    joint_torque_regressor,
    model_parameters,
    parameter_names,
    set_model_parameters,
    slotine_li_regressor,
)
from finemotion.errors import ConfigError, FrameNotFoundError, InvalidArrayError
from finemotion.kinematics import ToolKinematics

__all__ = ["Payload", "Robot", "paper_arm", "urdf_file"]

_TOOL_POINT_FRAME = "finemotion_tool_point"


@dataclass(frozen=True)
class Payload:
    """A rigid body attached to a frame of the arm (a tool, a camera).

    Attributes:
        name: the payload's name (also the name of its frame and of its URDF link).
        frame: the frame it is attached to.
        inertia: its spatial inertia expressed in ``frame`` (mass [kg], centre of
            mass [m] in ``frame``, rotational inertia about the centre of mass [kg m^2]).
    """

    name: str
    frame: str
    inertia: pin.Inertia


class _Scratch(threading.local):
    """A Robot's working memory, one per thread: made in each thread on its first use of
    the Robot (in the thread that builds the Robot, at once).

    Attributes:
        data: the ``pin.Data`` the dynamics and regressors compute in.
        kinematics: the tool point's kinematics (its own model copy and data).
    """

    def __init__(self, model: pin.Model, tool_id: int) -> None:
        self.data = model.createData()
        self.kinematics = ToolKinematics(model, tool_id)


class Robot:
    """A fixed-base arm on Pinocchio with a tool point.

    Build one with [`from_urdf`][finemotion.Robot.from_urdf],
    [`from_example`][finemotion.Robot.from_example] or [`paper_arm`][finemotion.paper_arm].

    The tool point ``x = p(q)`` is the world position of ``tool_frame`` plus
    ``tool_offset`` expressed in that frame. Dynamics follow
    ``M(q) qdd + C(q, v) v + B0 v + g(q) = tau``, with ``C`` the Christoffel-consistent
    Coriolis matrix and ``B0 = diag(model.damping)`` the viscous joint damping.

    Examples:
        >>> import finemotion as fm
        >>> ur5 = fm.Robot.from_example("ur5")
        >>> ur5.nv, ur5.tool_frame, round(ur5.total_mass, 2)
        (6, 'tool0', 16.99)
        >>> belief = ur5.perturbed(mass_scale=0.9, inertia_scale=0.9)   # a -10 % model
        >>> round(belief.total_mass, 2)
        15.29
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        tool_frame: str,
        tool_offset: ArrayLike = (0.0, 0.0, 0.0),
        source: ModelSource,
        reference_configuration: ArrayLike | None = None,
        payloads: Sequence[Payload] = (),
        tool_frame_reason: str = "given",
    ) -> None:
        """Wrap a model; prefer the ``from_*`` constructors.

        Args:
            model: a fixed-base Pinocchio model; the Robot keeps a private copy.
            tool_frame: name of the frame that carries the tool (a name shared by a link
                and a joint means the link).
            tool_offset: the tool centre point in ``tool_frame``, shape (3,) [m].
            source: the URDF the model came from.
            reference_configuration: a default posture, shape (nq,); default mid-range
                within the joint limits.
            payloads: bodies already merged into ``model``'s inertias.
            tool_frame_reason: why ``tool_frame`` is the tool frame (for reports).

        Raises:
            FrameNotFoundError: ``tool_frame`` is not a frame of the model.
            AmbiguousFrameError: several frames are called ``tool_frame`` and none is a
                link's body frame.
        """
        self._model = model.copy()
        self._source = source
        self._payloads = tuple(payloads)
        frame_id = resolve_frame(self._model, tool_frame)
        self._tool_frame = tool_frame
        self._tool_frame_reason = tool_frame_reason
        # A copy: the caller's array stays the caller's (and writeable).
        self._tool_offset = check.vector(tool_offset, 3, "tool_offset").copy()
        self._tool_offset.flags.writeable = False
        if self._model.existFrame(_TOOL_POINT_FRAME):
            # A model derived from another Robot already carries the tool point frame.
            frame_id = self._model.getFrameId(_TOOL_POINT_FRAME)
        elif np.any(self._tool_offset != 0.0):
            frame = self._model.frames[frame_id]
            placement = frame.placement * pin.SE3(np.eye(3), self._tool_offset)
            frame_id = self._model.addFrame(
                pin.Frame(
                    _TOOL_POINT_FRAME,
                    frame.parentJoint,
                    frame_id,
                    placement,
                    pin.FrameType.OP_FRAME,
                )
            )
        self._tool_id = frame_id
        self._scratch = _Scratch(self._model, frame_id)
        if reference_configuration is None:
            q_ref = mid_range_configuration(self._model)
        else:
            q_ref = check.vector(reference_configuration, self._model.nq, "reference_configuration")
        self._q_ref = np.array(q_ref)
        self._q_ref.flags.writeable = False
        self._continuous = tuple(
            (self._model.joints[j].idx_q, self._model.names[j])
            for j in range(1, self._model.njoints)
            if self._model.joints[j].nq == 2 and self._model.joints[j].nv == 1
        )

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        tool_frame: str | None = None,
        *,
        tool_offset: ArrayLike = (0.0, 0.0, 0.0),
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        locked_joints: Mapping[str, float] | None = None,
        reference_configuration: ArrayLike | None = None,
    ) -> Robot:
        """Load an arm from a URDF file, checking that it is physical.

        The checks (the same for [`from_example`][finemotion.Robot.from_example]): every moving
        body, fixed links
        merged into it, has a finite mass > 0 and a rotational inertia that is positive
        definite and obeys the triangle inequality (``Ixx + Iyy >= Izz`` and the like, to
        a relative 1e-6); each link's ``<inertial>`` holds numbers (urdfdom reads
        ``"abc"`` or ``"nan"`` as 0); joint axes are non-zero; damping and friction are
        >= 0; the mass matrix is positive definite at the reference posture. Joints with
        Coulomb friction raise an
        [`UnmodelledFrictionWarning`][finemotion.UnmodelledFrictionWarning]: no
        plant of finemotion applies it.

        ``<mimic>`` joints are not modelled as couplings: each must be in
        ``locked_joints`` (its leader may stay free; the mimic joint is then fixed while
        the leader moves). At ``nan`` it is placed at ``multiplier * leader + offset``
        of the reference posture.

        Args:
            path: the URDF file.
            tool_frame: the frame (link or joint name) that carries the tool; a name that
                is both a link's and a joint's means the link. Default: the end of the
                actuated chain (see [`tool_frame_reason`][finemotion.Robot.tool_frame_reason]): a
                tool-like frame
                (``tool0``, ``tcp``, ``flange``, ``ee``, ...) fixed to the last actuated
                joint of the longest serial chain, else the last link fixed to it.
            tool_offset: tool centre point in ``tool_frame``, shape (3,) [m].
            package_dirs: directories that resolve ``package://`` mesh paths (for
                visualization; the dynamics do not need them).
            locked_joints: joints to fix, name -> position [rad or m] (e.g. gripper
                fingers), ``nan`` for the reference posture's; fixed links are merged
                into their parent body.
            reference_configuration: the default posture of the loaded joints, either
                shape (nq,) or one angle per joint, shape (nv,)
                ([`as_configuration`][finemotion.Robot.as_configuration]), within the joint
                limits. Default: mid-range
                of the finite joint limits, 0 for continuous joints.

        Raises:
            URDFNotFoundError: no such file.
            URDFParseError: the file is not valid URDF (the parser's words included).
            FloatingBaseError: the model has a floating or planar joint.
            NonPhysicalModelError: a rule above broken, naming the link or joint.
            MimicJointError: a ``<mimic>`` joint not in ``locked_joints``.
            FrameNotFoundError: ``tool_frame`` is not a frame of the model.
            ConfigError: unknown locked joints, a reference posture of the wrong shape or
                outside the limits.

        Examples:
            >>> import finemotion as fm
            >>> arm = fm.Robot.from_urdf(fm.urdf_file("planar_2dof.urdf"), "tool")
            >>> arm.joint_names
            ('joint1', 'joint2')
        """
        path = Path(path).expanduser()
        loaded = build_urdf_model(path, locked_joints=locked_joints)
        source = ModelSource(
            urdf_path=path.resolve(),
            package_dirs=tuple(str(Path(p)) for p in (package_dirs or ())),
            locked_joints=tuple(loaded.locked.items()),
            name=loaded.model.name,
        )
        return cls._loaded(
            loaded, source, str(path), tool_frame, None, tool_offset, reference_configuration
        )

    @classmethod
    def from_example(
        cls,
        name: str,
        *,
        tool_frame: str | None = None,
        tool_offset: ArrayLike = (0.0, 0.0, 0.0),
        locked_joints: Mapping[str, float] | None = None,
        reference_configuration: ArrayLike | None = None,
    ) -> Robot:
        """Load an arm of example-robot-data by name (``'ur5'``, ``'panda'``, ...).

        The model goes through the checks of [`from_urdf`][finemotion.Robot.from_urdf]. Grippers
        are locked at
        the reference posture (`LOCKED_EXAMPLE_JOINTS`: the Panda's two fingers,
        the z1's ``jointGripper``, the Bravo 7's jaws, the SO-100's ``gripper``), which
        leaves the arm's joints. The default tool frame is ``tool0`` on the UR arms,
        ``panda_hand_tcp`` on the Panda, and the end of the actuated chain otherwise (see
        [`from_urdf`][finemotion.Robot.from_urdf]). The reference posture is the SRDF's when it
        lies within the
        joint limits, else mid-range (a logged note says so). Rotor parameters of the
        SRDF are not loaded (armature stays zero).

        Two fixes of example-robot-data 5.0.0: ``'ur3'`` (mapped there to the UR5's
        loader) loads ``ur3_robot.urdf``; ``'so100'``, marked free-flyer, is a desk arm
        whose URDF has no floating joint, and is loaded fixed-base.

        Args:
            name: the example-robot-data name.
            tool_frame: the frame that carries the tool; default as above.
            tool_offset: tool centre point in ``tool_frame``, shape (3,) [m].
            locked_joints: joints to fix instead of the default ones, name -> position
                (``nan`` for the reference posture's); ``{}`` locks none.
            reference_configuration: the default posture, shape (nq,) or (nv,).

        Raises:
            UnknownRobotError: ``name`` is not an example-robot-data robot (names listed).
            FloatingBaseError: the robot is a legged or mobile robot with a free-flyer.
            NonPhysicalModelError, MimicJointError, ConfigError: as
                [`from_urdf`][finemotion.Robot.from_urdf].

        Examples:
            >>> import finemotion as fm
            >>> panda = fm.Robot.from_example("panda")   # the fingers locked
            >>> panda.nv, panda.tool_frame
            (7, 'panda_hand_tcp')
        """
        files = example_urdf(name)
        if locked_joints is None:
            locked_joints = {joint: math.nan for joint in LOCKED_EXAMPLE_JOINTS.get(name, ())}
        loaded = build_urdf_model(
            files.urdf,
            locked_joints=locked_joints,
            reference=name,
            srdf=files.srdf,
            posture=files.posture,
        )
        source = ModelSource(
            urdf_path=files.urdf,
            package_dirs=files.package_dirs,
            locked_joints=tuple(loaded.locked.items()),
            name=name,
        )
        return cls._loaded(
            loaded,
            source,
            name,
            tool_frame,
            DEFAULT_TOOL_FRAMES.get(name),
            tool_offset,
            reference_configuration,
        )

    @classmethod
    def _loaded(
        cls,
        loaded: LoadedModel,
        source: ModelSource,
        label: str,
        tool_frame: str | None,
        preferred: str | None,
        tool_offset: ArrayLike,
        reference_configuration: ArrayLike | None,
    ) -> Robot:
        """The Robot of a checked model: tool frame, reference posture, last checks."""
        if tool_frame is not None:
            reason = "given"
        elif preferred is not None:
            tool_frame, reason = preferred, f"default for the example '{source.name}'"
        else:
            tool_frame, reason = default_tool_frame(loaded.model)
        robot = cls(
            loaded.model,
            tool_frame=tool_frame,
            tool_offset=tool_offset,
            source=source,
            reference_configuration=loaded.q_ref,
            tool_frame_reason=reason,
        )
        if reference_configuration is not None:
            q = robot.as_configuration(reference_configuration, "reference_configuration")
            outside = outside_limits(robot._model, q)
            if outside:
                raise ConfigError(
                    f"reference_configuration must lie within the joint limits: "
                    f"{'; '.join(outside)}",
                    name="reference_configuration",
                    value=np.asarray(reference_configuration).tolist(),
                )
            robot._q_ref = q
            robot._q_ref.flags.writeable = False
        check_mass_matrix(robot._model, robot._q_ref, label)
        warn_friction(robot._model, label)
        return robot

    def _derived(self, model: pin.Model, payloads: Sequence[Payload] | None = None) -> Robot:
        """A new Robot with the same tool and source around a changed copy of the model."""
        return Robot(
            model,
            tool_frame=self._tool_frame,
            tool_offset=self._tool_offset,
            source=self._source,
            reference_configuration=self._q_ref,
            payloads=self._payloads if payloads is None else payloads,
            tool_frame_reason=self._tool_frame_reason,
        )

    # ------------------------------------------------------------------ facts

    @property
    def name(self) -> str:
        """The robot's name (example name or URDF robot name)."""
        return self._source.name

    @property
    def model(self) -> pin.Model:
        """The Pinocchio model (a copy: changing it does not change the Robot)."""
        return self._model.copy()

    @property
    def nq(self) -> int:
        """Number of position coordinates."""
        return int(self._model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (degrees of freedom)."""
        return int(self._model.nv)

    @property
    def num_parameters(self) -> int:
        """``p``, the size of ``theta``: 10 per moving body plus one damping per joint velocity."""
        return 10 * (self._model.njoints - 1) + self._model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints, in model order."""
        return tuple(self._model.names[1:])

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of all frames of the model."""
        return tuple(f.name for f in self._model.frames)

    @property
    def tool_frame(self) -> str:
        """The frame that carries the tool."""
        return self._tool_frame

    @property
    def tool_frame_reason(self) -> str:
        """Why [`tool_frame`][finemotion.Robot.tool_frame] is the tool frame: ``'given'``, or
        which default rule
        chose it."""
        return self._tool_frame_reason

    @property
    def tool_offset(self) -> FloatArray:
        """The tool centre point in ``tool_frame``, shape (3,) [m]."""
        return self._tool_offset

    @property
    def urdf_path(self) -> Path:
        """The URDF file the model was built from."""
        return self._source.urdf_path

    @property
    def package_dirs(self) -> tuple[str, ...]:
        """Directories that resolve ``package://`` paths of the URDF."""
        return self._source.package_dirs

    @property
    def locked_joints(self) -> dict[str, float]:
        """Joints of the URDF fixed in this model, name -> position."""
        return dict(self._source.locked_joints)

    @property
    def payloads(self) -> tuple[Payload, ...]:
        """Bodies attached with [`with_payload`][finemotion.Robot.with_payload], already part of
        the dynamics."""
        return self._payloads

    @property
    def reference_configuration(self) -> FloatArray:
        """A default posture, shape (nq,): the one given at load, else the SRDF's for
        example robots (when within the limits), else mid-range within the joint limits
        (0 for continuous joints)."""
        return self._q_ref

    @property
    def position_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper joint position limits, each shape (nq,) [rad or m]."""
        return (
            np.array(self._model.lowerPositionLimit),
            np.array(self._model.upperPositionLimit),
        )

    @property
    def velocity_limits(self) -> FloatArray:
        """Joint velocity limits of the URDF, shape (nv,) [rad/s or m/s]."""
        return np.array(self._model.velocityLimit)

    @property
    def torque_limits(self) -> FloatArray:
        """Joint effort limits of the URDF, shape (nv,) [N m or N]."""
        return np.array(self._model.effortLimit)

    @property
    def damping(self) -> FloatArray:
        """The diagonal of the viscous damping ``B0``, shape (nv,) [N m s/rad]."""
        return np.array(self._model.damping)

    @property
    def total_mass(self) -> float:
        """Mass of all moving bodies [kg]."""
        return float(sum(self._model.inertias[j].mass for j in range(1, self._model.njoints)))

    @property
    def masses(self) -> dict[str, float]:
        """Mass of each moving body (fixed links merged), keyed by its joint [kg]."""
        return {
            self._model.names[j]: float(self._model.inertias[j].mass)
            for j in range(1, self._model.njoints)
        }

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, nq={self.nq}, nv={self.nv}, "
            f"tool_frame={self._tool_frame!r}, total_mass={self.total_mass:.3f} kg)"
        )

    def __getstate__(self) -> dict[str, Any]:
        """What a pickle or a copy keeps: everything but the per-thread scratch data."""
        state = self.__dict__.copy()
        del state["_scratch"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore a pickle or a copy, with scratch data of its own."""
        self.__dict__.update(state)
        self._scratch = _Scratch(self._model, self._tool_id)

    # ------------------------------------------------------------------ state checks

    def random_configuration(self, rng: np.random.Generator) -> FloatArray:
        """A configuration drawn uniformly within the joint limits (finite ones), shape (nq,).

        Args:
            rng: the random generator (for reproducible draws).
        """
        lower, upper = self.position_limits
        lower = np.where(np.isfinite(lower), lower, -np.pi)
        upper = np.where(np.isfinite(upper), upper, np.pi)
        return pin.normalize(self._model, rng.uniform(lower, upper))

    def _q(self, q: ArrayLike) -> FloatArray:
        return check.vector(q, self._model.nq, "q")

    def _v(self, v: ArrayLike, name: str = "v") -> FloatArray:
        return check.vector(v, self._model.nv, name)

    # ------------------------------------------------------------------ kinematics

    def tool_kinematics(self) -> ToolKinematics:
        """A new [`ToolKinematics`][finemotion.ToolKinematics] of the tool point, with its
        own copy of the model and its own data (one per owner; nothing is shared)."""
        return ToolKinematics(self._model, self._tool_id)

    def tool_position(self, q: ArrayLike) -> FloatArray:
        """World position of the tool point, ``x = p(q)``, shape (3,) [m].

        Args:
            q: joint positions, shape (nq,) [rad].
        """
        return self._scratch.kinematics.position(self._q(q))

    def tool_jacobian(self, q: ArrayLike) -> FloatArray:
        """Linear Jacobian of the tool point ``J_p(q)``, shape (3, nv), LOCAL_WORLD_ALIGNED.

        Args:
            q: joint positions, shape (nq,) [rad].
        """
        return self._scratch.kinematics.jacobian(self._q(q))[1]

    def tool_velocity(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """World velocity of the tool point, ``xdot = J_p v``, shape (3,) [m/s]."""
        return self._scratch.kinematics.velocity(self._q(q), self._v(v))[1]

    def tool_drift_acceleration(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Classical linear acceleration of the tool point at zero joint acceleration.

        ``a0 = Jdot_p v``, so that ``xddot = J_p qdd + a0``; shape (3,) [m/s^2].
        """
        return self._scratch.kinematics.drift_acceleration(self._q(q), self._v(v))

    def tool_jacobian_derivative(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Time derivative of the tool Jacobian, ``Jdot_p(q, v)``, shape (3, nv) [m/s per rad].

        The linear part of ``pin.getFrameJacobianTimeVariation`` in LOCAL_WORLD_ALIGNED:
        ``d/dt J_p(q(t)) = Jdot_p`` and ``Jdot_p v`` =
        [`tool_drift_acceleration`][finemotion.Robot.tool_drift_acceleration].
        """
        return np.array(self._scratch.kinematics.second_order(self._q(q), self._v(v))[2])

    # ------------------------------------------------------------------ dynamics

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space inertia matrix ``M(q)``, symmetric, shape (nv, nv) [kg m^2]."""
        # pin >= 4 returns the full symmetric matrix (tests check it against closed forms).
        return pin.crba(self._model, self._scratch.data, self._q(q))

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Christoffel-consistent Coriolis matrix ``C(q, v)``, shape (nv, nv).

        ``Mdot - 2 C`` is skew-symmetric. It does not include the damping ``B0``,
        which is [`damping`][finemotion.Robot.damping].
        """
        q, v = self._q(q), self._v(v)
        return np.array(pin.computeCoriolisMatrix(self._model, self._scratch.data, q, v))

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Generalized gravity ``g(q)``, shape (nv,) [N m]."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._scratch.data, self._q(q)))

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``C(q, v) v + B0 v + g(q)``, shape (nv,) [N m]."""
        q, v = self._q(q), self._v(v)
        return pin.nonLinearEffects(self._model, self._scratch.data, q, v) + self._model.damping * v

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """``tau = M a + C v + B0 v + g``, shape (nv,) [N m] (RNEA)."""
        q, v, a = self._q(q), self._v(v), self._v(a, "a")
        return pin.rnea(self._model, self._scratch.data, q, v, a) + self._model.damping * v

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations ``qdd`` of the free arm under ``tau``, shape (nv,) (ABA)."""
        q, v, tau = self._q(q), self._v(v), self._v(tau, "tau")
        return np.array(
            pin.aba(self._model, self._scratch.data, q, v, tau - self._model.damping * v)
        )

    # ------------------------------------------------------------------ parameters

    @property
    def parameters(self) -> FloatArray:
        """``theta``, shape (p,): 10 dynamic parameters per body, then the damping."""
        return model_parameters(self._model)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """A name for each entry of ``theta`` (``'joint1.m'``, ..., ``'joint2.b'``)."""
        return tuple(parameter_names(self._model))

    def with_parameters(self, theta: ArrayLike) -> Robot:
        """A new Robot whose inertias and damping are ``theta``.

        Each body's mass must be positive (its centre of mass is ``m c / m``) and the
        damping non-negative: the rules [`from_urdf`][finemotion.Robot.from_urdf] checks at load,
        less those on
        the rotational inertia, which an estimate ``theta_hat`` of plain gradient
        adaptation may break on the way (the arm still computes).

        Raises:
            InvalidArrayError: wrong shape or non-finite values.
            ConfigError: a non-positive mass or a negative damping, named.
        """
        theta = check.vector(theta, self.num_parameters, "theta")
        names = self.parameter_names
        n10 = 10 * (self._model.njoints - 1)
        for k in range(0, n10, 10):
            if not mass_ok(float(theta[k])):
                raise ConfigError(
                    f"theta[{k}] ({names[k]}) is a mass: {MASS_RULE}, got {theta[k]}",
                    name="theta",
                    value=theta[k],
                )
        for k in range(n10, theta.size):
            if not damping_ok(float(theta[k])):
                raise ConfigError(
                    f"theta[{k}] ({names[k]}) is a damping: {DAMPING_RULE}, got {theta[k]}",
                    name="theta",
                    value=theta[k],
                )
        model = self._model.copy()
        set_model_parameters(model, theta)
        return self._derived(model)

    def with_damping(self, damping: ArrayLike | float) -> Robot:
        """A new Robot with viscous joint damping ``B0 = diag(damping)`` [N m s/rad].

        Args:
            damping: a scalar for every joint, or shape (nv,).
        """
        b = np.full(self.nv, damping, dtype=float) if np.ndim(damping) == 0 else damping
        b = check.vector(b, self.nv, "damping")
        theta = self.parameters
        theta[-self.nv :] = b
        return self.with_parameters(theta)

    def with_rotor_inertia(self, inertia: ArrayLike | float) -> Robot:
        """A new Robot whose joints also carry their motors' inertia as the joints see it
        (the armature, ``I_r``, reflected through the gears) [kg m^2 or kg].

        URDFs leave it out. It adds ``diag(I_r)`` to ``M(q)``, so that the plants that step
        this Robot (its ``mass_matrix`` and Pinocchio's forward dynamics) carry it; the
        inertial parameters and the regressor do not (a controller's model of the links is
        unchanged), so it is for a true arm, not for a controller's model. The URDF this Robot
        writes (`to_urdf`) has no place for it and leaves it out.

        Args:
            inertia: a scalar for every joint, or shape (nv,), each >= 0 and finite.
        """
        values = np.full(self.nv, inertia, dtype=float) if np.ndim(inertia) == 0 else inertia
        values = check.vector(values, self.nv, "inertia")
        if np.any(values < 0.0):
            raise ConfigError(
                f"rotor inertia must be >= 0 on every joint, got {values.tolist()}",
                name="inertia",
                value=inertia,
            )
        model = self._model.copy()
        model.armature = np.asarray(values, dtype=float)
        return self._derived(model)

    def perturbed(
        self,
        *,
        mass_scale: float = 1.0,
        inertia_scale: float = 1.0,
        relative_noise: float = 0.0,
        rng: np.random.Generator | None = None,
        link_scales: ArrayLike | None = None,
    ) -> Robot:
        """A new Robot with wrong inertial parameters: the controller's belief.

        Every body (payloads included) keeps its centre of mass; its mass is scaled by
        ``mass_scale`` and its rotational inertia about the centre of mass by
        ``inertia_scale``. "Masses and inertias -10 %" is
        ``perturbed(mass_scale=0.9, inertia_scale=0.9)``, which scales all of ``theta``'s
        inertial part by 0.9.

        With ``relative_noise = s > 0``, each body's mass and each principal moment of
        inertia is further multiplied by ``exp(s n)`` and each centre-of-mass coordinate
        by ``1 + s n`` (``n`` standard normal), which keeps every body physically valid.

        Args:
            mass_scale: factor on every mass, > 0.
            inertia_scale: factor on every rotational inertia about the centre of mass, > 0.
            relative_noise: standard deviation of the random relative error, >= 0.
            rng: random generator; required for reproducibility when ``relative_noise > 0``.
            link_scales: a further factor per moving body (in joint order), on its mass and
                its rotational inertia alike (payloads on it included), shape (number of
                joints,), each > 0.

        Raises:
            ConfigError: a non-positive scale, ``link_scales`` of the wrong size.
        """
        mass_scale = check.positive(mass_scale, "mass_scale")
        inertia_scale = check.positive(inertia_scale, "inertia_scale")
        noise = check.positive(relative_noise, "relative_noise", allow_zero=True)
        if noise > 0.0 and rng is None:
            rng = np.random.default_rng()
        model = self._model.copy()
        links = np.ones(model.njoints - 1)
        if link_scales is not None:
            links = check.vector(link_scales, model.njoints - 1, "link_scales")
            if not np.all(links > 0.0):
                raise ConfigError(
                    f"link_scales must all be > 0, got {links.tolist()}",
                    name="link_scales",
                    value=links,
                )
        for j in range(1, model.njoints):
            link = float(links[j - 1])
            body = _scaled(model.inertias[j], mass_scale * link, inertia_scale * link)
            if noise > 0.0 and rng is not None:
                body = _noisy(body, noise, rng)
            _check_finite(body, model.names[j], mass_scale, inertia_scale, link)
            model.inertias[j] = body
        payloads = []
        for p in self._payloads:
            link = float(links[model.frames[resolve_frame(model, p.frame)].parentJoint - 1])
            scaled = _scaled(p.inertia, mass_scale * link, inertia_scale * link)
            payloads.append(replace(p, inertia=scaled))
        return self._derived(model, payloads)

    def with_payload(
        self,
        mass: float,
        *,
        com: ArrayLike = (0.0, 0.0, 0.0),
        inertia: ArrayLike | None = None,
        frame: str | None = None,
        name: str = "payload",
    ) -> Robot:
        """A new Robot carrying a rigid payload (an unknown camera, a tool).

        Args:
            mass: payload mass, > 0 [kg].
            com: its centre of mass in ``frame``, shape (3,) [m].
            inertia: its rotational inertia about the centre of mass, in ``frame``'s
                axes, shape (3, 3) symmetric positive semi-definite [kg m^2]; default a
                point mass.
            frame: the frame it is attached to; default the tool frame.
            name: the payload's name; a frame of that name is added at its attachment.

        Raises:
            FrameNotFoundError: ``frame`` is not a frame of the model (a name shared by a
                link and a joint means the link).
            AmbiguousFrameError: several frames are called ``frame`` and none is a link's.
            ConfigError: a non-positive mass, a non-symmetric or indefinite inertia, a
                name already used by a frame, a frame fixed to the world.
        """
        mass = check.positive(mass, "mass")
        c = check.vector(com, 3, "com")
        inertia_c = (
            np.zeros((3, 3)) if inertia is None else check.matrix(inertia, (3, 3), "inertia")
        )
        if (
            not np.allclose(inertia_c, inertia_c.T, atol=1e-12)
            or np.linalg.eigvalsh(inertia_c)[0] < -1e-12
        ):
            raise ConfigError(
                f"inertia must be symmetric positive semi-definite, got {inertia_c.tolist()}",
                name="inertia",
                value=inertia_c,
            )
        frame = self._tool_frame if frame is None else frame
        frames = [f.name for f in self._model.frames if f.name != _TOOL_POINT_FRAME]
        if frame not in frames:
            raise FrameNotFoundError(frame, frames)
        frame_id = resolve_frame(self._model, frame)
        if name in frames:
            raise ConfigError(
                f"payload name '{name}' is already a frame of the model; choose another name",
                name="name",
                value=name,
            )
        model = self._model.copy()
        parent = model.frames[frame_id]
        if parent.parentJoint == 0:
            raise ConfigError(
                f"frame '{frame}' is fixed to the world, so a payload there moves nothing; "
                f"attach it to a frame of a moving link, e.g. the tool frame '{self._tool_frame}'",
                name="frame",
                value=frame,
            )
        spatial = pin.Inertia(mass, c, inertia_c)
        model.inertias[parent.parentJoint] = model.inertias[
            parent.parentJoint
        ] + parent.placement.act(spatial)
        model.addFrame(
            pin.Frame(
                name,
                parent.parentJoint,
                frame_id,
                parent.placement,
                pin.FrameType.OP_FRAME,
            )
        )
        return self._derived(
            model, (*self._payloads, Payload(name=name, frame=frame, inertia=spatial))
        )

    # ------------------------------------------------------------------ regressors

    def regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """``Y(q, v, a)``, shape (nv, p), with ``Y theta`` =
        [`inverse_dynamics`][finemotion.Robot.inverse_dynamics] (eq. 15)."""
        model = self._model
        q = check.shaped(q, model.nq, "q")
        v, a = check.shaped(v, model.nv, "v"), check.shaped(a, model.nv, "a")
        Y = joint_torque_regressor(model, self._scratch.data, q, v, a)
        # Gravity columns carry q and friction columns v: a non-finite input shows in Y.
        return check.finite_result(Y, {"q": q, "v": v, "a": a})

    def slotine_li_regressor(
        self, q: ArrayLike, v: ArrayLike, v_r: ArrayLike, a_r: ArrayLike
    ) -> FloatArray:
        """Exact ``Y_r(q, v, v_r, a_r)``, shape (nv, p) (eq. 16).

        Theory: [the exact Slotine–Li regressor by polarization][the-exact-slotine-li-regressor].

        ``Y_r theta = M a_r + C(q, v) v_r + g + B0 v_r``.

        Examples:
            >>> import numpy as np
            >>> import finemotion as fm
            >>> arm = fm.paper_arm()
            >>> q, v = np.array([0.3, 1.2]), np.array([0.1, -0.2])
            >>> v_r, a_r = np.array([0.2, 0.0]), np.array([1.0, -1.0])
            >>> Y_r = arm.slotine_li_regressor(q, v, v_r, a_r)
            >>> tau = arm.mass_matrix(q) @ a_r + arm.coriolis_matrix(q, v) @ v_r + arm.gravity(q)
            >>> bool(np.allclose(Y_r @ arm.parameters, tau))
            True
        """
        model = self._model
        nv = model.nv
        q = check.shaped(q, model.nq, "q")
        v, v_r = check.shaped(v, nv, "v"), check.shaped(v_r, nv, "v_r")
        a_r = check.shaped(a_r, nv, "a_r")
        Y_r = slotine_li_regressor(model, self._scratch.data, q, v, v_r, a_r)
        return check.finite_result(Y_r, {"q": q, "v": v, "v_r": v_r, "a_r": a_r})

    def base_parameters(
        self,
        *,
        include_damping: bool = True,
        n_samples: int = 100,
        tolerance: float = 1e-10,
        rng: np.random.Generator | None = None,
    ) -> BaseParameters:
        """The identifiable combinations of ``theta``.

        Stacks ``Y(q, v, a)`` over ``n_samples`` random states (``q`` uniform within the
        limits, ``v`` and ``a`` standard normal) and runs QR with column pivoting: a
        column is independent when its pivot exceeds ``tolerance`` times the largest.

        Args:
            include_damping: keep the viscous columns; ``False`` gives the rigid-body
                parameters alone (indices then refer to the first ``10 n_bodies`` entries).
            n_samples: number of random states.
            tolerance: relative rank threshold on R's pivots.
            rng: random generator; default ``np.random.default_rng(0)`` (reproducible).
        """
        if n_samples < 1:
            raise ConfigError(
                f"n_samples must be >= 1, got {n_samples}", name="n_samples", value=n_samples
            )
        rng = np.random.default_rng(0) if rng is None else rng
        data = self._scratch.data
        rows = []
        for _ in range(n_samples):
            q = self.random_configuration(rng)
            v = rng.standard_normal(self.nv)
            a = rng.standard_normal(self.nv)
            rows.append(joint_torque_regressor(self._model, data, q, v, a))
        W = np.vstack(rows)
        names = list(self.parameter_names)
        if not include_damping:
            W = W[:, : -self.nv]
            names = names[: -self.nv]
        return compute_base_parameters(W, names, tolerance=tolerance)

    # ------------------------------------------------------------------ output

    def to_urdf(self, path: str | os.PathLike[str]) -> Path:
        """Write this arm (parameters, damping, payloads, locked joints) as a URDF file.

        The file is the source URDF edited through yourdfpy: each moving body's
        inertia (fixed child links merged into it) goes to the joint's child link,
        payloads become fixed links, locked joints become fixed joints. Reloading it
        with [`from_urdf`][finemotion.Robot.from_urdf] gives the same ``M``, ``C`` and ``g``.

        Returns:
            The path written.
        """
        from finemotion._urdf import write_urdf  # yourdfpy takes a quarter second to import

        return write_urdf(self, Path(path))

    # ------------------------------------------------------------------ configuration space

    def configuration_from_angles(self, angles: ArrayLike) -> FloatArray:
        """The configuration ``q`` (nq,) of one angle (or displacement) per joint (nv,).

        Revolute and prismatic joints keep their value; a continuous joint's angle
        ``a`` [rad] becomes ``(cos a, sin a)``. Equal to ``angles`` when ``nq == nv``.

        Args:
            angles: one coordinate per degree of freedom, shape (nv,) [rad or m].
        """
        a = check.vector(angles, self.nv, "angles")
        if not self._continuous:
            return a.copy()
        return np.array(pin.integrate(self._model, pin.neutral(self._model), a))

    def angles(self, q: ArrayLike) -> FloatArray:
        """One angle (or displacement) per joint, shape (nv,), of a configuration (nq,).

        The inverse of [`configuration_from_angles`][finemotion.Robot.configuration_from_angles]:
        a continuous joint's
        ``(cos, sin)`` becomes ``atan2(sin, cos)`` in ``(-pi, pi]`` [rad].
        """
        q = self._q(q)
        if not self._continuous:
            return q.copy()
        return np.array(pin.difference(self._model, pin.neutral(self._model), q))

    def as_configuration(self, posture: ArrayLike, name: str = "q") -> FloatArray:
        """A posture given either way, as a configuration of shape (nq,).

        Accepts a configuration, shape (nq,), whose continuous-joint ``(cos, sin)`` pairs
        are within 1e-3 of unit norm (they are normalized), or one angle per joint,
        shape (nv,) [rad or m]
        ([`configuration_from_angles`][finemotion.Robot.configuration_from_angles]). When ``nq ==
        nv``
        the two are the same.

        Args:
            posture: the posture.
            name: the argument's name, for error messages.

        Raises:
            ConfigError: (an [`InvalidArrayError`][finemotion.InvalidArrayError]) another shape, a
                non-finite entry, or a ``(cos, sin)`` pair farther than 1e-3 from the
                unit circle; the message names ``name`` and both accepted shapes.
        """
        nq, nv = self.nq, self.nv
        if nq == nv:
            return check.vector(posture, nq, name).copy()
        try:
            shape = np.shape(posture)
        except (TypeError, ValueError):
            shape = ()
        if shape == (nv,):
            return self.configuration_from_angles(check.vector(posture, nv, name))
        if shape != (nq,):
            raise InvalidArrayError(
                f"{name} must have shape ({nq},) (a Pinocchio configuration, (cos, sin) for "
                f"each continuous joint) or ({nv},) (one angle per joint), got shape {shape}",
                name=name,
                value=posture,
                expected_shape=(nq,),
            )
        q = check.vector(posture, nq, name).copy()
        for idx, joint in self._continuous:
            norm = math.hypot(q[idx], q[idx + 1])
            if abs(norm - 1.0) > 1e-3:
                raise InvalidArrayError(
                    f"{name}[{idx}:{idx + 2}] = {q[idx : idx + 2].tolist()} is the (cos, sin) "
                    f"of continuous joint '{joint}' and must have unit norm (within 1e-3), "
                    f"got norm {norm:.6g}; give a configuration of shape ({nq},) with unit "
                    f"pairs or one angle per joint, shape ({nv},)",
                    name=name,
                    value=posture,
                    expected_shape=(nq,),
                )
            q[idx : idx + 2] /= norm
        return q

    def integrate(self, q: ArrayLike, dq: ArrayLike) -> FloatArray:
        """``q (+) dq``: the configuration reached from ``q`` along the tangent vector ``dq``.

        Equal to ``q + dq`` for revolute and prismatic joints; exact on continuous joints
        (``nq != nv``). Shapes (nq,), (nv,) -> (nq,).
        """
        q, dq = self._q(q), self._v(dq, "dq")
        return pin.integrate(self._model, q, dq)

    def difference(self, q0: ArrayLike, q1: ArrayLike) -> FloatArray:
        """``q1 (-) q0``: the tangent vector that takes ``q0`` to ``q1``, shape (nv,)."""
        q0, q1 = check.vector(q0, self.nq, "q0"), check.vector(q1, self.nq, "q1")
        return pin.difference(self._model, q0, q1)


def _scaled(inertia: pin.Inertia, mass_scale: float, inertia_scale: float) -> pin.Inertia:
    return pin.Inertia(
        inertia.mass * mass_scale,
        np.array(inertia.lever),
        np.array(inertia.inertia) * inertia_scale,
    )


def _check_finite(
    body: pin.Inertia, joint: str, mass_scale: float, inertia_scale: float, link: float
) -> None:
    """A scaled body's mass and inertia are finite numbers (a product may overflow).

    Raises:
        ConfigError: naming the scale that overflowed and the body.
    """
    if math.isfinite(body.mass) and np.isfinite(np.array(body.inertia)).all():
        return
    name, scale = (
        ("mass_scale", mass_scale)
        if not math.isfinite(body.mass)
        else ("inertia_scale", inertia_scale)
    )
    raise ConfigError(
        f"{name} = {scale:g} (link scale {link:g}) makes the body of joint '{joint}' "
        f"non-finite (mass {body.mass:g}); scales must keep every mass and inertia finite",
        name=name,
        value=scale,
    )


def _noisy(inertia: pin.Inertia, noise: float, rng: np.random.Generator) -> pin.Inertia:
    eigvals, axes = np.linalg.eigh(np.array(inertia.inertia))
    eigvals = eigvals * np.exp(noise * rng.standard_normal(3))
    mass = inertia.mass * math.exp(noise * rng.standard_normal())
    lever = np.array(inertia.lever) * (1.0 + noise * rng.standard_normal(3))
    return pin.Inertia(mass, lever, axes @ np.diag(eigvals) @ axes.T)


def urdf_file(name: str) -> Path:
    """A URDF file that ships with finemotion, by file name.

    ``'planar_2dof.urdf'`` is the paper's arm ([`paper_arm`][finemotion.paper_arm]);
    ``'awkward_arm.urdf'`` a
    6-DOF arm with the features real description packages have (fixed joints between
    links, a non-unit and a tilted joint axis, a continuous joint, a visual mesh that does
    not exist, and a gripper whose second finger mimics the first).

    Raises:
        ConfigError: no such shipped file (the shipped ones are listed).
    """
    folder = resources.files("finemotion") / "urdf"
    shipped = sorted(f.name for f in folder.iterdir() if f.name.endswith(".urdf"))
    if name not in shipped:
        raise ConfigError(
            f"finemotion ships no URDF file {name!r}; it ships: {', '.join(shipped)}",
            name="name",
            value=name,
        )
    return Path(str(folder / name))


def paper_arm(*, damping: ArrayLike | float = 0.0) -> Robot:
    """The 2-DOF arm of the paper's study (section 6), tool frame ``tool``.

    Vertical X–Z plane, gravity -Z, both joints about -Y: at ``q = 0`` both links
    point along +X and the tip is at ``x = l1 cos q1 + l2 cos(q1 + q2)``,
    ``z = l1 sin q1 + l2 sin(q1 + q2)``, with ``l1 = 1``, ``l2 = 0.8``,
    ``lc1 = 0.42``, ``lc2 = 0.57`` [m], ``m1 = 10``, ``m2 = 7`` [kg],
    ``I1 = 0.2``, ``I2 = 0.1`` [kg m^2].

    Args:
        damping: viscous joint damping ``B0`` [N m s/rad], scalar or shape (2,);
            none by default.

    Examples:
        >>> import finemotion as fm
        >>> arm = fm.paper_arm()
        >>> arm.joint_names, arm.tool_frame, arm.num_parameters
        (('joint1', 'joint2'), 'tool', 22)
    """
    with resources.as_file(resources.files("finemotion") / "urdf" / "planar_2dof.urdf") as path:
        robot = Robot.from_urdf(path, "tool")
    if np.any(np.asarray(damping) != 0.0):
        robot = robot.with_damping(damping)
    return robot
