"""The filtered torque equation: its pieces give τ = ṗ − ℓ, and Φ θ* = y along a motion to the first-order hold's
O(h²), on an arm with armature and friction; a wrong θ misses by far more."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.torque_filter import STICK_SPEED, TAINT, TorqueFilter


def _arm() -> tuple[pa.Robot, np.ndarray]:
    """An own 4-joint arm with rotor armature, viscous and Coulomb friction in θ."""
    robot = pa.Robot.from_urdf_text(arm_urdf(4), name="own4", friction=True)
    theta = robot.parameters()
    lay = robot.layout
    theta[lay.armature] = [0.2, 0.1, 0.05, 0.01]
    theta[lay.viscous], theta[lay.coulomb] = [0.5, 0.4, 0.2, 0.1], [0.3, 0.2, 0.1, 0.05]
    return robot, theta


W = np.array([0.7, 1.3, 1.9, 2.6])  # [rad/s]: the motion's frequencies


def _motion(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return 0.5 * np.sin(W * t) + 0.2, 0.5 * W * np.cos(W * t), -0.5 * W * W * np.sin(W * t)


def test_the_pieces_give_the_torque_as_the_momentum_rate_less_the_rest() -> None:
    """d/dt(Y_p θ) − Y_ℓ θ = W(q, q̇, q̈) θ along the motion: ṗ by a central difference in time (δ = 1e-4 s, error
    ~δ² ‖p⃛‖ ≈ 1e-8 of τ; measured 2e-9 relative), bound 1e-7."""
    robot, theta = _arm()
    flt = TorqueFilter(robot, 10.0)
    worst = 0.0
    for t in np.linspace(0.1, 3.0, 12):
        q, v, a = _motion(t)
        delta = 1e-4
        before, after = (flt.pieces(*_motion(t + s)[:2])[0] @ theta for s in (-delta, delta))
        rest = flt.pieces(q, v)[1] @ theta
        tau = robot.regressor(q, v, a) @ theta
        worst = max(worst, float(np.abs((after - before) / (2 * delta) - rest - tau).max() / np.abs(tau).max()))
    assert worst < 1e-7


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.slow
@pytest.mark.mutation
def test_the_filtered_equation_holds_to_the_hold_s_second_order(order: int) -> None:
    """Fed τ = W θ* at every sample (linear in between), ‖Φθ* − y‖∞ / ‖y‖∞ over the last 2 s of 4 s: measured
    6.4e-7 (order 1) and 6.7e-7 (order 2) at h = 1 ms, and ~16× less at h/4 (O(h²)): bounds 1.5e-6 and a ratio of
    at least 10. θ* with
    the wrist's friction 20 % off misses by at least 1e-3 (measured ~1e-2)."""

    def worst(h: float, theta_used: np.ndarray) -> float:
        robot, theta = _arm()
        flt = TorqueFilter(robot, 10.0, order)
        q, v, a = _motion(0.0)
        flt.restart(q, v)
        np.testing.assert_array_equal(flt.phi, 0.0)
        np.testing.assert_array_equal(flt.y, 0.0)
        tau0 = robot.regressor(q, v, a) @ theta
        out = 0.0
        steps = round(4.0 / h)
        for k in range(1, steps + 1):
            q, v, a = _motion(k * h)
            tau = robot.regressor(q, v, a) @ theta
            flt.step(q, v, h, tau0, tau)
            tau0 = tau
            if k > steps // 2:
                out = max(out, float(np.abs(flt.phi @ theta_used - flt.y).max() / np.abs(flt.y).max()))
        return out

    _, theta = _arm()
    coarse, fine = worst(1e-3, theta), worst(2.5e-4, theta)
    assert coarse < 1.5e-6
    assert coarse / fine > 10.0
    wrong = theta.copy()
    lay = _arm()[0].layout
    wrong[lay.coulomb.stop - 1] *= 1.2  # type: ignore[union-attr]
    assert worst(1e-3, wrong) > 1e-3


def test_a_snapshot_restores_the_filter_exactly() -> None:
    robot, theta = _arm()
    flt = TorqueFilter(robot, 10.0)
    q, v, a = _motion(0.0)
    flt.restart(q, v)
    tau = robot.regressor(q, v, a) @ theta
    flt.step(*_motion(1e-3)[:2], 1e-3, tau, tau)
    saved = flt.snapshot()
    phi, y = flt.phi.copy(), flt.y.copy()
    flt.step(*_motion(2e-3)[:2], 1e-3, tau, 2 * tau)
    flt.restore(saved)
    np.testing.assert_array_equal(flt.phi, phi)
    np.testing.assert_array_equal(flt.y, y)


def _sticking(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_motion`` with joint 1 at rest over [1.0, 1.4] s (q̇ = ±0.5 (t − t_c)², q̈ continuous), reversing there."""
    q, v, a = _motion(t)
    if t < 1.0:
        q[0], v[0], a[0] = 0.3 - 0.5 * (1.0 - t) ** 3 / 3.0, 0.5 * (1.0 - t) ** 2, -(1.0 - t)
    elif t <= 1.4:
        q[0], v[0], a[0] = 0.3, 0.0, 0.0
    else:
        q[0], v[0], a[0] = 0.3 - 0.5 * (t - 1.4) ** 3 / 3.0, -0.5 * (t - 1.4) ** 2, -(t - 1.4)
    return q, v, a


@pytest.mark.parametrize("order", [1, 2])
def test_rows_of_a_joint_that_may_have_stuck_are_not_sliding(order: int) -> None:
    """Joint 1 at rest for 0.4 s holds a friction torque the model cannot give (0.8 F_c sin 7t, inside ±F_c): its row
    is not ``sliding`` from the time it slows below stick_speed until H[stuck] ≤ TAINT, and every sliding row of every
    joint (the others reverse too) meets Φθ* = y to 2 F_c TAINT plus the hold's 1.5e-6 ‖y‖∞; rows not sliding just
    after the rest miss by at least ten times that. A model without Coulomb friction, or stick_speed 0 (the default),
    has every row sliding."""
    robot, theta = _arm()
    lay = robot.layout
    coulomb = theta[lay.coulomb]
    flt = TorqueFilter(robot, 10.0, order, stick_speed=0.01)
    h = 1e-3

    def torque(t: float) -> np.ndarray:
        q, v, a = _sticking(t)
        tau = robot.regressor(q, v, a) @ theta  # (sign 0 = 0 at rest: no model friction there)
        if v[0] == 0.0:
            tau[0] += 0.8 * coulomb[0] * np.sin(7.0 * t)
        return tau

    flt.restart(*_sticking(0.0)[:2])
    tau0 = torque(0.0)
    stuck_from, freed, kept_error, dropped_error = None, None, 0.0, 0.0
    for k in range(1, 3001):
        t = k * h
        q, v, _ = _sticking(t)
        tau = torque(t)
        flt.step(q, v, h, tau0, tau)
        tau0 = tau
        error = np.abs(flt.phi @ theta - flt.y)
        sliding = flt.sliding
        if stuck_from is None and not sliding[0]:
            stuck_from = t
        if stuck_from is not None and freed is None and sliding[0]:
            freed = t
        bound = 2.0 * coulomb * TAINT + 1.5e-6 * np.abs(flt.y).max()
        kept_error = max(kept_error, float((error / bound)[sliding].max(initial=0.0)))
        if 1.4 < t < 1.6 and not sliding[0]:
            dropped_error = max(dropped_error, float(error[0] / bound[0]))
    assert stuck_from is not None
    assert freed is not None
    assert 1.0 - np.sqrt(0.01 / 0.5) - 2 * h <= stuck_from <= 1.0  # below stick_speed: 0.5 (1 − t)² < 0.01
    assert freed > 1.4 + np.sqrt(0.01 / 0.5)  # after the rest, once faster, as long as H remembers
    assert kept_error <= 1.0
    assert dropped_error >= 10.0
    assert STICK_SPEED == 0.0
    for plain in (TorqueFilter(pa.Robot.from_urdf_text(arm_urdf(4), name="own4"), 10.0, order, stick_speed=0.01),
                  TorqueFilter(robot, 10.0, order)):
        plain.restart(*_sticking(0.0)[:2])
        plain.step(*_sticking(1.2)[:2], h, tau0, tau0)
        assert plain.sliding.all()
