"""Base parameters: the combinations of θ that the joint torques determine, whatever the motion (Gautier 1990).

W has dependent columns for every arm (a body's parameters that no joint moves, the first body's inertia about
anything but its axis, an armature and the inertia it adds to): only β = θ_B + K θ_D, with W_D = W_B K, can be
found from torques. The split is structural, so it is found on random states rather than on the log, where a weak
excitation must show as a large standard deviation, not as a missing column: the pivoted QR
(``scipy.linalg.qr(..., pivoting=True)``) of W stacked over random (q, q̇, q̈), columns scaled to unit norm,
keeps the columns whose ``|R_kk|`` exceeds ``RANK_TOLERANCE`` × ``|R_00|`` (on the bundled arms the ratio falls
from about 0.1 to 1e-14 at the rank, a clean gap).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import linalg

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.model.robot import Robot

RANK_TOLERANCE = 1e-8
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class BaseParameters:
    """``independent``: indices of the base columns among the fit's columns; ``dependent``: the others; ``K``:
    W_D = W_B K, so the base parameters are β = θ_B + K θ_D. ``names``: the fit's column names."""

    independent: IntArray
    dependent: IntArray
    K: FloatArray
    names: tuple[str, ...]

    @property
    def rank(self) -> int:
        """The number of base parameters."""
        return int(self.independent.size)

    def of(self, theta: FloatArray) -> FloatArray:
        """β of a full parameter vector [the units of each base column's parameter]."""
        out: FloatArray = theta[self.independent] + self.K @ theta[self.dependent]
        return out

    def describe(self, index: int, tolerance: float = 1e-9) -> str:
        """Base parameter ``index`` written as its combination, e.g. ``link2.I_zz + 1 link3.m + ...``."""
        parts = [self.names[int(self.independent[index])]]
        for k, c in zip(self.dependent, self.K[index], strict=True):
            if abs(c) > tolerance:
                parts.append(f"{c:+.4g} {self.names[int(k)]}")
        return " ".join(parts)


def base_parameters(robot: Robot, extra: Sequence[str] = (), *, samples: int | None = None,
                    seed: int = 0) -> BaseParameters:
    """The base parameters of ``robot``'s θ, plus ``extra`` columns that are independent by construction (the
    torque offsets of each joint, say, appended as identity blocks). The split is found on ``samples`` random
    states (default: enough for four rows per column) drawn with ``seed``."""
    n, p = robot.nv, robot.n_parameters
    m = samples if samples is not None else max(10, 4 * (p + len(extra)) // n + 4)
    rng = np.random.default_rng(seed)
    rows = np.zeros((m * n, p + len(extra)))
    w = np.zeros((n, p))
    for s in range(m):
        q, v, a = rng.uniform(-np.pi, np.pi, (3, n))
        rows[s * n:(s + 1) * n, :p] = robot.regressor_into(w, q, v, a)
        if extra:
            rows[s * n:(s + 1) * n, p:] = np.eye(n, len(extra))
    norms = np.linalg.norm(rows, axis=0)
    live = norms > RANK_TOLERANCE * norms.max()
    scaled = np.where(live, rows / np.where(live, norms, 1.0), 0.0)
    _, r, perm = linalg.qr(scaled, mode="economic", pivoting=True)
    diag = np.abs(np.diagonal(r))
    rank = int(np.count_nonzero(diag > RANK_TOLERANCE * diag[0]))
    independent = np.sort(perm[:rank]).astype(np.int64)
    dependent = np.setdiff1d(np.arange(rows.shape[1]), independent).astype(np.int64)
    # W_D = W_B K by least squares on the unscaled columns: exact to rounding for a structural dependence
    k, *_ = linalg.lstsq(rows[:, independent], rows[:, dependent])
    names = (*robot.parameter_names(), *extra)
    return BaseParameters(independent, dependent, np.asarray(k, dtype=float), tuple(names))
