"""The Lyapunov matrix solves AᵀP + PA = −Q and the error system has the thesis's form."""

from __future__ import annotations

import numpy as np
import pytest

from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.lyapunov import error_matrices, lyapunov_matrix


@pytest.mark.parametrize(("k0", "k1"), [(100.0, 100.0), (1000.0, 1000.0), (100.0, 20.0)])
def test_lyapunov_equation_residual(k0: float, k1: float) -> None:
    n = 3
    a, b = error_matrices(np.full(n, k0), np.linspace(k1, 2 * k1, n))
    q = np.diag(np.linspace(0.01, 1.0, 2 * n))
    p = lyapunov_matrix(a, q)
    assert np.abs(a.T @ p + p @ a + q).max() < 1e-9 * np.abs(p).max() * max(k0, k1)
    assert np.array_equal(p, p.T)
    assert np.linalg.eigvalsh(p).min() > 0
    assert np.array_equal(b, np.vstack([np.zeros((n, n)), np.eye(n)]))
    assert np.array_equal(a[:n, n:], np.eye(n))


def test_non_hurwitz_is_refused() -> None:
    a = np.array([[0.0, 1.0], [1.0, 0.0]])
    with pytest.raises(ConfigError, match="Hurwitz"):
        lyapunov_matrix(a, np.eye(2))
