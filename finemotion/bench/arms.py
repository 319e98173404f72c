"""The arms the benchmarks run, and the shipped scenario of each one's fine-motion task."""

from __future__ import annotations

from finemotion.robot import Robot, paper_arm

__all__ = ["BENCH_ROBOTS", "STEP_STUDIES", "load_bench_robot"]

BENCH_ROBOTS = ("paper_arm", "ur5", "panda")
STEP_STUDIES = {
    "paper_arm": "paper_mirror",
    "ur5": "ur5_dome_camera",
    "panda": "panda_table_slide",
}
"""The shipped scenario whose fine-motion task each robot's step benchmark runs."""


def load_bench_robot(name: str) -> Robot:
    """The robot named in a benchmark table: ``paper_arm`` or an example-robot-data name."""
    return paper_arm() if name == "paper_arm" else Robot.from_example(name)
