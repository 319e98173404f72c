"""The compiled step: when [`simulate`][finemotion.simulate] runs a loop in C++, and how.

The extension ``finemotion._step`` (``src/step.cpp``, built at install by scikit-build-core
with nanobind against the Pinocchio library of the ``pin`` wheel) runs the loops of
``finemotion.loop.run_sampled`` and of ``simulation``'s continuous RK4 operation by
operation, for

- the controllers [`FineMotionController`][finemotion.FineMotionController],
  [`SlotineLiController`][finemotion.SlotineLiController] and
  [`ComputedTorqueController`][finemotion.ComputedTorqueController], every option;
- every shipped stabilizer ([`KINDS`][finemotion.stabilizers.KINDS]);
- plane, sphere, cylinder and wave surfaces, and intersections of them;
- a [`FreePlant`][finemotion.FreePlant], alone or with a [`Push`][finemotion.Push];
- RK4, sampled or continuous (a progress bar fills when the compiled loop returns);
- under sampled control, the controller's front end ([`FrontEnd`][finemotion.FrontEnd], from
  its [`ArmSpec`][finemotion.ArmSpec]) and the arm's [`Hardware`][finemotion.Hardware]
  (every effect of [`HardwareLoop`][finemotion.hardware.HardwareLoop], its noises drawn in
  Python from the run's seeded generator, in the order the Python loop draws them), on arms
  whose joints have one angle each (no continuous joint).

Each class declares its compiled form next to its mathematics (``compiled()``: a typed struct
of the extension, or ``None``), and this module only asks for them: a class without one, or
a subclass that changed the law but not its compiled form, runs on the Python path, which is
the reference; the tests hold the two equal. The extension checks every size and value it
receives against the run's models, so that no state on the Python side can make it index out
of bounds. The extension is optional: without it (no C++ compiler at install, or a ``pin``
other than the one it was built against) every run takes the Python path, and
[`step_backend`][finemotion.step_backend] says why in one line.
"""

from __future__ import annotations

import logging
import multiprocessing
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from finemotion._extension import STEP as _STEP
from finemotion._extension import WHY as _WHY
from finemotion._validation import FloatArray
from finemotion.constraint import Constraint
from finemotion.controllers.controller import Controller
from finemotion.dynamics import indefinite_model_error
from finemotion.errors import (
    ConfigError,
    FinemotionError,
    SimulationDivergedError,
    SurfaceSingularityError,
)
from finemotion.hardware import HardwareLoop
from finemotion.plants.plant import Plant
from finemotion.surfaces import IntersectionSurface, Surface

__all__ = ["BACKENDS", "CompiledRun", "choose_backend", "compiled_run", "step_backend"]

BACKENDS = ("auto", "python", "compiled")
"""What [`simulate`][finemotion.simulate]'s ``backend`` accepts: the compiled step where it
applies (``"auto"``), the Python reference always, or the compiled step or an error."""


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


def _why_not(plant: Plant, controller: Controller) -> str:
    """Why the run has no compiled form: the part without one, named."""
    if plant.compiled() is None:
        return (
            f"the plant {type(plant).__name__} has no compiled step here (a FreePlant has one, "
            "alone or with a Push: an external force other than a Push has no compiled form)"
        )
    if controller.front_end is not None and controller.front_end.compiled() is None:
        return (
            "the controller's front end (spec=) has no compiled form on an arm with continuous "
            "joints: its run takes the Python path"
        )
    constraint = controller.constraint
    stabilizer = getattr(controller, "stabilizer", None)
    if constraint is not None and constraint.surface.compiled() is None:
        return f"the surface {type(constraint.surface).__name__} has no compiled form"
    if stabilizer is not None and stabilizer.compiled() is None:
        return f"the stabilizer {type(stabilizer).__name__} has no compiled form"
    return f"the controller {type(controller).__name__} has no compiled step"


# ---------------------------------------------------------------------- a run


@dataclass
class CompiledRun:
    """A run's loop in the extension: built once, then `run`. With ``devices`` (the run's
    hardware) its logs hold the sensing columns and the hardware's counts."""

    plant: Plant
    controller: Controller
    max_velocity: float
    kernel: Any
    devices: HardwareLoop | None = None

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
        """The loop: the logs as ``finemotion.loop.RunLog.stack`` gives them, and the error that
        ended the run (``None`` when it completed)."""
        trajectory = self.controller.trajectory
        if sampled:
            desired = trajectory.sample(times[::substeps])
        else:
            desired = trajectory.sample(np.concatenate([times, times[:-1] + 0.5 * h]))
        instants = desired.q.shape[0] if sampled else 0
        noise = np.zeros((0, 0)) if self.devices is None else self.devices.noises(instants)
        logs = self.kernel.run(
            times, q, v, z, h, substeps, sampled, desired.q, desired.v, desired.a, noise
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
    """The surfaces of one component each, in the order of the parts of ``compiled()``."""
    if isinstance(surface, IntersectionSurface):
        return [s for member in surface.surfaces for s in _flatten(member)]
    return [surface]


def compiled_run(
    plant: Plant,
    controller: Controller,
    *,
    integrator: str,
    hardware: HardwareLoop | None,
    max_velocity: float,
) -> tuple[CompiledRun | None, str]:
    """The compiled loop of this run (through ``hardware``, the run's chain of effects, if
    any), or ``None`` and why it takes the Python path."""
    if _STEP is None:
        note_python_path()
        return None, _WHY
    if integrator != "rk4":
        return None, f"the integrator {integrator!r} has no compiled step (only 'rk4')"
    plant_form = plant.compiled()
    law = controller.compiled()
    front = controller.front_end
    front_form = None if front is None else front.compiled()
    if plant_form is None or law is None or (front is not None and front_form is None):
        return None, _why_not(plant, controller)
    hardware_form = None if hardware is None else hardware.compiled()
    if hardware is not None and (hardware_form is None or hardware.model is not controller.model):
        return None, (
            "the hardware has no compiled form here (an arm with continuous joints, or an "
            "effect that is not finemotion.hardware's own)"
        )
    kernel = _STEP.Run(
        plant.robot.model,
        controller.model.model,
        plant_form,
        law,
        float(max_velocity),
        front_form,
        hardware_form,
    )
    return CompiledRun(plant, controller, float(max_velocity), kernel, hardware), ""


def choose_backend(
    backend: str,
    plant: Plant,
    controller: Controller,
    *,
    integrator: str,
    hardware: HardwareLoop | None,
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
    surface = [] if task is None else task.surface.compiled()
    if surface is None:
        return None
    robot = plant.robot
    out = _STEP.measure(robot.model, robot.tool_kinematics().frame_id, surface, q, v, q_desired)
    if out.pop("surface_failed"):
        return None
    if task is not None:
        out["G"] = out["G"].reshape(-1, task.dim, 3)
    return dict(out)
