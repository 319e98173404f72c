"""The compiled step: when [`simulate`][finemotion.simulate] runs a loop in C++, and how.

The extension ``finemotion._step`` (``src/step.cpp``, built at install by scikit-build-core
with nanobind against the Pinocchio library of the ``pin`` wheel) runs the loops of
``simulation._Loop.run_sampled`` and ``run_continuous`` operation by operation, for

- the controllers [`FineMotionController`][finemotion.FineMotionController],
  [`SlotineLiController`][finemotion.SlotineLiController] and
  [`ComputedTorqueController`][finemotion.ComputedTorqueController], every option;
- the five shipped stabilizers;
- plane, sphere, cylinder and wave surfaces, and intersections of them;
- a [`FreePlant`][finemotion.FreePlant], alone or with a [`Push`][finemotion.Push];
- RK4, sampled or continuous, without [`Hardware`][finemotion.Hardware] (a progress bar
  fills when the compiled loop returns).

Everything else runs on the Python path, which is the reference: the tests hold the two
equal. The extension is optional: without it (no C++ compiler at install, or a ``pin``
other than the one it was built against) every run takes the Python path, and
[`step_backend`][finemotion.step_backend] says why in one line.
"""

from __future__ import annotations

import importlib
import logging
import math
import multiprocessing
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.controllers.computed_torque import ComputedTorqueController
from finemotion.controllers.controller import Controller
from finemotion.controllers.fine_motion import FineMotionController
from finemotion.controllers.slotine_li import SlotineLiController
from finemotion.dynamics import indefinite_model_error
from finemotion.errors import (
    ConfigError,
    FinemotionError,
    SimulationDivergedError,
    SurfaceSingularityError,
)
from finemotion.plants.free import FreePlant, Push
from finemotion.plants.plant import Plant
from finemotion.stabilizers import (
    BaumgarteStabilizer,
    NoStabilizer,
    PIDStabilizer,
    SampledSlidingModeStabilizer,
    SlidingModeStabilizer,
)
from finemotion.surfaces import (
    CylinderSurface,
    IntersectionSurface,
    PlaneSurface,
    SphereSurface,
    Surface,
    WaveSurface,
)

__all__ = ["BACKENDS", "CompiledRun", "choose_backend", "compiled_run", "step_backend"]

BACKENDS = ("auto", "python", "compiled")
"""What [`simulate`][finemotion.simulate]'s ``backend`` accepts: the compiled step where it
applies (``"auto"``), the Python reference always, or the compiled step or an error."""


def _load() -> tuple[Any, str]:
    """The extension module and ``""``, or ``None`` and why it cannot be used."""
    import pinocchio as pin  # loads the Pinocchio and Boost libraries the extension links

    try:
        _step = importlib.import_module("finemotion._step")
    except ModuleNotFoundError as error:
        if error.name != "finemotion._step":
            raise
        return (
            None,
            "the compiled step is not built (finemotion was installed without a C++ compiler)",
        )
    except ImportError as error:
        return None, f"the compiled step does not load ({error})"
    if pin.__version__ != _step.PINOCCHIO_VERSION:
        return None, (
            f"the compiled step was built against Pinocchio {_step.PINOCCHIO_VERSION}, "
            f"this is {pin.__version__}: reinstall finemotion"
        )
    return _step, ""


_STEP, _WHY = _load()


_noted = False


def note_python_path() -> None:
    """Say once, on the ``finemotion`` logger, that runs take the Python path, and why.

    Only the main process says it: the workers of a campaign stay quiet (the command or
    [`run_study`][finemotion.studies.run_study] that started them has said it).
    """
    global _noted
    if _noted or _STEP is not None or multiprocessing.parent_process() is not None:
        return
    _noted = True
    logging.getLogger(__name__).warning("runs take the Python path: %s", _WHY)


def step_backend() -> str:
    """One line: whether runs can use the compiled step, or why they run on Python.

    Examples:
        >>> import finemotion as fm
        >>> fm.step_backend().split(":")[0] in ("compiled", "python")
        True
    """
    if _STEP is None:
        return f"python: {_WHY}"
    return f"compiled: finemotion._step, on Pinocchio {_STEP.PINOCCHIO_VERSION}"


# ---------------------------------------------------------------------- what it covers

_STABILIZERS = (
    NoStabilizer,
    BaumgarteStabilizer,
    PIDStabilizer,
    SlidingModeStabilizer,
    SampledSlidingModeStabilizer,
)


def _surface_spec(surface: Surface) -> list[dict[str, Any]] | None:
    """The surface's components for the extension, or ``None`` if it has no compiled form."""
    if type(surface) is PlaneSurface:
        return [{"kind": "plane", "point": surface.point, "normal": surface.normal}]
    if type(surface) is SphereSurface:
        return [{"kind": "sphere", "center": surface.center, "radius": surface.radius}]
    if type(surface) is CylinderSurface:
        axis = surface.axis
        return [
            {
                "kind": "cylinder",
                "point": surface.point,
                "radius": surface.radius,
                "projector": np.eye(3) - np.outer(axis, axis),
            }
        ]
    if type(surface) is WaveSurface:
        return [
            {
                "kind": "wave",
                "amplitude": surface.amplitude,
                "kx": 2.0 * math.pi / surface.wavelength_x,
                "ky": 2.0 * math.pi / surface.wavelength_y,
                "height": surface.height,
            }
        ]
    if type(surface) is IntersectionSurface:
        parts: list[dict[str, Any]] = []
        for member in surface.surfaces:
            spec = _surface_spec(member)
            if spec is None:
                return None
            parts.extend(spec)
        return parts
    return None


def _controller_spec(controller: Controller) -> tuple[dict[str, Any] | None, str]:
    """What the extension needs of the law, or ``None`` and why it is not covered."""
    kind = type(controller)
    model = controller.model
    spec: dict[str, Any] = {"p": controller.num_parameters, "nz": controller.init().size}
    if type(controller) is ComputedTorqueController:
        gains = controller.config
        spec |= {
            "controller": "computed_torque",
            "m": 0,
            "Kp": gains.Kp,
            "Kv": gains.Kv,
            "damping": np.array(model.model.damping),
        }
        return spec, ""
    if kind not in (FineMotionController, SlotineLiController):
        return None, f"the controller {kind.__name__} has no compiled step"
    controller = cast(FineMotionController | SlotineLiController, controller)
    consistent, robust = controller._consistent, controller._robust
    spec |= {
        "Kd": controller.config.Kd,
        "Gamma": controller.config.Gamma,
        "theta0": controller._theta0,
        "consistent": consistent is not None,
        "consistency_inverse_period": 0.0 if consistent is None else consistent.inverse_period,
        "robust": robust is not None,
        "dead_zone": 0.0 if robust is None else robust.dead_zone,
        "leakage": 0.0 if robust is None else robust.leakage,
        "leakage_kind": "sigma" if robust is None else robust.leakage_kind,
    }
    if isinstance(controller, SlotineLiController):
        spec |= {"controller": "slotine_li", "m": 0, "Lambda": controller.config.Lambda}
        return spec, ""
    constraint = controller.constraint
    surface = _surface_spec(constraint.surface)
    if surface is None:
        return None, f"the surface {type(constraint.surface).__name__} has no compiled form"
    stabilizer = controller.stabilizer
    if type(stabilizer) not in _STABILIZERS:
        return None, f"the stabilizer {type(stabilizer).__name__} has no compiled form"
    c = controller.config
    spec |= {
        "controller": "fine_motion",
        "m": constraint.dim,
        "alpha": c.alpha,
        "lambda_d": c.lambda_d,
        "q1": [int(i) for i in constraint.q1_indices],
        "q2": [int(i) for i in constraint.q2_indices],
        "adapts": controller._adapts,
        "estimate": controller._estimate,
        "damping0": controller._damping0,
        "stabilizer": stabilizer.describe(),
        "surface": surface,
        "delta": constraint.delta,
        "max_condition": constraint.max_condition,
        "controller_frame": model.tool_kinematics().frame_id,
    }
    return spec, ""


def _plant_spec(plant: Plant) -> tuple[dict[str, Any] | None, str]:
    if type(plant) is not FreePlant:
        return None, f"the plant {type(plant).__name__} has no compiled step"
    force = plant._force
    if force is not None and type(force) is not Push:
        return None, "an external force other than a Push has no compiled form"
    spec: dict[str, Any] = {
        "plant_damping": np.array(plant.robot.model.damping),
        "push": force is not None,
    }
    if isinstance(force, Push):
        spec |= {
            "push_force": force.force,
            "push_start": force.start,
            "push_end": force.end,
            "plant_frame": plant.robot.tool_kinematics().frame_id,
        }
    return spec, ""


# ---------------------------------------------------------------------- a run


@dataclass
class CompiledRun:
    """A run's loop in the extension: built once, then `run`."""

    plant: Plant
    controller: Controller
    max_velocity: float
    kernel: Any

    def step(
        self, q: FloatArray, v: FloatArray, z: FloatArray, desired: tuple[FloatArray, ...]
    ) -> tuple[Any, ...]:
        """One control step at ``(q, v, z)`` with the desired ``(q_d, v_d, a_d)``:
        ``(tau, lambda_hat, u_cs, S, tracking_error, condition_number, z_dot)``."""
        return self.kernel.step(q, v, z, *desired)

    def advance(
        self, t: float, q: FloatArray, v: FloatArray, tau: FloatArray, h: float
    ) -> tuple[FloatArray, FloatArray]:
        """One plant step under the held ``tau``: ``(q, v)`` at ``t + h``."""
        q_next, v_next = self.kernel.advance(t, q, v, tau, h)
        return q_next, v_next

    def run(
        self,
        times: FloatArray,
        q: FloatArray,
        v: FloatArray,
        z: FloatArray,
        h: float,
        substeps: int,
        sampled: bool,
    ) -> tuple[dict[str, FloatArray], FinemotionError | None]:
        """The loop: the logs as ``simulation._Log.stack`` gives them, and the error that
        ended the run (``None`` when it completed)."""
        trajectory = self.controller.trajectory
        if sampled:
            desired = trajectory.sample(times[::substeps])
        else:
            desired = trajectory.sample(np.concatenate([times, times[:-1] + 0.5 * h]))
        logs = self.kernel.run(
            times, q, v, z, h, substeps, sampled, desired.q, desired.v, desired.a
        )
        error = self._error(logs.pop("error"))
        n = logs["t"].size
        logs["plant_lam"] = np.zeros((n, self.plant.multiplier_size))
        logs["contact"] = np.zeros((n, 3))
        return logs, error

    def _error(self, found: dict[str, Any] | None) -> FinemotionError | None:
        """The Python error of what stopped the loop, with the Python path's message."""
        if found is None:
            return None
        kind = found["kind"]
        if kind == "diverged":
            return SimulationDivergedError.joint_speed(
                float(found["time"]), float(found["value"]), self.max_velocity
            )
        if kind == "indefinite":
            return indefinite_model_error(np.array(found["q"]), np.array(found["pivots"]))
        # Only the fine-motion law stops for its constraint: singular, or no surface gradient.
        constraint = cast(Constraint, self.controller.constraint)
        if kind == "singular":
            return constraint.singular_error(np.array(found["q"]), float(found["value"]))
        member = _flatten(constraint.surface)[int(found["component"])]
        return SurfaceSingularityError(member, np.array(found["x"]), str(found["reason"]))


def _flatten(surface: Surface) -> list[Surface]:
    """The surfaces of one component each, in the order of ``_surface_spec``'s parts."""
    if isinstance(surface, IntersectionSurface):
        return [s for member in surface.surfaces for s in _flatten(member)]
    return [surface]


def compiled_run(
    plant: Plant,
    controller: Controller,
    *,
    integrator: str,
    hardware: object,
    max_velocity: float,
) -> tuple[CompiledRun | None, str]:
    """The compiled loop of this run, or ``None`` and why it takes the Python path."""
    if _STEP is None:
        note_python_path()
        return None, _WHY
    if integrator != "rk4":
        return None, f"the integrator {integrator!r} has no compiled step (only 'rk4')"
    if hardware is not None:
        return None, "a run through Hardware has no compiled step"
    plant_spec, why = _plant_spec(plant)
    if plant_spec is None:
        return None, why
    spec, why = _controller_spec(controller)
    if spec is None:
        return None, why
    spec |= plant_spec
    spec["max_velocity"] = float(max_velocity)
    kernel = _STEP.Run(plant.robot.model, controller.model.model, spec)
    return CompiledRun(plant, controller, float(max_velocity), kernel), ""


def choose_backend(
    backend: str,
    plant: Plant,
    controller: Controller,
    *,
    integrator: str,
    hardware: object,
    max_velocity: float,
) -> CompiledRun | None:
    """The compiled loop that ``backend`` (one of `BACKENDS`) gives this run, or ``None`` for
    the Python path.

    Raises:
        ConfigError: an unknown backend, or ``"compiled"`` for a run it does not cover
            (the message says why).
    """
    if backend not in BACKENDS:
        raise ConfigError(
            f"backend must be one of {BACKENDS}, got {backend!r}", name="backend", value=backend
        )
    if backend == "python":
        return None
    compiled, why = compiled_run(
        plant, controller, integrator=integrator, hardware=hardware, max_velocity=max_velocity
    )
    if compiled is None and backend == "compiled":
        raise ConfigError(
            f"backend='compiled' does not apply to this run: {why}", name="backend", value=backend
        )
    return compiled


def measure(
    plant: Plant, task: Constraint | None, q: FloatArray, v: FloatArray, q_desired: FloatArray
) -> dict[str, FloatArray] | None:
    """The tool point along a run (``x``, ``xdot``, ``x_desired``) and the task's surface
    there (``theta``, ``G``), or ``None`` when the extension cannot compute them."""
    if _STEP is None:
        return None
    surface = [] if task is None else _surface_spec(task.surface)
    if surface is None:
        return None
    robot = plant.robot
    out = _STEP.measure(robot.model, robot.tool_kinematics().frame_id, surface, q, v, q_desired)
    if out.pop("surface_failed"):
        return None
    if task is not None:
        out["G"] = out["G"].reshape(-1, task.dim, 3)
    return dict(out)
