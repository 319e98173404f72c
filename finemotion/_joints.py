"""Joint by joint facts of a Pinocchio model: kinds, position limits, spread postures (private).

Pinocchio stores every joint's coordinates at ``idx_q : idx_q + nq``. A revolute joint
(``RX``, ``RY``, ``RZ``, unaligned) has one angle [rad]; a continuous joint (``RUBX`` ...,
nq = 2, nv = 1) stores ``(cos, sin)`` of its angle, whose entries of
``lowerPositionLimit`` / ``upperPositionLimit`` are not limits at all; a prismatic
joint has one length [m]. Only joints with one coordinate (revolute, prismatic,
helical) have position limits here; continuous and multi-coordinate joints have none.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from finemotion._validation import FloatArray

__all__ = ["JointLimits", "joint_kind", "spread_configurations"]

_TWO_PI = 2.0 * math.pi

LIMIT_TOLERANCE = 1e-9
"""How far past a limit a joint may be and still count as within it [rad or m]."""


def joint_kind(model: pin.Model, joint: int) -> str:
    """``'revolute'``, ``'continuous'``, ``'prismatic'``, ``'helical'``, ``'rotation'``
    (spherical, universal: a rotation about the joint's origin) or ``'other'``."""
    jm = model.joints[joint]
    name, nq, nv = jm.shortname(), jm.nq, jm.nv
    if nq == 2 and nv == 1:
        return "continuous"
    if nq == 1 and name.startswith("JointModelR"):
        return "revolute"
    if nq == 1 and name.startswith("JointModelP"):
        return "prismatic"
    if nq == 1 and name.startswith("JointModelH"):
        return "helical"
    if name.startswith(("JointModelSpherical", "JointModelUniversal")):
        return "rotation"
    return "other"


class JointLimits:
    """The finite position limits of a model's one-coordinate joints, joint by joint.

    A revolute joint's angles ``q + 2 pi k`` (``k`` whole turns) are one posture, so it
    is within its limits when one of them is; a prismatic or helical joint's only when
    ``q`` itself is. Arrays run over the limited joints, in model order.

    Args:
        model: the Pinocchio model.

    Attributes:
        names: the limited joints' names.
        index: their coordinates in ``q`` (``idx_q``).
        lower: their lower limits [rad or m] (``-inf`` when one side has none).
        upper: their upper limits [rad or m].
        periodic: which are revolute.
    """

    def __init__(self, model: pin.Model) -> None:
        names, index, lower, upper, periodic = [], [], [], [], []
        for j in range(1, model.njoints):
            kind = joint_kind(model, j)
            if kind not in ("revolute", "prismatic", "helical"):
                continue
            i = model.joints[j].idx_q
            lo, up = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
            if math.isfinite(lo) or math.isfinite(up):
                names.append(model.names[j])
                index.append(i)
                lower.append(lo)
                upper.append(up)
                periodic.append(kind == "revolute")
        self.names: tuple[str, ...] = tuple(names)
        self.index = np.array(index, dtype=int)
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        self.periodic = np.array(periodic, dtype=bool)

    def turns(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per limited joint, the range ``[k_min, k_max]`` of whole turns ``k`` that put
        ``q + 2 pi k`` within the limits (``k = 0`` alone for a joint that is not
        periodic); empty where ``k_min > k_max``; infinite ends stay infinite."""
        value = q[self.index]
        lower, upper = self.lower - LIMIT_TOLERANCE, self.upper + LIMIT_TOLERANCE
        inside = (lower <= value) & (value <= upper)
        with np.errstate(invalid="ignore"):
            k_min = np.where(self.periodic, np.ceil((lower - value) / _TWO_PI), ~inside)
            k_max = np.where(self.periodic, np.floor((upper - value) / _TWO_PI), 0.0)
        return k_min.astype(float), k_max

    def wrapped(self, q: FloatArray, reference: FloatArray) -> FloatArray:
        """``q`` with each revolute angle moved by whole turns into its limits, to the
        equivalent nearest ``reference``'s angle; angles with no equivalent within the
        limits stay as they are (`violation` finds them)."""
        k_min, k_max = self.turns(q)
        ideal = np.round((reference[self.index] - q[self.index]) / _TWO_PI)
        k = np.where(self.periodic & (k_min <= k_max), np.clip(ideal, k_min, k_max), 0.0)
        out = q.copy()
        out[self.index] += _TWO_PI * k
        return out

    def clamped(self, q: FloatArray) -> FloatArray:
        """``q`` with every limited coordinate clipped into its limits."""
        out = np.array(q)
        out[self.index] = np.clip(out[self.index], self.lower, self.upper)
        return out

    def violation(self, q: FloatArray) -> int | None:
        """The first limited joint (its position in `names`) whose coordinate in
        ``q`` lies outside its limits, or ``None``."""
        value = q[self.index]
        outside = (value < self.lower - LIMIT_TOLERANCE) | (value > self.upper + LIMIT_TOLERANCE)
        hits = np.flatnonzero(outside)
        return int(hits[0]) if hits.size else None

    def describe(self, joint: int, value: float) -> str:
        """``joint 'name' (q = value, limits [lower, upper])`` for limited joint ``joint``."""
        return (
            f"joint '{self.names[joint]}' (q = {value:.6g}, limits "
            f"[{self.lower[joint]:.6g}, {self.upper[joint]:.6g}])"
        )


def _r_sequence(count: int, dim: int) -> FloatArray:
    """``count`` points of Roberts' low-discrepancy R_d sequence in ``[0, 1)^dim``:
    ``u_k = frac(1/2 + k alpha)``, ``alpha_j = g^-(j+1)``, ``g^(dim+1) = g + 1``."""
    g = 2.0
    for _ in range(60):
        g = (1.0 + g) ** (1.0 / (dim + 1))
    alpha = g ** -np.arange(1.0, dim + 1.0)
    return np.modf(0.5 + np.outer(np.arange(1.0, count + 1.0), alpha))[0]


def spread_configurations(model: pin.Model, reference: FloatArray, count: int) -> list[FloatArray]:
    """``count`` configurations spread over the joint limits, the same on every call.

    The first ``count`` points of the R_d low-discrepancy sequence (one coordinate per
    degree of freedom) scaled onto each joint's range: a revolute joint's limits (a
    window of 2 pi about their middle when they are wider; ``[-pi, pi]`` without limits),
    a continuous joint's angle in ``[-pi, pi)`` stored as ``(cos, sin)``, a prismatic
    joint's finite limits. Joints of other kinds, and prismatic joints without finite
    limits, keep ``reference``'s coordinates.
    """
    if count <= 0:
        return []
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    u = _r_sequence(count, max(model.nv, 1))
    starts = [np.array(reference, dtype=float) for _ in range(count)]
    for j in range(1, model.njoints):
        kind = joint_kind(model, j)
        i, iv = model.joints[j].idx_q, model.joints[j].idx_v
        lo, up = float(lower[i]), float(upper[i])
        if kind == "continuous":
            lo, up = -math.pi, math.pi
        elif kind in ("revolute", "helical"):
            if not (math.isfinite(lo) and math.isfinite(up)):
                lo, up = -math.pi, math.pi
            elif up - lo > _TWO_PI:
                middle = 0.5 * (lo + up)
                lo, up = middle - math.pi, middle + math.pi
        elif kind != "prismatic" or not (math.isfinite(lo) and math.isfinite(up)):
            continue
        for start, point in zip(starts, u, strict=True):
            value = lo + (up - lo) * float(point[iv])
            if kind == "continuous":
                start[i], start[i + 1] = math.cos(value), math.sin(value)
            else:
                start[i] = value
    return starts
