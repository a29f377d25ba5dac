"""Finite Fourier series: the periodic excitation trajectory of identification (Swevers et al., 1997).

For joint j with H harmonics of the base angular frequency ω = 2π f:

    q_j(t) = q0_j + Σ_{k=1..H} (a_jk / (ω k)) sin(ω k t) − (b_jk / (ω k)) cos(ω k t)
    q̇_j(t) =        Σ_k a_jk cos(ω k t) + b_jk sin(ω k t)
    q̈_j(t) =        Σ_k ω k (−a_jk sin(ω k t) + b_jk cos(ω k t))

so a_jk, b_jk are velocity amplitudes [rad/s] ([m/s] for prismatic joints). The period is 1/f [s].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.reference.base import FloatArray, Reference
from piecewise_adaptive.reference.limits import joint_limits

UNLIMITED_REVOLUTE = math.pi / 2  # [rad] half range assumed for a revolute joint without position limits
UNLIMITED_PRISMATIC = 0.1  # [m] the same for a prismatic joint


class Fourier(Reference):
    """q_d(t) = offset + Σ_k (a_k/(ω k)) sin(ω k t) − (b_k/(ω k)) cos(ω k t), ω = 2π base_frequency.

    ``base_frequency`` [Hz] > 0. ``a``, ``b``: shape (n, H), velocity amplitudes [rad/s]
    ([m/s] for prismatic joints), one row per joint and one column per harmonic k = 1..H.
    ``offset`` q0 [rad] ([m]): a number or an n-vector. See the module docstring for q̇, q̈.
    """

    def __init__(self, base_frequency: float, a: ArrayLike, b: ArrayLike, offset: ArrayLike = 0.0) -> None:
        f = _checks.positive(base_frequency, "Fourier base frequency [Hz]")
        a_arr = _checks.array(a, "Fourier sine coefficients a [rad/s]")
        if a_arr.ndim != 2 or 0 in a_arr.shape:
            raise ShapeError("Fourier sine coefficients a [rad/s]", a_arr.shape, "(n joints, H harmonics)")
        b_arr = _checks.array(b, "Fourier cosine coefficients b [rad/s]")
        if b_arr.shape != a_arr.shape:
            raise ShapeError("Fourier cosine coefficients b [rad/s]", b_arr.shape, a_arr.shape)
        n, h = a_arr.shape
        off = _checks.array(offset, "Fourier offset q0 [rad]")
        off = np.full(n, float(off)) if off.ndim == 0 else _checks.vector(off, n, "Fourier offset q0 [rad]")
        self.n = int(n)
        self.base_frequency = f
        self.a = a_arr
        self.b = b_arr
        self.offset = off
        w = 2.0 * math.pi * f
        self._wk = w * np.arange(1, h + 1)  # ω k [rad/s]
        # out = [sin(ωkt), cos(ωkt)] @ K, K of shape (2H, 3n): q − q0, q̇, q̈ side by side
        wk = self._wk[:, None]
        sin_rows = np.concatenate([a_arr.T / wk, b_arr.T, -a_arr.T * wk], axis=1)
        cos_rows = np.concatenate([-b_arr.T / wk, a_arr.T, b_arr.T * wk], axis=1)
        self._K = np.ascontiguousarray(np.concatenate([sin_rows, cos_rows]))
        self._base = np.concatenate([off, np.zeros(2 * n)])

    @property
    def period(self) -> float:
        """1 / base_frequency [s]."""
        return 1.0 / self.base_frequency

    @property
    def harmonics(self) -> int:
        """H, the number of harmonics."""
        return int(self.a.shape[1])

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Analytic bounds per joint: max |q_j − q0_j| [rad] and max |q̇_j| [rad/s] over all t.

        |a sin x − b cos x| ≤ √(a² + b²), so max |q_j − q0_j| ≤ Σ_k √(a²+b²)/(ω k) and
        max |q̇_j| ≤ Σ_k √(a²+b²).
        """
        amp = np.hypot(self.a, self.b)
        return amp @ (1.0 / self._wk), amp.sum(axis=1)

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = self._wk * t
        out = self._base + np.concatenate([np.sin(x), np.cos(x)]) @ self._K
        n = self.n
        return out[:n], out[n : 2 * n], out[2 * n :]

    def evaluate_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        x = np.outer(np.asarray(t, dtype=float).reshape(-1), self._wk)
        out = self._base + np.concatenate([np.sin(x), np.cos(x)], axis=1) @ self._K
        n = self.n
        return out[:, :n], out[:, n : 2 * n], out[:, 2 * n :]

    @classmethod
    def within_limits(
        cls,
        robot: Robot,
        base_frequency: float = 0.1,
        harmonics: int = 5,
        fraction: float = 0.8,
        seed: int = 0,
    ) -> Fourier:
        """A random excitation that stays inside ``fraction`` of every joint's range and speed limit.

        Coefficients a_jk, b_jk are drawn from N(0, 1) / k (a decaying spectrum) with ``seed``; the
        offset is the middle of the joint range. Each joint is then scaled analytically with the
        bounds of ``bounds()`` so that |q_j − q0_j| ≤ fraction · (upper − lower)/2 and
        |q̇_j| ≤ fraction · velocity limit for all t. A joint without position limits (0 or
        infinite in the URDF) gets a half range of π/2 [rad] (0.1 [m] if prismatic) around 0; a
        joint without a velocity limit is bounded by its range only. ``base_frequency`` [Hz] > 0
        sets the period 1/f [s]; ``harmonics`` ≥ 1; 0 < ``fraction`` ≤ 1.
        """
        f = _checks.positive(base_frequency, "Fourier base frequency [Hz]")
        if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) or harmonics < 1:
            raise ConfigError("Fourier harmonics", harmonics, "an integer >= 1")
        frac = _checks.positive(fraction, "Fourier fraction of the joint limits")
        if frac > 1.0:
            raise ConfigError("Fourier fraction of the joint limits", fraction, "a number in (0, 1]")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ConfigError("Fourier seed", seed, "an integer")
        limits = joint_limits(robot)
        n, h = robot.nv, int(harmonics)
        rng = np.random.default_rng(int(seed))
        k = np.arange(1, h + 1)
        a = rng.standard_normal((n, h)) / k
        b = rng.standard_normal((n, h)) / k
        draft = cls(f, a, b)
        dq, dv = draft.bounds()
        offset = np.zeros(n)
        scale = np.empty(n)
        for j, lim in enumerate(limits):
            if lim.has_position:
                offset[j] = 0.5 * (lim.lower + lim.upper)
                half = 0.5 * (lim.upper - lim.lower)
            else:
                half = UNLIMITED_PRISMATIC if lim.prismatic else UNLIMITED_REVOLUTE
            s = frac * half / dq[j]
            if lim.has_velocity:
                s = min(s, frac * lim.velocity / dv[j])
            scale[j] = s
        return cls(f, a * scale[:, None], b * scale[:, None], offset)
