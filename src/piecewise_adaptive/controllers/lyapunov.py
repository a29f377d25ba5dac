"""The error system of computed-torque control and its Lyapunov matrix P (AᵀP + PA = −Q)."""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from piecewise_adaptive.errors import ConfigError

FloatArray = NDArray[np.float64]


def error_matrices(k0: FloatArray, k1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A = [[0, I], [−K0, −K1]] and B = [0; I] of ė = A e + B D̂⁻¹ W θ̃ (eq. 5.28–5.29)."""
    n = k0.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.diag(k0)
    a[n:, n:] = -np.diag(k1)
    b = np.vstack([np.zeros((n, n)), np.eye(n)])
    return a, b


def lyapunov_matrix(a: FloatArray, q: FloatArray) -> FloatArray:
    """The symmetric positive-definite P with AᵀP + PA = −Q, for a Hurwitz A (eq. 5.30)."""
    if np.linalg.eigvals(a).real.max() >= 0.0:
        raise ConfigError("error-system matrix A", "eigenvalues with real part >= 0", "a Hurwitz matrix")
    p: FloatArray = np.asarray(scipy.linalg.solve_continuous_lyapunov(a.T, -q), dtype=float)
    p = 0.5 * (p + p.T)
    if np.linalg.eigvalsh(p).min() <= 0.0:  # cannot happen for Hurwitz A and Q > 0; kept as a guard
        raise ConfigError("Lyapunov matrix P", "not positive definite", "Q symmetric positive definite")
    return p


def slow_pole(k0: FloatArray, k1: FloatArray) -> FloatArray:
    """Per joint, the real part λ [1/s] of the slower root of s² + K1 s + K0 (K1/2 for complex roots), so that
    ë + K1 ė + K0 e = (d/dt + λ')(ė + λ e)."""
    out: FloatArray = k1 / 2.0 - np.sqrt(np.maximum(k1**2 / 4.0 - k0, 0.0))
    return out
