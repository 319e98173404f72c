"""The base of every controller, and what a control step returns.

A controller is written ``init() -> z0`` and ``step(t, q, v, z) -> (Command, z_dot)``:
its state ``z`` (the parameter estimate ``theta_hat`` and any integrator) is explicit,
so that the simulation can integrate it with the plant, log it, and replay any step.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import numpy as np

from finemotion import _validation as check
from finemotion._extension import STEP
from finemotion._validation import FloatArray, diagonal_gain
from finemotion.constraint import Constraint
from finemotion.errors import ConfigError
from finemotion.frontend import FrontEnd, FrontEndLaw
from finemotion.robot import Robot
from finemotion.spec import ArmSpec
from finemotion.trajectory.joint import JointSamples, JointTrajectory

__all__ = [
    "Command",
    "ControlLaw",
    "Controller",
    "compiled_adaptation",
    "config_dict",
    "diagonal_gain",
]


class Command(NamedTuple):
    """What a control step returns (a named tuple: cheap to make thousands of times a second).

    Attributes:
        tau: joint torques to apply, shape (nv,) [N m].
        lambda_hat: the controller's multiplier, shape (m,) (empty for the baselines) [N].
        u_cs: the stabilizer's output, shape (m,) [m/s^2] (empty for the baselines).
        S: the sliding variable ``v - v_r``, shape (nv,) [rad/s].
        tracking_error: ``q1 - q1d`` (fine motion) or ``q - q_d`` (baselines) [rad].
        condition_number: ``|J_phi| |J2^{-1}|`` (nan for the baselines).
    """

    tau: FloatArray
    lambda_hat: FloatArray
    u_cs: FloatArray
    S: FloatArray
    tracking_error: FloatArray
    condition_number: float


ControlLaw = Callable[[float, FloatArray, FloatArray, FloatArray], tuple[Command, FloatArray]]
"""``law(t, q, v, z) -> (command, z_dot)``: a controller's law on the state it is given."""


def config_dict(name: str, config: Any, **extra: Any) -> dict[str, Any]:
    """A controller's description for result files: its name, its config as plain values."""
    values = {
        f.name: (
            getattr(config, f.name).tolist()
            if hasattr(getattr(config, f.name), "tolist")
            else getattr(config, f.name)
        )
        for f in dataclasses.fields(config)
    }
    return {"name": name, **values, **extra}


class _DesiredCache:
    """The desired trajectory at the times a simulation will ask for, computed once.

    ``entry(sample, i)`` turns row ``i`` of a [`JointSamples`][finemotion.JointSamples] into what
    the
    controller needs.
    """

    def __init__(
        self,
        trajectory: JointTrajectory,
        entry: Callable[[JointSamples, int], tuple[FloatArray, ...]],
    ) -> None:
        self.trajectory = trajectory
        self._entry = entry
        self._table: dict[float, tuple[FloatArray, ...]] = {}

    def prepare(self, times: Iterable[float]) -> None:
        ts = np.array(sorted({float(t) for t in times}))
        samples = self.trajectory.sample(ts)
        self._table = {float(t): self._entry(samples, i) for i, t in enumerate(ts)}

    def __call__(self, t: float) -> tuple[FloatArray, ...]:
        hit = self._table.get(t)
        if hit is not None:
            return hit
        return self._entry(self.trajectory.sample([t]), 0)


class Controller(ABC):
    """A joint-torque controller tracking a desired joint trajectory.

    Subclasses hold a frozen configuration and a ``Robot`` — the controller's belief
    about the arm, never the plant's robot — and implement [`init`][finemotion.Controller.init] and
    [`step`][finemotion.Controller.step].

    A concrete controller declares its compiled form next to its law,
    [`compiled`][finemotion.Controller.compiled]; a subclass that overrides `step` but not
    `compiled` has none, so that the compiled step never runs a law it does not know.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        overrides = "step" in cls.__dict__ or "law" in cls.__dict__
        if overrides and "compiled" not in cls.__dict__:
            cls.compiled = Controller.compiled  # type: ignore[method-assign]

    def compiled(self) -> Any:
        """The law's compiled form: a struct of the extension ``finemotion._step`` that
        holds what the compiled step needs of this controller (its gains, its estimate's
        start, its stabilizer's and surface's compiled forms), or ``None`` when it has none
        (or the extension is not built, or a part of it, its stabilizer or its surface, has
        no compiled form)."""
        return None

    def __init__(
        self, model: Robot, trajectory: JointTrajectory, control_period: float | None = None
    ) -> None:
        if not isinstance(model, Robot):
            raise ConfigError(f"model must be a finemotion.Robot, got {model!r}", name="model")
        if not isinstance(trajectory, JointTrajectory):
            raise ConfigError(
                f"trajectory must be a finemotion JointTrajectory, got {trajectory!r}",
                name="trajectory",
            )
        if trajectory.robot.nq != model.nq or trajectory.robot.nv != model.nv:
            raise ConfigError(
                f"the trajectory is for an arm with nq = {trajectory.robot.nq}, but the model has "
                f"nq = {model.nq}",
                name="trajectory",
            )
        self._robot = model
        self._trajectory = trajectory
        self._control_period = (
            None if control_period is None else check.positive(control_period, "control_period")
        )
        self._postures: FloatArray | None = None
        self._desired = _DesiredCache(trajectory, self._desired_row)
        self._pin_model = model.model
        self._pin_data = self._pin_model.createData()
        self._nq_is_nv = model.nq == model.nv
        self.spec: ArmSpec | None = None
        self.front_end: FrontEndLaw | None = None
        self._law_size = 0

    def _attach_front_end(
        self, spec: ArmSpec | None, front_end: FrontEnd | None, bandwidth: float | None
    ) -> None:
        """Wrap the law in the front end ``spec`` needs (``front_end``: its options), with
        the designed observer ``bandwidth`` [Hz]; nothing without a spec."""
        if spec is None:
            if front_end is not None:
                raise ConfigError(
                    "front_end needs spec=, the ArmSpec it works for", name="front_end"
                )
            return
        from finemotion.controllers.design import design_observer_bandwidth

        options = FrontEnd() if front_end is None else front_end
        if bandwidth is None:
            bandwidth = design_observer_bandwidth(spec, self._robot)
        self.spec = spec
        self._law_size = self.law_init().size
        self.front_end = options.resolve(spec, self._robot, bandwidth, self.kept_directions)

    def kept_directions(self, q: FloatArray) -> FloatArray | None:
        """The rows ``A`` whose ``A tau`` the front end keeps when it shapes the command to
        the arm's limits (``None``: none, a plain clip); the fine-motion law keeps its
        constraint's acceleration."""
        return None

    @property
    def model(self) -> Robot:
        """The controller's belief about the arm."""
        return self._robot

    @property
    def trajectory(self) -> JointTrajectory:
        """The desired joint trajectory."""
        return self._trajectory

    @property
    def control_period(self) -> float | None:
        """The sampling period the gains were chosen for [s] (``None``: continuous)."""
        return self._control_period

    def loop_rates(self) -> dict[str, float]:
        """The rates of the law's linear loops near the reference, gain name -> [1/s].

        Used to check a sampling period (``T rate < 2`` for a held loop) or an
        integration step (``dt rate < 2.785`` for RK4). Empty by default.
        """
        return {}

    def trajectory_postures(self) -> FloatArray:
        """41 postures of the desired trajectory, evenly spread in time, shape (41, nq):
        where the gain design and the step checks evaluate the arm (computed once)."""
        if self._postures is None:
            from finemotion.controllers.design import trajectory_postures

            self._postures = trajectory_postures(self._trajectory)
        return self._postures

    def _damping_rate(self, Kd: FloatArray) -> float:
        """``max eig(M_hat^-1 diag(Kd))`` over the trajectory's postures [1/s]."""
        from finemotion.controllers.design import damping_loop_gain

        return damping_loop_gain(self._robot, Kd, 1.0, self.trajectory_postures())

    @property
    def constraint(self) -> Constraint | None:
        """The task's constraint, if the controller knows it (``None`` for the baselines)."""
        return None

    @property
    def num_parameters(self) -> int:
        """Size of ``theta_hat`` in the state (0 if the controller does not adapt)."""
        return 0

    def prepare(self, times: Iterable[float]) -> None:
        """Precompute the desired trajectory at the times a simulation will query."""
        self._desired.prepare(times)

    def _desired_row(self, samples: JointSamples, i: int) -> tuple[FloatArray, ...]:
        """What a step needs of the desired trajectory at sample ``i``: ``(q_d, v_d, a_d)``.

        Subclasses that precompute more (the fine-motion law's offsets) override it.
        """
        return samples.q[i], samples.v[i], samples.a[i]

    def law_init(self) -> FloatArray:
        """The law's state at the start of a run (every concrete controller has one)."""
        raise NotImplementedError(f"{type(self).__name__} defines no law_init")

    def law(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray
    ) -> tuple[Command, FloatArray]:
        """One evaluation of the control law on the state it is given: the command and
        ``dz/dt`` of the law's state (every concrete controller has one)."""
        raise NotImplementedError(f"{type(self).__name__} defines no law")

    def init(self) -> FloatArray:
        """The controller's state at the start of a run, ``z0``: the law's, then its front
        end's (with a spec)."""
        if self.front_end is None:
            return self.law_init()
        return np.concatenate((self.law_init(), self.front_end.initial_state()))

    def step(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray
    ) -> tuple[Command, FloatArray]:
        """One control step: the command and ``dz/dt``. Without a spec, the law on what it
        is given; with one, the law through its front end
        (Theory: [the front end][the-front-end]: the state estimated and predicted
        from what the arm reports, the command shaped to its limits).

        Args:
            t: time [s]; q: joint positions (nq,); v: joint velocities (nv,);
            z: the controller's state.
        """
        front_end = self.front_end
        if front_end is None:
            return self.law(t, q, v, z)
        return front_end.step(self.law, t, q, v, z, self._law_size, self.num_parameters)

    def theta_hat(self, z: FloatArray) -> FloatArray:
        """The parameter estimate the control law uses, from the state ``z``: (p,), or empty;
        from a stack of states (T, nz), the stack of estimates (T, p)."""
        return z[..., : self.num_parameters]

    def lyapunov(
        self,
        truth: Robot,
        q: FloatArray,
        S: FloatArray,
        tracking_error: FloatArray,
        theta_hat: FloatArray,
    ) -> FloatArray | None:
        """The law's Lyapunov function along a logged run, with the true arm, shape (T,).

        Args:
            truth: the plant's (true) arm.
            q: logged joint positions, shape (T, nq) [rad].
            S: logged sliding variables, shape (T, nv) [rad/s].
            tracking_error: the law's tracking error, shape (T, k).
            theta_hat: the parameter estimates in use, shape (T, p).

        Returns:
            ``V(t)``, or ``None`` for a law whose stability argument has none (the default).
        """
        return None

    def front_end_description(self) -> dict[str, Any]:
        """What a controller with a spec adds to its description: the spec's figures and what
        its front end chose, and why (nothing without a spec)."""
        if self.spec is None or self.front_end is None:
            return {}
        return {"spec": self.spec.describe(), "front_end": self.front_end.describe()}

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The controller's name, gains and options, for result files and reports."""

    def _error(self, q: FloatArray, q_d: FloatArray) -> FloatArray:
        """``q (-) q_d`` on the configuration space."""
        if self._nq_is_nv:
            return q - q_d
        import pinocchio as pin

        return pin.difference(self._pin_model, q_d, q)


def compiled_adaptation(
    Kd: FloatArray, Gamma: FloatArray, theta0: FloatArray, consistent: Any, robust: Any
) -> Any:
    """The adaptation both adaptive laws share, as the extension's ``Adaptation``: the
    gains, the estimate's start, the consistent projection (``None``: off) and the robust
    modification (``None``: off)."""
    out = STEP.Adaptation()
    out.Kd = Kd
    out.Gamma = Gamma
    out.theta0 = theta0
    out.consistent = consistent is not None
    out.consistency_inverse_period = 0.0 if consistent is None else consistent.inverse_period
    out.robust = robust is not None
    out.dead_zone = 0.0 if robust is None else robust.dead_zone
    out.leakage = 0.0 if robust is None else robust.leakage
    out.e_modification = robust is not None and robust.leakage_kind == "e"
    return out
