"""The validation error ‖W(θ̂ − θ*)‖ / ‖Wθ*‖: its identities, the same number from Pinocchio's RNEA, what it
says of a run visit by visit, and bad inputs refused."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import arm_urdf, shortened

import piecewise_adaptive as pa
from piecewise_adaptive.validation import prediction_error, stacked_regressor, validation_errors, validation_motion


@pytest.fixture(scope="module")
def arm() -> pa.Robot:
    return pa.Robot.from_urdf_text(arm_urdf(4, masses=(3.0, 2.0, 1.0, 0.3)))


def test_the_error_is_zero_for_the_truth_and_scales_with_a_uniform_error(arm: pa.Robot) -> None:
    w = stacked_regressor(arm, validation_motion(arm), 5.0, 200)
    theta = arm.parameters()
    assert prediction_error(w, theta[None], theta)[0] == 0.0
    out = prediction_error(w, np.array([1.1 * theta, 0.7 * theta]), theta)
    np.testing.assert_allclose(out, [0.1, 0.3], rtol=1e-12)


def test_only_the_identifiable_part_counts(arm: pa.Robot) -> None:
    """A direction W does not see (its null space: e.g. a base link's parameters) changes nothing."""
    w = stacked_regressor(arm, validation_motion(arm), 5.0, 200)
    _, sv, vt = np.linalg.svd(w)
    unseen = vt[np.sum(sv > 1e-9 * sv[0]):]
    assert unseen.shape[0] > 0  # a serial arm has unidentifiable parameters
    theta = arm.parameters()
    base = prediction_error(w, (1.05 * theta)[None], theta)[0]
    moved = prediction_error(w, (1.05 * theta + 3.0 * np.linalg.norm(theta) * unseen[0])[None], theta)[0]
    assert moved == pytest.approx(base, rel=1e-6)


def test_it_equals_the_torque_error_of_pinocchios_rnea(arm: pa.Robot) -> None:
    """The stacked regressor against the torques RNEA computes with the estimate's and the truth's
    parameters, sample by sample, on the validation motion."""
    motion = validation_motion(arm, seed=3)
    times = np.linspace(0.0, 4.0, 50)
    theta = arm.parameters()
    rng = np.random.default_rng(0)
    estimate = theta * rng.uniform(0.7, 1.3, theta.size)
    q, v, a = motion.evaluate_many(times)
    guess, truth = arm.with_parameters(estimate), arm
    tau_hat = np.concatenate([guess.inverse_dynamics(q[k], v[k], a[k]) for k in range(times.size)])
    tau = np.concatenate([truth.inverse_dynamics(q[k], v[k], a[k]) for k in range(times.size)])
    expected = np.linalg.norm(tau_hat - tau) / np.linalg.norm(tau)
    got = prediction_error(stacked_regressor(arm, motion, 4.0, 50), estimate[None], theta)[0]
    assert got == pytest.approx(expected, rel=1e-9)
    assert expected > 0.01  # the check is not 0 = 0


def _order_bound(w: np.ndarray, error: np.ndarray, true: np.ndarray) -> float:
    """Relative bound on ‖We‖/‖Wθ*‖ computed with two summation orders: 2·p·ε·(κ(e) + κ(θ*)) + 4ε."""
    def kappa(x: np.ndarray) -> float:
        return float(np.linalg.norm(np.abs(w) @ np.abs(x)) / np.linalg.norm(w @ x))
    eps = float(np.finfo(float).eps)
    return 2.0 * w.shape[1] * eps * (kappa(error) + kappa(true)) + 4.0 * eps


@pytest.mark.numerics
@pytest.mark.slow
def test_a_run_reports_each_visit_from_its_last_estimate_and_the_bank_learns() -> None:
    """On the UR5 cycle (32 s: two visits per mode) one row per visit, each the error of the visited slot's
    estimate at the visit's last sample; the mode bank's second visit predicts better than its first
    (measured 0.63 and 0.52 of the first; at most 0.8, so that a law learning half as fast fails). Gradient
    learning: concurrent learning's first visit is already at 6e-6, where a second cannot be told better."""
    sc = shortened("ur5_payload_cycle", period=8.0, duration=32.0, learning="gradient")
    result = sc.run()
    table = validation_errors(result, sc.robot)
    visits = result.visits()
    assert [(v.mode, v.number, v.end) for v in table] == [(v.mode, v.number, v.end) for v in visits]
    w = stacked_regressor(sc.robot, validation_motion(sc.robot), 5.0, 500)
    for row, (_, i1) in zip(table, result.segments(), strict=True):
        m = result.mode_names.index(row.mode)
        est = result.theta_hat[i1 - 1, result.slot_of_mode[m]]
        direct = prediction_error(w, est[None], result.theta_true[m])[0]
        # the report forms all visits' W(θ̂ − θ*) in one product, the direct formula one row: the same sums in
        # another order. Each entry is within γ_p = p·ε/2 of exact relative to |W||x| (Higham, §3.1), so each norm
        # within p·ε·κ of exact, κ = ‖|W||x|‖ / ‖Wx‖ its cancellation condition number; both norms, both orders
        assert abs(row.prediction_error - direct) <= _order_bound(w, est - result.theta_true[m],
                                                                  result.theta_true[m]) * direct
    for errors in table.by_mode().values():
        assert errors[1] <= 0.8 * errors[0]
        assert 0.01 < errors[0] < 0.2  # measured 0.081 (empty) and 0.093 (carrying)
    assert "pred. err" in str(table)
    assert result.validation_errors(sc.robot) == table  # the method next to visits() is the same table


def test_bad_inputs_are_refused(arm: pa.Robot) -> None:
    sc = shortened("ur5_payload_cycle", period=0.02, duration=0.05)
    nominal = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, kind="nominal")).run()
    with pytest.raises(pa.ConfigError, match=r"validation_errors.*nominal.*adaptive controller"):
        validation_errors(nominal, sc.robot)
    result = sc.run()
    with pytest.raises(pa.ConfigError, match=r"validation robot.*the run's model: 66 parameters"):
        validation_errors(result, arm)
    with pytest.raises(pa.ConfigError, match=r"validation reference.*4 joints.*6 joints"):
        validation_errors(result, sc.robot, validation_motion(arm))
    with pytest.raises(pa.ConfigError, match="validation samples"):
        validation_errors(result, sc.robot, samples=0)
    with pytest.raises(pa.ConfigError, match="validation duration"):
        validation_errors(result, sc.robot, duration=float("nan"))


def test_each_joints_error_is_reported_and_adds_up_to_the_whole(arm: pa.Robot) -> None:
    """Per joint, ‖W_j(θ̂ − θ*)‖ / ‖W_jθ*‖ over that joint's rows of W: the squares of the numerators and the
    denominators add up to the whole's (to a few ε, the same sums split), the worst joint is named, and a joint
    with no torque on the motion gives 0 without a NumPy warning."""
    from piecewise_adaptive.validation import _per_joint  # noqa: PLC0415  (the helper itself)

    rng = np.random.default_rng(7)
    theta = arm.parameters()
    w = stacked_regressor(arm, validation_motion(arm), 5.0, 200)
    est = theta + 0.05 * np.abs(theta).max() * rng.normal(size=(3, theta.size))
    per = _per_joint(w, est, np.broadcast_to(theta, est.shape), arm.nv)
    n = arm.nv
    for k in range(3):
        nums = [np.linalg.norm(w[j::n] @ (est[k] - theta)) for j in range(n)]
        dens = [np.linalg.norm(w[j::n] @ theta) for j in range(n)]
        np.testing.assert_allclose(per[k], np.array(nums) / np.array(dens), rtol=1e-12)
        whole = prediction_error(w, est[k][None], theta)[0]
        assert float(np.sqrt(np.sum(np.square(nums)) / np.sum(np.square(dens)))) == pytest.approx(whole, rel=1e-12)
    blank = w.copy()
    blank[0::n] = 0.0  # joint 1 carries no torque on this motion
    with np.errstate(all="raise"):
        out = _per_joint(blank, np.stack([theta, est[0]]), np.stack([theta, theta]), n)
    assert out[0, 0] == 0.0
    assert out[1, 0] == 0.0  # its rows are 0: its prediction too
    sc = shortened("ur5_payload_cycle", period=4.0, duration=8.0, learning="gradient")
    table = validation_errors(sc.run(), sc.robot)
    for row in table:
        assert len(row.joint_errors) == sc.robot.nv
        assert row.worst_joint == sc.robot.joint_names[int(np.argmax(row.joint_errors))]
    assert "worst joint" in str(table)
