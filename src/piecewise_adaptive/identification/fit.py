"""The fits of identification: weighted least squares on the base parameters, and the physically consistent fit.

Weighted least squares (WLS): each joint's rows divided by its residual standard deviation σ_j, from an ordinary
fit first and then from each weighted fit until σ settles (Gautier & Poignet 2001), so that a joint measured with
more noise counts for less; the base parameters' covariance σ²(AᵀA)⁻¹ gives their relative standard deviations.

Consistent fit: over the full θ (and the torque offsets), the convex problem

    min ½ Σ_k ‖Σ⁻¹(W_k x − τ_k)‖² + λ Σ_b D(J_b ‖ J_b⁰),   D(J ‖ J⁰) = −log det(J J⁰⁻¹) + tr(J⁰⁻¹ J) − 4,

with every body's pseudo-inertia J_b ≻ 0 and armature and friction ≥ 0 (Lee, Wensing & Park, "Geometric robot
dynamic identification", 2020: the log-det divergence from a prior J⁰, here the model's own values). −log det is a
barrier, so every iterate is consistent; the bounds on armature and friction are kept by a log barrier of weight
1e-3 λ, while the data's weight rises tenfold per stage from where it balances the prior to 1 (path following, each
stage's minimum the next one's start). λ (``prior_weight``) is small against the N·n rows of
data: it decides only what the data leaves undetermined (the directions W does not see, where least squares would
take any value, and consistency alone allows a 100 kg link), and costs the fit nothing measurable elsewhere. Newton's
method with a backtracking line search; the data's Hessian AᵀΣ⁻²A is formed once, so an iteration costs one
(p × p) solve: our own 40 lines rather than a conic solver, since the problem is small, smooth and strictly convex,
and a generic SDP solver would add a dependency for no gain in accuracy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import linalg

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model import consistency

IntArray = NDArray[np.int64]
_BARRIER = 1e-3  # the weight of the bounds' log barrier, relative to the prior's
_NEWTON_TOLERANCE = 1e-10  # stop when the Newton decrement² / 2 is below this (in the objective's units)
_MAX_NEWTON = 100
_WLS_STAGES = 5  # fits at most, the first unweighted


@dataclass(frozen=True)
class LeastSquares:
    """A weighted least-squares fit on columns ``columns``: ``x`` [their units], ``std`` their standard deviations
    [the same units], ``condition`` [-] the condition number of the column-scaled weighted regressor, ``sigma`` (n,)
    the residual standard deviation per joint [N·m or N]."""

    columns: IntArray
    x: FloatArray
    std: FloatArray
    condition: float
    sigma: FloatArray

    @property
    def relative_std(self) -> FloatArray:
        """σ(β_k) / ``|β_k|`` [-], inf where β_k is 0."""
        with np.errstate(divide="ignore"):
            out: FloatArray = np.where(self.x != 0.0, self.std / np.abs(self.x), np.inf)
        return out


def weighted_least_squares(w: FloatArray, tau: FloatArray, columns: IntArray) -> LeastSquares:
    """Iterated WLS on ``columns`` of the stacked regressor ``w`` (N × n × P) against ``tau`` [N·m or N, N × n]: each
    joint weighted by the residual σ_j of the previous fit, from an unweighted one, until σ settles (1 %, at most
    ``_WLS_STAGES`` fits: one reweighting leaves a quiet joint's σ inflated by the noisy joints' first fit)."""
    a = w[:, :, columns]
    # every fit on the joints' normal equations, their Gram matrices formed once: one (r × r) solve a fit (cond² of
    # the column-scaled base regressor, ~1e3 on the arms tried, costs 1e-13 here); R of its QR for std and cond
    per_joint = a.transpose(1, 2, 0)
    gram = per_joint @ a.transpose(1, 0, 2)  # (n, r, r)
    rhs = np.einsum("npk,kn->np", per_joint, tau)  # (n, r)
    sigma = np.ones(tau.shape[1])
    for stage in range(_WLS_STAGES):
        x = _normal_solve(np.tensordot(sigma**-2, gram, axes=1), sigma**-2 @ rhs)
        settled = _residual_sigma(a, x, tau, columns.size)
        done = stage > 0 and bool(np.all(np.abs(settled - sigma) <= 0.01 * sigma))
        sigma = settled
        if done:
            break
    x = _normal_solve(np.tensordot(sigma**-2, gram, axes=1), sigma**-2 @ rhs)
    flat = (a / sigma[None, :, None]).reshape(-1, columns.size)
    y = (tau / sigma).reshape(-1)
    norms = np.linalg.norm(flat, axis=0)
    r = linalg.qr(flat / norms, mode="r")[0][: columns.size]
    residual = flat @ x - y
    dof = max(flat.shape[0] - columns.size, 1)
    s2 = float(residual @ residual) / dof
    singular = linalg.svdvals(r)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else float("inf")
    r_inv = linalg.solve_triangular(r, np.eye(columns.size))
    std = np.sqrt(s2 * np.sum(r_inv**2, axis=1)) / norms
    return LeastSquares(columns, x, std, condition, _residual_sigma(a, x, tau, columns.size))


def _normal_solve(gram: FloatArray, rhs: FloatArray) -> FloatArray:
    """G⁻¹b for a Gram matrix G, Jacobi-scaled then by Cholesky (least squares where rounding left it singular)."""
    d = 1.0 / np.sqrt(np.maximum(np.diagonal(gram), np.finfo(float).tiny))
    try:
        out: FloatArray = d * linalg.cho_solve(linalg.cho_factor(gram * d[:, None] * d[None, :]), d * rhs)
    except linalg.LinAlgError:
        out = d * _solve(gram * d[:, None] * d[None, :], d * rhs)
    return out


def _solve(a: FloatArray, y: FloatArray) -> FloatArray:
    x, *_ = linalg.lstsq(a, y, lapack_driver="gelsy")
    return np.asarray(x, dtype=float)


def _residual_sigma(a: FloatArray, x: FloatArray, tau: FloatArray, p: int) -> FloatArray:
    residual = np.einsum("knp,p->kn", a, x) - tau
    dof = max(tau.shape[0] - p / tau.shape[1], 1.0)
    sigma = np.sqrt(np.sum(residual**2, axis=0) / dof)
    floor = 1e-12 * max(float(np.abs(tau).max()), 1e-300)  # a joint fitted exactly: no division by zero
    out: FloatArray = np.maximum(sigma, floor)
    return out


@dataclass(frozen=True)
class ConsistentFit:
    """The consistent fit's ``x`` (θ, then the offsets [N·m or N]), its Newton iterations and the final objective
    terms [-]: ``data_term`` ½‖Σ⁻¹(W x − τ)‖², ``prior_term`` λ times the divergences from the prior."""

    x: FloatArray
    iterations: int
    data_term: float
    prior_term: float


def consistent_fit(
    gram: FloatArray, rhs: FloatArray, y2: float, prior: FloatArray, n_bodies: int, nonnegative: IntArray,
    prior_weight: float, start: FloatArray, scalars: tuple[IntArray, FloatArray, FloatArray] | None = None,
) -> ConsistentFit:
    """Minimise ½xᵀGx − bᵀx + ½y² + λ Σ_b D(J_b‖J_b⁰) + λ Σ_i ½((x_i − c_i)/s_i)² over x with J_b ≻ 0 and
    x[nonnegative] ≥ 0.

    ``gram`` G = AᵀΣ⁻²A and ``rhs`` b = AᵀΣ⁻²τ of the weighted data, ``y2`` = ‖Σ⁻¹τ‖²; ``prior`` the inertial
    block of the prior θ⁰ (10 per body, each J⁰ ≻ 0); ``start`` strictly feasible; ``scalars`` = (i, c, s): the
    scalar parameters' prior (armature, friction, offsets: centre c and width s, a width that leaves the data in
    charge wherever the data sees the parameter and holds it where it does not, e.g. a Coulomb friction and a torque
    offset on a joint that never reverses, which the data cannot tell apart). Raises ConfigError (``prior_weight``
    λ not a finite number > 0, a ``start`` not strictly feasible).
    """
    if not prior_weight > 0.0 or not np.isfinite(prior_weight):
        raise ConfigError("prior_weight", prior_weight, "a finite number > 0")
    inertial = slice(0, 10 * n_bodies)
    j0_inv = np.linalg.inv(consistency.pseudo_inertias(prior))
    logdet0 = float(np.sum(np.linalg.slogdet(consistency.pseudo_inertias(prior))[1]))
    e = consistency.PSEUDO_BASIS.reshape(10, 16)  # row i: vec ∂J/∂π_i
    grad_trace = (j0_inv.reshape(-1, 16) @ e.T).reshape(-1)  # ∂ tr(J⁰⁻¹J) / ∂π, per body

    s_index, s_centre, s_scale = scalars if scalars is not None else (
        np.zeros(0, dtype=np.int64), np.zeros(0), np.ones(0))
    s_curvature = 1.0 / s_scale**2

    def terms(x: FloatArray, mu: float, weight: float) -> tuple[float, float, float] | None:
        if not consistency.is_consistent(x[inertial]) or np.any(x[nonnegative] <= 0.0):
            return None
        j = consistency.pseudo_inertias(x[inertial])
        logdet = float(np.sum(np.linalg.slogdet(j)[1]))
        prior_term = -logdet + logdet0 + float(grad_trace @ x[inertial]) - 4.0 * n_bodies
        prior_term += 0.5 * float(np.sum(s_curvature * (x[s_index] - s_centre) ** 2))
        data = 0.5 * float(x @ gram @ x) - float(rhs @ x) + 0.5 * y2
        return weight * data, prior_weight * prior_term, -mu * float(np.sum(np.log(x[nonnegative])))

    x = start.copy()
    if terms(x, 1.0, 1.0) is None:
        raise ConfigError("consistent fit", "its start", "a strictly feasible start (every J ≻ 0, bounds > 0)")
    # path following: the data's weight rises from where it balances the prior to 1, each stage's minimum the next
    # one's start (a barrier problem solved at full weight from the start creeps along the boundary)
    data_scale = max(float(np.trace(gram)) / gram.shape[0], 1e-300)
    weight = min(1.0, prior_weight / data_scale)
    mu = _BARRIER * prior_weight
    iterations = 0
    while True:
        for _ in range(_MAX_NEWTON):
            iterations += 1
            j_inv = np.linalg.inv(consistency.pseudo_inertias(x[inertial]))
            g = weight * (gram @ x - rhs)
            g[inertial] += prior_weight * (grad_trace - (j_inv.reshape(-1, 16) @ e.T).reshape(-1))
            h = weight * gram
            h[inertial, inertial] += prior_weight * linalg.block_diag(*consistency.hessian(x[inertial]))
            g[s_index] += prior_weight * s_curvature * (x[s_index] - s_centre)
            h[s_index, s_index] += prior_weight * s_curvature
            xb = x[nonnegative]
            g[nonnegative] -= mu / xb
            h[nonnegative, nonnegative] += mu / xb**2
            step = -_newton_step(h, g)
            decrement = float(-g @ step)
            if decrement / 2.0 <= _NEWTON_TOLERANCE:
                break
            f0 = sum(_feasible(terms(x, mu, weight)))
            t = 1.0
            while t > 1e-12:
                trial = terms(x + t * step, mu, weight)
                if trial is not None and sum(trial) <= f0 - 0.25 * t * decrement:
                    break
                t *= 0.5
            else:  # no descent left at this weight (rounding): the next stage starts here
                break
            x = x + t * step
        if weight >= 1.0:
            break
        weight = min(1.0, 10.0 * weight)
    final = _feasible(terms(x, mu, 1.0))
    return ConsistentFit(x, iterations, final[0], final[1])


def _newton_step(h: FloatArray, g: FloatArray) -> FloatArray:
    """H⁻¹g, H symmetric positive definite but badly scaled (kg next to kg·m² next to N·m): Jacobi-scaled, then
    by Cholesky, or by eigenvalues floored at ε·λ_max where rounding left it semi-definite."""
    d = 1.0 / np.sqrt(np.maximum(np.diagonal(h), np.finfo(float).tiny))
    hs = h * d[:, None] * d[None, :]
    try:
        out: FloatArray = d * linalg.cho_solve(linalg.cho_factor(hs), d * g)
    except linalg.LinAlgError:
        values, vectors = linalg.eigh(hs)
        values = np.maximum(values, np.finfo(float).eps * values.max())
        out = d * (vectors @ ((vectors.T @ (d * g)) / values))
    return out


def _feasible(terms: tuple[float, float, float] | None) -> tuple[float, float, float]:
    if terms is None:  # every accepted step is feasible: the line search tries only feasible points
        raise RuntimeError("consistent fit: an iterate left the feasible set")  # pragma: no cover
    return terms
