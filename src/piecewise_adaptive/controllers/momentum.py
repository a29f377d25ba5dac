"""A model's momentum balance ṗ = u − β(q, q̇) over a step of a digital loop, the residual detection judges each
mode's model by (docs/site/explanation/detection.md, "The residual")."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.model.robot import Robot


def balance(r: Robot, q: FloatArray, v: FloatArray, zero: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The momentum p = D(q) q̇ (armature included) and β = g(q) + F_v q̇ − C(q, q̇)ᵀq̇ [N·m] of ``r``'s model (the
    Coulomb term is averaged over each step apart, ``mean_sign``), g(q) computed once for both; ``zero``: nv zeros.
    p is RNEA's τ(q, 0, q̇) − g(q): no D(q) (CRBA's upper triangle mirrored took 24 µs on the UR5 where RNEA takes
    2)."""
    g = np.array(pin.computeGeneralizedGravity(r.model, r.data, q))  # copied: the next call reuses data
    p: FloatArray = np.array(pin.rnea(r.model, r.data, q, zero, v))
    p -= g
    beta: FloatArray = g - pin.computeCoriolisMatrix(r.model, r.data, q, v).T @ v
    if r.friction:
        beta += r.model.damping * v
    return p, beta


def mean_sign(a: FloatArray, b: FloatArray) -> FloatArray:
    """The mean of sign(q̇) over a step in which q̇ goes linearly from ``a`` to ``b`` [-]: (|b| − |a|)/(b − a), sign(a)
    where they are equal. The end points' mean (0 at a reversal) missed F_c of a joint reversing mid-step by up to
    F_c, the residual's largest error on an arm with Coulomb friction."""
    d = b - a
    moved = d != 0.0
    out: FloatArray = np.where(moved, (np.abs(b) - np.abs(a)) / np.where(moved, d, 1.0), np.sign(a))
    return out
