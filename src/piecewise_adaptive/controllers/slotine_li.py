"""Passivity-based (Slotine–Li) control, which needs no joint acceleration (eqs. 4.27–4.36).

q̇_r = q̇_d − Λ(q − q_d), s = q̇ − q̇_r, u = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s, and the update
θ̂̇_i = −Γ_i Yᵀ s χ_i: with one slot per mode the mode bank of ch. 6 item (iii), with one shared
slot the constant-parameter law of sec. 4.2. V = ½ sᵀ D s + ½ Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j decreases at
V̇ = −sᵀ K_D s (− sᵀ F_v s with viscous friction) inside each mode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.robot import Robot, set_model_parameters

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PassivityGains:
    """Λ [1/s] and K_D [N·m·s/rad] of one mode, symmetric positive definite n×n matrices."""

    lam: FloatArray
    kd: FloatArray

    @classmethod
    def make(cls, lam: ArrayLike, kd: ArrayLike, n: int) -> PassivityGains:
        """From numbers (times I), n-vectors (diagonals) or n×n matrices."""
        return cls(_checks.spd_matrix(lam, n, "Lambda"), _checks.spd_matrix(kd, n, "KD"))

    def reference(
        self, q: FloatArray, v: FloatArray, qd: FloatArray, vd: FloatArray, ad: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q̇_r, q̈_r, s) of eq. 4.27; q̈_r uses q̇, not q̈."""
        v_r = vd - self.lam @ (q - qd)
        a_r = ad - self.lam @ (v - vd)
        return v_r, a_r, v - v_r

    def sliding(self, q: FloatArray, v: FloatArray, qd: FloatArray, vd: FloatArray) -> FloatArray:
        """s = q̇ − q̇_r = (q̇ − q̇_d) + Λ(q − q_d)."""
        s: FloatArray = v - vd + self.lam @ (q - qd)
        return s


def _kinetic(robot: Robot, theta: FloatArray, q: FloatArray, s: FloatArray) -> float:
    """½ sᵀ D(θ, q) s on a model that carries θ (analysis only)."""
    set_model_parameters(robot.model, robot.layout, theta)
    upper = np.triu(pin.crba(robot.model, robot.data, q))
    d = upper + np.triu(upper, 1).T
    return 0.5 * float(s @ d @ s)


class PassivityNominal(Controller):
    """u = Y θ*_i − K_D s with the true parameters of the active mode (eq. 4.29)."""

    kind = "passivity_nominal"

    def __init__(self, robots: Sequence[Robot], gains: Sequence[PassivityGains]) -> None:
        self.robots = list(robots)
        self.gains = list(gains)
        self.mode = 0
        self._theta = [r.parameters() for r in self.robots]
        self._y = np.zeros((self.robots[0].nv, self.robots[0].n_parameters))
        self._analysis = self.robots[0]._copy()

    def torque(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        g = self.gains[self.mode]
        v_r, a_r, s = g.reference(q, v, qd, vd, ad)
        y = self.robots[self.mode].slotine_li_regressor_into(self._y, q, v, v_r, a_r)
        tau: FloatArray = y @ self._theta[self.mode] - g.kd @ s
        return tau

    def lyapunov(
        self, q: FloatArray, v: FloatArray, z: FloatArray, qd: FloatArray, vd: FloatArray,
        theta_true: FloatArray,
    ) -> float:
        """V = ½ sᵀ D s (eq. 4.31)."""
        s = self.gains[self.mode].sliding(q, v, qd, vd)
        return _kinetic(self._analysis, theta_true[self.mode], q, s)


class SlotineLi(BankLaw):
    """Adaptive Slotine–Li control over a ModeBank: ``kind`` "slotine_li" (one slot) or "slotine_li_bank"."""

    def __init__(
        self,
        robot: Robot,
        bank: ModeBank,
        gains: Sequence[PassivityGains],
        gamma: ArrayLike,
        *,
        kind: str = "slotine_li_bank",
        adaptation: Adaptation | None = None,
    ) -> None:
        super().__init__(robot, bank, gains, gamma, kind, adaptation)
        self.gains = list(gains)
        self._y = np.zeros((robot.nv, robot.n_parameters))
        self._yt = self._y.T
        self._s = np.zeros(robot.nv)
        self._at: tuple[object, object, object] | None = None
        self._analysis = robot._copy()

    def torque(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        g = self.gains[self.mode]
        v_r, a_r, s = g.reference(q, v, qd, vd, ad)
        self.robot.slotine_li_regressor_into(self._y, q, v, v_r, a_r)
        self._s = s
        self._at = (q, v, z)  # the update below reuses Y and s at this very state
        tau: FloatArray = self._y @ z - g.kd @ s
        return tau

    def state_derivative(
        self, q: FloatArray, v: FloatArray, a: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        """θ̂̇ = −Γ Yᵀ s; the plant's acceleration ``a`` is not used."""
        at = self._at
        if at is None or at[0] is not q or at[1] is not v or at[2] is not z:  # not right after torque()
            self.torque(0.0, q, v, z, qd, vd, ad)
        return self.update(z, self._yt @ self._s, float(np.linalg.norm(q - qd)))

    def lyapunov(
        self, q: FloatArray, v: FloatArray, z: FloatArray, qd: FloatArray, vd: FloatArray,
        theta_true: FloatArray,
    ) -> float:
        """V = ½ sᵀ D s + ½ Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j (eq. 4.35 with one term per slot)."""
        s = self.gains[self.mode].sliding(q, v, qd, vd)
        return _kinetic(self._analysis, theta_true[self.mode], q, s) + 0.5 * self.parameter_energy(z, theta_true)
