"""Constraint stabilizers: ``u_cs`` with ``phi_dd = u_cs`` (paper §5, Remark 2).

Every concrete stabilizer registers its kind in [`KINDS`][finemotion.stabilizers.KINDS],
which the study files' schema, the study factory and the compiled step read.
"""

from finemotion.stabilizers.baumgarte import BaumgarteStabilizer
from finemotion.stabilizers.none import NoStabilizer
from finemotion.stabilizers.pid import PIDStabilizer
from finemotion.stabilizers.sampled_sliding_mode import SampledSlidingModeStabilizer
from finemotion.stabilizers.sliding_mode import SlidingModeStabilizer
from finemotion.stabilizers.stabilizer import KINDS as KINDS
from finemotion.stabilizers.stabilizer import Stabilizer
from finemotion.stabilizers.super_twisting import SuperTwistingStabilizer

__all__ = [
    "BaumgarteStabilizer",
    "NoStabilizer",
    "PIDStabilizer",
    "SampledSlidingModeStabilizer",
    "SlidingModeStabilizer",
    "Stabilizer",
    "SuperTwistingStabilizer",
]
