"""The base of the constraint stabilizers: ``u_cs`` such that ``phi_dd = u_cs`` (paper §5),
and the registry of their kinds."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from finemotion._validation import FloatArray

__all__ = ["KINDS", "Stabilizer"]

KINDS: dict[str, type[Stabilizer]] = {}
"""Every stabilizer by kind, in the order they are defined: the one table that the study files'
schema (its kinds, keys and defaults), the study factory and the compiled step read."""


class Stabilizer(ABC):
    """A law ``u_cs(phi, phi_dot, state)`` that pulls ``phi`` back to zero (eq. 26).

    The controller's multiplier makes its model obey ``phi_dd = u_cs``; because the model
    is wrong, ``phi`` drifts, and ``u_cs`` is what brings it back. A stabilizer may keep
    an internal state (an integral), integrated by the simulation with the rest of the
    controller's state.

    A stabilizer is a description: frozen once built (every concrete class is an
    immutable dataclass; assigning to a field raises
    [`ImmutableError`][finemotion.errors.ImmutableError]). What it derives from its
    parameters (a boundary layer, an inverse period) is derived once, at construction.

    A concrete class declares, next to its law:

    - ``kind``: its name in study files, result files and the registry `KINDS`;
    - ``study_keys``: its parameters as a study file gives them, each with the schema's type
      of value and its default;
    - [`compiled`][finemotion.Stabilizer.compiled]: its compiled form, the struct of the
      extension that runs the same law in the compiled step.

    A subclass that overrides `evaluate` but not `compiled` has no compiled form (its
    runs take the Python path), so that the compiled step never runs a law it does not
    know.
    """

    kind: ClassVar[str]
    """The stabilizer's name (``describe()["name"]``, a study file's ``[stabilizer] kind``)."""

    study_keys: ClassVar[Mapping[str, tuple[str, Any]]] = {}
    """The ``[stabilizer]`` keys of this kind: key -> (the schema's type of value, default)."""

    state_size: int = 0
    """Size of the stabilizer's state per constraint component."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "evaluate" in cls.__dict__ and "compiled" not in cls.__dict__:
            cls.compiled = Stabilizer.compiled  # type: ignore[method-assign]
        kind = cls.__dict__.get("kind")
        if isinstance(kind, str):
            if kind in KINDS and KINDS[kind].__qualname__ != cls.__qualname__:
                raise TypeError(f"the stabilizer kind {kind!r} is taken by {KINDS[kind].__name__}")
            KINDS[kind] = cls

    @abstractmethod
    def evaluate(
        self, phi: FloatArray, phi_dot: FloatArray, state: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """``u_cs`` (m,) [m/s^2] and the state's time derivative (``state_size * m``,)."""

    def initial_state(self, m: int) -> FloatArray:
        """The state at the start of a run, zeros."""
        return np.zeros(self.state_size * m)

    def rate(self) -> float:
        """The fastest rate of the law's linear part [1/s], for step-size checks (0: none)."""
        return 0.0

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """The stabilizer's name and parameters, for result files and reports."""

    def compiled(self) -> Any:
        """The law's compiled form, a struct of the extension ``finemotion._step`` built from
        the same parameters, or ``None`` when it has none (or the extension is not built)."""
        return None

    @classmethod
    def from_study(cls, values: Mapping[str, Any], period: float | None) -> Stabilizer:
        """The stabilizer a study file's ``[stabilizer]`` table describes: ``values`` holds
        every key of `study_keys`; ``period`` is the control period (``None``: continuous)."""
        return cls(**{key: values[key] for key in cls.study_keys})
