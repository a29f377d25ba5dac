"""The momentum balance of a model and the mean sign of a velocity over a step, against direct computations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.momentum import balance, mean_sign


def test_mean_sign_is_the_share_of_the_step_on_each_side_of_the_reversal() -> None:
    a = np.array([1.0, -2.0, 0.5, 0.0, 3.0, -1.0, 0.0, 2.0])
    b = np.array([2.0, -1.0, -1.5, 1.0, 0.0, -1.0, 0.0, 2.0])
    # by where the line from a to b crosses zero: 0.5 of 2.0 (a quarter of the step) positive, the rest negative
    expected = [1.0, -1.0, 0.25 - 0.75, 1.0, 1.0, -1.0, 0.0, 1.0]
    np.testing.assert_allclose(mean_sign(a, b), expected, rtol=0.0, atol=1e-15)
    # against the mean of the sign over a fine grid of the step (error at most one cell: 1e-5)
    rng = np.random.default_rng(2)
    a, b = rng.uniform(-1.0, 1.0, 50), rng.uniform(-1.0, 1.0, 50)
    s = (np.arange(100_000) + 0.5) / 100_000
    grid = np.mean(np.sign(a[:, None] + (b - a)[:, None] * s[None, :]), axis=1)
    np.testing.assert_allclose(mean_sign(a, b), grid, atol=2e-5)


def test_balance_is_the_momentum_and_the_rest_of_the_dynamics() -> None:
    """p = D(q) q̇ from CRBA and β = g + F_v q̇ − Cᵀq̇ from Pinocchio's own functions, on our own 3-joint arm with
    friction (its Coulomb term is left to mean_sign)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), name="own3", friction=True)
    theta = robot.parameters()
    assert robot.layout.viscous is not None
    theta[robot.layout.viscous] = [0.4, 0.3, 0.2]
    r = robot.with_parameters(theta)
    rng = np.random.default_rng(4)
    q, v = rng.uniform(-1.0, 1.0, 3), rng.uniform(-2.0, 2.0, 3)
    p, beta = balance(r, q, v, np.zeros(3))
    upper = pin.crba(r.model, r.data, q)
    d = np.triu(upper) + np.triu(upper, 1).T
    g = pin.computeGeneralizedGravity(r.model, r.data, q).copy()
    c = pin.computeCoriolisMatrix(r.model, r.data, q, v).copy()
    # rounding of the two computations, well below 1e-12 of the largest entry (measured 2e-16)
    np.testing.assert_allclose(p, d @ v, rtol=0.0, atol=1e-12 * np.max(np.abs(d @ v)))
    expected = g + np.array([0.4, 0.3, 0.2]) * v - c.T @ v
    np.testing.assert_allclose(beta, expected, rtol=0.0, atol=1e-12 * np.max(np.abs(expected)))
