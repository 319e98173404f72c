"""Frozen configurations whose assignment says what to do instead (private).

A frozen dataclass already refuses ``obj.field = value``, with a
``dataclasses.FrozenInstanceError`` that only says "cannot assign to field". `immutable` puts
over it a refusal that names the class, the field and the remedy::

    @immutable
    @dataclass(frozen=True, kw_only=True)
    class Hardware:
        delay_periods: int = 0

    Hardware().delay_periods = 2
    # ImmutableError: Hardware.delay_periods cannot change after it is built: build a new
    # one, e.g. dataclasses.replace(obj, delay_periods=2)

Use it above ``@dataclass(frozen=True, ...)`` (any other dataclass options: positional
fields, ``eq``, ``order``), on every concrete class (a subclass decorated by ``@dataclass``
alone gets the plain dataclass refusal back). ``__post_init__`` normalises its fields with
``object.__setattr__(self, "field", value)``, as for any frozen dataclass;
``dataclasses.replace``, ``copy`` and ``pickle`` work as before. Type checkers see a plain
frozen dataclass.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NoReturn, TypeVar

from finemotion._validation import short
from finemotion.errors import ImmutableError

__all__ = ["immutable"]

T = TypeVar("T", bound=type)


def _refusal(obj: object, name: str, value: object, *, deleting: bool) -> ImmutableError:
    owner = type(obj).__name__
    fields = [f.name for f in dataclasses.fields(obj)]  # type: ignore[arg-type]
    example = f"{name}=..." if deleting else f"{name}={short(value)}"
    if name not in fields:
        example = f"{fields[0]}=..." if fields else "..."
        return ImmutableError(
            f"{owner} has no field {name!r} and cannot change after it is built "
            f"(its fields: {', '.join(fields) or 'none'}): build a new one, e.g. "
            f"dataclasses.replace(obj, {example})",
            owner=owner,
            name=name,
            value=value,
        )
    verb = "cannot be deleted" if deleting else "cannot change"
    return ImmutableError(
        f"{owner}.{name} {verb} after it is built: build a new one, e.g. "
        f"dataclasses.replace(obj, {example})",
        owner=owner,
        name=name,
        value=value,
    )


def _setattr(self: object, name: str, value: Any) -> NoReturn:
    raise _refusal(self, name, value, deleting=False)


def _delattr(self: object, name: str) -> NoReturn:
    raise _refusal(self, name, None, deleting=True)


def immutable(cls: T) -> T:
    """``cls``, a frozen dataclass, whose ``obj.field = value`` and ``del obj.field`` raise
    an [`ImmutableError`][finemotion.errors.ImmutableError] that names the class and the field
    and says to build a new object with ``dataclasses.replace``.

    Raises:
        TypeError: ``cls`` is not a frozen dataclass (decorate it with
            ``@dataclass(frozen=True)`` first, below this decorator).
    """
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen:
        raise TypeError(
            f"@immutable needs a frozen dataclass, got {cls.__name__}: put "
            "@dataclass(frozen=True, ...) below @immutable"
        )
    cls.__setattr__ = _setattr  # type: ignore[assignment]
    cls.__delattr__ = _delattr  # type: ignore[assignment]
    return cls
