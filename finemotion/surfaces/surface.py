"""The base of every surface: ``Theta: R^3 -> R^m`` with its derivatives (paper §2)."""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from finemotion import _validation as check
from finemotion._validation import FloatArray
from finemotion.errors import ImmutableError

__all__ = ["Surface"]


class Surface(ABC):
    """A smooth (C^2) description of an object's surface in Cartesian space.

    ``Theta(x) > 0`` in free space, ``= 0`` on the object's surface, ``< 0`` inside it;
    ``m`` components describe an intersection (``m = 2``: a line,
    ``m = 3``: a point). The growth surface at clearance ``delta`` is
    ``Theta(x) = delta``.

    Subclasses implement [`evaluate`][finemotion.Surface.evaluate], which returns the value,
    gradient and
    Hessians together; the public methods check ``x`` and split the result.

    A surface is a description: once built it never changes (assigning to any attribute
    raises [`ImmutableError`][finemotion.errors.ImmutableError]; build a new surface
    instead). A concrete class declares its compiled form next to its mathematics,
    [`compiled`][finemotion.Surface.compiled]; a subclass that overrides `evaluate` or
    `evaluate_rate` but not `compiled` has none, so that the compiled step never evaluates
    a surface it does not know.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        own = cls.__dict__
        if ("evaluate" in own or "evaluate_rate" in own) and "compiled" not in own:
            cls.compiled = Surface.compiled  # type: ignore[method-assign]
        init = own.get("__init__")
        if init is None:
            return

        @functools.wraps(init)
        def sealed(self: Surface, *args: Any, **kw: Any) -> None:
            init(self, *args, **kw)
            if type(self).__init__ is sealed:  # the outermost constructor has finished
                object.__setattr__(self, "_sealed", True)

        cls.__init__ = sealed  # type: ignore[method-assign, assignment]

    def __setattr__(self, name: str, value: Any) -> None:
        if self.__dict__.get("_sealed"):
            owner = type(self).__name__
            raise ImmutableError(
                f"{owner}.{name} cannot change after it is built: a surface is a description; "
                f"build a new {owner}",
                owner=owner,
                name=name,
                value=value,
            )
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        self.__setattr__(name, None)  # refused once built, like an assignment
        object.__delattr__(self, name)

    def compiled(self) -> list[Any] | None:
        """The surface's compiled form: its components as structs of the extension
        ``finemotion._step`` (one per component, built from the same parameters), or
        ``None`` when it has none (or the extension is not built)."""
        return None

    @property
    @abstractmethod
    def dim(self) -> int:
        """``m``, the number of scalar constraints."""

    @abstractmethod
    def evaluate(self, x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Value (m,), gradient (m, 3) and Hessians (m, 3, 3) at ``x`` (no argument checks).

        This is the hot-path entry used by [`Constraint`][finemotion.Constraint].
        """

    def evaluate_rate(
        self, x: FloatArray, xdot: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Value (m,), gradient (m, 3) and ``Hess @ xdot`` (m, 3) (no argument checks).

        What the constraint's drift and ``Jdot_phi`` need; concrete surfaces override it
        with a cheaper closed form.
        """
        value, gradient, hessian = self.evaluate(x)
        return value, gradient, hessian @ xdot

    def value(self, x: ArrayLike) -> FloatArray:
        """``Theta(x)``, shape (m,) [m for signed distances].

        Args:
            x: a Cartesian point, shape (3,) [m].
        """
        return self.evaluate(check.vector(x, 3, "x"))[0]

    def gradient(self, x: ArrayLike) -> FloatArray:
        """``dTheta/dx``, shape (m, 3)."""
        return self.evaluate(check.vector(x, 3, "x"))[1]

    def hessian(self, x: ArrayLike) -> FloatArray:
        """``d^2 Theta/dx^2`` per component, shape (m, 3, 3) [1/m]."""
        return self.evaluate(check.vector(x, 3, "x"))[2]

    def clearance(self, x: ArrayLike) -> FloatArray:
        """Signed distance from ``x`` to the object's surface, shape (m,) [m].

        Exact for planes, spheres and cylinders (where ``Theta`` is the signed
        distance); first order, ``Theta / |grad Theta|``, for other surfaces.
        """
        value, gradient, _ = self.evaluate(check.vector(x, 3, "x"))
        return value / np.linalg.norm(gradient, axis=1)
