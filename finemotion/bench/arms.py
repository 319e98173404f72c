"""The arms the benchmarks run, and the shipped scenario of each one's fine-motion task."""

from __future__ import annotations

from typing import Any

from finemotion.robot import Robot, paper_arm

__all__ = ["BENCH_HARDWARE", "BENCH_ROBOTS", "STEP_STUDIES", "load_bench_robot"]

BENCH_ROBOTS = ("paper_arm", "ur5", "panda")
STEP_STUDIES = {
    "paper_arm": "paper_mirror",
    "ur5": "ur5_dome_camera",
    "panda": "panda_table_slide",
}
"""The shipped scenario whose fine-motion task each robot's step benchmark runs."""

BENCH_HARDWARE: dict[str, tuple[str, dict[str, Any]]] = {
    # The paper's arm has no preset: the Panda's sensing, its actuation scaled to this heavier
    # arm, as in the campaign paper_claim_realistic.
    "paper_arm": (
        "panda",
        {
            "torque_limits": [300.0, 100.0],
            "torque_rate_limit": [3450.0, 1150.0],
            "coulomb_friction": [1.5, 0.5],
        },
    ),
    "ur5": ("ur5e", {}),
    "panda": ("panda", {}),
}
"""The hardware preset (and changes to it) each robot's run with hardware goes through."""


def load_bench_robot(name: str) -> Robot:
    """The robot named in a benchmark table: ``paper_arm`` or an example-robot-data name."""
    return paper_arm() if name == "paper_arm" else Robot.from_example(name)
