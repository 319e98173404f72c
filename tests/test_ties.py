"""Discrete choices that rounding cannot flip: a tie, to rounding, goes to the first
candidate in the stated order, whatever side of it the processor's last digit falls."""

from __future__ import annotations

import math

import numpy as np
import pytest

import finemotion as fm
from finemotion._ties import TIE_TOLERANCE, first_of_nearest

MIRROR = fm.PlaneSurface(point=[1.2, 0, 0], normal=[-1, 0, 0])


def test_the_first_of_the_nearest():
    assert first_of_nearest([2.0, 1.0, 3.0]) == 1
    assert first_of_nearest([1.0 + 1e-13, 1.0, 1.0 - 1e-13]) == 0  # a tie: the first
    assert first_of_nearest([1.0 + 10 * TIE_TOLERANCE, 1.0]) == 1  # beyond it: the smallest
    assert first_of_nearest([1e-20, 0.0]) == 0  # below 1 the tolerance is absolute
    assert first_of_nearest([math.inf, 5.0]) == 1
    assert first_of_nearest([math.inf, math.inf]) == 0


@pytest.mark.numerics
@pytest.mark.parametrize("offset", [-1e-13, 0.0, 1e-13])
def test_a_partition_tie_goes_to_the_first_joint_whatever_the_rounding(paper, offset):
    # At q1 = 0 the paper arm's two joints move the tool equally towards the mirror:
    # |J_phi[0]| = |J_phi[1]|. A rounding-sized offset either way is the same tie.
    constraint = fm.Constraint(paper, MIRROR, 0.001)
    q = np.array([offset, 1.0])
    worst = constraint.partition_conditions([q])
    assert worst[(0,)] == pytest.approx(worst[(1,)], rel=1e-12)
    assert constraint.choose_partition([q]) == (0,)
    # Away from the tie the better conditioned joint wins, whichever it is.
    assert fm.Constraint(paper, MIRROR, 0.001).choose_partition([[0.3, 1.0]]) == (0,)
    assert fm.Constraint(paper, MIRROR, 0.001).choose_partition([[-0.6, 1.0]]) == (1,)


@pytest.mark.numerics
def test_the_first_posture_does_not_depend_on_rounding_of_its_start():
    """The awkward arm's planner starts at its reference posture, where the arm is straight
    and the Jacobian singular. Full Newton steps from there bounce across the workspace and
    land where the last digits say (another posture on another processor); decreasing steps
    end at the same posture from starts a rounding apart."""
    arm = fm.Robot.from_urdf(
        fm.urdf_file("awkward_arm.urdf"),
        locked_joints={"finger_1_joint": 0.01, "finger_2_joint": math.nan},
    )
    table = fm.PlaneSurface(point=[0, 0, 0.25], normal=[0, 0, 1])
    task = fm.Constraint(arm, table, clearance=0.005)
    path = fm.slide_on_plane(
        table, 0.005, start=[0.45, -0.08, 0], direction=[0, 1, 0], speed=0.08, ramp_time=0.3
    )
    reference = arm.reference_configuration
    firsts = []
    for k, eps in enumerate((0.0, 1e-13, -1e-13)):
        guess = reference.copy()
        guess[k % arm.nv] += eps
        plan = fm.plan_on_surface(task, path, duration=0.05, q_guess=guess, posture=reference)
        firsts.append(plan.evaluate(0.0).q)
    # The same posture: to the Newton tolerance's reach in joint space, not a jump.
    np.testing.assert_allclose(firsts[1], firsts[0], atol=1e-6)
    np.testing.assert_allclose(firsts[2], firsts[0], atol=1e-6)
