"""The distributions of a campaign's ``[vary]`` entries: how each drawn value is drawn, and
whether every value it can draw is one its key allows."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from finemotion._validation import short
from finemotion.studies.sections import DERIVED_CHECKS, SECTIONS
from finemotion.studies.values import (
    CHECKS,
    MAX_SIZE,
    NORMAL_SPAN,
    copy_plain,
    fail,
    integer,
    number,
    vector,
)

__all__ = ["DISTRIBUTIONS", "Distribution"]

DISTRIBUTIONS = ("uniform", "normal", "choice", "direction")
"""The distributions of a ``[vary]`` entry."""


@dataclass(frozen=True)
class Distribution:
    """One ``[vary]`` entry: a dotted key and the law its value is drawn from."""

    key: str
    kind: str
    params: Any
    size: int | str | None

    def draw(self, rng: np.random.Generator, links: int) -> Any:
        """One value (``links``: the size of ``size = "links"`` draws)."""
        size = links if self.size == "links" else self.size
        if self.kind in ("uniform", "normal"):
            a, b = self.params
            count = 1 if size is None else int(size)
            draw = rng.uniform if self.kind == "uniform" else rng.normal
            value = [float(x) for x in draw(a, b, count)]
            return value[0] if size is None else value
        if self.kind == "choice":
            return copy_plain(self.params[int(rng.integers(len(self.params)))])
        if self.params == "sphere":
            u = rng.standard_normal(3)
            return (u / np.linalg.norm(u)).tolist()
        a, b = (np.asarray(v, dtype=float) for v in self.params)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        return (math.cos(angle) * a + math.sin(angle) * b).tolist()

    def spec(self) -> dict[str, Any]:
        """The entry as written."""
        out: dict[str, Any] = {self.kind: self.params}
        if self.size is not None:
            out["size"] = self.size
        return out


def is_distribution(value: Any) -> bool:
    """A ``[vary]`` table is an entry unless it only holds tables (TOML's nested keys)."""
    return isinstance(value, dict) and (
        any(k in DISTRIBUTIONS for k in value)
        or not all(isinstance(v, dict) for v in value.values())
    )


def parse_distribution(where: str, key: str, spec: Any) -> Distribution:
    if not isinstance(spec, dict):
        raise fail(
            where,
            f"[vary] '{key}' must be a table such as {{ uniform = [0.7, 1.3] }}, got {short(spec)}",
            key,
            spec,
        )
    kinds = [k for k in spec if k in DISTRIBUTIONS]
    unknown = [k for k in spec if k not in (*DISTRIBUTIONS, "size")]
    if len(kinds) != 1 or unknown:
        raise fail(
            where,
            f"[vary] '{key}' needs exactly one of {', '.join(DISTRIBUTIONS)} (and optionally "
            f"'size'), got {sorted(spec)}",
            key,
            spec,
        )
    kind = kinds[0]
    params = spec[kind]
    size = spec.get("size")
    if size is not None and not (size == "links" or (integer(size) and 1 <= size <= MAX_SIZE)):
        raise fail(
            where, f"[vary] '{key}' size must be 'links' or an integer 1..{MAX_SIZE}", key, size
        )
    numbers = isinstance(params, list) and all(number(x) for x in params)
    if kind == "uniform" and not (numbers and len(params) == 2 and params[0] <= params[1]):
        raise fail(where, f"[vary] '{key}' uniform needs [low, high], got {short(params)}", key)
    if kind == "normal" and not (numbers and len(params) == 2 and params[1] >= 0):
        raise fail(where, f"[vary] '{key}' normal needs [mean, std >= 0], got {short(params)}", key)
    if kind == "choice" and not (isinstance(params, list) and params):
        raise fail(where, f"[vary] '{key}' choice needs a non-empty list, got {short(params)}", key)
    if kind == "direction":
        planar = isinstance(params, list) and len(params) == 2 and all(vector(3)(v) for v in params)
        if params != "sphere" and not planar:
            raise fail(
                where,
                f"[vary] '{key}' direction needs \"sphere\" or two orthonormal vectors "
                f"[[ux, uy, uz], [vx, vy, vz]] spanning a plane, got {short(params)}",
                key,
            )
        if planar:
            a, b = (np.asarray(v, dtype=float) for v in params)
            if not np.allclose([a @ a, b @ b, a @ b], [1.0, 1.0, 0.0], atol=1e-9):
                raise fail(where, f"[vary] '{key}' direction vectors must be orthonormal", key)
    if kind in ("choice", "direction") and size is not None:
        raise fail(where, f"[vary] '{key}' {kind} takes no 'size'", key, size)
    return Distribution(key, kind, copy_plain(params), size)


def support_problem(d: Distribution, links: int | None) -> str | None:
    """A key no scenario has, or a value ``d`` can draw that its key refuses, in words, or
    ``None`` (the range of a draw of ``size = "links"`` is left for when ``links``, the
    arm's moving bodies, is known: not ``None``)."""
    check = DERIVED_CHECKS.get(d.key)
    section, _, leaf = d.key.rpartition(".")
    where = "the top level" if not section else f"[{section}]"
    if check is None:
        if section not in SECTIONS:
            return (
                f"[vary] '{d.key}': unknown section [{section}]; sections are "
                f"{sorted(s for s in SECTIONS if s)}"
            )
        entry = SECTIONS[section].get(leaf)
        if entry is None:
            return (
                f"[vary] '{d.key}': unknown key '{leaf}' in {where}; allowed: "
                f"{', '.join(sorted(SECTIONS[section]))}"
            )
        check = entry[0]
    if d.size == "links" and links is None:
        return None
    test, allowed = CHECKS[check]
    size = links if d.size == "links" else d.size
    if d.kind in ("uniform", "normal"):
        low, high = (float(x) for x in d.params)
        if d.kind == "normal":
            low, high = low - NORMAL_SPAN * high, low + NORMAL_SPAN * high
        candidates: list[Any] = [x if size is None else [x] * int(size) for x in (low, high)]
    elif d.kind == "choice":
        candidates = list(d.params)
    else:
        candidates = [[1.0, 0.0, 0.0] if d.params == "sphere" else list(d.params[0])]
    for value in candidates:
        if not test(value):
            span = " (a normal is checked over mean +- 6 std)" if d.kind == "normal" else ""
            return (
                f"[vary] '{d.key}' = {short(d.spec())} can draw {short(value)}{span}, which "
                f"{where} key '{leaf}' refuses: it must be {allowed}"
            )
    return None
