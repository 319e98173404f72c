"""Discrete choices that rounding cannot flip (private).

A choice of the best of several candidates (the start nearest the guess, the best
conditioned partition) compares numbers that carry rounding errors. Two candidates whose
scores differ by rounding alone are a tie, and a tie goes to the first candidate in the
stated order, so that the same input gives the same choice on any processor.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

TIE_TOLERANCE = 1e-9
"""Scores within this relative distance of the best are tied (far above the 1e-16 of one
rounding, and the 1e-12 that a well-posed solve carries)."""


def first_of_nearest(scores: Sequence[float], rtol: float = TIE_TOLERANCE) -> int:
    """The index of the first score within ``rtol`` of the smallest (relative to it, or
    absolute below 1).

    Raises:
        ValueError: no scores.
    """
    best = min(scores)
    if not math.isfinite(best):
        return scores.index(best)
    bound = best + rtol * max(1.0, abs(best))
    return next(i for i, score in enumerate(scores) if score <= bound)
