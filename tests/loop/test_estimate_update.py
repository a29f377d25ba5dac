"""One update of a loop's estimate (estimate_update.py): halved while it would leave the consistent set, refused
at once where a mass held at its bound is the cause."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.loop.estimate_update import SHORTENINGS, update


class _Law:
    """A law whose post_step accepts z only while |z| ≤ 1 (a stand-in for the consistent set)."""

    def __init__(self, bound_error: bool = False) -> None:
        self.bound_error, self.tries = bound_error, 0

    def post_step(self, z: np.ndarray) -> None:
        self.tries += 1
        if self.bound_error:
            raise pa.EstimateBoundError("body 'b' left the set with its mass held at its bound")
        if np.abs(z).max() > 1.0:
            raise pa.EstimateConsistencyError("left the set")


def test_a_step_inside_is_taken_whole() -> None:
    law = _Law()
    z, shortened = update(law, np.zeros(2), np.array([1.0, -1.0]), 0.5)  # type: ignore[arg-type]
    np.testing.assert_array_equal(z, [0.5, -0.5])
    assert (shortened, law.tries) == (False, 1)


def test_a_step_that_leaves_is_halved_until_it_stays() -> None:
    law = _Law()
    z, shortened = update(law, np.zeros(1), np.array([10.0]), 1.0)  # type: ignore[arg-type]
    np.testing.assert_array_equal(z, [0.625])  # 10 → 5 → 2.5 → 1.25 → 0.625
    assert (shortened, law.tries) == (True, 5)


def test_beyond_the_last_halving_or_for_a_bound_the_error_is_raised() -> None:
    law = _Law()
    with pytest.raises(pa.EstimateConsistencyError, match="left the set"):
        update(law, np.zeros(1), np.array([1e300]), 1.0)  # type: ignore[arg-type]
    assert law.tries == SHORTENINGS + 1
    bounded = _Law(bound_error=True)
    with pytest.raises(pa.EstimateBoundError, match="held at its bound"):
        update(bounded, np.zeros(1), np.array([1.0]), 1.0)  # type: ignore[arg-type]
    assert bounded.tries == 1
    with pytest.raises(pa.EstimateConsistencyError, match="non-finite"):
        update(_Law(), np.zeros(1), np.array([np.nan]), 1.0)  # type: ignore[arg-type]
