"""ModeBank: one parameter estimate θ̂_i per working mode; a single estimate is a bank of one slot."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ConfigError, ShapeError, UnknownNameError

FloatArray = NDArray[np.float64]


class ModeBank:
    """Estimates θ̂ [one row per slot] and the slot each mode reads and updates.

    ``ModeBank.per_mode(...)`` gives each mode its own slot (the thesis's eqs. 5.35–5.36);
    ``ModeBank.single(...)`` maps every mode to one shared slot (the "existing" law of sec. 5.5).
    """

    def __init__(self, mode_names: Sequence[str], slot_of_mode: Sequence[int], estimates: ArrayLike) -> None:
        self.mode_names = [str(m) for m in mode_names]
        if len(set(self.mode_names)) != len(self.mode_names):
            raise ConfigError("mode names", self.mode_names, "distinct names")
        self.slot_of_mode = np.array(slot_of_mode, dtype=int)
        est = _checks.array(estimates, "estimates")
        if est.ndim != 2:
            raise ShapeError("estimates", est.shape, "(n_slots, n_parameters)")
        if self.slot_of_mode.shape != (len(self.mode_names),):
            raise ShapeError("slot_of_mode", self.slot_of_mode.shape, (len(self.mode_names),))
        if self.slot_of_mode.min() < 0 or self.slot_of_mode.max() >= est.shape[0]:
            raise ConfigError("slot_of_mode", self.slot_of_mode.tolist(), f"slots in 0..{est.shape[0] - 1}")
        self.estimates: FloatArray = est

    @classmethod
    def per_mode(cls, initial: Mapping[str, ArrayLike]) -> ModeBank:
        """One slot per mode, starting from ``initial[mode]``."""
        names = list(initial)
        return cls(names, range(len(names)), np.array([np.asarray(initial[m], dtype=float) for m in names]))

    @classmethod
    def single(cls, mode_names: Sequence[str], initial: ArrayLike) -> ModeBank:
        """One slot shared by every mode."""
        return cls(mode_names, [0] * len(mode_names), np.atleast_2d(np.asarray(initial, dtype=float)))

    @property
    def n_slots(self) -> int:
        return int(self.estimates.shape[0])

    @property
    def n_parameters(self) -> int:
        return int(self.estimates.shape[1])

    def index(self, mode: str | int) -> int:
        """Index of a mode given by name or index."""
        if isinstance(mode, (int, np.integer)) and not isinstance(mode, bool):
            if 0 <= int(mode) < len(self.mode_names):
                return int(mode)
            raise UnknownNameError("mode index", mode, [str(i) for i in range(len(self.mode_names))])
        if mode not in self.mode_names:
            raise UnknownNameError("mode", mode, self.mode_names)
        return self.mode_names.index(str(mode))

    def slot(self, mode: str | int) -> int:
        """The slot a mode reads and updates."""
        return int(self.slot_of_mode[self.index(mode)])

    def estimate(self, mode: str | int) -> FloatArray:
        """A copy of the estimate the mode uses."""
        out: FloatArray = self.estimates[self.slot(mode)].copy()
        return out

    def store(self, mode: str | int, theta: FloatArray) -> None:
        """Write the estimate of a mode's slot (only that slot changes)."""
        self.estimates[self.slot(mode)] = theta

    def copy(self) -> ModeBank:
        return ModeBank(self.mode_names, self.slot_of_mode.tolist(), self.estimates.copy())
