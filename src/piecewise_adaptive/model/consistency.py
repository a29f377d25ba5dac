"""Physical consistency of inertial estimates: pseudo-inertia, the log-det metric, its Bregman divergence.

A body's ten parameters π are consistent when its pseudo-inertia J(π) (4×4, linear in π) is positive definite; the
laws move them along H⁻¹ of the log-det barrier −log det J, computed without inverting H, for all bodies at once
(batched in NumPy). The derivation: the site's explanation page "Physically consistent estimates".
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: ∂J/∂π_i for Pinocchio's parameter order [m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]
PSEUDO_BASIS: FloatArray = np.array(
    [pin.PseudoInertia.FromDynamicParameters(e).toMatrix() for e in np.eye(10)]
)
_E = PSEUDO_BASIS.reshape(10, 16).T.copy()  # vec J = _E π
_ET = _E.T.copy()
_F_T = (_E @ np.linalg.inv(_E.T @ _E)).T.copy()  # g ↦ vec G
_E_PINV_T = np.linalg.pinv(_E).T.copy()  # vec Y ↦ π


def pseudo_inertias(inertial: FloatArray) -> FloatArray:
    """J of every body [n_bodies × 4 × 4] from the inertial block of θ [10 n_bodies]."""
    out: FloatArray = (inertial.reshape(-1, 10) @ _ET).reshape(-1, 4, 4)
    return out


#: δ of the consistency decision: a body counts as physically consistent when λ_min(J) > δ·|tr J|, i.e. when
#: J − δ|tr J|·1 has a Cholesky factor. eigvalsh and Cholesky of a 4×4 are backward stable, with an error in the
#: eigenvalues of at most a small multiple of n·ε·‖J‖ (n = 4; ‖J‖₂ ≤ tr J for J ⪰ 0); δ = 64ε sits well above that
#: floor, so the decision does not depend on the BLAS kernel, the summation order or the compiled core (which
#: applies the same rule). A body within δ of the boundary is physically a degenerate one (a point or a rod).
CONSISTENCY_FLOOR = 64.0 * float(np.finfo(float).eps)


def smallest_eigenvalues(inertial: FloatArray) -> FloatArray:
    """Smallest eigenvalue of each body's pseudo-inertia [kg·m²]: > 0 means physically consistent.

    Values within ``CONSISTENCY_FLOOR``·|tr J| of 0, where rounding decides the sign, are returned as 0.0.
    """
    j = pseudo_inertias(inertial)
    lowest = np.asarray(np.linalg.eigvalsh(j)[:, 0], dtype=float)
    floor = CONSISTENCY_FLOOR * np.abs(np.einsum("bxx->b", j))
    out: FloatArray = np.where(np.abs(lowest) <= floor, 0.0, lowest)
    return out


def is_consistent(inertial: FloatArray) -> bool:
    """Whether every body's pseudo-inertia is positive definite, by the rule of ``CONSISTENCY_FLOOR``."""
    if not np.isfinite(inertial).all():
        return False
    j = pseudo_inertias(inertial)
    shift = CONSISTENCY_FLOOR * np.abs(np.einsum("bxx->b", j))
    try:
        np.linalg.cholesky(j - shift[:, None, None] * np.eye(4))
    except np.linalg.LinAlgError:
        return False
    return True


def natural_direction(inertial: FloatArray, gradient: FloatArray) -> FloatArray:
    """H(π)⁻¹ g per body: the log-det metric's answer to the gradient g [10 n_bodies]."""
    j = pseudo_inertias(inertial)
    g = (gradient.reshape(-1, 10) @ _F_T).reshape(-1, 4, 4)
    out: FloatArray = ((j @ g @ j).reshape(-1, 16) @ _E_PINV_T).reshape(-1)
    return out


def natural_directions(inertial: FloatArray, rows: FloatArray) -> FloatArray:
    """``natural_direction`` of every row of ``rows`` [m × 10 n_bodies] at one estimate, in one batch."""
    j = pseudo_inertias(inertial)
    m = rows.shape[0]
    g = (rows.reshape(m, -1, 10) @ _F_T).reshape(m, -1, 4, 4)
    out: FloatArray = ((j @ g @ j).reshape(m, -1, 16) @ _E_PINV_T).reshape(m, -1)
    return out


def inverse_hessians(inertial: FloatArray) -> FloatArray:
    """H(π)⁻¹ of every body [n_bodies × 10 × 10]: ``natural_direction``'s linear map, column i its answer to e_i."""
    j = pseudo_inertias(inertial)
    g = _F_T.reshape(10, 4, 4)  # G of each e_i
    jgj = (j[:, None] @ g[None] @ j[:, None]).reshape(j.shape[0], 10, 16)
    out: FloatArray = (jgj @ _E_PINV_T).transpose(0, 2, 1)
    return out


def metric_roots(inertial: FloatArray, gains: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per body, a root S_b of the log-det metric's block γ_b H_b(π)⁻¹ (S_b S_bᵀ = that block: its Cholesky factor,
    or its symmetric root where Cholesky refuses a block at the edge of positive definiteness) and S_b's
    pseudo-inverse [n_bodies × 10 × 10]; ``gains`` γ_b [n_bodies], 0 (frozen) giving 0 in both."""
    blocks = inverse_hessians(inertial) * gains[:, None, None]
    blocks = 0.5 * (blocks + blocks.transpose(0, 2, 1))
    live = gains > 0.0
    roots, inverses = np.zeros_like(blocks), np.zeros_like(blocks)
    try:
        roots[live] = np.linalg.cholesky(blocks[live])
        inverses[live] = np.linalg.inv(roots[live])  # 10 × 10 triangular blocks: S⁺ itself is the output
    except np.linalg.LinAlgError:
        val, vec = np.linalg.eigh(blocks)
        val = np.maximum(val, 0.0)
        root = np.sqrt(val)
        inv = np.where(val > 0.0, 1.0 / np.where(val > 0.0, root, 1.0), 0.0)
        roots = (vec * root[:, None, :]) @ vec.transpose(0, 2, 1)
        inverses = (vec * inv[:, None, :]) @ vec.transpose(0, 2, 1)
    return roots, inverses


def hessian(inertial: FloatArray) -> FloatArray:
    """H_ij = tr(J⁻¹E_i J⁻¹E_j) of every body [n_bodies × 10 × 10] (for checks; the law never forms it)."""
    j_inv = np.linalg.inv(pseudo_inertias(inertial))
    b = np.einsum("bxy,iyz->bixz", j_inv, PSEUDO_BASIS)
    out: FloatArray = np.einsum("bixz,bjzx->bij", b, b)
    return out


def bregman(true: FloatArray, estimate: FloatArray) -> FloatArray:
    """d(π*‖π̂) of the log-det barrier for every body [-], ≥ 0 and 0 only at π̂ = π*."""
    j_true, j_hat = pseudo_inertias(true), pseudo_inertias(estimate)
    _, logdet_hat = np.linalg.slogdet(j_hat)
    _, logdet_true = np.linalg.slogdet(j_true)
    trace = np.einsum("bxx->b", np.linalg.solve(j_hat, j_true))
    out: FloatArray = logdet_hat - logdet_true + trace - 4.0
    return out


def block_diagonal(blocks: FloatArray) -> FloatArray:
    """The block-diagonal matrix of ``blocks`` [b × k × k] (NumPy only: SciPy's block_diag keeps small objects per
    call, which a real-time loop's memory would show)."""
    b, k, _ = blocks.shape
    out = np.zeros((b, k, b, k))
    index = np.arange(b)
    out[index, :, index, :] = blocks
    result: FloatArray = out.reshape(b * k, b * k)
    return result
