"""The fits: weighted least squares (exact without noise; with noise, standard deviations that are calibrated and a
per-joint σ that is the noise's; the condition number), and the physically consistent fit (consistent where least
squares is not, optimal by its KKT conditions, the least-squares answer where that is consistent and the prior light,
bad inputs refused).

The data: our own 3-joint arm with friction, W over 300 random states (speeds up to 6 rad/s, accelerations up to
20 rad/s²), its 22 base parameters; τ = Wθ, plus white noise of a different σ on each joint.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.identification.base import BaseParameters, base_parameters
from piecewise_adaptive.identification.fit import ConsistentFit, LeastSquares, consistent_fit, weighted_least_squares
from piecewise_adaptive.model import consistency

EPS = float(np.finfo(float).eps)
SAMPLES = 300
NOISE = np.array([0.05, 0.2, 1.0])  # [N·m] per joint
BARRIER = 1e-3  # the bounds' log-barrier weight relative to the prior's (fit.py's module docstring and _BARRIER)


def problem() -> tuple[pa.Robot, BaseParameters, np.ndarray, np.ndarray]:
    """The arm, its base parameters, W (N × n × P) and a θ with armature and positive friction."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), friction=True)
    base = base_parameters(robot)
    rng = np.random.default_rng(0)
    scale = np.array([[1.0], [3.0], [10.0]])
    w = np.stack([robot.regressor(*(rng.uniform(-2.0, 2.0, (3, 3)) * scale)) for _ in range(SAMPLES)])
    theta = robot.parameters()
    lay = robot.layout
    theta[lay.armature] = 0.05
    theta[lay.viscous] = [0.5, 0.3, 0.2]
    theta[lay.coulomb] = [1.0, 0.5, 0.2]
    return robot, base, w, theta


# ---------------------------------------------------------------------------------------------------- least squares
def test_noise_free_data_give_the_exact_parameters() -> None:
    """τ = Wθ exactly: x = β(θ) to rounding, ε·κ·max|β| (1.8e-15 measured; 100× that asserted), the residual σ at
    its floor 1e-12·max|τ| on every joint (so no joint outweighs another), the std ~ rounding."""
    _, base, w, theta = problem()
    tau = w @ theta
    fit = weighted_least_squares(w, tau, base.independent)
    assert isinstance(fit, LeastSquares)
    beta = base.of(theta)
    np.testing.assert_array_equal(fit.columns, base.independent)
    assert np.abs(fit.x - beta).max() <= 100 * EPS * fit.condition * np.abs(beta).max()
    np.testing.assert_allclose(fit.sigma, 1e-12 * np.abs(tau).max(), rtol=1e-12)
    assert np.all(fit.std <= 1e-10 * np.abs(beta).max())
    # W x reproduces τ
    assert np.abs(w[:, :, base.independent] @ fit.x - tau).max() <= 1e-12 * np.abs(tau).max()


def test_the_condition_number_is_the_scaled_matrixs() -> None:
    """Equal weights (the noise-free case: every σ at its floor): the ratio of the extreme singular values of W_B with
    its columns scaled to unit norm, computed here by NumPy's SVD; then with noise, of W_B/σ_j (σ_j the first,
    ordinary fit's residual standard deviation per joint, with N − P/n degrees of freedom) likewise."""
    _, base, w, theta = problem()
    a = w[:, :, base.independent]

    def scaled_condition(rows: np.ndarray) -> float:
        flat = rows.reshape(-1, base.rank)
        s = np.linalg.svd(flat / np.linalg.norm(flat, axis=0), compute_uv=False)
        return float(s[0] / s[-1])

    fit = weighted_least_squares(w, w @ theta, base.independent)
    assert fit.condition == pytest.approx(scaled_condition(a), rel=1e-10)
    rng = np.random.default_rng(1)
    tau = w @ theta + NOISE * rng.standard_normal((SAMPLES, 3))
    fit = weighted_least_squares(w, tau, base.independent)
    assert fit.condition == pytest.approx(scaled_condition(a / first_stage_sigma(a, tau)[None, :, None]), rel=1e-10)
    # a column scaled by 1e6 leaves it unchanged: the columns are normalised
    scaled = w.copy()
    scaled[:, :, base.independent[0]] *= 1e6
    assert weighted_least_squares(scaled, tau, base.independent).condition == pytest.approx(fit.condition, rel=1e-8)


def draws(count: int = 50) -> tuple[BaseParameters, np.ndarray, list[LeastSquares]]:
    _, base, w, theta = problem()
    tau = w @ theta
    fits = [weighted_least_squares(w, tau + NOISE * np.random.default_rng(100 + k).standard_normal(tau.shape),
                                   base.independent) for k in range(count)]
    return base, base.of(theta), fits


def first_stage_sigma(a: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Each joint's residual σ (N − P/n degrees of freedom) as the fit settles it: from the ordinary fit, then from
    each fit weighted by the last σ, until it moves by at most 1 % (at most five fits), written here with NumPy."""
    def sigma_of(x: np.ndarray) -> np.ndarray:
        return np.sqrt(np.sum((a @ x - tau) ** 2, axis=0) / (tau.shape[0] - a.shape[2] / tau.shape[1]))

    x, *_ = np.linalg.lstsq(a.reshape(-1, a.shape[2]), tau.reshape(-1), rcond=None)
    sigma = sigma_of(x)
    for _ in range(4):
        x, *_ = np.linalg.lstsq((a / sigma[None, :, None]).reshape(-1, a.shape[2]), (tau / sigma).reshape(-1),
                                rcond=None)
        new = sigma_of(x)
        done = bool(np.all(np.abs(new - sigma) <= 0.01 * sigma))
        sigma = new
        if done:
            break
    return sigma


def test_the_standard_deviations_are_calibrated() -> None:
    """Over 50 noise draws, z = (x − β)/std: pooled over the 22 parameters its RMS is 0.964 (measured), [0.9, 1.1]
    asserted; each parameter's RMS over its 50 draws (a ±10 % statistic) 0.78 to 1.21, [0.7, 1.3] asserted; the
    largest |z| of the 1100 is 3.2, below 4.5."""
    _, beta, fits = draws()
    z = np.array([(f.x - beta) / f.std for f in fits])
    assert 0.9 <= math.sqrt(float(np.mean(z**2))) <= 1.1
    per_parameter = np.sqrt(np.mean(z**2, axis=0))
    assert np.all((per_parameter >= 0.7) & (per_parameter <= 1.3))
    assert np.abs(z).max() < 4.5


def test_the_standard_deviations_formula() -> None:
    """std = √(s²·diag((A_wᵀA_w)⁻¹)) with A_w the rows weighted by the first, ordinary fit's σ_j and s² the
    weighted residual's variance over N·n − P degrees of freedom, by NumPy's inverse here (the fit goes through a QR):
    to 1e-8."""
    _, base, w, theta = problem()
    tau = w @ theta + NOISE * np.random.default_rng(8).standard_normal((SAMPLES, 3))
    fit = weighted_least_squares(w, tau, base.independent)
    a = w[:, :, base.independent]
    weighted = (a / first_stage_sigma(a, tau)[None, :, None]).reshape(-1, base.rank)
    y = (tau / first_stage_sigma(a, tau)).reshape(-1)
    x, *_ = np.linalg.lstsq(weighted, y, rcond=None)
    s2 = float(np.sum((weighted @ x - y) ** 2)) / (weighted.shape[0] - base.rank)
    np.testing.assert_allclose(fit.x, x, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fit.std, np.sqrt(s2 * np.diag(np.linalg.inv(weighted.T @ weighted))), rtol=1e-8)


def test_the_per_joint_sigma_is_the_noise() -> None:
    """Each joint's residual σ is its noise's: within 4 standard errors of √(1/2N) = 4.1 % on every draw, and the
    mean of 50 draws within 2 % (its standard error 0.6 %)."""
    _, _, fits = draws()
    sigma = np.array([f.sigma for f in fits])
    assert np.all(np.abs(sigma / NOISE - 1.0) <= 4.0 / math.sqrt(2 * SAMPLES))
    np.testing.assert_allclose(sigma.mean(axis=0), NOISE, rtol=0.02)


def test_the_weights_make_a_noisy_joint_count_less() -> None:
    """A joint 1e3 times noisier than the others: WLS predicts the two quiet joints' torques (noise 0.01) to 0.002 to
    0.004 RMS, ordinary least squares over the same rows (every joint alike) to 0.33 to 0.57, spoilt by the noisy
    joint (three seeds measured; 20× asserted); WLS's errors stay within 5 of its std (2.4 measured)."""
    _, base, w, theta = problem()
    noise = np.array([0.01, 0.01, 10.0])
    tau = w @ theta + noise * np.random.default_rng(2).standard_normal((SAMPLES, 3))
    fit = weighted_least_squares(w, tau, base.independent)
    a = w[:, :, base.independent]
    ols, *_ = np.linalg.lstsq(a.reshape(-1, base.rank), tau.reshape(-1), rcond=None)
    beta = base.of(theta)
    quiet = a[:, :2]
    assert rms(quiet @ (ols - beta)) > 20 * rms(quiet @ (fit.x - beta))
    assert np.all(np.abs(fit.x - beta) <= 5 * fit.std)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def test_only_the_given_columns() -> None:
    """Columns outside ``columns`` are ignored, whatever they hold."""
    _, base, w, theta = problem()
    tau = w @ theta
    garbage = w.copy()
    garbage[:, :, base.dependent] = np.random.default_rng(3).normal(size=(SAMPLES, 3, base.dependent.size))
    a = weighted_least_squares(w, tau, base.independent)
    b = weighted_least_squares(garbage, tau, base.independent)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.std, b.std)


def test_relative_std() -> None:
    fit = LeastSquares(np.array([0, 1, 2]), np.array([2.0, -4.0, 0.0]), np.array([0.1, 1.0, 0.5]), 1.0, np.ones(1))
    np.testing.assert_array_equal(fit.relative_std, [0.05, 0.25, np.inf])


# ---------------------------------------------------------------------------------------------------- consistent fit
def objective(x: np.ndarray, gram: np.ndarray, rhs: np.ndarray, y2: float, prior: np.ndarray, n_bodies: int,
              weight: float) -> tuple[float, float]:
    """The data term ½xᵀGx − bᵀx + ½y² and λΣ_b D(J_b‖J⁰_b), D = −log det(J J⁰⁻¹) + tr(J⁰⁻¹J) − 4, by our own hand."""
    data = 0.5 * float(x @ gram @ x) - float(rhs @ x) + 0.5 * y2
    j = consistency.pseudo_inertias(x[: 10 * n_bodies])
    j0 = consistency.pseudo_inertias(prior)
    d = 0.0
    for jb, j0b in zip(j, j0, strict=True):
        d += -np.linalg.slogdet(jb @ np.linalg.inv(j0b))[1] + np.trace(np.linalg.solve(j0b, jb)) - 4.0
    return data, weight * float(d)


def gradient(x: np.ndarray, gram: np.ndarray, rhs: np.ndarray, prior: np.ndarray, n_bodies: int,
             weight: float) -> np.ndarray:
    """∇ of data + prior: Gx − b, plus λ(tr(J⁰⁻¹E_i) − tr(J⁻¹E_i)) on each body's ten parameters."""
    g = gram @ x - rhs
    j_inv = np.linalg.inv(consistency.pseudo_inertias(x[: 10 * n_bodies]))
    j0_inv = np.linalg.inv(consistency.pseudo_inertias(prior))
    e = consistency.PSEUDO_BASIS
    trace = np.einsum("bxy,iyx->bi", j0_inv, e) - np.einsum("bxy,iyx->bi", j_inv, e)
    g[: 10 * n_bodies] += weight * trace.reshape(-1)
    return g


def random_consistent(rng: np.random.Generator, near: np.ndarray, n_bodies: int, spread: float) -> np.ndarray:
    """A consistent point: each J = J(near)·exp-ish random PD perturbation, the bounded entries positive."""
    x = near.copy()
    basis = consistency.PSEUDO_BASIS.reshape(10, 16).T
    for b, jb in enumerate(consistency.pseudo_inertias(near[: 10 * n_bodies])):
        m = spread * rng.normal(size=(4, 4))
        root = np.linalg.cholesky(jb) @ (np.eye(4) + m)
        pi, *_ = np.linalg.lstsq(basis, (root @ root.T).reshape(16), rcond=None)
        x[10 * b: 10 * b + 10] = pi
    return x


def check_kkt(fit: ConsistentFit, gram: np.ndarray, rhs: np.ndarray, y2: float, prior: np.ndarray, n_bodies: int,
              nonnegative: np.ndarray, weight: float) -> float:
    """The fit is the minimum of data + prior over J ≻ 0, x[nonnegative] ≥ 0, to the barrier's gap.

    Stationarity: on the free entries the gradient vanishes (to the Newton decrement's tolerance: a decrement² / 2 of
    1e-10 bounds the Jacobi-scaled gradient by √(2e-10·P), so |g_i| ≤ √(2e-10·P·H_ii); 10× asserted). On the bounded
    ones it is a multiplier ν_i ≥ 0 with ν_i x_i ≈ μ = 1e-3 λ (the log barrier's first-order condition). Then the
    duality gap Σν_i x_i bounds f(x) − min f (convexity), and it is returned for the caller's comparisons."""
    x = fit.x
    data, prior_term = objective(x, gram, rhs, y2, prior, n_bodies, weight)
    assert fit.data_term == pytest.approx(data, rel=1e-9, abs=1e-9)
    assert fit.prior_term == pytest.approx(prior_term, rel=1e-9, abs=1e-12)
    g = gradient(x, gram, rhs, prior, n_bodies, weight)
    mu = BARRIER * weight
    h_diag = np.diagonal(gram).copy()
    bodies = consistency.hessian(x[: 10 * n_bodies])
    h_diag[: 10 * n_bodies] += weight * np.concatenate([np.diagonal(h) for h in bodies])
    h_diag[nonnegative] += mu / x[nonnegative] ** 2
    barrier_gradient = g.copy()
    barrier_gradient[nonnegative] -= mu / x[nonnegative]
    bound = 10 * np.sqrt(2e-10 * x.size * h_diag)
    assert np.all(np.abs(barrier_gradient) <= bound)
    assert np.all(g[nonnegative] >= -bound[nonnegative])
    gap = float(np.sum(g[nonnegative] * x[nonnegative]))
    assert gap <= 1.01 * mu * nonnegative.size + float(np.sum(bound[nonnegative] * x[nonnegative]))
    return gap + float(np.sum(bound * np.abs(x)))


def one_body_problem(mass: float, viscous: float, noise: float = 0.01) -> tuple[np.ndarray, ...]:
    """One body and its armature, viscous and Coulomb friction seen directly through a random, full-rank A (400 × 13):
    least squares recovers the θ the data were made from, here with the given mass and viscous friction."""
    robot = pa.Robot.from_urdf_text(arm_urdf(1), friction=True)
    theta = robot.parameters()
    theta[10:] = [0.02, 0.3, 0.4]
    prior = theta[:10].copy()
    truth = theta.copy()
    truth[:10] *= mass / truth[0]  # the whole body scaled: consistent for a positive mass, J ≺ 0 for a negative
    truth[11] = viscous
    rng = np.random.default_rng(4)
    a = rng.normal(size=(400, 13))
    y = a @ truth + noise * rng.normal(size=400)
    gram, rhs = a.T @ a, a.T @ y
    return gram, rhs, float(y @ y), prior, theta, np.linalg.solve(gram, rhs)


NONNEGATIVE = np.arange(10, 13)


@pytest.mark.parametrize(("mass", "viscous"), [(-1.0, 0.3), (4.0, -0.5), (-1.0, -0.5)])
def test_consistent_where_least_squares_is_not(mass: float, viscous: float) -> None:
    """The data say a negative mass, or a negative viscous friction, or both: least squares follows them (and so
    is inconsistent); the consistent fit is consistent, its bounds > 0, optimal by KKT, no worse than the prior (its
    objective below the prior's by far) nor than any other consistent point tried."""
    gram, rhs, y2, prior, start, x_ls = one_body_problem(mass, viscous)
    assert x_ls[0] < 0 or x_ls[11] < 0
    assert consistency.smallest_eigenvalues(x_ls[:10])[0] < 0 or x_ls[11] < 0
    weight = 1.0
    fit = consistent_fit(gram, rhs, y2, prior, 1, NONNEGATIVE, weight, start)
    assert isinstance(fit, ConsistentFit)
    assert np.all(consistency.smallest_eigenvalues(fit.x[:10]) > 0)
    assert consistency.is_consistent(fit.x[:10])
    assert np.all(fit.x[NONNEGATIVE] > 0)
    gap = check_kkt(fit, gram, rhs, y2, prior, 1, NONNEGATIVE, weight)
    f = fit.data_term + fit.prior_term
    at_prior = sum(objective(start, gram, rhs, y2, prior, 1, weight))
    assert f < 0.5 * at_prior
    rng = np.random.default_rng(5)
    for _ in range(200):
        other = random_consistent(rng, fit.x, 1, 0.05)
        other[NONNEGATIVE] = np.abs(fit.x[NONNEGATIVE] + 0.01 * rng.normal(size=3))
        assert f <= sum(objective(other, gram, rhs, y2, prior, 1, weight)) + gap
    assert fit.iterations < 500


def test_the_least_squares_answer_where_it_is_consistent() -> None:
    """Consistent data (positive mass and friction, noise 0.01): with λ = 1e-4 the fit moves from the least-squares
    x_ls only by what the prior and the barrier pull, to first order one Newton step from x_ls, Δ = −H⁻¹(λ∇D(x_ls) −
    μ/x_ls on the bounds), H = G + λ∇²D + μ/x_ls², μ = 1e-3 λ (the prior's curvature counts: the body's smallest
    pseudo-inertia eigenvalue is 1.3e-3, and G⁻¹ alone misses by 18 %): |x − x_ls − Δ| is 0.7 % of |Δ| (measured;
    5 % asserted, plus Newton's tolerance), and the shift, 4.5e-5 at most, is below a tenth of least squares' std."""
    gram, rhs, y2, prior, start, x_ls = one_body_problem(3.0, 0.3)
    assert consistency.smallest_eigenvalues(x_ls[:10])[0] > 0
    assert np.all(x_ls[NONNEGATIVE] > 0)
    weight = 1e-4
    fit = consistent_fit(gram, rhs, y2, prior, 1, NONNEGATIVE, weight, start)
    pull = gradient(x_ls, gram, rhs, prior, 1, weight) - (gram @ x_ls - rhs)
    pull[NONNEGATIVE] -= BARRIER * weight / x_ls[NONNEGATIVE]
    hessian = gram.copy()
    hessian[:10, :10] += weight * consistency.hessian(x_ls[:10])[0]
    hessian[NONNEGATIVE, NONNEGATIVE] += BARRIER * weight / x_ls[NONNEGATIVE] ** 2
    delta = -np.linalg.solve(hessian, pull)
    newton = np.sqrt(2e-10 * 13 / np.diagonal(gram))
    assert np.all(np.abs(fit.x - x_ls - delta) <= 5e-2 * np.abs(delta).max() + newton)
    # and that pull is far below what the data decide: a tenth of least squares' own std, 0.01·√diag(G⁻¹)
    assert np.all(np.abs(fit.x - x_ls) <= 0.1 * 0.01 * np.sqrt(np.diag(np.linalg.inv(gram))))
    check_kkt(fit, gram, rhs, y2, prior, 1, NONNEGATIVE, weight)


def test_on_an_arms_data_with_a_negative_friction() -> None:
    """The arm's data made with joint 2's viscous friction at −0.3: WLS finds it negative (a base parameter of its
    own); the consistent fit over the full θ (a singular data Hessian: only the prior decides the unseen directions)
    is consistent, keeps every friction and armature > 0, and satisfies KKT, with λ = 0.01·N·n as identify's."""
    robot, base, w, theta = problem()
    lay = robot.layout
    theta[lay.viscous.start + 1] = -0.3
    rng = np.random.default_rng(6)
    tau = w @ theta + NOISE * rng.standard_normal((SAMPLES, 3))
    wls = weighted_least_squares(w, tau, base.independent)
    viscous2 = list(base.independent).index(lay.viscous.start + 1)
    assert wls.x[viscous2] < -0.2
    a = (w / wls.sigma[None, :, None]).reshape(-1, robot.n_parameters)
    y = (tau / wls.sigma).reshape(-1)
    gram, rhs, y2 = a.T @ a, a.T @ y, float(y @ y)
    assert np.linalg.matrix_rank(gram) == base.rank < robot.n_parameters
    prior = robot.parameters()[lay.inertial]
    nonnegative = np.arange(lay.armature.start, lay.size)
    start = robot.parameters()
    start[nonnegative] = 0.01
    weight = 0.01 * SAMPLES * 3
    fit = consistent_fit(gram, rhs, y2, prior, 3, nonnegative, weight, start)
    assert np.all(consistency.smallest_eigenvalues(fit.x[lay.inertial]) > 0)
    assert np.all(fit.x[nonnegative] > 0)
    assert fit.x[lay.viscous.start + 1] < 1e-2  # pressed against its bound
    check_kkt(fit, gram, rhs, y2, prior, 3, nonnegative, weight)
    assert fit.data_term + fit.prior_term < sum(objective(start, gram, rhs, y2, prior, 3, weight))
    # what the data say elsewhere is kept: joints 1 and 3 fitted to their noise (0.99 of WLS's σ measured, 10 %
    # asserted); joint 2 no worse than WLS's fit with its viscous term dropped, √(σ₂² + (0.3·RMS q̇₂)²) = 1.05 N·m
    # (0.68 measured: its Coulomb term, pressed to 0 as well, and the inertias take up part of it)
    residual = np.sqrt(np.mean((w @ fit.x - tau) ** 2, axis=0))
    np.testing.assert_allclose(residual[[0, 2]], wls.sigma[[0, 2]], rtol=0.1)
    v2 = w[:, 1, lay.viscous.start + 1]
    assert residual[1] <= math.sqrt(wls.sigma[1] ** 2 + (0.3 * rms(v2)) ** 2)


@pytest.mark.parametrize("weight", [0.0, -1.0, float("nan"), float("inf")])
def test_a_bad_prior_weight_is_refused(weight: float) -> None:
    gram, rhs, y2, prior, start, _ = one_body_problem(3.0, 0.3)
    with pytest.raises(ConfigError, match="prior_weight"):
        consistent_fit(gram, rhs, y2, prior, 1, NONNEGATIVE, weight, start)


@pytest.mark.parametrize("where", ["mass", "bound", "zero bound"])
def test_an_infeasible_start_is_refused(where: str) -> None:
    gram, rhs, y2, prior, start, _ = one_body_problem(3.0, 0.3)
    bad = start.copy()
    if where == "mass":
        bad[0] = -1.0
    elif where == "bound":
        bad[11] = -0.1
    else:
        bad[12] = 0.0  # on the bound: not strictly feasible
    with pytest.raises(ConfigError, match="strictly feasible start"):
        consistent_fit(gram, rhs, y2, prior, 1, NONNEGATIVE, 1.0, bad)
