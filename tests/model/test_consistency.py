"""Pseudo-inertia, the log-det metric and its Bregman divergence, against Pinocchio and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import piecewise_adaptive as pa
from piecewise_adaptive.model import consistency
from tests.helpers import bodies_with_spectra


def test_pseudo_inertia_matches_pinocchio(rng: np.random.Generator) -> None:
    for _ in range(20):
        pi = rng.normal(size=10)
        expected = pin.PseudoInertia.FromDynamicParameters(pi).toMatrix()
        assert np.allclose(consistency.pseudo_inertias(pi)[0], expected, atol=1e-12)


def test_bundled_arms_are_consistent_and_a_negative_mass_is_not(ur5: pa.Robot) -> None:
    inertial = ur5.parameters()[ur5.layout.inertial]
    assert consistency.is_consistent(inertial)
    assert consistency.smallest_eigenvalues(inertial).min() > 0
    bad = inertial.copy()
    bad[10] = -1.0  # upper_arm_link.m
    assert not consistency.is_consistent(bad)


def test_natural_direction_solves_the_hessian(ur5: pa.Robot, rng: np.random.Generator) -> None:
    inertial = ur5.parameters()[ur5.layout.inertial]
    g = rng.normal(size=inertial.size)
    h = consistency.hessian(inertial)
    direct = np.concatenate([np.linalg.solve(hb, gb) for hb, gb in zip(h, g.reshape(-1, 10), strict=True)])
    x = consistency.natural_direction(inertial, g)
    assert np.allclose(x, direct, rtol=1e-8, atol=1e-8 * np.abs(direct).max())


def test_inverse_hessians_are_natural_directions_linear_map(ur5: pa.Robot, rng: np.random.Generator) -> None:
    """H_b⁻¹ of every body: its product with a gradient is ``natural_direction``'s answer (the same arithmetic, to a
    few ε), and it inverts the Hessian to ε·cond(H_b)."""
    inertial = ur5.parameters()[ur5.layout.inertial] * rng.uniform(0.5, 1.5, 1)
    inverse = consistency.inverse_hessians(inertial)
    g = rng.normal(size=inertial.size)
    x = consistency.natural_direction(inertial, g)
    mapped = np.einsum("bij,bj->bi", inverse, g.reshape(-1, 10)).reshape(-1)
    assert np.abs(mapped - x).max() <= 1e-13 * np.abs(x).max()
    for h_b, inv_b in zip(consistency.hessian(inertial), inverse, strict=True):
        bound = 10.0 * np.finfo(float).eps * np.linalg.cond(h_b)
        assert np.abs(h_b @ inv_b - np.eye(10)).max() <= bound


def test_hessian_is_the_second_derivative_of_minus_log_det(ur5: pa.Robot, rng: np.random.Generator) -> None:
    inertial = ur5.parameters()[ur5.layout.inertial][:10]  # one well-conditioned body
    d = rng.normal(size=10) * np.abs(inertial)
    psi = lambda x: -np.linalg.slogdet(consistency.pseudo_inertias(x)[0])[1]  # noqa: E731
    step = 1e-3
    second = (psi(inertial + step * d) - 2 * psi(inertial) + psi(inertial - step * d)) / step**2
    h = consistency.hessian(inertial)[0]
    assert np.isclose(d @ h @ d, second, rtol=1e-4)


def test_bregman_divergence(ur5: pa.Robot) -> None:
    inertial = ur5.parameters()[ur5.layout.inertial]
    assert np.allclose(consistency.bregman(inertial, inertial), 0.0, atol=1e-12)
    assert np.all(consistency.bregman(inertial, 0.8 * inertial) > 0)
    assert np.all(consistency.bregman(0.8 * inertial, inertial) > 0)


def test_smallest_eigenvalues_are_the_smallest(rng: np.random.Generator) -> None:
    """Per body, the lowest eigenvalue of J (not another one): random bodies, most of them inconsistent."""
    inertial = rng.normal(size=40)
    expected = [np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(pi).toMatrix()).min()
                for pi in inertial.reshape(-1, 10)]
    assert np.allclose(consistency.smallest_eigenvalues(inertial), expected, rtol=0.0, atol=1e-12)
    assert min(expected) < 0.0 < max(np.linalg.eigvalsh(consistency.pseudo_inertias(inertial))[:, 1])


@pytest.mark.numerics
def test_the_consistency_decision_is_made_away_from_the_rounding_floor(rng: np.random.Generator) -> None:
    """A body whose smallest eigenvalue sits at 1e-18 of its largest is 0 to rounding: eigvalsh returns it as
    ±(a few ε)·‖J‖ with a sign set by the BLAS kernel, so the library reads it as 0.0, i.e. not consistent, the
    same on every kernel and in the compiled core (which applies the same rule). At 1e-12, four orders of magnitude
    above the floor (64 ε ≈ 1.4e-14), it is consistent everywhere; at −1e-12 it is not."""
    floor = consistency.CONSISTENCY_FLOOR
    assert floor == 64.0 * np.finfo(float).eps
    for scale in (1e-6, 1.0, 1e4):  # the rule is relative: a light body is judged as a heavy one
        at_floor = bodies_with_spectra(rng, [[scale, 0.5 * scale, 0.3 * scale, s * scale]
                                              for s in (1e-18, -1e-18, 0.0)])
        assert np.array_equal(consistency.smallest_eigenvalues(at_floor), np.zeros(3))
        for body in at_floor.reshape(-1, 10):
            assert not consistency.is_consistent(body)
        above = bodies_with_spectra(rng, [[scale, 0.5 * scale, 0.3 * scale, 1e-12 * scale]])
        np.testing.assert_allclose(consistency.smallest_eigenvalues(above), [1e-12 * scale], rtol=1e-3)
        assert consistency.is_consistent(above)
        below = bodies_with_spectra(rng, [[scale, 0.5 * scale, 0.3 * scale, -1e-12 * scale]])
        assert consistency.smallest_eigenvalues(below)[0] < 0.0
        assert not consistency.is_consistent(below)
    assert not consistency.is_consistent(np.full(10, np.inf))


def test_block_diagonal_places_each_block_on_the_diagonal_and_zeros_elsewhere() -> None:
    """block_diagonal of b blocks k × k is SciPy's block_diag of them (copies: exact)."""
    blocks = np.random.default_rng(3).normal(size=(3, 4, 4))
    np.testing.assert_array_equal(consistency.block_diagonal(blocks), scipy.linalg.block_diag(*blocks))
