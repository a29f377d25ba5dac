"""The Lyapunov matrix solves AᵀP + PA = −Q and the error system has the thesis's form."""

from __future__ import annotations

import numpy as np
import pytest

from piecewise_adaptive.controllers.lyapunov import error_matrices, lyapunov_matrix, slow_pole
from piecewise_adaptive.errors import ConfigError


@pytest.mark.parametrize(("k0", "k1"), [(100.0, 100.0), (1000.0, 1000.0), (100.0, 20.0)])
def test_lyapunov_equation_residual(k0: float, k1: float) -> None:
    n = 3
    a, b = error_matrices(np.full(n, k0), np.linspace(k1, 2 * k1, n))
    q = np.diag(np.linspace(0.01, 1.0, 2 * n))
    p = lyapunov_matrix(a, q)
    # an identity: measured residual at most 2.3e-16 of |P|·max(K0, K1) (1 ε); bound 2e-14 (~100 ε, round-off)
    assert np.abs(a.T @ p + p @ a + q).max() < 2e-14 * np.abs(p).max() * max(k0, k1)
    assert np.array_equal(p, p.T)
    assert np.linalg.eigvalsh(p).min() > 0
    assert np.array_equal(b, np.vstack([np.zeros((n, n)), np.eye(n)]))
    assert np.array_equal(a[:n, n:], np.eye(n))


def test_non_hurwitz_is_refused() -> None:
    a = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(ConfigError, match="Hurwitz"):
        lyapunov_matrix(a, np.eye(2))


@pytest.mark.parametrize(("k0", "k1"), [(0.0, 1.0), (-0.1, 1.0)])
def test_a_marginal_or_slowly_unstable_error_system_is_refused(k0: float, k1: float) -> None:
    """K0 = 0 puts an eigenvalue exactly at 0; K0 = −0.1 one at +0.092 1/s: neither is Hurwitz."""
    a, _ = error_matrices(np.array([k0]), np.array([k1]))
    with pytest.raises(ConfigError, match="Hurwitz"):
        lyapunov_matrix(a, np.eye(2))


def test_a_q_that_is_not_positive_definite_is_refused() -> None:
    a, _ = error_matrices(np.array([100.0]), np.array([20.0]))
    with pytest.raises(ConfigError, match="not positive definite"):
        lyapunov_matrix(a, np.zeros((2, 2)))  # P = 0 exactly
    with pytest.raises(ConfigError, match="not positive definite"):
        lyapunov_matrix(a, -np.eye(2))


def test_the_slow_pole_is_the_slower_roots_real_part() -> None:
    """Against np.roots: real roots (overdamped, critical) and complex ones (underdamped: K1/2)."""
    k0, k1 = np.array([100.0, 100.0, 100.0, 62500.0]), np.array([50.0, 20.0, 5.0, 500.0])
    expected = [-max(np.roots([1.0, b, a]).real) for a, b in zip(k0, k1, strict=True)]
    # a double root (K1 = 20, K0 = 100) is known to √ε ≈ 1.5e-8 relative by either computation: bound 1e-7
    np.testing.assert_allclose(slow_pole(k0, k1), expected, rtol=1e-7, atol=0.0)
