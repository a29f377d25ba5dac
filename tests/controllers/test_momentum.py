"""The momentum balance's regressors and the mean sign of a velocity over a step, against direct computations."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.detection_settings import Detection
from piecewise_adaptive.controllers.momentum import MomentumRegressor, mean_sign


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


def test_the_regressors_give_the_momentum_and_the_rest_of_the_dynamics() -> None:
    """Y_p θ = D(q) q̇ from CRBA, and Y_ℓ θ = Cᵀq̇ − g − F_v q̇ − F_c sign(q̇) from Pinocchio's Coriolis matrix and
    gravity, on our own 3-joint arm with friction, at random states (some joint at rest in one)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), name="own3", friction=True)
    theta = robot.parameters()
    lay = robot.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    theta[lay.viscous], theta[lay.coulomb] = [0.4, 0.3, 0.2], [1.5, 0.0, 0.7]
    r = robot.with_parameters(theta)
    regressor = MomentumRegressor(robot)
    rng = np.random.default_rng(4)
    worst = [0.0, 0.0]
    for k in range(20):
        q, v = rng.uniform(-2.0, 2.0, 3), rng.uniform(-3.0, 3.0, 3)
        if k == 3:
            v[1] = 0.0
        momentum, rest = regressor.at(q, v)
        upper = pin.crba(r.model, r.data, q)
        d = np.triu(upper) + np.triu(upper, 1).T
        g = pin.computeGeneralizedGravity(r.model, r.data, q).copy()
        c = pin.computeCoriolisMatrix(r.model, r.data, q, v).copy()
        expected = c.T @ v - g - theta[lay.viscous] * v - theta[lay.coulomb] * np.sign(v)
        worst[0] = max(worst[0], float(np.max(np.abs(momentum @ theta - d @ v)) / np.max(np.abs(d @ v))))
        worst[1] = max(worst[1], float(np.max(np.abs(rest @ theta - expected)) / np.max(np.abs(expected))))
    # p: rounding (measured 6e-16); ℓ: Ḋ q̇'s central difference, δ² truncation and ε/δ rounding, each about
    # 1e-11 of the regressor (momentum.DELTA; measured 2e-11 of ℓ's largest entry). A wrong term or sign: 1e-2 or more
    assert worst[0] < 1e-12
    assert worst[1] < 1e-9


def test_the_mass_regressor_gives_the_mass_matrix_of_any_parameters() -> None:
    """Y_D θ = D(q) from CRBA (armature included) on our own 4-joint arm, for its own θ and for one with a payload,
    at random configurations; ``inertias`` gives every mode's at once, and the compiled core's (CRBA on each mode's
    estimate) the same to rounding."""
    robot = pa.Robot.from_urdf_text(arm_urdf(4), name="own4")
    part = robot.with_payload(1.2, [0.02, 0.0, 0.05])
    regressor = MomentumRegressor(robot)
    rng = np.random.default_rng(7)
    estimates = np.array([robot.parameters(), part.parameters()])
    estimates[:, robot.layout.armature] = [0.01, 0.02, 0.0, 0.005]
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, 4)
        d = regressor.inertias(q, estimates)
        for i, r in enumerate((robot, part)):
            expected = r.with_parameters(estimates[i]).mass_matrix(q)
            np.testing.assert_allclose((regressor.mass(q) @ estimates[i]).reshape(4, 4), expected, rtol=0.0,
                                       atol=1e-12 * np.abs(expected).max())
            np.testing.assert_allclose(d[i], expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
    if not native.available():
        return
    modes = [pa.Mode("empty", robot), pa.Mode("part", part)]
    with native.using("native"):
        law: Any = pa.make_controller(robot=robot, modes=modes, settings=pa.ControllerSettings(kind="mode_bank"),
                                      detection=Detection(enabled=True)).law
    compiled = law.detector.regressor
    assert isinstance(compiled, native.CompiledPieces)
    q = rng.uniform(-2.0, 2.0, 4)
    out = np.empty((2, 16))
    assert compiled.kernel.mode_inertias(q, estimates, out)
    expected = regressor.inertias(q, estimates)
    np.testing.assert_allclose(out.reshape(2, 4, 4), expected, rtol=0.0, atol=1e-13 * np.abs(expected).max())
    assert not compiled.kernel.mode_inertias(np.full(4, np.nan), estimates, out)  # refused: Python's runs then
    np.testing.assert_array_equal(compiled.inertias(np.full(4, np.nan), estimates),
                                  regressor.inertias(np.full(4, np.nan), estimates))
