"""The controller interface the simulator drives."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class Controller(ABC):
    """A control law u = κ(t, q, q̇, z) with a continuous internal state z (the active estimate).

    The simulator calls ``begin_segment`` when a mode becomes active, integrates z with
    ``state_derivative`` (which may read the plant's true q̈) and hands z back with ``end_segment``.
    """

    kind: str = ""
    n_state: int = 0

    def begin_segment(self, mode: int) -> FloatArray:
        """Make ``mode`` the active one; return the state z it starts from."""
        self.mode = mode
        return np.zeros(0)

    def end_segment(self, mode: int, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """Store the state reached at the end of the mode's segment."""

    @abstractmethod
    def torque(
        self, t: float, q: FloatArray, v: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        """Joint torques u [N·m]."""

    def state_derivative(
        self, q: FloatArray, v: FloatArray, a: FloatArray, z: FloatArray,
        qd: FloatArray, vd: FloatArray, ad: FloatArray,
    ) -> FloatArray:
        """ż given the plant's acceleration a [rad/s²] (the simulator calls it right after ``torque``)."""
        return np.zeros(0)

    def post_step(self, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """Called by the simulator after every step with the state z, which it may change in place."""

    @property
    def estimate_shape(self) -> tuple[int, int]:
        """Shape of ``estimates()``: (n_slots, n_parameters), (0, 0) for a law without estimates."""
        return (0, 0)

    def estimates(self, z: FloatArray) -> FloatArray:
        """Every estimate slot [n_slots × n_parameters], the active one taken from z (for logging)."""
        return np.zeros((0, 0))

    @abstractmethod
    def lyapunov(
        self, q: FloatArray, v: FloatArray, z: FloatArray, qd: FloatArray, vd: FloatArray,
        theta_true: FloatArray,
    ) -> float:
        """The law's Lyapunov function V; ``theta_true`` [n_modes × n_parameters] is for analysis only."""
