"""The switch between learnt modes as a sequential test: Page's CUSUM of the log-likelihood ratio of each candidate's
residual against the mode in use's (Basseville & Nikiforov, *Detection of Abrupt Changes*, 1993, §2.2), with the
noise of each residual channel measured on the mode in use while it explains the motion, and each learnt candidate's
residual carried into the mode in use's noise (``carried``).

Under the mode in use m, a residual channel c of joint k is taken as Gaussian with the variance σ²_mck measured on m;
each step adds the log-likelihood ratio ``scale_c · Σ_k (ρ_mck² − ρ_jck²) / (2 σ²_mck)`` of candidate j, at most
half the threshold, so that no single step (a glitch, a Coulomb reversal) decides alone: a switch that clean
measurements show at once is found in two control periods, and one in noise when its evidence allows. The
explanation: docs/site/explanation/detection.md.
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
from scipy import linalg

from piecewise_adaptive._typing import FloatArray, IntArray

#: a residual sample more than this many variances off counts as this many when the noise is measured (once ready)
WINSOR = 9.0
#: [1/s] the rate at which the velocities' median spread is tracked: a step moves it by a factor e^(±TRACK·h)
TRACK = 3.0
#: the median of |x| for a standard normal x
MEDIAN = 0.6744897501960817
#: [s] a mode's noise is measured for this long before it decides (an exact mean until then, a 1 s average after)
MEASURE_TIME = 0.2


def carried(inertias: FloatArray, mode: int, residuals: FloatArray, modes: IntArray, share: FloatArray) -> FloatArray:
    """The ``residuals`` [modes × channels × joints] [N·m] with the raw channel of ``modes`` carried into ``mode``'s
    noise: ρ_j + s ⊙ (D_m D_j⁻¹ ρ_j − ρ_j), ``inertias`` D_j(q) [modes × joints × joints] [kg·m²], ``share`` s
    [joints] the part of the raw channel's noise that the velocities' explains. Velocity noise v enters mode j's raw
    residual as D_j Δv/h: carried, every candidate's carries mode m's D_m Δv/h, so that a candidate differs from m by
    its prediction alone, not by how its inertia scales the noise (a lighter model's residual was the smaller on noise
    alone, and won by it). A torque's noise enters every mode alike and is left as it is; so is the filtered channel
    (its noise is the models' errors) and a mode whose D_j is not positive definite."""
    out = residuals.copy()
    for j in modes:  # (a few modes; no loop over joints)
        try:
            factor = linalg.cho_factor(inertias[j], lower=True, check_finite=False)
        except linalg.LinAlgError:
            continue
        raw = residuals[j, 0]
        out[j, 0] = raw + share * (inertias[mode] @ linalg.cho_solve(factor, raw, check_finite=False) - raw)
    return out


class ChangeTest:
    """Each mode's measured residual noise and each candidate's evidence against the mode in use; state replaced,
    never changed in place (snapshots hold the old arrays)."""

    def __init__(self, modes: int, channels: int, joints: int) -> None:
        self.noise = np.full((modes, channels, joints), np.nan)  # σ² [N²·m²] per mode, channel, joint
        self.measured = np.zeros(modes)  # [s] each mode's noise has been measured
        self.evidence = np.zeros((modes, channels))  # the CUSUM S_jc [-] of each candidate against the mode in use
        self.score = np.zeros((modes, channels))  # the same without the cap: what ranks candidates that win at once
        self.spread = np.zeros(joints)  # [rad/s] the median size of the measured q̇'s third difference (0: none yet)

    def ready(self, mode: int) -> bool:
        """Whether ``mode``'s noise has been measured long enough to test against it."""
        return bool(self.measured[mode] >= MEASURE_TIME)

    def measure(self, mode: int, residuals: FloatArray, h: float, least: float) -> None:
        """Absorb a step of h [s] of ``mode``'s own residuals [channels × joints] [N·m] into its noise, each
        variance at least ``least`` [N²·m²]."""
        x = residuals * residuals
        known = self.noise[mode] if self.measured[mode] > 0.0 else x
        if self.ready(mode):  # (not before: a mean of a few samples would clip ordinary ones)
            x = np.minimum(x, WINSOR * known)
        weight = max(1.0 - float(np.exp(-h)), h / (self.measured[mode] + h))  # the exact mean over the first second
        noise = self.noise.copy()
        noise[mode] = np.maximum(known + weight * (x - known), least)
        measured = self.measured.copy()
        measured[mode] += h
        self.noise, self.measured = noise, measured

    def measure_velocity(self, third: FloatArray, h: float) -> None:
        """Absorb a step of h [s]'s third difference q̇_k − 3q̇_{k−1} + 3q̇_{k−2} − q̇_{k−3} [rad/s] (a smooth motion's
        is h³ times the third derivative of q̇, far below the noise's): the median of its size, tracked (a step of
        ±TRACK·h in its logarithm), is robust to the jumps of q̈ at a Coulomb reversal or a switch, which a mean square
        took for noise."""
        x = np.abs(third)
        self.spread = np.where(self.spread > 0.0, self.spread * np.exp(TRACK * h * np.sign(x - self.spread)), x)

    @property
    def jitter(self) -> FloatArray:
        """σ_v² [rad²/s²] per joint: white velocity noise σ_v gives the third difference a median size of
        MEDIAN·√20·σ_v."""
        out: FloatArray = (self.spread / (MEDIAN * math.sqrt(20.0))) ** 2
        return out

    def share(self, mode: int, inertia: FloatArray, h: float) -> FloatArray:
        """The part [0, 1] of ``mode``'s raw residual noise per joint that its velocities' explains: Σ_k D_jk² ·
        2σ_v,k²/h² over the measured variance, ``inertia`` D_m(q) [kg·m²]."""
        share: FloatArray = np.nan_to_num(np.minimum(1.0, (inertia * inertia) @ (2.0 * self.jitter / (h * h))
                                                      / self.noise[mode, 0]))
        return share

    def update(self, mode: int, residuals: FloatArray, scales: FloatArray, candidates: IntArray, threshold: float
               ) -> IntArray:
        """One step of every candidate's CUSUM against ``mode`` from all modes' ``residuals`` [modes × channels ×
        joints] [N·m]; ``scales`` [-] per channel: the independent samples a step of it holds. Returns the candidates
        whose evidence reached ``threshold`` on a channel (several may at once: each step counts at most half of it,
        so the evidence does not rank them)."""
        others = candidates[candidates != mode]
        evidence, score = np.zeros_like(self.evidence), np.zeros_like(self.score)
        if others.size:
            sq = residuals * residuals
            llr = scales * np.einsum("jck,ck->jc", sq[mode] - sq[others], 0.5 / self.noise[mode])
            evidence[others] = np.maximum(0.0, self.evidence[others] + np.minimum(llr, 0.5 * threshold))
            score[others] = np.maximum(0.0, self.score[others] + llr)
        self.evidence, self.score = evidence, score
        out: IntArray = others[evidence[others].max(axis=1, initial=0.0) >= threshold]
        return out

    def strongest(self, winners: IntArray, channels: int = 2) -> int:
        """Of candidates that won at once, the one with the most evidence before the cap on the first ``channels``
        channels (1: the raw one alone)."""
        return int(winners[np.argmax(self.score[winners, :channels].max(axis=1))])

    def reset(self) -> None:
        """A switch: every candidate's evidence starts again."""
        self.evidence, self.score = np.zeros_like(self.evidence), np.zeros_like(self.score)

    def copy_slot(self, slot: int, source: int) -> None:
        """A created slot taken up: its model carries ``source``'s estimate, so it starts with ``source``'s noise."""
        noise, measured = self.noise.copy(), self.measured.copy()
        noise[slot], measured[slot] = noise[source], measured[source]
        self.noise, self.measured = noise, measured

    def snapshot(self) -> tuple[FloatArray, ...]:
        return self.noise, self.measured, self.evidence, self.score, self.spread

    def restore(self, saved: object) -> None:
        self.noise, self.measured, self.evidence, self.score, self.spread = cast("tuple[Any, ...]", saved)
