"""The interface every desired trajectory implements: q_d(t), q̇_d(t), q̈_d(t) for n joints."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Reference(ABC):
    """A desired trajectory of n joints.

    Positions are in [rad] for revolute joints and [m] for prismatic ones; velocities and
    accelerations in the matching [rad/s], [rad/s²] or [m/s], [m/s²]; times in [s].
    """

    n: int

    @abstractmethod
    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q_d [rad], q̇_d [rad/s], q̈_d [rad/s²]) at time t [s]: three arrays of shape (n,)."""

    @abstractmethod
    def evaluate_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The same for an array of times t [s]: three arrays of shape (len(t), n)."""
