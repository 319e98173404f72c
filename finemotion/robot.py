"""The arm: a Pinocchio model that finemotion owns, plus the tool point.

A :class:`Robot` is immutable from the outside: every change of parameters
(``with_parameters``, ``perturbed``, ``with_payload``, ``with_damping``) returns a new
``Robot`` with its own ``pin.Model`` and ``pin.Data``, so that the true arm of a plant
and the belief of a controller never share state.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._loading import (
    DEFAULT_TOOL_FRAMES,
    LOCKED_EXAMPLE_JOINTS,
    ModelSource,
    build_urdf_model,
    example_urdf,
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
from finemotion.errors import ConfigError, FrameNotFoundError
from finemotion.kinematics import ToolKinematics

__all__ = ["Payload", "Robot", "paper_arm"]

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


class Robot:
    """A fixed-base arm on Pinocchio with a tool point.

    Build one with :meth:`from_urdf`, :meth:`from_example` or :func:`paper_arm`.

    The tool point ``x = p(q)`` is the world position of ``tool_frame`` plus
    ``tool_offset`` expressed in that frame. Dynamics follow
    ``M(q) qdd + C(q, v) v + B0 v + g(q) = tau``, with ``C`` the Christoffel-consistent
    Coriolis matrix and ``B0 = diag(model.damping)`` the viscous joint damping.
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
    ) -> None:
        """Wrap a model; prefer the ``from_*`` constructors.

        Args:
            model: a fixed-base Pinocchio model; the Robot keeps a private copy.
            tool_frame: name of the frame that carries the tool.
            tool_offset: the tool centre point in ``tool_frame``, shape (3,) [m].
            source: the URDF the model came from.
            reference_configuration: a default posture, shape (nq,).
            payloads: bodies already merged into ``model``'s inertias.
        """
        self._model = model.copy()
        self._source = source
        self._payloads = tuple(payloads)
        frame_names = [f.name for f in self._model.frames]
        if tool_frame not in frame_names:
            raise FrameNotFoundError(tool_frame, frame_names)
        self._tool_frame = tool_frame
        # A copy: the caller's array stays the caller's (and writeable).
        self._tool_offset = check.vector(tool_offset, 3, "tool_offset").copy()
        self._tool_offset.flags.writeable = False
        frame_id = self._model.getFrameId(tool_frame)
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
        self._data = self._model.createData()
        self._kinematics = ToolKinematics(self._model, frame_id)
        if reference_configuration is None:
            q_ref = pin.neutral(self._model)
        else:
            q_ref = check.vector(reference_configuration, self._model.nq, "reference_configuration")
        self._q_ref = np.array(q_ref)
        self._q_ref.flags.writeable = False

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        tool_frame: str,
        *,
        tool_offset: ArrayLike = (0.0, 0.0, 0.0),
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        locked_joints: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load an arm from a URDF file.

        Args:
            path: the URDF file.
            tool_frame: the frame (link or joint name) that carries the tool.
            tool_offset: tool centre point in ``tool_frame``, shape (3,) [m].
            package_dirs: directories that resolve ``package://`` mesh paths (for
                visualization; the dynamics do not need them).
            locked_joints: joints to fix, name -> position [rad or m] (e.g. gripper
                fingers); fixed links are merged into their parent body.

        Raises:
            URDFNotFoundError: no such file.
            URDFParseError: the file is not valid URDF (the parser's words included).
            FloatingBaseError: the model has a floating or planar joint.
            FrameNotFoundError: ``tool_frame`` is not a frame of the model.
        """
        path = Path(path).expanduser()
        model, locked, q0 = build_urdf_model(path, locked_joints=locked_joints)
        source = ModelSource(
            urdf_path=path.resolve(),
            package_dirs=tuple(str(Path(p)) for p in (package_dirs or ())),
            locked_joints=tuple(locked.items()),
            name=model.name,
        )
        return cls(
            model,
            tool_frame=tool_frame,
            tool_offset=tool_offset,
            source=source,
            reference_configuration=q0,
        )

    @classmethod
    def from_example(
        cls,
        name: str,
        *,
        tool_frame: str | None = None,
        tool_offset: ArrayLike = (0.0, 0.0, 0.0),
    ) -> Robot:
        """Load an arm of example-robot-data by name (``'ur5'``, ``'panda'``, ...).

        The Panda's two finger joints are locked at the SRDF's reference posture, which
        leaves its 7 arm joints. The default tool frame is ``tool0`` on the UR arms,
        ``panda_hand_tcp`` on the Panda, and the last body frame otherwise. Rotor
        parameters of the SRDF are not loaded (armature stays zero).

        Raises:
            UnknownRobotError: ``name`` is not an example-robot-data robot (names listed).
            FloatingBaseError: the robot is a legged or mobile robot with a free-flyer.
        """
        urdf, package_dirs, srdf, posture = example_urdf(name)
        locked = {joint: math.nan for joint in LOCKED_EXAMPLE_JOINTS.get(name, ())}
        model, positions, q0 = build_urdf_model(
            urdf, locked_joints=locked, reference=name, srdf=srdf, posture=posture
        )
        if tool_frame is None:
            tool_frame = DEFAULT_TOOL_FRAMES.get(name) or _last_body_frame(model)
        source = ModelSource(
            urdf_path=urdf,
            package_dirs=package_dirs,
            locked_joints=tuple(positions.items()),
            name=name,
        )
        return cls(
            model,
            tool_frame=tool_frame,
            tool_offset=tool_offset,
            source=source,
            reference_configuration=q0,
        )

    def _derived(self, model: pin.Model, payloads: Sequence[Payload] | None = None) -> Robot:
        """A new Robot with the same tool and source around a changed copy of the model."""
        return Robot(
            model,
            tool_frame=self._tool_frame,
            tool_offset=self._tool_offset,
            source=self._source,
            reference_configuration=self._q_ref,
            payloads=self._payloads if payloads is None else payloads,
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
        """Bodies attached with :meth:`with_payload`, already part of the dynamics."""
        return self._payloads

    @property
    def reference_configuration(self) -> FloatArray:
        """A default posture, shape (nq,): the SRDF's for example robots, else neutral."""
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
        """A new :class:`~finemotion.kinematics.ToolKinematics` of the tool point, with its
        own copy of the model and its own data (one per owner; nothing is shared)."""
        return ToolKinematics(self._model, self._tool_id)

    def tool_position(self, q: ArrayLike) -> FloatArray:
        """World position of the tool point, ``x = p(q)``, shape (3,) [m].

        Args:
            q: joint positions, shape (nq,) [rad].
        """
        return self._kinematics.position(self._q(q))

    def tool_jacobian(self, q: ArrayLike) -> FloatArray:
        """Linear Jacobian of the tool point ``J_p(q)``, shape (3, nv), LOCAL_WORLD_ALIGNED.

        Args:
            q: joint positions, shape (nq,) [rad].
        """
        return self._kinematics.jacobian(self._q(q))[1]

    def tool_velocity(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """World velocity of the tool point, ``xdot = J_p v``, shape (3,) [m/s]."""
        return self._kinematics.velocity(self._q(q), self._v(v))[1]

    def tool_drift_acceleration(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Classical linear acceleration of the tool point at zero joint acceleration.

        ``a0 = Jdot_p v``, so that ``xddot = J_p qdd + a0``; shape (3,) [m/s^2].
        """
        return self._kinematics.drift_acceleration(self._q(q), self._v(v))

    def tool_jacobian_derivative(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Time derivative of the tool Jacobian, ``Jdot_p(q, v)``, shape (3, nv) [m/s per rad].

        The linear part of ``pin.getFrameJacobianTimeVariation`` in LOCAL_WORLD_ALIGNED:
        ``d/dt J_p(q(t)) = Jdot_p`` and ``Jdot_p v`` = :meth:`tool_drift_acceleration`.
        """
        return np.array(self._kinematics.second_order(self._q(q), self._v(v))[2])

    # ------------------------------------------------------------------ dynamics

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space inertia matrix ``M(q)``, symmetric, shape (nv, nv) [kg m^2]."""
        # pin >= 4 returns the full symmetric matrix (tests check it against closed forms).
        return pin.crba(self._model, self._data, self._q(q))

    def coriolis_matrix(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """Christoffel-consistent Coriolis matrix ``C(q, v)``, shape (nv, nv).

        ``Mdot - 2 C`` is skew-symmetric. It does not include the damping ``B0``,
        which is :attr:`damping`.
        """
        q, v = self._q(q), self._v(v)
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, v))

    def gravity(self, q: ArrayLike) -> FloatArray:
        """Generalized gravity ``g(q)``, shape (nv,) [N m]."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, self._q(q)))

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> FloatArray:
        """``C(q, v) v + B0 v + g(q)``, shape (nv,) [N m]."""
        q, v = self._q(q), self._v(v)
        return pin.nonLinearEffects(self._model, self._data, q, v) + self._model.damping * v

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """``tau = M a + C v + B0 v + g``, shape (nv,) [N m] (RNEA)."""
        q, v, a = self._q(q), self._v(v), self._v(a, "a")
        return pin.rnea(self._model, self._data, q, v, a) + self._model.damping * v

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations ``qdd`` of the free arm under ``tau``, shape (nv,) (ABA)."""
        q, v, tau = self._q(q), self._v(v), self._v(tau, "tau")
        return np.array(pin.aba(self._model, self._data, q, v, tau - self._model.damping * v))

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
        damping non-negative.

        Raises:
            InvalidArrayError: wrong shape or non-finite values.
            ConfigError: a non-positive mass or a negative damping, named.
        """
        theta = check.vector(theta, self.num_parameters, "theta")
        names = self.parameter_names
        n10 = 10 * (self._model.njoints - 1)
        for k in range(0, n10, 10):
            if not theta[k] > 0.0:
                raise ConfigError(
                    f"theta[{k}] ({names[k]}) is a mass and must be > 0, got {theta[k]}",
                    name="theta",
                    value=theta[k],
                )
        negative = np.flatnonzero(theta[n10:] < 0.0)
        if negative.size:
            k = n10 + int(negative[0])
            raise ConfigError(
                f"theta[{k}] ({names[k]}) is a viscous damping and must be >= 0, got {theta[k]}",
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
            model.inertias[j] = body
        payloads = []
        for p in self._payloads:
            link = float(links[model.frames[model.getFrameId(p.frame)].parentJoint - 1])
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
            FrameNotFoundError: ``frame`` is not a frame of the model.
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
        if name in frames:
            raise ConfigError(
                f"payload name '{name}' is already a frame of the model; choose another name",
                name="name",
                value=name,
            )
        model = self._model.copy()
        parent = model.frames[model.getFrameId(frame)]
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
                model.getFrameId(frame),
                parent.placement,
                pin.FrameType.OP_FRAME,
            )
        )
        return self._derived(
            model, (*self._payloads, Payload(name=name, frame=frame, inertia=spatial))
        )

    # ------------------------------------------------------------------ regressors

    def regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """``Y(q, v, a)``, shape (nv, p), with ``Y theta`` = :meth:`inverse_dynamics` (eq. 15)."""
        model = self._model
        q = check.shaped(q, model.nq, "q")
        v, a = check.shaped(v, model.nv, "v"), check.shaped(a, model.nv, "a")
        Y = joint_torque_regressor(model, self._data, q, v, a)
        # Gravity columns carry q and friction columns v: a non-finite input shows in Y.
        return check.finite_result(Y, {"q": q, "v": v, "a": a})

    def slotine_li_regressor(
        self, q: ArrayLike, v: ArrayLike, v_r: ArrayLike, a_r: ArrayLike
    ) -> FloatArray:
        """Exact ``Y_r(q, v, v_r, a_r)``, shape (nv, p) (eq. 16).

        ``Y_r theta = M a_r + C(q, v) v_r + g + B0 v_r``.
        """
        model = self._model
        nv = model.nv
        q = check.shaped(q, model.nq, "q")
        v, v_r = check.shaped(v, nv, "v"), check.shaped(v_r, nv, "v_r")
        a_r = check.shaped(a_r, nv, "a_r")
        Y_r = slotine_li_regressor(model, self._data, q, v, v_r, a_r)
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
        rows = []
        for _ in range(n_samples):
            q = self.random_configuration(rng)
            v = rng.standard_normal(self.nv)
            a = rng.standard_normal(self.nv)
            rows.append(joint_torque_regressor(self._model, self._data, q, v, a))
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
        with :meth:`from_urdf` gives the same ``M``, ``C`` and ``g``.

        Returns:
            The path written.
        """
        from finemotion._urdf import write_urdf

        return write_urdf(self, Path(path))

    # ------------------------------------------------------------------ configuration space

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


def _last_body_frame(model: pin.Model) -> str:
    bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    return bodies[-1]


def _scaled(inertia: pin.Inertia, mass_scale: float, inertia_scale: float) -> pin.Inertia:
    return pin.Inertia(
        inertia.mass * mass_scale,
        np.array(inertia.lever),
        np.array(inertia.inertia) * inertia_scale,
    )


def _noisy(inertia: pin.Inertia, noise: float, rng: np.random.Generator) -> pin.Inertia:
    eigvals, axes = np.linalg.eigh(np.array(inertia.inertia))
    eigvals = eigvals * np.exp(noise * rng.standard_normal(3))
    mass = inertia.mass * math.exp(noise * rng.standard_normal())
    lever = np.array(inertia.lever) * (1.0 + noise * rng.standard_normal(3))
    return pin.Inertia(mass, lever, axes @ np.diag(eigvals) @ axes.T)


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
    """
    with resources.as_file(resources.files("finemotion") / "urdf" / "planar_2dof.urdf") as path:
        robot = Robot.from_urdf(path, "tool")
    if np.any(np.asarray(damping) != 0.0):
        robot = robot.with_damping(damping)
    return robot
