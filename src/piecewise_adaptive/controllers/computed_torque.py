"""Computed-torque control (eqs. 5.19–5.21): nominal (5.32), single estimate (4.23) and mode bank (5.35).

u = D̂ a_q + Ĉ q̇ + ĝ = W(q, q̇, a_q) θ̂ with a_q = q̈_d − K1 (q̇ − q̇_d) − K0 (q − q_d), and the law
θ̂̇_i = −Γ_i (D̂_i⁻¹ W(q, q̇, q̈))ᵀ Bᵀ P_i e χ_i, computed as −Γ_i Wᵀ (D̂_i⁻¹ (Bᵀ P_i e)) since D̂ is
symmetric: one Cholesky factorisation and one solve, never D̂⁻¹ W.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import EstimateInertiaError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.lyapunov import error_matrices, lyapunov_matrix
from piecewise_adaptive.robot import Robot, set_model_parameters

FloatArray = NDArray[np.float64]

#: D̂ counts as singular when its Cholesky pivots span more than this ratio (condition ≈ 1e14).
SINGULAR_PIVOT_RATIO = 1e-7


@dataclass(frozen=True)
class ModeGains:
    """K0 [1/s²], K1 [1/s] (diagonals), the Lyapunov matrix P and BᵀP of one mode."""

    k0: FloatArray
    k1: FloatArray
    p: FloatArray
    btp: FloatArray

    @classmethod
    def make(cls, k0: ArrayLike, k1: ArrayLike, q_weight: ArrayLike, n: int) -> ModeGains:
        """Gains from K0, K1 (numbers or n-vectors) and the weight Q (number, 2n-vector or 2n×2n)."""
        k0v = _checks.diagonal_gain(k0, n, "K0")
        k1v = _checks.diagonal_gain(k1, n, "K1")
        q = _checks.spd_matrix(q_weight, 2 * n, "Q")
        a, _ = error_matrices(k0v, k1v)
        p = lyapunov_matrix(a, q)
        return cls(k0v, k1v, p, np.ascontiguousarray(p[n:, :]))


class NominalComputedTorque(Controller):
    """Computed torque with the true parameters of the active mode (eq. 5.32)."""

    kind = "nominal"

    def __init__(self, robots: Sequence[Robot], gains: Sequence[ModeGains]) -> None:
        self.robots = list(robots)
        self.gains = list(gains)
        self.mode = 0

    def torque(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        g = self.gains[self.mode]
        a_q = ad - g.k1 * (v - vd) - g.k0 * (q - qd)
        robot = self.robots[self.mode]
        tau = np.asarray(pin.rnea(robot.model, robot.data, q, v, a_q))
        if robot.friction:
            tau = tau + robot.model.damping * v + robot.model.friction * np.sign(v)
        return tau

    def lyapunov(
        self, q: FloatArray, v: FloatArray, z: FloatArray, qd: FloatArray, vd: FloatArray,
        theta_true: FloatArray,
    ) -> float:
        e = np.concatenate([q - qd, v - vd])
        return float(e @ self.gains[self.mode].p @ e)


class AdaptiveComputedTorque(BankLaw):
    """Adaptive computed torque: a ModeBank of estimates, only the active mode's slot moving."""

    def __init__(
        self,
        robot: Robot,
        bank: ModeBank,
        gains: Sequence[ModeGains],
        gamma: ArrayLike,
        *,
        kind: str = "mode_bank",
        adaptation: Adaptation | None = None,
    ) -> None:
        super().__init__(robot, bank, gains, gamma, kind, adaptation)
        self.gains = list(gains)
        self._estimate = robot._copy()  # a model that carries θ̂, for D̂(θ̂, q)
        self._w = np.zeros((robot.nv, robot.n_parameters))
        self._wt = self._w.T  # a view: Wᵀ y without a copy

    def torque(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        g = self.gains[self.mode]
        a_q = ad - g.k1 * (v - vd) - g.k0 * (q - qd)
        return self.robot.regressor_into(self._w, q, v, a_q) @ z

    def state_derivative(
        self, q: FloatArray, v: FloatArray, a: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        g = self.gains[self.mode]
        n = self.robot.nv
        r = g.btp[:, :n] @ (q - qd) + g.btp[:, n:] @ (v - vd)  # Bᵀ P e
        y = self.solve_inertia(q, z, r)  # D̂⁻¹ Bᵀ P e
        self.robot.regressor_into(self._w, q, v, a)
        return self.update(z, self._wt @ y, float(np.linalg.norm(q - qd)))

    def solve_inertia(self, q: FloatArray, theta: FloatArray, rhs: FloatArray) -> FloatArray:
        """D̂(θ, q)⁻¹ rhs by Cholesky; EstimateInertiaError if D̂ is not positive definite or singular."""
        est = self._estimate
        set_model_parameters(est.model, est.layout, theta)
        m = pin.crba(est.model, est.data, q)  # upper triangle is what LAPACK reads
        c, info = lapack.dpotrf(m, lower=0, clean=0)
        if info != 0:
            raise EstimateInertiaError(
                f"the estimated inertia matrix D̂ is not positive definite (leading minor {info} ≤ 0)"
            )
        pivots = np.diagonal(c)
        ratio = pivots.min() / pivots.max()
        if ratio < SINGULAR_PIVOT_RATIO:
            raise EstimateInertiaError(
                f"the estimated inertia matrix D̂ is numerically singular (condition ≈ {ratio**-2:.1e})"
            )
        y, _ = lapack.dpotrs(c, rhs, lower=0)
        return np.asarray(y)

    def lyapunov(
        self, q: FloatArray, v: FloatArray, z: FloatArray, qd: FloatArray, vd: FloatArray,
        theta_true: FloatArray,
    ) -> float:
        """V = eᵀ P_i e + Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j (eq. 5.37), frozen parameters (Γ = 0) left out."""
        e = np.concatenate([q - qd, v - vd])
        return float(e @ self.gains[self.mode].p @ e) + self.parameter_energy(z, theta_true)
