"""One update of a loop's estimate: z + h·ż, shortened where a whole step would leave the consistent set.

Euler's step can cross the boundary the continuous flow never reaches: the update then takes half the step, and half
again, at most SHORTENINGS times; a body whose mass is held at its bound raises EstimateBoundError at once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import EstimateBoundError, EstimateConsistencyError
from piecewise_adaptive.loop.inputs import finite

if TYPE_CHECKING:
    from piecewise_adaptive.controllers.base import Controller

#: halvings of an update that would leave the consistent set before the step is refused (2^-20 of it at the least)
SHORTENINGS = 20


def update(law: Controller, z: FloatArray, dz: FloatArray, h: float) -> tuple[FloatArray, bool]:
    """z + h·ż [the law's state] with the law's bounds enforced, h [s] halved while the estimate would leave the
    consistent set: (the new state, whether h was shortened). EstimateConsistencyError if it still does at
    2^-SHORTENINGS h or ż is not finite; EstimateBoundError (a mass held at its bound) at once."""
    if not finite(dz):
        raise EstimateConsistencyError("the estimate's rate became non-finite within one step")
    step = h
    for _ in range(SHORTENINGS):
        z_new: FloatArray = z + step * dz
        try:
            law.post_step(z_new)
            break
        except EstimateBoundError:
            raise
        except EstimateConsistencyError:
            step *= 0.5
    else:  # the last try: raises if the estimate still leaves the set
        z_new = z + step * dz
        law.post_step(z_new)
    if not finite(z_new):
        raise EstimateConsistencyError("the estimate became non-finite within one step")
    return z_new, step < h
