"""The thesis's cases: every case runs under both readings of Γ; its parameter groups; estimates and V behave."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.lyapunov import error_matrices
from piecewise_adaptive.studies.thesis_cases import CASES, READINGS, Reproduction, run_study, thesis_parameters

pytestmark = pytest.mark.slow  # long runs of the studies


@pytest.fixture(scope="module")
def study() -> Reproduction:
    return run_study(quick=True, progress=False)


def test_every_case_ran(study: Reproduction) -> None:
    expected = {(c.key, r) for c in CASES for r in (READINGS if c.adaptive else ("-",))}
    assert set(study.runs) == expected
    assert all(isinstance(r, pa.Result) for r in study.runs.values())


def test_inactive_estimates_do_not_move(study: Reproduction) -> None:
    for (key, _), result in study.runs.items():
        if not isinstance(result, pa.Result) or result.theta_hat.shape[1] < 2:
            continue
        for i0, i1 in result.segments():
            active = result.slot_of_mode[result.mode[i0]]
            for slot in range(result.theta_hat.shape[1]):
                if slot != active:
                    assert np.array_equal(result.theta_hat[i0:i1, slot], np.repeat(result.theta_hat[i0:i0 + 1, slot],
                                                                                   i1 - i0, axis=0)), key


def test_lyapunov_does_not_increase_inside_segments(study: Reproduction) -> None:
    for key, result in study.runs.items():
        assert isinstance(result, pa.Result)
        for i0, i1 in result.segments()[:-1]:
            v = result.V[i0:i1]
            assert np.diff(v).max() <= 1e-10 * v.max(), key


def test_nominal_errors_follow_the_linear_error_system_and_vanish(study: Reproduction) -> None:
    """With the true parameters ė = A_i e exactly (eq. 5.33): compare with expm(A_i t) e(t0)."""
    for case in CASES[:2]:
        result, sc = study.runs[(case.key, "-")], study.scenarios[(case.key, "-")]
        assert isinstance(result, pa.Result)
        gains = sc.builder.mode_gains()
        e = np.hstack([result.error, result.velocity_error])
        for i0, i1 in result.segments()[:-1]:
            g = gains[result.mode[i0]]
            a, _ = error_matrices(g.k0, g.k1)
            t = result.t[i0:i1] - result.t[i0]
            predicted = np.array([scipy.linalg.expm(a * tau) @ e[i0] for tau in t])
            assert np.abs(predicted - e[i0:i1]).max() <= 1e-3 * np.abs(e[i0]).max()
            assert np.linalg.eigvals(a).real.max() < 0  # Hurwitz: the error vanishes


def test_thesis_parameter_groups(two_link: pa.Robot) -> None:
    """θ1+θ5, θ2, θ3+θ6, θ4, θ7, θ8, θ9 of (5.9) from Pinocchio's parameters of the 3 kg mode."""
    transform, labels = thesis_parameters(two_link)
    got = transform(two_link.parameters()[None, :])[0]
    m1, lc1, i1, m2, lc2, i2, g = 1.0, 0.5, 1 / 12, 3.0, 1.0, 0.4, 9.8
    expected = [m1 * lc1**2 + i1, m2, m2 * lc2**2 + i2, m2 * lc2, m1 * lc1 * g, m2 * g, m2 * lc2 * g]
    assert np.allclose(got, expected, atol=1e-12)
    assert len(labels) == 7

