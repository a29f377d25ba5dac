"""holdout_report against numbers worked out by hand on eleven samples of two joints.

t = 0, 1, …, 10 s and edge = 3 s: the last edge is t ≥ 7 (four samples), the interior 3 < t < 7 (t = 4, 5, 6).
τ = (2, −1) on every sample, so ‖τ_0‖ = 2√11, ‖τ_1‖ = √11, ‖τ‖ = √55. The prediction errs on joint 0 only:
by 0.1 in the interior and 0.3 in the last edge, so ‖e_0‖² = 3·0.01 + 4·0.09 = 0.39, and the edge ratio is
√(4·0.09/8) / √(3·0.01/6) = √0.045 / √0.005 = 3. The raw torque differs from the filtered one by +0.5 on joint 1 at
t = 0: ‖τ̂ − raw‖² = 0.39 + 0.25 = 0.64, ‖raw‖² = 44 + 10 + 0.25 = 54.25.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from piecewise_adaptive.identification.report import Holdout, holdout_report

EPS = float(np.finfo(float).eps)
T = np.arange(11.0)
EDGE = 3.0


def arrays() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    tau = np.column_stack([np.full(11, 2.0), np.full(11, -1.0)])
    tau_hat = tau.copy()
    tau_hat[4:7, 0] += 0.1
    tau_hat[7:, 0] -= 0.3  # the sign does not matter: norms and RMS
    raw = tau.copy()
    raw[0, 1] += 0.5
    return tau_hat, tau, raw


def test_numbers_by_hand() -> None:
    tau_hat, tau, raw = arrays()
    h = holdout_report(tau_hat, tau, raw, T, EDGE)
    assert isinstance(h, Holdout)
    # a few roundings in each norm: 10 ε relative is far above them and far below any wrong formula
    assert h.overall == pytest.approx(math.sqrt(0.39) / math.sqrt(55.0), rel=10 * EPS)
    np.testing.assert_allclose(h.per_joint, [math.sqrt(0.39) / (2 * math.sqrt(11.0)), 0.0], rtol=10 * EPS, atol=0)
    assert h.raw == pytest.approx(0.8 / math.sqrt(54.25), rel=10 * EPS)
    assert h.edge_ratio == pytest.approx(3.0, rel=10 * EPS)
    assert h.edge == EDGE
    np.testing.assert_array_equal(h.t, T)
    np.testing.assert_array_equal(h.tau, tau)
    np.testing.assert_array_equal(h.tau_hat, tau_hat)


def test_the_edges_are_where_the_docstring_puts_them() -> None:
    """An error at t = 3 (the first edge's last sample) counts nowhere in the ratio; one at t = 7 counts in the last
    edge; one at t = 6 in the interior."""
    tau = np.ones((11, 1))
    base = np.full((11, 1), 1.0)
    base[4:7] += 0.1  # interior RMS 0.1 (each of t = 4, 5, 6)
    base[7:] += 0.1  # last edge RMS 0.1: ratio 1
    h = holdout_report(base, tau, tau, T, EDGE)
    assert h.edge_ratio == pytest.approx(1.0, rel=10 * EPS)
    first = base.copy()
    first[:4] += 5.0  # the first edge, t = 0 … 3: left out of both
    assert holdout_report(first, tau, tau, T, EDGE).edge_ratio == pytest.approx(1.0, rel=10 * EPS)
    at_seven = base.copy()
    at_seven[7] = 1.0 + 0.1 * math.sqrt(13.0)  # last edge: (13 + 3)·0.01 / 4 = 0.04 → RMS 0.2
    assert holdout_report(at_seven, tau, tau, T, EDGE).edge_ratio == pytest.approx(2.0, rel=10 * EPS)


def test_a_perfect_prediction_and_a_joint_without_torque() -> None:
    tau = np.column_stack([np.linspace(1.0, 2.0, 11), np.zeros(11)])
    tau_hat = tau.copy()
    tau_hat[5, 0] += 0.01  # the only error: in the interior
    h = holdout_report(tau_hat, tau, tau, T, EDGE)
    # the torque-free joint: 0, not a division by zero
    assert h.per_joint[1] == 0.0
    assert h.edge_ratio == 0.0  # nothing wrong at the end
    assert h.overall == pytest.approx(0.01 / float(np.linalg.norm(tau)), rel=10 * EPS)
    assert h.raw == h.overall


def test_too_short_for_an_interior_gives_nan() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    tau = np.ones((4, 2))
    h = holdout_report(tau + 0.1, tau, tau, t, EDGE)
    assert math.isnan(h.edge_ratio)
    assert h.overall == pytest.approx(0.1, rel=10 * EPS)
