"""Shared fixtures: bundled robots are loaded once per session; the Hypothesis profiles; the files' order."""

from __future__ import annotations

import ctypes
import os
from collections import Counter
from pathlib import Path

# One BLAS thread per test process, set before NumPy loads OpenBLAS: the suite runs three workers on two cores, and
# OpenBLAS's own threads on the small matrices of our arms (a 91×91 eigh: 0.8 ms on one thread, 2.5 ms on two with
# the other core busy) only contend with the other workers. Commands the tests start inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import piecewise_adaptive as pa


def pytest_report_header() -> str:
    """The OpenBLAS kernel NumPy runs on (``make numerics`` runs the ``numerics`` tests on a second one)."""
    libs = sorted((Path(np.__file__).parent.parent / "numpy.libs").glob("libscipy_openblas64_*.so"))
    try:
        name = ctypes.CDLL(str(libs[0])).scipy_openblas_get_corename64_
        name.restype = ctypes.c_char_p
        kernel = name().decode()
    except (IndexError, OSError, AttributeError):
        kernel = "unknown (not NumPy's bundled OpenBLAS)"
    return f"OpenBLAS kernel: {kernel} (OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', 'unset')})"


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


# The files of the fast tests whose bounds sit below about 1e-9 (ulps, ε × a condition number) or that compare the
# compiled core with Python: each of their tests not marked slow is a `numerics` test, which `make numerics` runs a
# second time under another OpenBLAS kernel. A slow test with such a bound carries the marker itself.
NUMERICS_FILES = frozenset({
    "model/test_consistency.py", "test_native.py", "model/test_parameters.py", "controllers/test_lyapunov.py",
    "model/test_robot.py", "model/test_urdf.py", "model/test_payloads.py", "test_two_link.py", "test_validation.py",
    "controllers/test_bank_law.py", "controllers/test_bounds.py", "controllers/test_computed_torque.py",
    "controllers/test_slotine_li.py", "controllers/test_learning.py", "controllers/test_detection_index.py",
    "controllers/test_base.py", "simulation/test_integrators.py", "simulation/test_continuous.py",
    "simulation/test_sampled.py", "reference/test_segments.py", "reference/test_piecewise.py",
})


def pytest_itemcollected(item: pytest.Item) -> None:
    tests = Path(__file__).parent
    where = item.path.relative_to(tests).as_posix() if item.path.is_relative_to(tests) else ""
    if where in NUMERICS_FILES and not item.get_closest_marker("slow"):
        item.add_marker(pytest.mark.numerics)


@pytest.hookimpl(trylast=True)  # after `-m` has deselected
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files that hold the most slow tests first, then the files that hold the most tests.

    Under ``--dist loadfile --no-loadscope-reorder`` (pyproject's addopts) the workers take the files in this
    order: the long runs start first and the many short files fill in behind them, so the suite does not end on one
    worker running a 45 s wheel build alone (xdist's own reorder, by test count, put it last).
    """
    slow = Counter(item.path for item in items if item.get_closest_marker("slow"))
    count = Counter(item.path for item in items)
    first = {path: i for i, path in enumerate(dict.fromkeys(item.path for item in items))}
    items.sort(key=lambda item: (-slow[item.path], -count[item.path], first[item.path]))  # stable: a file's own order
