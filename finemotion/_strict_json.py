"""Strict JSON for every file and printout of the package (private): ``null``, never ``NaN``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["dumps", "strict_json"]


def strict_json(value: Any) -> Any:
    """``value`` with NaN and infinities as ``None``, numpy values as Python ones, paths as
    strings."""
    if isinstance(value, dict):
        return {str(k): strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, np.ndarray):
        return strict_json(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """``json.dumps`` of `strict_json` ``(value)``, refusing any NaN left."""
    return json.dumps(strict_json(value), allow_nan=False, **kwargs)
