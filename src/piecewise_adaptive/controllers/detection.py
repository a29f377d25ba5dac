"""Modes detected, not told: the bank's estimates as a bank of models, the best predictor of the power balance
taken as the active mode (multiple-model identification, Narendra & Balakrishnan, IEEE TAC 1997).

Each mode i's estimate predicts the filtered power balance (``power_filter``; a filter of its own, never
restarted, bandwidth ``bandwidth``): ε_i = φ θ̂_i − y [W], normalised by the running RMS of y so that the
indices are dimensionless, e_i = ε_i / rms(y). The performance index is

    J_i(t) = α e_i(t)² + β m_i(t),   ṁ_i = −λ m_i + λ e_i²   (m_i: e_i² averaged over the last 1/λ seconds)

and the controller uses the mode with the smallest J_i among the candidates (all modes, or those a hint
allows), switching only when it beats the one in use by the factor ``1 − hysteresis`` and at least
``dwell`` seconds after the last switch, so that it never chatters. Only the slot in use adapts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.controllers.power_filter import PowerFilter
from piecewise_adaptive.errors import ConfigError, UnknownNameError
from piecewise_adaptive.robot import Robot


@dataclass(frozen=True)
class Detection:
    """The ``[detection]`` settings. ``alpha``, ``beta``: weights of the instantaneous and the averaged normalised
    prediction error; ``forgetting`` λ [1/s]; ``hysteresis`` [-] in [0, 1); ``dwell`` [s]; ``bandwidth`` [1/s] of
    the detection filter; ``hints``: hint name -> the modes it allows (e.g. {"closed": ["part", "tool"]})."""

    enabled: bool = False
    alpha: float = 1.0
    beta: float = 1.0
    forgetting: float = 20.0
    hysteresis: float = 0.3
    dwell: float = 0.05
    bandwidth: float = 40.0
    hints: Mapping[str, Sequence[str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ConfigError("detection enabled", self.enabled, "true or false")
        _checks.nonnegative(self.alpha, "detection alpha")
        _checks.nonnegative(self.beta, "detection beta")
        if self.alpha + self.beta <= 0.0:
            raise ConfigError("detection alpha + beta", self.alpha + self.beta, "a positive sum")
        _checks.positive(self.forgetting, "detection forgetting [1/s]")
        _checks.nonnegative(self.dwell, "detection dwell [s]")
        _checks.positive(self.bandwidth, "detection bandwidth [1/s]")
        if not (0.0 <= self.hysteresis < 1.0):
            raise ConfigError("detection hysteresis", self.hysteresis, "a number in [0, 1)")

    def candidates(self, mode_names: Sequence[str]) -> dict[str, IntArray]:
        """Each hint's allowed mode indices; UnknownNameError for a mode the scenario does not have."""
        out = {}
        for hint, modes in self.hints.items():
            for m in modes:
                if m not in mode_names:
                    raise UnknownNameError(f"mode of detection hint {hint!r}", m, list(mode_names))
            out[hint] = np.array([mode_names.index(m) for m in modes], dtype=np.int64)
        return out


class Detector:
    """The indices J_i of every mode and the decision; state replaced, never changed in place."""

    def __init__(self, robot: Robot, settings: Detection, mode_names: Sequence[str]) -> None:
        self.settings = settings
        self.mode_names = list(mode_names)
        self.filter = PowerFilter(robot, settings.bandwidth)
        self.allowed = settings.candidates(self.mode_names)
        n = len(self.mode_names)
        self.memory = np.zeros(n)
        self.index = np.zeros(n)  # J_i
        self.power = 0.0  # running mean of y² [W²]
        self.since = math.inf  # [s] since the last switch
        self.mode = 0
        self.started = False

    def restart(self, q: FloatArray, v: FloatArray, mode: int) -> None:
        """The loop starts at (q, q̇) using ``mode``."""
        self.filter.restart(q, v)
        n = len(self.mode_names)
        self.memory, self.index, self.power, self.since = np.zeros(n), np.zeros(n), 0.0, math.inf
        self.mode, self.started = mode, True

    def observe(
        self, q: FloatArray, v: FloatArray, h: float, work: float, friction: FloatArray | None,
        estimates: FloatArray, hint: str | None = None,
    ) -> int:
        """Absorb a step of h [s] and return the mode to use; ``estimates`` [modes × parameters] is each mode's θ̂."""
        if hint is not None and hint not in self.allowed:
            raise UnknownNameError("detection hint", hint, sorted(self.allowed))
        f = self.filter
        f.step(q, v, h, work, friction)
        s = self.settings
        keep = math.exp(-s.forgetting * h)
        self.power = keep * self.power + (1.0 - keep) * f.y * f.y
        scale = math.sqrt(self.power) + 1e-12
        e2 = ((estimates @ f.phi - f.y) / scale) ** 2
        self.memory = keep * self.memory + (1.0 - keep) * e2
        self.index = s.alpha * e2 + s.beta * self.memory
        self.since += h
        candidates = self.allowed[hint] if hint is not None else np.arange(len(self.mode_names))
        best = int(candidates[np.argmin(self.index[candidates])])
        current_allowed = self.mode in candidates
        better = self.index[best] < (1.0 - s.hysteresis) * self.index[self.mode]
        if best != self.mode and (not current_allowed or (better and self.since >= s.dwell)):
            self.mode, self.since = best, 0.0
        return self.mode

    def snapshot(self) -> object:
        return (self.filter.snapshot(), self.memory, self.index, self.power, self.since, self.mode, self.started)

    def restore(self, saved: object) -> None:
        values = saved if isinstance(saved, tuple) else ()
        flt, self.memory, self.index, self.power, self.since, self.mode, self.started = values
        self.filter.restore(flt)
