"""Shared fixtures: bundled robots are loaded once per session."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa


@pytest.fixture(scope="session")
def ur5() -> pa.Robot:
    return pa.Robot.from_example("ur5")


@pytest.fixture(scope="session")
def two_link() -> pa.Robot:
    return pa.Robot.from_example("two_link", gravity=[0.0, 0.0, -9.8])


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
