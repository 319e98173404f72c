"""The MuJoCo plant: the same URDF arm simulated by a second, independent physics engine.

A controller tested only against the model it was written with proves little. This plant
loads the [`Robot`][finemotion.Robot]'s URDF into MuJoCo (``mujoco.MjSpec.from_file``),
so the dynamics come from MuJoCo's own parser and recursive algorithms, and can put the
real object into the world as a body that the tool actually hits.

What is built (the choices are the plant's, documented in the "MuJoCo plant" concept page):

- the URDF is [`Robot.to_urdf`][finemotion.Robot.to_urdf] of the plant's arm (its inertias,
  damping, payloads
  and locked joints, the Panda's fingers included) without visual or collision elements:
  MuJoCo reads the dynamics from the inertials and needs no meshes;
- fixed links are fused by MuJoCo's compiler, so the tool point is a site added to the
  tool frame's link before compiling;
- joints keep the Robot's order (checked), armature and damping are set from the
  Robot's model; MuJoCo's friction loss is zero, since the Pinocchio plants model no
  Coulomb friction either (a URDF with ``<dynamics friction>`` > 0 raises an
  [`UnmodelledFrictionWarning`][finemotion.UnmodelledFrictionWarning] at load), so every plant
  simulates the
  same arm; joint limits are off unless ``joint_limits=True``, gravity is the model's;
- torques go through ``qfrc_applied``, unclamped (URDF effort limits would clamp MuJoCo
  actuators only, and the plant has none: clamp in the controller if limits are wanted);
- every contact is off but the one between a small sphere at the tool point and the
  ``obstacle``.
"""

from __future__ import annotations

import logging
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from finemotion import _validation as check
from finemotion._loading import resolve_frame
from finemotion._validation import FloatArray
from finemotion.errors import ConfigError, FinemotionError, SimulationDivergedError
from finemotion.plants.free import ExternalForce
from finemotion.plants.plant import NO_CONTACT, Plant, PlantAcceleration, PlantStep
from finemotion.robot import Payload, Robot
from finemotion.surfaces import CylinderSurface, PlaneSurface, SphereSurface, Surface

__all__ = ["MUJOCO_INTEGRATORS", "OBSTACLE_KINDS", "TOOL_RADIUS", "MujocoPlant"]

MUJOCO_INTEGRATORS = ("rk4", "euler", "implicit", "implicitfast")
"""MuJoCo's integrators, by the name [`MujocoPlant`][finemotion.MujocoPlant] accepts."""

_OBSTACLE_CLASSES = (PlaneSurface, SphereSurface, CylinderSurface)
OBSTACLE_KINDS = tuple(c.__name__ for c in _OBSTACLE_CLASSES)
"""The surfaces that can become a MuJoCo obstacle."""

TOOL_RADIUS = 1e-3
"""Radius of the sphere that collides for the tool point [m]; the obstacle is shrunk by
it, so contact starts when the tool point itself reaches the real surface."""

_CYLINDER_HALF_LENGTH = 100.0
_INSTALL = "install the extra: pip install 'finemotion[mujoco]'"
_log = logging.getLogger("finemotion.mujoco")


def _mujoco() -> Any:
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - the mujoco extra is installed in CI
        raise FinemotionError(f"MuJoCo is needed for MujocoPlant: {_INSTALL}") from e
    if mujoco.get_mju_user_warning() is None:
        # MuJoCo's default handler appends every warning to MUJOCO_LOG.TXT in the working
        # directory; the plant reads data.warning instead and logs the text.
        mujoco.set_mju_user_warning(_log.warning)
    return mujoco


class MujocoPlant(Plant):
    """The true arm simulated by MuJoCo, interchangeable with [`FreePlant`][finemotion.FreePlant].

    Sampled control (``simulate(..., control_period=...)`` with the ``"rk4"`` simulation
    integrator) hands each step ``dt`` to MuJoCo, which integrates it with its own
    ``integrator`` under the held torque, in ``dt / timestep`` steps. Under continuous
    control the controller is evaluated inside the integration step, so the simulation's
    own integrator steps MuJoCo's forward dynamics (``mj_forward``) instead.

    Args:
        robot: the true arm; its URDF (through [`Robot.to_urdf`][finemotion.Robot.to_urdf]) is
            what MuJoCo
            loads.
        timestep: MuJoCo's step [s]; default the simulation's ``dt`` (one MuJoCo step per
            simulation step). It must divide ``dt``.
        integrator: one of [`MUJOCO_INTEGRATORS`][finemotion.plants.MUJOCO_INTEGRATORS].
        obstacle: the real object (a [`PlaneSurface`][finemotion.PlaneSurface],
            [`SphereSurface`][finemotion.SphereSurface] or
            [`CylinderSurface`][finemotion.CylinderSurface]; the object is the side where the
            surface's value is
            negative), put into the world with contacts on; ``None`` for free space.
        joint_limits: enforce the URDF joint limits (MuJoCo's soft limits); the
            Pinocchio plants never do.
        payload: bodies to attach (see [`attach`][finemotion.MujocoPlant.attach]).
        external_force: an unmodelled force at the tool point ``f(t, x, xdot)`` [N],
            applied with ``mj_applyFT``. With MuJoCo's own stepping it is evaluated at the
            start of each step and held, as the torque is.
        contact_solref: MuJoCo's ``solref`` of the obstacle contact, ``(timeconst [s],
            dampratio)``.
        contact_friction: the Coulomb friction coefficient between tool and object;
            0 (the default) makes the contact frictionless, so the recorded force is the
            normal force alone.

    Raises:
        ConfigError: an unknown integrator, an obstacle kind MuJoCo cannot hold, a bad
            timestep, a model MuJoCo rejects, joints that do not match the Robot's.
        FinemotionError: MuJoCo is not installed.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        timestep: float | None = None,
        integrator: str = "rk4",
        obstacle: Surface | None = None,
        joint_limits: bool = False,
        payload: Payload | Sequence[Payload] | None = None,
        external_force: ExternalForce | None = None,
        contact_solref: Sequence[float] = (0.005, 1.0),
        contact_friction: float = 0.0,
    ) -> None:
        super().__init__(robot)
        mujoco = _mujoco()
        self._mj = mujoco
        if integrator not in MUJOCO_INTEGRATORS:
            raise ConfigError(
                f"integrator must be one of {MUJOCO_INTEGRATORS}, got {integrator!r}",
                name="integrator",
                value=integrator,
            )
        if obstacle is not None and not self.can_hold(obstacle):
            raise ConfigError(
                f"obstacle must be one of {OBSTACLE_KINDS} (MuJoCo has no geom for other "
                f"surfaces), got {obstacle!r}",
                name="obstacle",
                value=obstacle,
            )
        if external_force is not None and not callable(external_force):
            raise ConfigError(
                f"external_force must be callable f(t, x, xdot), got {external_force!r}",
                name="external_force",
            )
        if len(contact_solref) != 2:
            raise ConfigError(
                f"contact_solref must be (timeconst, dampratio), got {contact_solref!r}",
                name="contact_solref",
                value=contact_solref,
            )
        self._timestep = None if timestep is None else check.positive(timestep, "timestep")
        self._integrator = integrator
        self._obstacle = obstacle
        self._joint_limits = bool(joint_limits)
        self._force = external_force
        self._solref = (
            check.positive(contact_solref[0], "contact_solref[0]"),
            check.positive(contact_solref[1], "contact_solref[1]"),
        )
        self._friction = check.positive(contact_friction, "contact_friction", allow_zero=True)
        self._payloads: list[Payload] = []
        self._steps: dict[float, int] = {}
        self._spec = self._build_spec()
        self._compile()
        self._check_joints()
        for p in [payload] if isinstance(payload, Payload) else list(payload or ()):
            self.attach(p)
        self._check_tool_site()

    @staticmethod
    def can_hold(surface: object) -> bool:
        """Whether ``surface`` can be a MuJoCo obstacle (one of
        [`OBSTACLE_KINDS`][finemotion.plants.OBSTACLE_KINDS])."""
        return isinstance(surface, _OBSTACLE_CLASSES)

    # ------------------------------------------------------------------ building

    def _build_spec(self) -> Any:
        mujoco, robot = self._mj, self._robot
        from finemotion._urdf import write_urdf

        with tempfile.TemporaryDirectory(prefix="finemotion-mujoco-") as tmp:
            urdf = write_urdf(robot, Path(tmp) / f"{robot.name}.urdf", geometry=False)
            try:
                spec = mujoco.MjSpec.from_file(str(urdf))
            except ValueError as e:
                raise ConfigError(
                    f"MuJoCo cannot load the URDF of '{robot.name}': {e}", name="robot"
                ) from e
        spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
        option = spec.option
        option.integrator = {
            "rk4": mujoco.mjtIntegrator.mjINT_RK4,
            "euler": mujoco.mjtIntegrator.mjINT_EULER,
            "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        }[self._integrator]
        option.gravity = np.array(self._model.gravity.linear)
        flags = mujoco.mjtDisableBit
        # Diverging runs keep their state (and are reported), never reset silently.
        option.disableflags |= flags.mjDSBL_AUTORESET | flags.mjDSBL_FILTERPARENT
        if self._obstacle is None:
            option.disableflags |= flags.mjDSBL_CONTACT
        model = self._model
        by_name = {spec_joint.name: spec_joint for spec_joint in spec.joints}
        for j in range(1, model.njoints):
            name, idx_v = model.names[j], model.joints[j].idx_v
            joint = by_name.get(name)
            if joint is None:
                continue  # reported by _check_joints with the full list
            damping = np.zeros_like(np.asarray(joint.damping, dtype=float))
            damping.reshape(-1)[0] = model.damping[idx_v]
            joint.damping = damping
            joint.armature = float(model.armature[idx_v])
            # Coulomb friction is off, as in the Pinocchio plants (the Robot warned at load).
            joint.frictionloss = 0.0
            if not self._joint_limits:
                joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        body, position, rotation = self._frame_body(spec, robot.tool_frame)
        tool_point = position + rotation @ robot.tool_offset
        self._site_name = "finemotion_tool"
        body.add_site(name=self._site_name, pos=tool_point, size=[TOOL_RADIUS, 0, 0])
        if self._obstacle is not None:
            contact = {
                "contype": 1,
                "conaffinity": 1,
                "solref": list(self._solref),
                "condim": 3 if self._friction > 0.0 else 1,
                "friction": [self._friction, 0.005, 0.0001],
            }
            body.add_geom(
                name="finemotion_tool_tip",
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[TOOL_RADIUS, 0, 0],
                pos=tool_point,
                **contact,
            )
            spec.worldbody.add_geom(
                name="finemotion_obstacle", **_obstacle_geom(mujoco, self._obstacle), **contact
            )
        return spec

    def _frame_body(self, spec: Any, frame: str) -> tuple[Any, FloatArray, FloatArray]:
        """The spec body that carries a frame of the Robot, and the frame's pose in it.

        A URDF link is a body of the spec before compiling (fixed ones are fused later);
        any other frame (a joint, an added frame) is placed on its joint's body.

        Returns:
            The body, the frame's position (3,) and rotation (3, 3) in it.
        """
        model = self._model
        f = model.frames[resolve_frame(model, frame)]
        if f.type == pin.FrameType.BODY and spec.body(frame) is not None:
            return spec.body(frame), np.zeros(3), np.eye(3)
        joint_body = spec.joint(model.names[f.parentJoint]).parent
        return joint_body, np.array(f.placement.translation), np.array(f.placement.rotation)

    def _compile(self) -> None:
        try:
            self._m = self._spec.compile()
        except ValueError as e:
            raise ConfigError(
                f"MuJoCo rejects the model of '{self._robot.name}': {e}", name="robot"
            ) from e
        self._d = self._mj.MjData(self._m)
        self._after_compile()

    def _after_compile(self) -> None:
        mujoco, m = self._mj, self._m
        self._site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, self._site_name)
        self._site_body = int(m.site_bodyid[self._site])
        self._obstacle_geom = (
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "finemotion_obstacle")
            if self._obstacle is not None
            else -1
        )
        self._wrench = np.zeros(6)
        self._qfrc = np.zeros(m.nv)
        self._site_velocity = np.zeros(6)
        self._zero3 = np.zeros(3)
        self._warnings = [
            int(mujoco.mjtWarning.mjWARN_BADQPOS),
            int(mujoco.mjtWarning.mjWARN_BADQVEL),
            int(mujoco.mjtWarning.mjWARN_BADQACC),
        ]

    def _check_joints(self) -> None:
        m, mujoco = self._m, self._mj
        names = tuple(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt))
        if names != self._robot.joint_names or m.nv != self._robot.nv:
            raise ConfigError(
                f"MuJoCo's joints {names} do not match the Robot's {self._robot.joint_names}",
                name="robot",
            )
        model = self._model
        # Continuous joints: Pinocchio stores (cos, sin), MuJoCo the angle.
        continuous = False
        for j in range(1, model.njoints):
            joint = model.joints[j]
            if joint.nq == 2 and joint.nv == 1:
                continuous = True
            elif joint.nq != 1 or joint.nv != 1:
                raise ConfigError(
                    f"joint '{model.names[j]}' has nq = {joint.nq}, nv = {joint.nv}; "
                    "MujocoPlant supports revolute, prismatic and continuous joints",
                    name="robot",
                )
        self._flat = not continuous

    def _check_tool_site(self) -> None:
        """The site is the Robot's tool point (to rounding), at a random configuration."""
        q = self._robot.random_configuration(np.random.default_rng(0))
        self._set(q, np.zeros(self._robot.nv))
        self._mj.mj_kinematics(self._m, self._d)
        x = np.array(self._d.site_xpos[self._site])
        expected = self._robot.tool_position(q)
        if not np.allclose(x, expected, rtol=0.0, atol=1e-9):
            raise ConfigError(
                f"the MuJoCo tool site is at {x.tolist()} where the Robot's tool point is at "
                f"{expected.tolist()} (frame '{self._robot.tool_frame}')",
                name="robot",
            )

    def attach(self, payload: Payload) -> None:
        """Attach a rigid body with explicit inertia to the arm, keeping the state.

        The body is added to the MuJoCo model at ``payload.frame`` and the model is
        recompiled, carrying ``q`` and ``v`` over. The Pinocchio arm
        ([`robot`][finemotion.Plant.robot]) is not
        changed: the payload is unknown to everything but the physics.

        Args:
            payload: a [`Payload`][finemotion.Payload] (its inertia is expressed in its frame).

        Raises:
            ConfigError: not a Payload, an unknown frame, a name already in the model.
        """
        if not isinstance(payload, Payload):
            raise ConfigError(
                f"payload must be a finemotion.Payload, got {payload!r}", name="payload"
            )
        frames = [f.name for f in self._model.frames]
        if payload.frame not in frames:
            raise ConfigError(
                f"payload frame '{payload.frame}' is not a frame of the arm; frames: {frames}",
                name="payload",
                value=payload.frame,
            )
        if payload.name in frames or payload.name in {p.name for p in self._payloads}:
            raise ConfigError(
                f"payload name '{payload.name}' is already used in the model; choose another",
                name="payload",
                value=payload.name,
            )
        parent, position, rotation = self._frame_body(self._spec, payload.frame)
        inertia = payload.inertia
        body = parent.add_body(name=payload.name, pos=position)
        body.quat = _quaternion(rotation)
        body.explicitinertial = True
        body.mass = float(inertia.mass)
        body.ipos = np.array(inertia.lever)
        # Principal axes: MuJoCo's full-inertia form refuses a point mass.
        moments, axes = np.linalg.eigh(np.array(inertia.inertia))
        if np.linalg.det(axes) < 0.0:
            axes[:, 0] = -axes[:, 0]
        body.inertia = np.maximum(moments, 0.0)
        body.iquat = _quaternion(axes)
        q, v = np.array(self._d.qpos), np.array(self._d.qvel)
        try:
            self._m, self._d = self._spec.recompile(self._m, self._d)
        except ValueError as e:
            raise ConfigError(
                f"MuJoCo rejects payload '{payload.name}': {e}", name="payload"
            ) from e
        self._d.qpos[:], self._d.qvel[:] = q, v
        self._after_compile()
        self._payloads.append(payload)

    # ------------------------------------------------------------------ facts

    @property
    def mj_model(self) -> Any:
        """The compiled ``mujoco.MjModel`` (read it; changes are not checked)."""
        return self._m

    @property
    def mj_data(self) -> Any:
        """The plant's ``mujoco.MjData``."""
        return self._d

    @property
    def payloads(self) -> tuple[Payload, ...]:
        """The bodies attached to the MuJoCo model only."""
        return tuple(self._payloads)

    @property
    def obstacle(self) -> Surface | None:
        """The real object in the MuJoCo world, if any."""
        return self._obstacle

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """MuJoCo's joint-space inertia matrix at ``q``, shape (nv, nv)."""
        self._set(check.vector(q, self._robot.nq, "q"), np.zeros(self._robot.nv))
        mujoco = self._mj
        mujoco.mj_forward(self._m, self._d)
        M = np.zeros((self._m.nv, self._m.nv))
        mujoco.mj_fullM(self._m, self._d, M)
        return M

    def bias_forces(self, q: FloatArray, v: FloatArray) -> FloatArray:
        """MuJoCo's ``C(q, v) v + g(q)`` (``qfrc_bias``, damping not included), shape (nv,)."""
        self._set(check.vector(q, self._robot.nq, "q"), check.vector(v, self._robot.nv, "v"))
        self._mj.mj_forward(self._m, self._d)
        return np.array(self._d.qfrc_bias)

    # ------------------------------------------------------------------ dynamics

    def _set(self, q: FloatArray, v: FloatArray) -> None:
        d = self._d
        if self._flat:
            d.qpos[:] = q
        else:
            model, qpos, address = self._model, d.qpos, self._m.jnt_qposadr
            for j in range(1, model.njoints):
                joint = model.joints[j]
                i = joint.idx_q
                qpos[address[j - 1]] = math.atan2(q[i + 1], q[i]) if joint.nq == 2 else q[i]
        d.qvel[:] = v

    def _get_q(self) -> FloatArray:
        qpos = np.array(self._d.qpos)
        if self._flat:
            return qpos
        model, m = self._model, self._m
        q = np.zeros(model.nq)
        for j in range(1, model.njoints):
            joint = model.joints[j]
            angle = qpos[int(m.jnt_qposadr[j - 1])]
            if joint.nq == 2:
                q[joint.idx_q], q[joint.idx_q + 1] = math.cos(angle), math.sin(angle)
            else:
                q[joint.idx_q] = angle
        return q

    def _applied(self, t: float, tau: FloatArray) -> None:
        """Write ``tau`` and the external force at the tool into ``qfrc_applied``."""
        d = self._d
        if self._force is None:
            d.qfrc_applied[:] = tau
            return
        mujoco, m = self._mj, self._m
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        x = np.array(d.site_xpos[self._site])
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, self._site, self._site_velocity, 0)
        force = np.asarray(self._force(t, x, self._site_velocity[3:].copy()), dtype=float)
        if force.shape != (3,) or not np.isfinite(force).all():
            raise ConfigError(
                f"external_force must return a finite force of shape (3,), got {force!r}",
                name="external_force",
            )
        qfrc = self._qfrc
        qfrc[:] = tau
        mujoco.mj_applyFT(m, d, force, self._zero3, x, self._site_body, qfrc)
        d.qfrc_applied[:] = qfrc

    def acceleration(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray
    ) -> PlantAcceleration:
        self._set(q, v)
        d = self._d
        d.time = t
        self._applied(t, tau)
        self._mj.mj_forward(self._m, d)
        return PlantAcceleration(np.array(d.qacc), _EMPTY, self._contact_force())

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> PlantStep:
        """``h`` seconds of MuJoCo's own integrator under the held torque, in
        ``h / timestep`` steps; the contact force is the one at the step's start."""
        mujoco, m, d = self._mj, self._m, self._d
        timestep = h if self._timestep is None else self._timestep
        steps = self._steps.get(h)
        if steps is None:
            steps = check.whole_multiple(h, timestep)
            if steps is None:
                raise ConfigError(
                    f"MujocoPlant timestep ({timestep} s) must divide the simulation step ({h} s)",
                    name="timestep",
                    value=timestep,
                )
            self._steps[h] = steps
        m.opt.timestep = timestep
        self._set(q, v)
        d.time = t
        contact: FloatArray = NO_CONTACT
        if self._obstacle is not None:
            # The contact force of the logged sample, at the step's start: after an RK4
            # mj_step the data holds a later stage's contacts (measured: neither the start
            # state's nor the end state's).
            self._applied(t, tau)
            mujoco.mj_forward(m, d)
            contact = self._contact_force()
        before = [d.warning[w].number for w in self._warnings]
        for k in range(steps):
            self._applied(t + k * timestep, tau)
            mujoco.mj_step(m, d)
        after = [d.warning[w].number for w in self._warnings]
        if after != before:
            kinds = [
                str(mujoco.mjtWarning(w).name)
                for w, a, b in zip(self._warnings, after, before, strict=True)
                if a != b
            ]
            raise SimulationDivergedError(
                f"MuJoCo reported {', '.join(kinds)} between t = {t:.6g} s and "
                f"{t + h:.6g} s: the simulation is unstable",
                time=t,
                reason="MuJoCo warning " + ", ".join(kinds),
            )
        return PlantStep(self._get_q(), np.array(d.qvel), _EMPTY, contact)

    def _contact_force(self) -> FloatArray:
        """The obstacle's contact forces on the tool, summed, world frame, shape (3,) [N], at
        the state of the last ``mj_forward`` (zero without an obstacle)."""
        if self._obstacle is None:
            return NO_CONTACT
        mujoco, m, d = self._mj, self._m, self._d
        total = np.zeros(3)
        for i in range(d.ncon):
            contact = d.contact[i]
            mujoco.mj_contactForce(m, d, i, self._wrench)
            # The force in the contact frame acts on geom2 (by geom1); rows of frame are
            # the normal (from geom1 to geom2) and the two tangents.
            world = contact.frame.reshape(3, 3).T @ self._wrench[:3]
            total += world if contact.geom1 == self._obstacle_geom else -world
        return total

    def describe(self) -> dict[str, Any]:
        return {
            "name": "mujoco",
            "mujoco": self._mj.__version__,
            "integrator": self._integrator,
            "timestep": self._timestep,
            "obstacle": None if self._obstacle is None else repr(self._obstacle),
            "contact_solref": list(self._solref),
            "contact_friction": self._friction,
            "joint_limits": self._joint_limits,
            "payloads": [p.name for p in self._payloads],
            "external_force": self._force is not None,
        }


_EMPTY = np.zeros(0)


def _quaternion(rotation: FloatArray) -> list[float]:
    """``(w, x, y, z)`` of a rotation matrix, MuJoCo's order."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float))
    return [q.w, q.x, q.y, q.z]


def _z_to(direction: FloatArray) -> list[float]:
    """The quaternion that turns the z axis onto ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    n = direction / np.linalg.norm(direction)
    return _quaternion(pin.Quaternion.FromTwoVectors(z, n).matrix())


def _obstacle_geom(mujoco: Any, surface: Surface) -> dict[str, Any]:
    """The MuJoCo geom of the real object, shrunk by
    [`TOOL_RADIUS`][finemotion.plants.mujoco.TOOL_RADIUS]."""
    r = TOOL_RADIUS
    if isinstance(surface, PlaneSurface):
        n = surface.normal
        return {
            "type": mujoco.mjtGeom.mjGEOM_PLANE,
            "size": [0.0, 0.0, 1.0],
            "pos": surface.point - r * n,
            "quat": _z_to(n),
        }
    if isinstance(surface, SphereSurface):
        return {
            "type": mujoco.mjtGeom.mjGEOM_SPHERE,
            "size": [_shrunk_radius(surface, "sphere"), 0.0, 0.0],
            "pos": surface.center,
        }
    if isinstance(surface, CylinderSurface):
        return {
            "type": mujoco.mjtGeom.mjGEOM_CYLINDER,
            "size": [_shrunk_radius(surface, "cylinder"), _CYLINDER_HALF_LENGTH, 0.0],
            "pos": surface.point,
            "quat": _z_to(surface.axis),
        }
    raise ConfigError(  # pragma: no cover - the constructor checks the kind
        f"obstacle must be one of {OBSTACLE_KINDS}, got {surface!r}", name="obstacle"
    )


def _shrunk_radius(surface: SphereSurface | CylinderSurface, kind: str) -> float:
    """The radius of the obstacle geom: the surface's less
    [`TOOL_RADIUS`][finemotion.plants.mujoco.TOOL_RADIUS]."""
    if surface.radius <= TOOL_RADIUS:
        raise ConfigError(
            f"a {kind} obstacle needs a radius above {TOOL_RADIUS} m, got {surface.radius}",
            name="obstacle",
            value=surface.radius,
        )
    return surface.radius - TOOL_RADIUS
