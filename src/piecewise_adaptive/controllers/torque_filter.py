"""The filtered torque equation Φ θ* = y [n rows], free of q̈, over the steps of a loop.

τ = W(q, q̇, q̈) θ* is rewritten through the momentum p = D(q) q̇ as τ = ṗ − ℓ (no q̈), and both sides pass through
one low-pass filter H = (a/(s + a))ᵏ: Φ = s·H[Y_p] − H[Y_ℓ], y = H[τ], exact for any motion while θ* is constant.
Each section is discretised exactly for inputs linear over a step (first-order hold), the filter restarts at rest
with every segment, and its state is replaced, never changed in place (snapshots are references). The derivation
and how each term is computed: docs/site/explanation/learning.md ("The torque equation without q̈").
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.momentum import MomentumRegressor
from piecewise_adaptive.model.robot import Robot

Order = Literal[1, 2]


class TorqueFilter:
    """Φ [n × p, N·m per unit parameter] and y [n, N·m] of one filter of bandwidth a [1/s] and order k."""

    def __init__(self, robot: Robot, bandwidth: float, order: Order = 2) -> None:
        self.robot = robot
        self.bandwidth = bandwidth
        self.order = order
        n, p = robot.nv, robot.n_parameters
        self._n, self._p = n, p
        self._regressor = MomentumRegressor(robot)
        zero_np, zero_n = np.zeros((n, p)), np.zeros(n)
        #: the sections' states: H¹, H² of Y_p, Y_ℓ and τ, and the last samples of their inputs
        self.states: tuple[FloatArray, ...] = (zero_np,) * 4 + (zero_n,) * 2
        self.last: tuple[FloatArray, FloatArray] = (zero_np, zero_np)
        self.phi: FloatArray = zero_np
        self.y: FloatArray = zero_n

    def pieces(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(Y_p, Y_ℓ) at (q, q̇) [n × p each]: p = Y_p θ [N·m·s], ℓ = Y_ℓ θ [N·m], τ = ṗ − ℓ (``MomentumRegressor``)."""
        return self._regressor.at(q, v)

    def restart(self, q: FloatArray, v: FloatArray) -> None:
        """Start at rest at (q [rad], q̇ [rad/s]): Φ = 0, y = 0."""
        momentum, rest = self.pieces(q, v)
        zero_np, zero_n = np.zeros((self._n, self._p)), np.zeros(self._n)
        self.states = (momentum, momentum, zero_np, zero_np, zero_n, zero_n)
        self.last = (momentum, rest)
        self.phi, self.y = zero_np, zero_n

    def step(self, q: FloatArray, v: FloatArray, h: float, tau0: FloatArray | None, tau1: FloatArray) -> None:
        """Absorb a step of h [s] that ended at (q, q̇), the joint torque going linearly from τ0 to τ1 [N·m]
        over it (held: τ0 = τ1); ``tau0=None``: y is τ1 itself, H[τ] carried outside (a continuous loop's z)."""
        momentum, rest = self.pieces(q, v)
        keep = math.exp(-self.bandwidth * h)
        c = -math.expm1(-self.bandwidth * h) / (self.bandwidth * h)  # (1 − λ)/(a h)
        now, before = 1.0 - c, c - keep  # x ← λ x + (1 − c) u1 + (c − λ) u0: exact for u linear over the step

        def section(x: FloatArray, u0: FloatArray, u1: FloatArray) -> FloatArray:
            out: FloatArray = keep * x + now * u1 + before * u0
            return out

        p1, p2, l1, l2, t1, t2 = self.states
        p0, r0 = self.last
        p1_new, l1_new = section(p1, p0, momentum), section(l1, r0, rest)
        p2_new, l2_new = section(p2, p1, p1_new), section(l2, l1, l1_new)
        if tau0 is None:
            t1_new, t2_new = t1, t2
        else:
            t1_new = section(t1, tau0, tau1)
            t2_new = section(t2, t1, t1_new)
        self.states = (p1_new, p2_new, l1_new, l2_new, t1_new, t2_new)
        self.last = (momentum, rest)
        a = self.bandwidth
        if self.order == 1:
            self.phi = a * (momentum - p1_new) - l1_new
            self.y = t1_new if tau0 is not None else tau1
        else:
            self.phi = a * (p1_new - p2_new) - l2_new
            self.y = t2_new if tau0 is not None else tau1

    def snapshot(self) -> tuple[object, ...]:
        return (self.states, self.last, self.phi, self.y)

    def restore(self, saved: tuple[object, ...]) -> None:
        self.states, self.last, self.phi, self.y = saved  # type: ignore[assignment]
