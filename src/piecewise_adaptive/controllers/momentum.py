"""A robot's momentum balance τ = ṗ − ℓ(q, q̇), linear in θ and free of q̈: its regressors (Y_p, Y_ℓ), which the
learner's torque filter and the detector's residual share (docs/site/explanation/learning.md, "The torque equation
without q̈"; detection.md, "The residual")."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.model.robot import Robot

#: the central difference's half step [rad or m] along q̇/‖q̇‖ for Ḋ q̇: its rounding (ε/δ) is 2e-11 of the regressor,
#: its truncation (δ²) grows with |q̇|²: 5e-12–1.1e-10 of the pieces' largest entry on the bundled arms at |q̇_j| ≤ 2
#: rad/s (tests/test_native_passes.py; the compiled core's pieces are exact, native/src/passes.hpp)
DELTA = 1e-5


class MomentumRegressor:
    """(Y_p, Y_ℓ) of ``robot`` at (q, q̇) [n × p each, in its parameter layout]: p = D(q) q̇ = Y_p θ [N·m·s] (armature
    included) and ℓ = Ḋ q̇ − C(q, q̇) q̇ − g(q) − F_v q̇ − F_c sign(q̇) = C(q, q̇)ᵀ q̇ − g(q) − friction = Y_ℓ θ [N·m]."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        n, p = robot.nv, robot.n_parameters
        self._n, self._p = n, p
        lay = robot.layout
        self._inertial, self._diag = lay.inertial, np.arange(n)
        self._armature = lay.armature.start + self._diag
        friction = lay.viscous is not None and lay.coulomb is not None
        self._viscous = lay.viscous.start + self._diag if friction else None  # type: ignore[union-attr]
        self._coulomb = lay.coulomb.start + self._diag if friction else None  # type: ignore[union-attr]
        self._free = robot.model.copy()  # gravity off: its regressor at (q, 0, q̇) is D(q) q̇'s
        self._free.gravity.linear = np.zeros(3)
        self._free_data = self._free.createData()
        self._zero = np.zeros(n)

    def at(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(Y_p, Y_ℓ) at (q [rad], q̇ [rad/s]): four joint-torque regressor calls, Ḋ q̇ by a central difference."""
        n, p, inertial = self._n, self._p, self._inertial
        free, data, zero = self._free, self._free_data, self._zero
        momentum = np.zeros((n, p))
        momentum[:, inertial] = pin.computeJointTorqueRegressor(free, data, q, zero, v)
        momentum[self._diag, self._armature] = v
        rest = np.zeros((n, p))
        speed = float(np.sqrt(v @ v))
        if speed > 0.0:  # Ḋ q̇ = ∂(D q̇)/∂q · q̇, a central difference along q̇
            step = (DELTA / speed) * v
            np.copyto(rest[:, inertial], pin.computeJointTorqueRegressor(free, data, q + step, zero, v))
            rest[:, inertial] -= pin.computeJointTorqueRegressor(free, data, q - step, zero, v)
            rest[:, inertial] *= speed / (2.0 * DELTA)
        rest[:, inertial] -= pin.computeJointTorqueRegressor(self.robot.model, self.robot.data, q, v, zero)
        if self._viscous is not None and self._coulomb is not None:
            rest[self._diag, self._viscous] = -v
            rest[self._diag, self._coulomb] = -np.sign(v)
        return momentum, rest

    def mass(self, q: FloatArray) -> FloatArray:
        """Y_D at q [rad]: D(q) = Y_D θ [kg·m², n·n × p, row j·n + k the entry D_jk], one regressor call per
        joint."""
        n, p = self._n, self._p
        out = np.zeros((n, n, p))  # [row j, column k, parameter]
        data, zero, unit = self._free_data, self._zero, np.eye(n)
        for k in range(n):  # column k: the torque of q̈ = e_k at rest, gravity off
            out[:, k, self._inertial] = pin.computeJointTorqueRegressor(self._free, data, q, zero, unit[k])
        out[self._diag, self._diag, self._armature] = 1.0
        return out.reshape(n * n, p)

    def inertias(self, q: FloatArray, estimates: FloatArray) -> FloatArray:
        """Every mode's D_i(q) [kg·m², modes × n × n] from its θ̂ (``estimates`` [modes × parameters]): Y_D θ̂_i (the
        compiled core's ``mode_inertias``, by CRBA)."""
        n = self._n
        out: FloatArray = (estimates @ self.mass(q).T).reshape(-1, n, n)
        return out


def mean_sign(a: FloatArray, b: FloatArray) -> FloatArray:
    """The mean of sign(q̇) over a step in which q̇ goes linearly from ``a`` to ``b`` [-]: (|b| − |a|)/(b − a), sign(a)
    where they are equal. The end points' mean (0 at a reversal) missed F_c of a joint reversing mid-step by up to
    F_c, the residual's largest error on an arm with Coulomb friction."""
    d = b - a
    moved = d != 0.0
    out: FloatArray = np.where(moved, (np.abs(b) - np.abs(a)) / np.where(moved, d, 1.0), np.sign(a))
    return out
