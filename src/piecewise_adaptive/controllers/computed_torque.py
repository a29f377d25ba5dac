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

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.bank_law import Adaptation, BankLaw
from piecewise_adaptive.controllers.base import Controller, LoopState, Trace
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.kernels import CompiledKernels
from piecewise_adaptive.controllers.learning import Learning
from piecewise_adaptive.controllers.lyapunov import error_matrices, lyapunov_matrix, slow_pole
from piecewise_adaptive.errors import EstimateInertiaError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.model import consistency
from piecewise_adaptive.model.parameters import set_model_parameters
from piecewise_adaptive.model.robot import Robot

#: D̂ counts as singular when its Cholesky pivots span more than this ratio (condition ≈ 1e14).
SINGULAR_PIVOT_RATIO = 1e-7


@dataclass(frozen=True)
class ModeGains:
    """K0 [1/s²], K1 [1/s] (diagonals), the Lyapunov matrix P, the two blocks of BᵀP of one mode, and per joint
    λ [1/s], the real part of the slower root of s² + K1 s + K0: ë + K1 ė + K0 e = (d/dt + λ')(ė + λ e)."""

    k0: FloatArray
    k1: FloatArray
    p: FloatArray
    btp_q: FloatArray  # the position and velocity blocks of Bᵀ P
    btp_v: FloatArray
    slow: FloatArray

    @classmethod
    def make(cls, k0: ArrayLike, k1: ArrayLike, q_weight: ArrayLike, n: int) -> ModeGains:
        """Gains from K0 [1/s²], K1 [1/s] (numbers or n-vectors, positive) and the weight Q (number, 2n-vector or
        2n×2n, symmetric positive definite) for n joints. Raises ShapeError (a wrong shape), ConfigError (a gain
        <= 0, a Q not symmetric positive definite)."""
        k0v = _checks.diagonal_gain(k0, n, "K0")
        k1v = _checks.diagonal_gain(k1, n, "K1")
        q = _checks.spd_matrix(q_weight, 2 * n, "Q")
        a, _ = error_matrices(k0v, k1v)
        p = lyapunov_matrix(a, q)
        return cls(k0v, k1v, p, np.ascontiguousarray(p[n:, :n]), np.ascontiguousarray(p[n:, n:]), slow_pole(k0v, k1v))

    def command(self, state: LoopState) -> FloatArray:
        """a_q = q̈_d − K1 (q̇ − q̇_d) − K0 (q − q_d) [rad/s²] (eq. 5.20)."""
        out: FloatArray = state.a_des - self.k1 * (state.v - state.v_des) - self.k0 * (state.q - state.q_des)
        return out

    def reference_velocity(self, state: LoopState) -> FloatArray:
        """q̇_r = q̇_d − λ (q − q_d) [rad/s]: the velocity of the friction feed-forward F_v q̇_r + F_c sign q̇_r.

        σ = q̇ − q̇_r = ė + λ e is the error's slow mode (σ̇ + λ' σ = 0 with the true model). Against the plant's
        F_v q̇ + F_c sign q̇ the feed-forward leaves −F_v σ − F_c (sign q̇ − sign q̇_r) in the error equation: the
        joint's own damping damps σ instead of being cancelled by a held torque (which no sample rate can do where
        b T > D), and at a reversal the Coulomb term turns with the motion asked for."""
        out: FloatArray = state.v_des - self.slow * (state.q - state.q_des)
        return out

    def projected_error(self, state: LoopState) -> FloatArray:
        """Bᵀ P e with e = (q − q_d [rad], q̇ − q̇_d [rad/s])."""
        out: FloatArray = self.btp_q @ (state.q - state.q_des) + self.btp_v @ (state.v - state.v_des)
        return out

    def fastest_rate(self) -> tuple[float, str]:
        """``max |λ(A)|`` [1/s], the fastest pole of ë + K1 ė + K0 e = 0, and the gains that set it."""
        a, _ = error_matrices(self.k0, self.k1)
        return float(np.abs(np.linalg.eigvals(a)).max()), "K0 and K1"

    def error_energy_many(self, trace: Trace, mask: NDArray[np.bool_]) -> FloatArray:
        """eᵀ P e at the logged samples ``mask`` selects (a boolean mask over the trace's samples)."""
        e = np.concatenate([trace.q[mask] - trace.q_des[mask], trace.v[mask] - trace.v_des[mask]], axis=1)
        out: FloatArray = np.einsum("ki,ij,kj->k", e, self.p, e)
        return out

    def error_energy(self, state: LoopState) -> float:
        """eᵀ P e."""
        e = np.concatenate([state.q - state.q_des, state.v - state.v_des])
        return float(e @ self.p @ e)


class NominalComputedTorque(Controller):
    """Computed torque with the true parameters of the active mode (eq. 5.32).

    ``robots``: each mode's arm with its true parameters; ``gains``: each mode's ``ModeGains``, in the same order.
    """

    kind = "nominal"

    def __init__(self, robots: Sequence[Robot], gains: Sequence[ModeGains]) -> None:
        self.robots = list(robots)
        self.gains = list(gains)
        self.mode = 0

    def torque(self, state: LoopState, z: FloatArray) -> FloatArray:
        robot = self.robots[self.mode]
        q, v = state.q, state.v
        gains = self.gains[self.mode]
        tau = np.asarray(pin.rnea(robot.model, robot.data, q, v, gains.command(state)))
        if robot.friction:
            v_r = gains.reference_velocity(state)
            tau = tau + robot.model.damping * v_r + robot.model.friction * np.sign(v_r)
        return tau

    def fastest_rate(self, mode: int, inertia: FloatArray) -> tuple[float, str]:
        return self.gains[mode].fastest_rate()

    def lyapunov(self, state: LoopState, z: FloatArray, theta_true: FloatArray) -> float:
        """V = eᵀ P_i e."""
        return self.gains[self.mode].error_energy(state)

    def lyapunov_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        return _error_energy_many(self.gains, trace)


class AdaptiveComputedTorque(CompiledKernels, BankLaw):
    """Adaptive computed torque: a ModeBank of estimates, only the active mode's slot moving.

    ``kind``: "mode_bank" (one slot per mode) or "computed_torque" (one shared slot); the other arguments, and what
    they raise, are ``BankLaw``'s. Build it with ``pa.build_controller`` rather than by hand.
    """

    def __init__(
        self,
        robot: Robot,
        bank: ModeBank,
        gains: Sequence[ModeGains],
        gamma: ArrayLike,
        *,
        kind: str = "mode_bank",
        adaptation: Adaptation | None = None,
        learning: Learning | None = None,
        detection: Detection | None = None,
    ) -> None:
        super().__init__(robot, bank, gains, gamma, kind, adaptation, learning, detection)
        self.gains = list(gains)
        self.reads_acceleration = True
        self._estimate = robot.copy()  # a model that carries θ̂: RNEA gives W θ̂, ABA without gravity D̂⁻¹
        self._gravity = self._estimate.model.gravity.copy()
        self._no_gravity = pin.Motion.Zero()
        self._zero_v = np.zeros(robot.nv)
        self._gradient = np.zeros(robot.n_parameters)
        self._key: tuple[int, int] = (0, -1)  # (id, version) of the LoopState whose θ̂ the estimate model holds
        self.build_kernels()  # the compiled law (None: this Python code runs)

    def kernel_spec(self) -> tuple[type, float]:
        return AdaptiveComputedTorque, SINGULAR_PIVOT_RATIO

    def fastest_rate(self, mode: int, inertia: FloatArray) -> tuple[float, str]:
        return self.gains[mode].fastest_rate()

    def _load(self, state: LoopState, z: FloatArray) -> Robot:
        """The estimate model carrying θ̂ = z, written once per state (torque and update share it)."""
        key = (id(state), state.version)
        if key != self._key:
            set_model_parameters(self._estimate.model, self._estimate.layout, z)
            self._key = key
        return self._estimate

    def torque(self, state: LoopState, z: FloatArray) -> FloatArray:
        """u = W(q, q̇, a_q) θ̂ [N·m] (eq. 5.19), as RNEA on the model that carries θ̂, armature included, with the
        friction columns at q̇_r (F̂_v q̇_r + F̂_c sign q̇_r: ``ModeGains.reference_velocity``)."""
        kernel = native.kernel_of(self)  # None if a compiled method was replaced on this law
        if kernel is not None:
            tau = np.empty(self.robot.nv)
            if kernel.torque(self.mode, state.q, state.v, state.q_des, state.v_des, state.a_des, z, -1, tau):
                self._tau = tau
                return tau
        est = self._load(state, z)
        q, v = state.q, state.v
        tau = np.asarray(pin.rnea(est.model, est.data, q, v, self.gains[self.mode].command(state)))
        lay = est.layout
        if lay.viscous is not None and lay.coulomb is not None:
            v_r = self.gains[self.mode].reference_velocity(state)
            tau = tau + z[lay.viscous] * v_r + z[lay.coulomb] * np.sign(v_r)
        self._tau = tau
        return tau

    def state_derivative(self, state: LoopState, z: FloatArray) -> FloatArray:
        """θ̂̇ = −Γ Wᵀ(q, q̇, q̈) D̂⁻¹ Bᵀ P e (eq. 5.35), q̈ = ``state.a``; W is the plant's regressor at the
        measured state, its Coulomb column sign q̇ (sign q̇_r there, as in the torque, was measured worse on the
        Menagerie's xArm7: 3.2× the frictionless arm's RMS against 2.5×); Wᵀy without forming W's extra columns.
        Raises EstimateInertiaError (D̂ not positive definite, or D̂⁻¹ r not finite: ``solve_inertia``)."""
        kernel = native.kernel_of(self)
        if kernel is not None:
            dz = np.empty(self._p)
            if kernel.rate(self.mode, self._slot, state.q, state.v, state.a, state.q_des, state.v_des, state.a_des, z,
                           self._ref, self._adapting, -1, dz):
                return dz  # else Python recomputes it, raising the error that fits
        q, v, a = state.q, state.v, state.a
        r = self.gains[self.mode].projected_error(state)  # Bᵀ P e
        if self._logdet:
            est = self._load(state, z)
            model = est.model
            model.gravity = self._no_gravity  # then ABA(q, 0, r) = D̂⁻¹ r
            y = np.asarray(pin.aba(model, est.data, q, self._zero_v, r))
            model.gravity = self._gravity
            if not np.all(np.isfinite(y)):
                raise EstimateInertiaError(estimate_fault(est, z, "D̂⁻¹ r is not finite"))
        else:
            y = self.solve_inertia(q, z, r)
            self._key = (0, -1)  # solve_inertia wrote θ̂ itself
        gradient, lay = self._gradient, self.robot.layout
        np.matmul(pin.computeJointTorqueRegressor(self.robot.model, self.robot.data, q, v, a).T, y,
                  out=gradient[lay.inertial])
        np.multiply(a, y, out=gradient[lay.armature])
        if lay.viscous is not None and lay.coulomb is not None:
            np.multiply(v, y, out=gradient[lay.viscous])
            np.multiply(np.sign(v), y, out=gradient[lay.coulomb])
        return self.update(z, gradient, self.error_norm(state))

    def solve_inertia(self, q: FloatArray, theta: FloatArray, rhs: FloatArray) -> FloatArray:
        """D̂(θ, q)⁻¹ rhs; EstimateInertiaError naming the joint and the body at fault if D̂ is not positive definite.

        ``q`` [rad], ``theta`` [units of θ]; a ``rhs`` in [N·m] gives [rad/s²].

        With the log-det metric every body's estimate is physically consistent and the armatures are ≥ 0,
        so D̂ is positive definite by construction and the product is Pinocchio's ABA on the estimate
        model without gravity (ABA(q, 0, r) = D̂⁻¹ r, armature included), checked only for a finite result.
        Without it (``consistency = "none"``) D̂ is factorised by Cholesky, which is the check.
        """
        est = self._estimate
        set_model_parameters(est.model, est.layout, theta)
        self._key = (0, -1)
        if self._logdet:
            est.model.gravity = self._no_gravity
            y = np.asarray(pin.aba(est.model, est.data, q, self._zero_v, rhs))
            est.model.gravity = self._gravity
            if np.all(np.isfinite(y)):
                return y
            raise EstimateInertiaError(estimate_fault(est, theta, "D̂⁻¹ r is not finite"))
        m = pin.crba(est.model, est.data, q)  # upper triangle is what LAPACK reads
        c, info = lapack.dpotrf(m, lower=0, clean=0)
        pivots = np.diagonal(c)
        if info != 0 or pivots.min() / pivots.max() < SINGULAR_PIVOT_RATIO:
            index = info - 1 if info != 0 else int(np.argmin(pivots))
            joint = est.joint_names[index]
            raise EstimateInertiaError(estimate_fault(est, theta, f"D̂ is not positive definite at joint {joint!r}"))
        y, _ = lapack.dpotrs(c, rhs, lower=0)
        return np.asarray(y)

    def lyapunov(self, state: LoopState, z: FloatArray, theta_true: FloatArray) -> float:
        """V = eᵀ P_i e + Σ_j θ̃_jᵀ Γ_j⁻¹ θ̃_j (eq. 5.37), frozen parameters (Γ = 0) left out."""
        return self.gains[self.mode].error_energy(state) + self.parameter_energy(z, theta_true)

    def lyapunov_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        out: FloatArray = _error_energy_many(self.gains, trace) + self.parameter_energy_many(trace, theta_true)
        return out


def _error_energy_many(gains: Sequence[ModeGains], trace: Trace) -> FloatArray:
    out = np.empty(len(trace.t))
    for mode, g in enumerate(gains):
        mask = trace.mode == mode
        if np.any(mask):
            out[mask] = g.error_energy_many(trace, mask)
    return out


def estimate_fault(robot: Robot, theta: FloatArray, what: str) -> str:
    """Why an estimate θ̂ makes D̂ unusable, naming the bodies and joints at fault, and what to change."""
    lay, names = robot.layout, robot.parameter_names()
    if not np.isfinite(theta).all():  # eigvalsh would raise NumPy's LinAlgError
        return f"{what}: the estimate is not finite (it overflowed within one step). Lower gamma or the step"
    lowest = consistency.smallest_eigenvalues(theta[lay.inertial])
    faults = []
    for body in np.flatnonzero(lowest <= 0.0):
        link = names[10 * int(body)].split(".")[0]
        faults.append(f"body {link!r} is not physically consistent (mass {theta[10 * int(body)]:.3g} kg, "
                      f"pseudo-inertia eigenvalue {lowest[body]:.3g})")
    for k in np.flatnonzero(theta[lay.armature] < 0.0):
        faults.append(f"the armature of joint {robot.joint_names[int(k)]!r} is {theta[lay.armature][k]:.3g} kg·m²")
    found = "; ".join(faults) if faults else "every body is consistent but D̂ is numerically singular"
    return (f"{what}: {found}. Use consistency = 'logdet' (the default), which keeps every body consistent and "
            "the armatures >= 0, or a lower gamma")
