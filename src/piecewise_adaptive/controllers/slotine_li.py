"""Passivity-based (Slotine–Li) control, which needs no joint acceleration (eqs. 4.27–4.36).

q̇_r = q̇_d − Λ(q − q_d), s = q̇ − q̇_r, u = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s, and the update
θ̂̇_i = −Γ_i Yᵀ s χ_i: with one slot per mode the mode bank of ch. 6 item (iii), with one shared
slot the constant-parameter law of sec. 4.2. V = ½ sᵀ D s + ½ Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j decreases at
V̇ = −sᵀ K_D s (− sᵀ F_v s with viscous friction) inside each mode. The Coulomb column is sign q̇_r: the
plant's F_c sign q̇ then leaves F_c (sign q̇_r − sign q̇) in the error equation, and sᵀ of it is ≤ 0 on every joint
(where the signs differ s has q̇'s), so a reversal the estimate has not caught up with only adds dissipation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller, LoopState, Trace
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.kernels import CompiledKernels
from piecewise_adaptive.controllers.learning import Learning
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.model.robot import Robot


@dataclass(frozen=True)
class PassivityGains:
    """Λ [1/s] and K_D [N·m·s/rad] of one mode, symmetric positive definite n×n matrices."""

    lam: FloatArray
    kd: FloatArray

    @classmethod
    def make(cls, lam: ArrayLike, kd: ArrayLike, n: int) -> PassivityGains:
        """From numbers (times I), n-vectors (diagonals) or n×n matrices: Λ [1/s], K_D [N·m·s/rad], n joints.
        Raises ShapeError (a wrong shape), ConfigError (not symmetric positive definite)."""
        return cls(_checks.spd_matrix(lam, n, "Lambda"), _checks.spd_matrix(kd, n, "KD"))

    def reference(self, state: LoopState) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q̇_r [rad/s], q̈_r [rad/s²], s [rad/s]) of eq. 4.27; q̈_r uses q̇, not q̈."""
        v_r = state.v_des - self.lam @ (state.q - state.q_des)
        a_r = state.a_des - self.lam @ (state.v - state.v_des)
        return v_r, a_r, state.v - v_r

    def fastest_rate(self, inertia: FloatArray) -> tuple[float, str]:
        """max(λ(Λ), λ(D⁻¹K_D)) [1/s], how fast e and s decay where the plant's inertia is D [kg·m²], and the gain
        that sets it ("KD #j": K_D on joint j, the joint that moves most in the fastest mode of D⁻¹K_D)."""
        rates, vectors = scipy.linalg.eigh(self.kd, inertia)
        lam = float(np.linalg.eigvalsh(self.lam).max())
        if lam >= rates[-1]:
            return lam, "Lambda"
        return float(rates[-1]), f"KD #{int(np.argmax(np.abs(vectors[:, -1])))}"

    def sliding(self, state: LoopState) -> FloatArray:
        """s = q̇ − q̇_r = (q̇ − q̇_d) + Λ(q − q_d) [rad/s]."""
        s: FloatArray = state.v - state.v_des + self.lam @ (state.q - state.q_des)
        return s


def _kinetic(robot: Robot, theta: FloatArray, q: FloatArray, s: FloatArray) -> float:
    """½ sᵀ D(θ, q) s on a model that carries θ (analysis only)."""
    return 0.5 * float(s @ robot.assign_parameters(theta).mass_matrix(q) @ s)


def _kinetic_many(robot: Robot, gains: Sequence[PassivityGains], trace: Trace, theta_true: FloatArray) -> FloatArray:
    """½ sᵀ D(θ*_i, q) s at every logged sample, with the mode i active there (analysis only)."""
    out = np.empty(len(trace.t))
    for mode, g in enumerate(gains):
        rows = np.flatnonzero(trace.mode == mode)
        if rows.size == 0:
            continue
        robot.assign_parameters(theta_true[mode])
        s = trace.v[rows] - trace.v_des[rows] + (trace.q[rows] - trace.q_des[rows]) @ g.lam.T
        compiled = native.kinetic(robot.model, trace.q[rows], s)
        if compiled is not None:
            out[rows] = compiled
            continue
        for k, row in enumerate(rows):
            out[row] = 0.5 * float(s[k] @ robot.mass_matrix_unchecked(trace.q[row]) @ s[k])
    return out


class PassivityNominal(Controller):
    """u = Y θ*_i − K_D s with the true parameters of the active mode (eq. 4.29).

    ``robots``: each mode's arm with its true parameters; ``gains``: each mode's ``PassivityGains``, in that order.
    """

    kind = "passivity_nominal"

    def __init__(self, robots: Sequence[Robot], gains: Sequence[PassivityGains]) -> None:
        self.robots = list(robots)
        self.gains = list(gains)
        self.mode = 0
        self._zero = np.zeros(self.robots[0].nv)
        self._analysis = self.robots[0].copy()

    def torque(self, state: LoopState, z: FloatArray) -> FloatArray:
        """u = Y θ*_i − K_D s [N·m], as three RNEA calls on the mode's model (no regressor needed for θ* known):
        D q̈_r + g = RNEA(q, 0, q̈_r) and C(q, q̇) q̇_r = ¼[RNEA(q, q̇ + q̇_r, 0) − RNEA(q, q̇ − q̇_r, 0)]."""
        g = self.gains[self.mode]
        v_r, a_r, s = g.reference(state)
        robot = self.robots[self.mode]
        model, data, q, v, zero = robot.model, robot.data, state.q, state.v, self._zero
        tau: FloatArray = np.array(pin.rnea(model, data, q, zero, a_r))
        tau += 0.25 * pin.rnea(model, data, q, v + v_r, zero)
        tau -= 0.25 * pin.rnea(model, data, q, v - v_r, zero)
        if robot.friction:
            tau += model.damping * v_r + model.friction * np.sign(v_r)
        tau -= g.kd @ s
        return tau

    def fastest_rate(self, mode: int, inertia: FloatArray) -> tuple[float, str]:
        return self.gains[mode].fastest_rate(inertia)

    def lyapunov(self, state: LoopState, z: FloatArray, theta_true: FloatArray) -> float:
        """V = ½ sᵀ D s (eq. 4.31)."""
        return _kinetic(self._analysis, theta_true[self.mode], state.q, self.gains[self.mode].sliding(state))

    def lyapunov_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        return _kinetic_many(self._analysis, self.gains, trace, theta_true)


class SlotineLi(CompiledKernels, BankLaw):
    """Adaptive Slotine–Li control over a ModeBank: ``kind`` "slotine_li" (one slot) or "slotine_li_bank".

    ``gains``: each mode's ``PassivityGains``; the other arguments, and what they raise, are ``BankLaw``'s. Build it
    with ``pa.build_controller`` rather than by hand.
    """

    def __init__(
        self,
        robot: Robot,
        bank: ModeBank,
        gains: Sequence[PassivityGains],
        gamma: ArrayLike,
        *,
        kind: str = "slotine_li_bank",
        adaptation: Adaptation | None = None,
        learning: Learning | None = None,
        detection: Detection | None = None,
    ) -> None:
        super().__init__(robot, bank, gains, gamma, kind, adaptation, learning, detection)
        self.gains = list(gains)
        lay = robot.layout
        self._block = np.zeros((robot.nv, lay.inertial.stop))  # the inertial block of Y
        self._friction = lay.viscous is not None
        self._v_r = self._a_r = self._s = self._sign = np.zeros(robot.nv)
        self._gradient = np.zeros(robot.n_parameters)
        self._key: tuple[int, int] = (0, -1)  # (id, version) of the LoopState Y and s were computed at
        self._analysis = robot.copy()
        self.build_kernels()  # the compiled law (None: this Python code runs)
        self._native_state = 0  # id of the LoopState whose version keys the compiled law's Y

    def kernel_spec(self) -> tuple[type, float]:
        return SlotineLi, 0.0

    def _kernel_key(self, state: LoopState) -> int:
        """The compiled law's cache key for ``state``: its version, or -1 (no cache) for a state not seen last."""
        if id(state) != self._native_state:
            self._native_state = id(state)
            return -1
        return state.version

    def _regress(self, state: LoopState) -> None:
        """Y's inertial block, q̇_r, q̈_r and s into the workspace; computed once per state version.

        Y's other columns are diagonal (q̈_r for the armatures, q̇_r and sign q̇_r for friction), so they are
        applied elementwise instead of being written into a matrix.
        """
        key = (id(state), state.version)
        if key != self._key:
            self._v_r, self._a_r, self._s = self.gains[self.mode].reference(state)
            self.robot.slotine_li_inertial_into(self._block, state.q, state.v, self._v_r, self._a_r)
            if self._friction:
                self._sign = np.sign(self._v_r)
            self._key = key

    def torque(self, state: LoopState, z: FloatArray) -> FloatArray:
        """u = Y θ̂ − K_D s [N·m]."""
        kernel = native.kernel_of(self)  # None if a compiled method was replaced on this law
        if kernel is not None:
            out = np.empty(self.robot.nv)
            if kernel.torque(self.mode, state.q, state.v, state.q_des, state.v_des, state.a_des, z,
                             self._kernel_key(state), out):
                self._tau = out
                return out
        self._regress(state)
        lay = self.robot.layout
        tau: FloatArray = self._block @ z[lay.inertial] + z[lay.armature] * self._a_r
        tau -= self.gains[self.mode].kd @ self._s
        if lay.viscous is not None and lay.coulomb is not None:
            tau += z[lay.viscous] * self._v_r + z[lay.coulomb] * self._sign
        self._tau = tau
        return tau

    def state_derivative(self, state: LoopState, z: FloatArray) -> FloatArray:
        """θ̂̇ = −Γ Yᵀ s; q̈ (``state.a``) is not read."""
        kernel = native.kernel_of(self)
        if kernel is not None:
            dz = np.empty(self._p)
            if kernel.rate(self.mode, self._slot, state.q, state.v, state.v, state.q_des, state.v_des, state.a_des,
                           z, self._ref, self._adapting, self._kernel_key(state), dz):
                return dz  # else Python recomputes it, raising the error that fits
        self._regress(state)
        lay, gradient, s = self.robot.layout, self._gradient, self._s
        np.matmul(self._block.T, s, out=gradient[lay.inertial])
        np.multiply(self._a_r, s, out=gradient[lay.armature])
        if lay.viscous is not None and lay.coulomb is not None:
            np.multiply(self._v_r, s, out=gradient[lay.viscous])
            np.multiply(self._sign, s, out=gradient[lay.coulomb])
        return self.update(z, gradient, self.error_norm(state))

    def fastest_rate(self, mode: int, inertia: FloatArray) -> tuple[float, str]:
        return self.gains[mode].fastest_rate(inertia)

    def select_mode(self, mode: int) -> None:
        super().select_mode(mode)
        self._key = (0, -1)  # the gains change with the mode

    def begin_segment(self, mode: int, start: FloatArray | None = None) -> FloatArray:
        self._key = (0, -1)  # the gains change with the mode
        return super().begin_segment(mode, start)

    def lyapunov(self, state: LoopState, z: FloatArray, theta_true: FloatArray) -> float:
        """V = ½ sᵀ D s + ½ Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j (eq. 4.35 with one term per slot)."""
        s = self.gains[self.mode].sliding(state)
        return _kinetic(self._analysis, theta_true[self.mode], state.q, s) + 0.5 * self.parameter_energy(z, theta_true)

    def lyapunov_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        out: FloatArray = (_kinetic_many(self._analysis, self.gains, trace, theta_true)
                           + 0.5 * self.parameter_energy_many(trace, theta_true))
        return out
