"""The bundled two-link arm against the thesis's closed form (3.38)–(3.43), typos corrected.

THESIS_NOTES items 1–3 and 7: D11 has no ``2 l1 lc2²`` term, C12 = h(q̇1 + q̇2) with
h = −m2 l1 lc2 sin q2, gravity acts along −z of the arm's x-z plane with potential m g lc sin q.
The re-derived 2×9 regressor of (5.24) is checked too.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import piecewise_adaptive as pa

G = 9.8
M1, L1, LC1, I1 = 1.0, 1.0, 0.5, 1.0 / 12.0
# (m2 [kg], lc2 [m], I2 [kg m²]) of every mode of Tables 5.3 and 5.4
MODES = [(6.0, 1.0, 0.8), (3.0, 1.0, 0.4), (2.8, 0.9, 0.37)]


def _closed_form(m2: float, lc2: float, i2: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    d11 = M1 * LC1**2 + m2 * (L1**2 + lc2**2 + 2 * L1 * lc2 * c2) + I1 + i2
    d12 = m2 * (lc2**2 + L1 * lc2 * c2) + i2
    d22 = m2 * lc2**2 + i2
    h = -m2 * L1 * lc2 * s2
    d = np.array([[d11, d12], [d12, d22]])
    c = np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    g = np.array([(M1 * LC1 + m2 * L1) * G * c1 + m2 * lc2 * G * c12, m2 * lc2 * G * c12])
    return d, c, g


def _thesis_regressor(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(5.24) re-derived from (5.10)–(5.12): θ = (m1lc1², m2l1², m2lc2², m2l1lc2, I1, I2, m1lc1g, m2l1g, m2lc2g)."""
    c1, c2, s2, c12 = np.cos(q[0]), np.cos(q[1]), np.sin(q[1]), np.cos(q[0] + q[1])
    return np.array(
        [
            [a[0], a[0], a[0] + a[1], c2 * (2 * a[0] + a[1]) - s2 * (v[1] ** 2 + 2 * v[0] * v[1]), a[0],
             a[0] + a[1], c1, c1, c12],
            [0.0, 0.0, a[0] + a[1], c2 * a[0] + s2 * v[0] ** 2, 0.0, a[0] + a[1], 0.0, 0.0, c12],
        ]
    )


def _mode(two_link: pa.Robot, m2: float, lc2: float, i2: float) -> pa.Robot:
    return two_link.with_link_inertia("link2", m2, [lc2, 0.0, 0.0], [0.001, i2, i2])


@pytest.mark.parametrize(("m2", "lc2", "i2"), MODES)
def test_rnea_matches_closed_form(
    two_link: pa.Robot, m2: float, lc2: float, i2: float, rng: np.random.Generator
) -> None:
    robot = _mode(two_link, m2, lc2, i2)
    theta9 = np.array(
        [M1 * LC1**2, m2 * L1**2, m2 * lc2**2, m2 * L1 * lc2, I1, i2, M1 * LC1 * G, m2 * L1 * G, m2 * lc2 * G]
    )
    for q, v, a in rng.uniform(-np.pi, np.pi, (100, 3, 2)):
        d, c, g = _closed_form(m2, lc2, i2, q, v)
        tau = robot.inverse_dynamics(q, v, a)
        assert np.allclose(tau, d @ a + c @ v + g, rtol=0.0, atol=1e-9)
        assert np.allclose(_thesis_regressor(q, v, a) @ theta9, tau, rtol=0.0, atol=1e-9)
        assert np.allclose(robot.mass_matrix(q), d, atol=1e-12)


@pytest.mark.parametrize(("m2", "lc2", "i2"), MODES)
def test_corrected_coriolis_is_christoffel(
    two_link: pa.Robot, m2: float, lc2: float, i2: float, rng: np.random.Generator
) -> None:
    """Typo 2: the corrected C is Pinocchio's Christoffel-consistent Coriolis matrix (Ḋ − 2C skew)."""
    robot = _mode(two_link, m2, lc2, i2)
    for q, v in rng.uniform(-np.pi, np.pi, (20, 2, 2)):
        _, c, _ = _closed_form(m2, lc2, i2, q, v)
        assert np.allclose(pin.computeCoriolisMatrix(robot.model, robot.data, q, v), c, atol=1e-12)


def test_thesis_typo_in_d11_would_be_caught(two_link: pa.Robot) -> None:
    """The extracted (3.38) adds 2 l1 lc2²; Pinocchio disagrees with it, so the test above can fail."""
    q = np.array([0.3, 0.7])
    d, _, _ = _closed_form(3.0, 1.0, 0.4, q, np.zeros(2))
    typo = d[0, 0] + 3.0 * 2 * L1 * 1.0**2
    assert abs(_mode(two_link, 3.0, 1.0, 0.4).mass_matrix(q)[0, 0] - typo) > 1.0
