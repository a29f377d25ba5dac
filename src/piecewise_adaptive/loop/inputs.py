"""What a real-time loop is handed, checked: vectors of its n joints named with their units, and the desired state.

The names carry units in brackets ([rad or m] where the arm has a slide) and are made once; a float64 vector of
the right shape, the loop's usual input, is checked in two cheap reductions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.reference import Reference

#: the inputs, in the order of ``LoopInputs.names``
Q, V, A_MEAS, Q_DES, V_DES, A_DES, TAU_MEAS = range(7)


class LoopInputs:
    """The inputs of a loop over ``n`` joints (``slides``: some are prismatic, so units read "rad or m"; ``joints``:
    their names, for the entry a message names)."""

    def __init__(self, n: int, slides: bool, joints: Sequence[str] = ()) -> None:
        self.n = n
        self.joints = tuple(joints) if len(joints) == n else ()
        pos, vel, acc = ("rad or m", "rad/s or m/s", "rad/s² or m/s²") if slides else ("rad", "rad/s", "rad/s²")
        force = "N·m or N" if slides else "N·m"
        #: the inputs' names in messages (q, v, a_meas, q_des, v_des, a_des, tau_meas)
        self.names = (f"q [{pos}]", f"v [{vel}]", f"a_meas [{acc}]", f"q_des [{pos}]", f"v_des [{vel}]",
                      f"a_des [{acc}]", f"tau_meas [{force}]")

    def vector(self, value: ArrayLike, which: int) -> FloatArray:
        """Input ``which`` (Q, V, ...) as n finite floats, or ShapeError / ConfigError naming it with its unit."""
        what = self.names[which]
        if type(value) is np.ndarray and value.dtype == np.float64:  # the loop's usual case, checked cheaply
            out: FloatArray = value
        else:
            out = _checks.real(value, what, f"{self.n} numbers")
        if out.shape != (self.n,):
            raise ShapeError(what, out.shape, (self.n,))
        if not finite(out):
            j = int(np.flatnonzero(~np.isfinite(out))[0])
            where = f"joint {self.joints[j]!r}" if self.joints else f"entry {j}"
            raise ConfigError(what, value if isinstance(value, (list, tuple)) else out.tolist(),
                              f"finite numbers ({where} is {out[j]})")
        return out

    def desired(self, t: float, q_des: ArrayLike | None, v_des: ArrayLike | None, a_des: ArrayLike | None,
                reference: Reference | None) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q_d, q̇_d, q̈_d) at t [s]: the three given, checked, or none and the reference's."""
        given = [x is not None for x in (q_des, v_des, a_des)]
        if all(given):
            return (self.vector(q_des, Q_DES), self.vector(v_des, V_DES),  # type: ignore[arg-type]
                    self.vector(a_des, A_DES))  # type: ignore[arg-type]
        if any(given):
            named = [n for n, g in zip(("q_des", "v_des", "a_des"), given, strict=True) if g]
            raise ConfigError("desired state", named, "all of q_des, v_des, a_des, or none (to use the reference)")
        if reference is None:
            raise ConfigError("desired state", "none given",
                              "q_des, v_des and a_des (this controller has no reference)")
        return reference.evaluate(t)


def finite(x: FloatArray) -> bool:
    """All entries finite, in two cheap reductions (NaN fails the comparison; no overflow warning)."""
    return bool(np.abs(x).max() < np.inf)
