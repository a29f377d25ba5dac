"""What the arm learnt, carried to the modes not used yet (``[detection] new_from = "transferred"``).

Modes differ by their payloads; the arm is the same in all of them. So a declared mode never used is taken as its
prior plus the correction the base mode (the one the loop started in) has learnt, θ̂_i = θ̂_i(0) + θ̂_b − θ̂_b(0): the
learnt arm with the declared payload's difference. The detector tests it by that model, and its slot starts from it
when it is first used. The priors are the bank's estimates when the law was built: from a saved bank, what the base
mode learnt since it was loaded. Why: docs/site/explanation/detection.md.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.bounds import Bounds
from piecewise_adaptive.model import consistency


class Transfer:
    """The priors [modes × parameters] of every mode, which modes are ``declared`` (a created slot's prior is a
    placeholder: nothing to transfer to or from) and the ``base`` mode whose learnt correction the others get."""

    def __init__(self, priors: FloatArray, declared: NDArray[np.bool_], base: int) -> None:
        self.priors = priors.copy()
        self.declared = declared.copy()
        self.base = base

    def predict(self, estimates: FloatArray, used_for: FloatArray) -> None:
        """Each declared mode never used (``used_for`` [s] 0) in ``estimates`` [modes × parameters], in place: its
        prior plus the base row's learnt correction."""
        fresh = self.declared & (used_for == 0.0)
        if fresh.any():
            estimates[fresh] = self.priors[fresh] + (estimates[self.base] - self.priors[self.base])

    def start(self, mode: int, base: FloatArray, bounds: Bounds, inertial: slice | None) -> FloatArray | None:
        """``mode``'s first estimate from the base mode's estimate ``base`` [parameters], into the ``bounds``; None
        where that leaves the physically consistent set (checked on ``inertial``, the log-det metric's block: the
        prior is used then)."""
        theta: FloatArray = self.priors[mode] + (base - self.priors[self.base])
        bounds.enforce(theta)
        if inertial is not None and consistency.smallest_eigenvalues(theta[inertial]).min() <= 0.0:
            return None
        return theta
