"""Base parameters: the rank is the regressor's numerical rank, W_D = W_B K holds on states the split never saw, and
β = θ_B + K θ_D gives every θ's torques; the classical regrouping of a first joint about z and a second about y.

Bounds. K comes from a least-squares solve of W_D = W_B K on the split's states, so on other states the residual is
rounding amplified by the column-scaled W_B's condition number κ: |W_D − W_B K| ≤ c·ε·κ·max|W|, measured c ≤ 1.03
(our 3-joint arm), 0.59 (2 joints), 3.96 (the UR5); c = 100 asserted. The same for Wθ − W_B β with max|W|·max|θ|·
(1 + max|K|): measured 0.36, 0.51, 0.13; 100 asserted. A K off by one part in 1e6 breaks both by orders of magnitude.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.identification.base import BaseParameters, base_parameters

EPS = float(np.finfo(float).eps)
C = 100.0


def arm(joints: int, friction: bool = False) -> pa.Robot:
    return pa.Robot.from_urdf_text(arm_urdf(joints), friction=friction)


ROBOTS = {
    "two": lambda: arm(2),
    "three with friction": lambda: arm(3, friction=True),
}


def stacked(robot: pa.Robot, rng: np.random.Generator, states: int = 100) -> np.ndarray:
    """W over random states, with speeds and accelerations larger than the split's own (uniform in ±π)."""
    n = robot.nv
    scale = np.array([[1.0], [3.0], [10.0]])
    return np.vstack([robot.regressor(*(rng.uniform(-2.0, 2.0, (3, n)) * scale)) for _ in range(states)])


def condition(w: np.ndarray) -> float:
    s = np.linalg.svd(w / np.linalg.norm(w, axis=0), compute_uv=False)
    return float(s[0] / s[-1])


@pytest.mark.parametrize("name", list(ROBOTS))
def test_rank_is_the_numerical_rank(name: str) -> None:
    """The singular values of W over 200 other random states fall from 0.04·s_0 (or more) to 1e-16·s_0: a gap
    wide enough that any threshold between, here 1e-10·s_0, counts the rank."""
    robot = ROBOTS[name]()
    base = base_parameters(robot)
    w = stacked(robot, np.random.default_rng(1), 200)
    s = np.linalg.svd(w, compute_uv=False)
    assert base.rank == int(np.count_nonzero(s > 1e-10 * s[0]))
    assert s[base.rank - 1] > 1e-2 * s[0]
    assert base.rank < robot.n_parameters  # an arm always has dependent columns
    assert base.independent.size + base.dependent.size == robot.n_parameters
    assert np.array_equal(np.sort(np.concatenate([base.independent, base.dependent])), np.arange(robot.n_parameters))
    assert base.K.shape == (base.rank, robot.n_parameters - base.rank)
    assert base.names == tuple(robot.parameter_names())


@pytest.mark.parametrize("name", list(ROBOTS))
def test_dependence_is_structural(name: str) -> None:
    robot = ROBOTS[name]()
    base = base_parameters(robot)
    w = stacked(robot, np.random.default_rng(2))
    wb, wd = w[:, base.independent], w[:, base.dependent]
    kappa = condition(wb)
    assert np.abs(wd - wb @ base.K).max() <= C * EPS * kappa * np.abs(w).max()
    # a K a millionth off does not pass
    wrong = base.K * (1.0 + 1e-6)
    assert np.abs(wd - wb @ wrong).max() > 1e3 * C * EPS * kappa * np.abs(w).max()


@pytest.mark.parametrize("name", list(ROBOTS))
def test_base_parameters_give_every_thetas_torques(name: str) -> None:
    """W θ = W_B β(θ) for θ random (not a physical arm's: the identity is linear algebra)."""
    robot = ROBOTS[name]()
    base = base_parameters(robot)
    rng = np.random.default_rng(3)
    w = stacked(robot, rng)
    wb = w[:, base.independent]
    kappa = condition(wb)
    for _ in range(20):
        theta = rng.normal(size=robot.n_parameters) * np.abs(robot.parameters()).max()
        beta = base.of(theta)
        assert beta.shape == (base.rank,)
        tol = C * EPS * kappa * np.abs(w).max() * np.abs(theta).max() * (1.0 + np.abs(base.K).max())
        assert np.abs(w @ theta - wb @ beta).max() <= tol
    # θ changed along a null direction (θ_D = e_k, θ_B = −K e_k) changes no torque and no β
    theta = robot.parameters()
    for k in range(base.dependent.size):
        shifted = theta.copy()
        shifted[base.dependent[k]] += 1.0
        shifted[base.independent] -= base.K[:, k]
        np.testing.assert_allclose(base.of(shifted), base.of(theta), rtol=0, atol=1e-12)


def test_the_ur5() -> None:
    """A real arm's six joints: 40 base parameters of its 66, the same as the SVD's count, and structural."""
    robot = pa.Robot.from_example("ur5")
    base = base_parameters(robot)
    w = stacked(robot, np.random.default_rng(4), 60)
    s = np.linalg.svd(w, compute_uv=False)
    assert base.rank == int(np.count_nonzero(s > 1e-10 * s[0])) == 40
    wb = w[:, base.independent]
    assert np.abs(w[:, base.dependent] - wb @ base.K).max() <= C * EPS * condition(wb) * np.abs(w).max()


def test_a_first_joint_about_z() -> None:
    """Joint 1 turns about z (gravity's axis), joint 2 about y: of the first body's ten parameters only I_zz moves a
    joint (no gravity torque about z, and a body spinning about a fixed axis needs only its inertia about it), so the
    other nine are dependent with all-zero columns and no part in any β. The classical regrouping: the first base
    parameter is link1.I_zz + link2.I_zz + joint1.armature (what joint 1 turns at q2 = 0), the second link's I_xx − I_zz
    and I_yy + joint2.armature (its axis y); its m and mc_y (along its axis) fold into the first body and vanish."""
    robot = arm(2)
    base = base_parameters(robot)
    names = robot.parameter_names()
    first = [f"link1.{p}" for p in ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz")]
    index = {name: i for i, name in enumerate(names)}
    assert set(first) <= {names[i] for i in base.dependent}
    assert index["link1.I_zz"] in base.independent
    w = stacked(robot, np.random.default_rng(5), 30)
    zero = [index[p] for p in first]
    assert np.all(w[:, zero] == 0.0)
    columns = np.searchsorted(base.dependent, zero)
    np.testing.assert_array_equal(base.K[:, columns], 0.0)
    assert base.rank == 8
    described = {base.describe(i) for i in range(base.rank)}
    assert "link1.I_zz +1 link2.I_zz +1 joint1.armature" in described
    assert "link2.I_xx -1 link2.I_zz" in described
    assert "link2.I_yy +1 joint2.armature" in described
    assert {index["link2.m"], index["link2.mc_y"]} <= set(base.dependent.tolist())


def test_offsets_as_extra_columns_stay_independent() -> None:
    """A constant torque offset per joint (identity blocks): n more base parameters, each its own, with nothing of
    θ folded into it and θ's split unchanged."""
    robot = arm(3, friction=True)
    plain = base_parameters(robot)
    extra = tuple(f"{j}.offset" for j in robot.joint_names)
    base = base_parameters(robot, extra)
    p = robot.n_parameters
    assert base.rank == plain.rank + 3
    assert set(range(p, p + 3)) <= set(base.independent.tolist())
    assert base.names[p:] == extra
    rows = np.searchsorted(base.independent, np.arange(p, p + 3))
    np.testing.assert_allclose(base.K[rows], 0.0, rtol=0, atol=1e-12)
    # the same dependent columns as without the offsets (the pivoting may pick other representatives, the count not)
    assert base.dependent.size == plain.dependent.size
    for i in rows:
        assert base.describe(int(i)) == base.names[base.independent[i]]


def test_the_split_does_not_depend_on_the_draw() -> None:
    """Another seed or fewer samples: the same rank, and each split gives the same torques."""
    robot = arm(3, friction=True)
    reference = base_parameters(robot)
    rng = np.random.default_rng(6)
    w = stacked(robot, rng, 20)
    theta = robot.parameters()
    for other in (base_parameters(robot, seed=1), base_parameters(robot, seed=7, samples=12)):
        assert isinstance(other, BaseParameters)
        assert other.rank == reference.rank
        np.testing.assert_allclose(w[:, other.independent] @ other.of(theta), w @ theta, rtol=0,
                                   atol=1e-10 * np.abs(w @ theta).max())
