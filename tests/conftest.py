"""Shared fixtures: bundled robots are loaded once per session; the Hypothesis profiles."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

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


# Hypothesis: few, derandomized examples in the suite (each property test takes a few seconds, the same cases every
# run); HYPOTHESIS_PROFILE=thorough for a long search. No example database is written.
settings.register_profile("suite", max_examples=100, deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.register_profile("thorough", max_examples=2000, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))
