"""Shared fixtures: the bundled paper arm and two example-robot-data arms, a seeded rng."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import ROBOT_NAMES, load

import finemotion as fm


@pytest.fixture(scope="session")
def paper() -> fm.Robot:
    return load("paper_arm")


@pytest.fixture(scope="session")
def ur5() -> fm.Robot:
    return load("ur5")


@pytest.fixture(scope="session")
def panda() -> fm.Robot:
    return load("panda")


@pytest.fixture(scope="session", params=ROBOT_NAMES)
def robot(request: pytest.FixtureRequest) -> fm.Robot:
    """Each of the paper arm, UR5 and Panda in turn."""
    return load(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)
