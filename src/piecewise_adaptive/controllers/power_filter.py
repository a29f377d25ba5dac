"""The filtered power balance φ θ* = y, over the steps of a loop (see ``energy`` and ``controllers.learning``).

Over each step [t0, t0 + h], (Δe + ∫f) θ* = ∫q̇ᵀu dt holds exactly inside a mode; the filter is the
exponentially weighted average of those step equations,

    φ ← λ φ + (1 − λ)(Δe + ∫f)/h,   y ← λ y + (1 − λ) work/h,   λ = exp(−a h),

so φ θ* = y holds exactly for any sequence of steps while θ* is constant, and the prediction error of an
estimate is ε = φ θ̂ − y = φ θ̃. Its state is replaced, never changed in place (snapshots are references).
"""

from __future__ import annotations

import math

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.energy import energy_regressor_into
from piecewise_adaptive.robot import Robot


class PowerFilter:
    """φ [W per unit parameter] and y [W] of one filter of bandwidth a [1/s]."""

    def __init__(self, robot: Robot, bandwidth: float) -> None:
        self.robot = robot
        self.bandwidth = bandwidth
        lay = robot.layout
        self.friction = lay.viscous is not None and lay.coulomb is not None
        self._p, self._n = robot.n_parameters, robot.nv
        self.e_last = np.zeros(self._p)
        self.phi = np.zeros(self._p)
        self.y = 0.0

    def restart(self, q: FloatArray, v: FloatArray) -> None:
        """Start empty at (q [rad], q̇ [rad/s])."""
        self.e_last = energy_regressor_into(self.robot, np.zeros(self._p), q, v)
        self.phi, self.y = np.zeros(self._p), 0.0

    def step(self, q: FloatArray, v: FloatArray, h: float, work: float, friction: FloatArray | None) -> None:
        """Absorb a step of h [s] that ended at (q, q̇), the joint torques having done ``work`` [J]; ``friction`` =
        (∫q̇² [rad²/s], ∫|q̇| [rad]) per joint over it where the model has friction columns."""
        e = energy_regressor_into(self.robot, np.zeros(self._p), q, v)
        increment = e - self.e_last
        if self.friction and friction is not None:
            lay = self.robot.layout
            increment[lay.viscous] += friction[: self._n]
            increment[lay.coulomb] += friction[self._n :]
        keep = math.exp(-self.bandwidth * h)
        self.phi = keep * self.phi + ((1.0 - keep) / h) * increment
        self.y = keep * self.y + (1.0 - keep) * work / h
        self.e_last = e

    def snapshot(self) -> tuple[FloatArray, FloatArray, float]:
        return (self.e_last, self.phi, self.y)

    def restore(self, saved: tuple[FloatArray, FloatArray, float]) -> None:
        self.e_last, self.phi, self.y = saved
