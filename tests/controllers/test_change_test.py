"""ChangeTest: the measured residual noise and the CUSUM of the log-likelihood ratio, against direct computations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from piecewise_adaptive.controllers.change_test import MEASURE_TIME, MEDIAN, TRACK, WINSOR, ChangeTest, carried

H = 1.0 / 1024.0  # [s] a dyadic step: the times measured add up exactly


def _measured(test: ChangeTest, mode: int, samples: np.ndarray, least: float = 0.0) -> None:
    for x in samples:
        test.measure(mode, x, H, least)


def test_the_noise_is_the_exact_mean_square_over_the_first_second_then_a_one_second_average() -> None:
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(200, 2, 3))  # 0.195 s: not ready yet, so nothing is winsorised
    test = ChangeTest(2, 2, 3)
    _measured(test, 1, samples)
    np.testing.assert_allclose(test.noise[1], np.mean(samples**2, axis=0), rtol=1e-12)
    assert np.all(np.isnan(test.noise[0]))  # the other mode is not touched
    assert test.measured[1] == 200 * H
    assert test.measured[0] == 0.0
    before = test.noise[1].copy()
    test.measured = np.array([0.0, 5.0])  # after the first second: weight 1 − e^−h
    x = np.full((2, 3), 2.0) * np.sqrt(before)  # 4 σ²: below the winsor bound
    test.measure(1, x, H, 0.0)
    w = 1.0 - np.exp(-H)
    np.testing.assert_allclose(test.noise[1], before + w * (x**2 - before), rtol=1e-12)


def test_an_outlier_counts_as_winsor_variances_and_no_variance_is_below_least() -> None:
    test = ChangeTest(1, 1, 2)
    test.measure(0, np.array([[1.0, 1e-9]]), H, 1e-6)
    np.testing.assert_array_equal(test.noise[0], [[1.0, 1e-6]])  # the second below least
    test.measure(0, np.array([[1e6, 0.0]]), H, 1e-6)  # not ready: an ordinary mean
    np.testing.assert_allclose(test.noise[0, 0, 0], (1.0 + 1e12) / 2.0, rtol=1e-15)
    test.noise, test.measured = np.array([[[1.0, 1e-6]]]), np.array([5.0])  # ready, past the first second
    test.measure(0, np.array([[1e6, 0.0]]), H, 1e-6)
    # a glitch of 1e6 counts as WINSOR variances, and no variance falls below least
    w = 1.0 - np.exp(-H)
    np.testing.assert_allclose(test.noise[0, 0, 0], 1.0 + w * (WINSOR - 1.0), rtol=1e-15)
    assert test.noise[0, 0, 1] == 1e-6


def test_ready_once_measured_for_measure_time() -> None:
    test = ChangeTest(1, 1, 1)
    steps = math.ceil(MEASURE_TIME / H)
    _measured(test, 0, np.ones((steps - 1, 1, 1)))
    assert not test.ready(0)
    _measured(test, 0, np.ones((1, 1, 1)))
    assert test.measured[0] >= MEASURE_TIME
    assert test.ready(0)


def _tested(noise: float = 1.0) -> ChangeTest:
    test = ChangeTest(3, 2, 2)
    test.noise = np.full((3, 2, 2), noise)
    test.measured = np.full(3, 1.0)
    return test


def test_each_step_adds_the_log_likelihood_ratio_of_each_candidate() -> None:
    test = _tested()
    test.noise = np.array([[[1.0, 4.0], [2.0, 0.5]], [[9.0, 9.0], [9.0, 9.0]], [[9.0, 9.0], [9.0, 9.0]]])
    r = np.array([[[1.0, 2.0], [0.5, 1.0]], [[0.5, 1.0], [0.4, 0.2]], [[2.0, 2.0], [2.0, 2.0]]])
    scales = np.array([1.0, 0.25])
    assert test.update(0, r, scales, np.array([0, 1, 2]), threshold=100.0).size == 0
    # by hand, against mode 0's own noise (not the candidates')
    llr_1 = [(1.0 - 0.25) / 2.0 + (4.0 - 1.0) / 8.0, 0.25 * ((0.25 - 0.16) / 4.0 + (1.0 - 0.04) / 1.0)]
    np.testing.assert_allclose(test.evidence[1], llr_1, rtol=1e-14)
    np.testing.assert_array_equal(test.evidence[2], [0.0, 0.0])  # worse than the mode in use: no evidence
    np.testing.assert_array_equal(test.evidence[0], [0.0, 0.0])  # the mode in use is no candidate of its own
    assert test.update(0, r, scales, np.array([0, 1, 2]), threshold=100.0).size == 0
    np.testing.assert_allclose(test.evidence[1], 2 * np.array(llr_1), rtol=1e-14)


def test_a_decisive_step_counts_half_the_threshold_so_a_switch_takes_two() -> None:
    test = _tested()
    r = np.zeros((3, 2, 2))
    r[0] = 100.0  # the mode in use predicts very badly, mode 2 perfectly
    every = np.array([0, 1, 2])
    assert test.update(0, r, np.ones(2), every, threshold=20.0).size == 0
    np.testing.assert_array_equal(test.evidence[1:], 10.0)
    np.testing.assert_array_equal(test.update(0, r, np.ones(2), every, threshold=20.0), [1, 2])  # both, at once
    # a single glitch is forgotten at the next ordinary step, which gives the candidates negative evidence
    test.reset()
    assert test.update(0, r, np.ones(2), every, threshold=20.0).size == 0
    calm = np.ones((3, 2, 2)) * 5.0
    calm[0] = 0.0
    assert test.update(0, calm, np.ones(2), every, threshold=20.0).size == 0
    np.testing.assert_array_equal(test.evidence, 0.0)


def test_only_candidates_gather_evidence_and_each_over_the_threshold_is_returned() -> None:
    test = _tested()
    r = np.zeros((3, 2, 2))
    r[0], r[1] = 10.0, 8.0  # per step and channel: 100 − 64 = 36 for mode 1, 100 for mode 2
    assert test.update(0, r, np.ones(2), np.array([0, 1]), threshold=300.0).size == 0
    np.testing.assert_array_equal(test.evidence[1], 36.0)
    np.testing.assert_array_equal(test.evidence[2], 0.0)  # not a candidate yet
    every = np.array([0, 1, 2])
    assert test.update(0, r, np.ones(2), every, threshold=300.0).size == 0  # 72 and 100
    assert test.update(0, r, np.ones(2), every, threshold=300.0).size == 0  # 108 and 200
    np.testing.assert_array_equal(test.update(0, r, np.ones(2), every, threshold=300.0), [2])  # 144 and 300
    assert test.update(0, r, np.ones(2), np.array([0]), threshold=300.0).size == 0  # no candidate: nothing held
    np.testing.assert_array_equal(test.evidence, 0.0)


def test_a_created_slot_takes_its_sources_noise_and_snapshots_are_left_alone() -> None:
    test = _tested()
    test.noise = np.arange(12.0).reshape(3, 2, 2) + 1.0
    saved = test.snapshot()
    old = test.noise
    test.copy_slot(2, 0)
    np.testing.assert_array_equal(test.noise[2], test.noise[0])
    assert old[2, 0, 0] == 9.0  # replaced, not changed in place
    test.restore(saved)
    assert test.noise[2, 0, 0] == 9.0


@pytest.mark.parametrize("mode", [0, 2])
def test_a_reset_clears_every_candidates_evidence(mode: int) -> None:
    test = _tested()
    r = np.ones((3, 2, 2))
    r[mode] = 4.0
    test.update(mode, r, np.ones(2), np.array([0, 1, 2]), threshold=1e9)
    assert test.evidence.any()
    test.reset()
    np.testing.assert_array_equal(test.evidence, 0.0)


def test_of_candidates_that_win_at_once_the_one_with_most_evidence_before_the_cap_is_taken() -> None:
    """Both candidates far better than the mode in use: each step counts half the threshold for both, so both win
    at the second step together; mode 2, whose residual is the smaller, has the larger uncapped sum."""
    test = _tested()
    r = np.zeros((3, 2, 2))
    r[0], r[1], r[2] = 100.0, 3.0, 1.0
    every = np.array([0, 1, 2])
    assert test.update(0, r, np.ones(2), every, threshold=20.0).size == 0
    winners = test.update(0, r, np.ones(2), every, threshold=20.0)
    np.testing.assert_array_equal(winners, [1, 2])
    np.testing.assert_array_equal(test.evidence[1:], 20.0)  # capped: equal
    np.testing.assert_allclose(test.score[1], 2 * 2 * (1e4 - 9.0) / 2.0, rtol=1e-15)  # two steps, two joints
    assert test.strongest(winners) == 2
    reversed_order = ChangeTest(3, 2, 2)
    reversed_order.noise, reversed_order.measured = test.noise, test.measured
    r[1], r[2] = 1.0, 3.0
    for _ in range(2):
        winners = reversed_order.update(0, r, np.ones(2), every, threshold=20.0)
    assert reversed_order.strongest(winners) == 1  # not the order of the modes


def test_the_strongest_on_the_raw_channel_alone_ignores_the_filtered_one() -> None:
    """Mode 1 is the better on the filtered channel (index 1), mode 2 on the raw one: ranked on both channels mode 1
    is taken, on the raw channel alone (within the dwell, Detector._tested) mode 2."""
    test = _tested()
    r = np.zeros((3, 2, 2))
    r[0] = 100.0
    r[1, 0], r[1, 1] = 5.0, 0.0
    r[2, 0], r[2, 1] = 1.0, 50.0
    every = np.array([0, 1, 2])
    for _ in range(2):
        winners = test.update(0, r, np.ones(2), every, threshold=20.0)
    np.testing.assert_array_equal(winners, [1, 2])
    assert test.strongest(winners) == 1
    assert test.strongest(winners, channels=1) == 2


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def test_carried_gives_every_candidate_the_noise_of_the_mode_in_use() -> None:
    """Velocity noise enters mode j's raw residual as D_j a: carried with share 1, each candidate's is D_m a plus its
    own prediction error carried (D_m D_j⁻¹ e_j), so that D_m a cancels in the difference to mode m; share 0 leaves
    it, the filtered channel is never carried, and a D_j that is not positive definite is left as it is."""
    rng = np.random.default_rng(3)
    n = 4
    inertias = np.array([_spd(rng, n) for _ in range(3)])
    a, error = rng.normal(size=n), rng.normal(size=(3, n))
    residuals = rng.normal(size=(3, 2, n))
    residuals[:, 0] = np.einsum("jkl,l->jk", inertias, a) + error
    out = carried(inertias, 0, residuals, np.array([1, 2]), np.ones(n))
    for j in (1, 2):
        expected = inertias[0] @ a + inertias[0] @ np.linalg.solve(inertias[j], error[j])
        np.testing.assert_allclose(out[j, 0], expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(out[0], residuals[0])  # the mode in use and the filtered channel: as they were
    np.testing.assert_array_equal(out[:, 1], residuals[:, 1])
    half = carried(inertias, 0, residuals, np.array([1]), np.full(n, 0.5))
    np.testing.assert_allclose(half[1, 0], 0.5 * (residuals[1, 0] + out[1, 0]), rtol=1e-12)
    np.testing.assert_array_equal(carried(inertias, 0, residuals, np.array([1]), np.zeros(n)), residuals)
    inertias[2] = -inertias[2]
    np.testing.assert_array_equal(carried(inertias, 0, residuals, np.array([2]), np.ones(n))[2], residuals[2])


def test_the_velocity_noise_is_tracked_by_the_median_of_the_third_difference_and_ignores_jumps() -> None:
    """White velocity noise σ_v on a smooth motion: the tracked median of |q̇_k − 3q̇_{k−1} + 3q̇_{k−2} − q̇_{k−3}|
    gives σ_v² within 35 % after 4 s (the tracker wanders: 10–11 % standard deviation over 30 seeds, measured; about
    3 of them), also with a step of q̇ of 0.1 rad/s every 100 samples, which a mean square took for noise (31× the
    first joint's σ_v²). The first step takes its sample as it is, and a tracker at 0 starts from the next nonzero
    one."""
    rng = np.random.default_rng(5)
    sigma = np.array([1e-3, 3e-3])
    steps = 4003
    t = np.arange(steps) * H
    smooth = np.stack([np.sin(2.0 * t), 0.5 * np.cos(3.0 * t)], axis=1)
    jumps = np.where((np.arange(steps) // 100) % 2 == 0, 0.0, 0.1)[:, None] * np.ones(2)  # q̇ steps of 0.1 rad/s
    for jumpy in (False, True):
        v = smooth + rng.normal(size=(steps, 2)) * sigma + (jumps if jumpy else 0.0)
        test = ChangeTest(1, 2, 2)
        first = v[3] - 3.0 * v[2] + 3.0 * v[1] - v[0]
        test.measure_velocity(first, H)
        np.testing.assert_array_equal(test.spread, np.abs(first))
        for k in range(4, steps):
            test.measure_velocity(v[k] - 3.0 * v[k - 1] + 3.0 * v[k - 2] - v[k - 3], H)
        np.testing.assert_allclose(test.jitter, sigma**2, rtol=0.35)
    test = ChangeTest(1, 2, 2)
    test.measure_velocity(np.zeros(2), H)
    test.measure_velocity(np.array([2e-3, 0.0]), H)
    np.testing.assert_array_equal(test.spread, [2e-3, 0.0])
    test.measure_velocity(np.array([1.0, 0.0]), H)  # a jump moves it by one step of TRACK·h only
    np.testing.assert_allclose(test.spread[0], 2e-3 * np.exp(TRACK * H), rtol=1e-15)


def test_the_share_is_the_velocity_noises_part_of_the_measured_variance() -> None:
    test = ChangeTest(2, 2, 2)
    test.noise[1, 0] = [8.0, 1.0]
    test.spread = np.array([1e-3, 2e-3])
    np.testing.assert_allclose(test.jitter, (test.spread / (MEDIAN * np.sqrt(20.0))) ** 2, rtol=1e-15)
    inertia = np.array([[2.0, 0.0], [1.0, 1.0]])
    expected = (inertia**2 @ (2.0 * test.jitter / H**2)) / test.noise[1, 0]
    np.testing.assert_allclose(test.share(1, inertia, H), np.minimum(1.0, expected), rtol=1e-12)
    assert np.all(test.share(0, inertia, H) == 0.0)  # a mode whose noise is not measured: nothing carried
