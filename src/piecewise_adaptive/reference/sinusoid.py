"""Sinusoidal reference: q_d = offset + amplitude · sin(2π f t + phase), joint by joint."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.reference.base import FloatArray, Reference


class Sinusoid(Reference):
    """q_d = offset + amplitude · sin(2π frequency t + phase), joint by joint.

    ``offset``, ``amplitude`` [rad], ``frequency`` [Hz] and ``phase`` [rad]: numbers or n-vectors.
    The thesis's ``q_d = sin(π t)`` is amplitude 1, frequency 0.5. ``n``: the number of joints. Raises ShapeError (a
    vector not of length n), ConfigError (``n`` not a whole number ≥ 1, a value not finite, a frequency < 0).
    """

    def __init__(
        self,
        n: int,
        amplitude: ArrayLike = 1.0,
        frequency: ArrayLike = 0.5,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
    ) -> None:
        self.n = n = _checks.count(n, "reference joints n")
        self.amplitude = _broadcast(amplitude, n, "reference amplitude [rad]")
        self.frequency = _broadcast(frequency, n, "reference frequency [Hz]")
        if np.any(self.frequency < 0.0):
            raise ConfigError("reference frequency [Hz]", frequency, "numbers >= 0")
        self.phase = _broadcast(phase, n, "reference phase [rad]")
        self.offset = _broadcast(offset, n, "reference offset [rad]")
        self._w = 2.0 * np.pi * self.frequency
        self._aw = self.amplitude * self._w  # the products evaluate_many forms, once (the same roundings)
        self._aw2 = -self.amplitude * self._w**2

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        arg = self._w * t
        arg += self.phase
        s, c = np.sin(arg), np.cos(arg)
        q = self.amplitude * s
        q += self.offset
        return q, self._aw * c, self._aw2 * s

    def evaluate_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        arg = np.outer(t, self._w) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return self.offset + self.amplitude * s, self.amplitude * self._w * c, -self.amplitude * self._w**2 * s


def _broadcast(value: ArrayLike, n: int, what: str) -> FloatArray:
    out = _checks.array(value, what)
    if out.ndim == 0:
        return np.full(n, float(out))
    return _checks.vector(out, n, what)
