"""An exciting trajectory for identification: the finite Fourier series whose stacked regressor is best conditioned.

Swevers, Ganseman, Tukel, De Schutter, Van Brussel, "Optimal robot excitation and identification", IEEE T-RA
13(5), 1997: the coefficients a, b of ``Fourier`` minimise the condition number of W, the regressor
W(q(t_s), q̇(t_s), q̈(t_s)) stacked over ``samples`` times t_s = (s + ½) T / samples of one period T, on its base
columns, subject to the joint position, speed and acceleration limits.

* Base columns, fixed once (the objective stays smooth): the pivoted QR (``scipy.linalg.qr(..., pivoting=True)``)
  of the stacked W of the random start, on its columns of norm above ``ZERO_TOLERANCE`` · the largest (the others
  are zero but for rounding), each scaled to unit norm; the first r pivots, r = #{i : ``|R_ii|`` > ``RANK_TOLERANCE``
  · ``|R_00|``}. On the arms tried, ``|R_ii| / |R_00|`` drops from about 0.3 to about 1e-15 at r.
* Condition number: cond(W_b D), D scaling each base column of W_b to unit 2-norm on the trajectory at hand
  (equilibration, within √r of the best column scaling; van der Sluis, 1969): it does not depend on the units of
  the parameters (kg or g, m or mm). Rows are not scaled: torques in N·m, forces in N.
* Objective: ½ log((Σ λ_i^p)^(1/p) (Σ λ_i^(−p))^(1/p)) over the eigenvalues λ of (W_b D)ᵀ(W_b D), p = ``POWER``:
  a smooth bound on log cond, above it by at most log(r)/p; its gradient through q, q̇ (forward differences of the
  regressor) and q̈ (exact: W is linear in q̈). The condition numbers reported are the true ones.
* Limits: linear inequalities at the samples for SLSQP; then each joint's coefficients are scaled down, where
  needed, so that the limits hold at every t: on a grid of N = 200·H points of a period, a trigonometric polynomial
  f of degree H has ‖f‖∞ ≤ max_grid ``|f|`` / (1 − πH/N) and f ≤ max_grid f + (πH/N) ‖f‖∞ (Bernstein's inequality).
* At rest: q̇(0) = Σ_k a_jk = 0 and q̈(0) = ω Σ_k k b_jk = 0, by optimising in the null space of these two rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.reference.fourier import UNLIMITED_PRISMATIC, UNLIMITED_REVOLUTE, Fourier
from piecewise_adaptive.reference.limits import joint_limits

DEFAULT_ACCELERATION = 5.0  # [rad/s²] ([m/s²] prismatic) acceleration limit when none is given
ZERO_TOLERANCE = 1e-9  # a column of the stacked W whose norm is at most this times the largest is zero
RANK_TOLERANCE = 1e-8  # |R_ii| / |R_00| of the pivoted QR at or below which a column is not identifiable
SAMPLES_PER_HARMONIC = 12  # default samples per period, per harmonic
_CHECK_PER_HARMONIC = 200  # grid points per period and harmonic of the final limit check
POWER = 16.0  # p of the smooth log cond the optimiser minimises (module docstring)
RESTART_GAIN = 1e-3  # the least decrease of log cond for which SLSQP is started again
_STEP = 1e-7  # [rad], [rad/s] forward-difference step of the regressor's derivative in q and q̇


@dataclass(frozen=True)
class Excitation:
    """An optimised excitation: the reference and what it achieved.

    ``condition``, ``initial_condition`` [-]: cond of the stacked, column-scaled base regressor on the optimiser's
    samples, of the result and of the random feasible start. ``base_columns``: the indices into θ
    (``robot.parameter_names()``) of the base columns. Limits used: ``q_lower``, ``q_upper`` [rad or m], ``v_limit``
    [rad/s or m/s] (inf: none), ``a_limit`` [rad/s² or m/s²]. ``samples``: the optimiser's times per period,
    t_s = (s + ½) T / samples. ``iterations``, ``message``: SLSQP's, over its restarts.
    """

    reference: Fourier
    condition: float
    initial_condition: float
    base_columns: tuple[int, ...]
    q_lower: FloatArray
    q_upper: FloatArray
    v_limit: FloatArray
    a_limit: FloatArray
    samples: int
    iterations: int
    message: str


def exciting_trajectory(
    robot: Robot,
    *,
    period: float = 10.0,
    harmonics: int = 5,
    samples: int | None = None,
    q_limits: tuple[ArrayLike, ArrayLike] | None = None,
    v_limits: ArrayLike | None = None,
    a_limits: ArrayLike = DEFAULT_ACCELERATION,
    margin: float = 0.1,
    offset: ArrayLike | None = None,
    at_rest: bool = True,
    seed: int = 0,
    max_iterations: int = 100,
) -> Excitation:
    """The Fourier excitation of ``period`` [s] and ``harmonics`` H minimising the base regressor's cond.

    ``samples``: times per period in the stacked regressor and in the optimiser's limit constraints, ≥ 4·H (default
    12·H). ``q_limits``: (lower, upper) n-vectors [rad or m]; default the URDF's (±π/2 rad, ±0.1 m around 0 for a joint
    without), shrunk by ``margin``·(upper − lower)/2 at each end. ``v_limits``: a number or n-vector [rad/s or m/s] (inf
    allowed); default the URDF's × (1 − ``margin``), inf where the URDF has none. ``a_limits``: a number or n-vector
    [rad/s² or m/s²], default 5. ``offset`` q0 [rad or m]: default the middle of the range. ``at_rest``:
    q̇(0) = q̈(0) = 0 (needs H ≥ 2). ``seed``: the random start; the same seed, the same result. ``max_iterations``:
    SLSQP's, over its restarts. A local optimum: another seed, another trajectory.

    Raises ConfigError (not a Robot, a period <= 0, harmonics, samples, seed or max_iterations not a whole number in
    range, a margin outside [0, 1), position limits not lower < upper, rate limits not positive, an offset outside
    the limits), ShapeError (limits of the wrong length).

    Measured on this machine (2 cores, the other one busy; OPENBLAS_NUM_THREADS=1, as the tests run), defaults:
    panda with friction (62 base columns of 91): cond 12.7 → 5.85 in 0.9–1.5 s (33 iterations); ur5 (40 of 66):
    15.7 → 3.6 in 1.4–2.1 s (100). With two BLAS threads contending for the busy core: up to 10 s. At 12 samples
    per harmonic, the cond of the result on 1000 samples of its period is within 3 % of the optimiser's (panda, seeds
    0–2; ur5 within 0.1 %).
    """
    if not isinstance(robot, Robot):
        raise ConfigError("excitation robot", robot, "a piecewise_adaptive.Robot")
    n = robot.nv
    t_period = _checks.positive(period, "excitation period [s]")
    if not isinstance(at_rest, (bool, np.bool_)):
        raise ConfigError("excitation at_rest", at_rest, "True or False")
    h = _integer(harmonics, "excitation harmonics", 2 if at_rest else 1,
                 " (at least 2 with at_rest: q̇(0) = q̈(0) = 0 takes two conditions per joint)" if at_rest else "")
    count = SAMPLES_PER_HARMONIC * h if samples is None else _integer(samples, "excitation samples", 4 * h,
                                                                      " (4 per harmonic)")
    frac = _checks.nonnegative(margin, "excitation limit margin")
    if frac >= 1.0:
        raise ConfigError("excitation limit margin", margin, "a fraction in [0, 1)")
    rng_seed = _integer(seed, "excitation seed", None, "")
    iterations = _integer(max_iterations, "excitation max_iterations", 1, "")
    lower, upper, v_lim, a_lim = _limits(robot, q_limits, v_limits, a_limits, frac)
    if offset is None:
        q0 = 0.5 * (lower + upper)
    else:
        q0 = _checks.vector(offset, n, "excitation offset q0 [rad]")
        if np.any(q0 <= lower) or np.any(q0 >= upper):
            raise ConfigError("excitation offset q0 [rad]", q0.tolist(),
                              f"values strictly inside the position limits [{lower.tolist()}, {upper.tolist()}]")

    import scipy.optimize  # noqa: PLC0415 (loaded when a trajectory is optimised)

    problem = _Problem(robot, t_period, h, count, q0, lower, upper, v_lim, a_lim, at_rest)
    rng = np.random.default_rng(rng_seed)
    k = np.arange(1, h + 1, dtype=float)
    coefficients = rng.standard_normal((2 * h, n)) / np.concatenate([k, k])[:, None]
    start = problem.fit(problem.null.T @ coefficients)  # projected onto q̇(0) = q̈(0) = 0, scaled into the limits
    problem.choose_base(start)
    initial = problem.condition(start)
    a_ineq, c_ineq = problem.constraints()
    x, used, message = start.T.reshape(-1), 0, ""
    while used < iterations:  # SLSQP restarted (its quasi-Newton matrix reset) while it still gains
        result = scipy.optimize.minimize(
            problem.objective, x, jac=problem.gradient, method="SLSQP",
            constraints=[{"type": "ineq", "fun": lambda y: c_ineq - a_ineq @ y, "jac": lambda y: -a_ineq}],
            options={"maxiter": iterations - used, "ftol": 1e-7},
        )
        used += max(int(result.nit), 1)
        message = str(result.message)
        gain = problem.objective(x) - float(result.fun)
        if gain > 0.0:  # its x, made feasible at every t (SLSQP may leave a constraint broken by 1e-12)
            x = problem.fit(np.asarray(result.x, dtype=float).reshape(n, -1).T).T.reshape(-1)
        if gain < RESTART_GAIN:
            break
    best = problem.fit(x.reshape(n, -1).T)
    final = problem.condition(best)
    if not final < initial:  # the optimiser did not improve on its start: keep the start
        best, final = start, initial
    return Excitation(problem.reference(best), final, initial, problem.base_columns, lower, upper, v_lim, a_lim,
                      count, used, message)


def _integer(value: object, what: str, minimum: int | None, why: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or (
            minimum is not None and value < minimum):
        raise ConfigError(what, value, "an integer" + ("" if minimum is None else f" >= {minimum}") + why)
    return int(value)


def _limits(robot: Robot, q_limits: tuple[ArrayLike, ArrayLike] | None, v_limits: ArrayLike | None,
            a_limits: ArrayLike, margin: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(lower, upper, speed, acceleration) limits, n-vectors, from the arguments or the URDF."""
    n = robot.nv
    found = joint_limits(robot)
    if q_limits is None:
        lower, upper = np.empty(n), np.empty(n)
        for j, lim in enumerate(found):
            half = UNLIMITED_PRISMATIC if lim.prismatic else UNLIMITED_REVOLUTE
            lo, hi = (lim.lower, lim.upper) if lim.has_position else (-half, half)
            shrink = 0.5 * margin * (hi - lo)
            lower[j], upper[j] = lo + shrink, hi - shrink
    else:
        if not isinstance(q_limits, (tuple, list, np.ndarray)) or len(q_limits) != 2:
            raise ConfigError("excitation q_limits [rad]", q_limits, f"a pair (lower, upper) of {n}-vectors")
        lower = _checks.vector(q_limits[0], n, "excitation lower position limits [rad]")
        upper = _checks.vector(q_limits[1], n, "excitation upper position limits [rad]")
        if np.any(lower >= upper):
            raise ConfigError("excitation q_limits [rad]", (lower.tolist(), upper.tolist()), "lower < upper, joint "
                              "by joint")
    if v_limits is None:
        v_lim = np.array([lim.velocity * (1.0 - margin) for lim in found])
    else:
        v_lim = _rates(v_limits, n, "excitation speed limits [rad/s]", allow_inf=True)
    return lower, upper, v_lim, _rates(a_limits, n, "excitation acceleration limits [rad/s²]", allow_inf=False)


def _rates(value: ArrayLike, n: int, what: str, *, allow_inf: bool) -> FloatArray:
    out = _checks.real(value, what)
    if out.ndim == 0:
        out = np.full(n, float(out))
    if out.shape != (n,):
        raise ShapeError(what, out.shape, f"a number or shape ({n},)")
    if np.any(np.isnan(out)) or np.any(out <= 0.0) or (not allow_inf and not np.all(np.isfinite(out))):
        raise ConfigError(what, out.tolist(), "positive numbers" + (" (inf: no limit)" if allow_inf else ", finite"))
    return out


class _Problem:
    """The optimisation in the coordinates z (one column per joint) of the coefficients [a_j; b_j] = N z_j."""

    def __init__(self, robot: Robot, period: float, harmonics: int, samples: int, q0: FloatArray,
                 lower: FloatArray, upper: FloatArray, v_lim: FloatArray, a_lim: FloatArray, at_rest: bool) -> None:
        self.robot, self.period, self.h, self.q0 = robot, period, harmonics, q0
        self.lower, self.upper, self.v_lim, self.a_lim = lower, upper, v_lim, a_lim
        wk: FloatArray = 2.0 * math.pi / period * np.arange(1, harmonics + 1, dtype=float)
        self.wk = wk
        ones = np.ones((1, harmonics))
        self.null: FloatArray = (scipy.linalg.block_diag(scipy.linalg.null_space(ones),
                                                         scipy.linalg.null_space(wk[None, :]))
                                 if at_rest else np.eye(2 * harmonics))
        t = (np.arange(samples) + 0.5) * period / samples
        self.psi = [basis @ self.null for basis in _bases(t, wk)]  # q − q0, q̇, q̈ at the samples: (S, m) each
        n, p = robot.nv, robot.layout.size
        self._buffer = np.zeros((samples, n, p))
        self._diag = np.arange(n)
        self._cache: tuple[bytes, float, FloatArray, FloatArray, tuple[FloatArray, ...]] | None = None
        self.base_columns: tuple[int, ...] = ()
        self._coulomb = np.zeros(0, dtype=bool)

    def trajectory(self, z: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """q, q̇, q̈ at the samples, (S, n) each."""
        dq, v, a = (psi @ z for psi in self.psi)
        return self.q0 + dq, v, a

    def stacked(self, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """The regressor stacked over the samples, (S·n, p): ``robot.regressor`` sample by sample, its diagonal
        armature and friction columns (``robot.layout``) filled for all samples at once."""
        out, model, data, lay = self._buffer, self.robot.model, self.robot.data, self.robot.layout
        for s in range(q.shape[0]):
            out[s, :, lay.inertial] = pin.computeJointTorqueRegressor(model, data, q[s], v[s], a[s])
        diag = self._diag
        out[:, diag, lay.armature.start + diag] = a
        if lay.viscous is not None and lay.coulomb is not None:
            out[:, diag, lay.viscous.start + diag] = v
            out[:, diag, lay.coulomb.start + diag] = np.sign(v)
        return out.reshape(-1, out.shape[2])

    def choose_base(self, z: FloatArray) -> None:
        w = self.stacked(*self.trajectory(z))
        norms = np.linalg.norm(w, axis=0)
        nonzero = np.flatnonzero(norms > ZERO_TOLERANCE * norms.max())  # not rounding noise, made unit by scaling
        _, r, pivots = scipy.linalg.qr(w[:, nonzero] / norms[nonzero], mode="economic", pivoting=True)
        diag = np.abs(np.diag(r))
        rank = int(np.count_nonzero(diag > RANK_TOLERANCE * diag[0]))
        self.base_columns = tuple(sorted(int(c) for c in nonzero[pivots[:rank]]))
        lay = self.robot.layout
        coulomb = range(lay.coulomb.start, lay.coulomb.stop) if lay.coulomb is not None else range(0)
        self._coulomb = np.array([c in coulomb for c in self.base_columns], dtype=bool)

    def condition(self, z: FloatArray) -> float:
        w = self.stacked(*self.trajectory(z))[:, self.base_columns]
        sigma = scipy.linalg.svd(w / np.linalg.norm(w, axis=0), compute_uv=False)
        return float(sigma[0] / sigma[-1])

    def _evaluate(self, x: FloatArray) -> tuple[float, FloatArray, FloatArray, tuple[FloatArray, ...]]:
        """log cond at x, the scaled base regressor's gradient G_W, W_b and (q, q̇, q̈); the last x's kept."""
        key = x.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1:]
        state = self.trajectory(x.reshape(self.robot.nv, -1).T)
        w = self.stacked(*state)[:, self.base_columns]
        norms = np.linalg.norm(w, axis=0)
        m = w / norms
        lam, vec = np.linalg.eigh(m.T @ m)
        lam = np.maximum(lam, 1e-300 * lam[-1])
        p = POWER
        up, down = (lam / lam[-1]) ** p, (lam[0] / lam) ** p  # scaled so that neither overflows
        value = 0.5 * math.log(lam[-1] / lam[0]) + (math.log(up.sum()) + math.log(down.sum())) / (2.0 * p)
        g_m = m @ ((vec * (up / (lam * up.sum()) - down / (lam * down.sum()))) @ vec.T)
        g_w = (g_m - m * np.einsum("ij,ij->j", m, g_m)) / norms  # through the column scaling too
        self._cache = (key, value, g_w, w, state)
        return value, g_w, w, state

    def objective(self, x: FloatArray) -> float:
        """log cond of the column-scaled base regressor at x = z joint by joint."""
        return self._evaluate(x)[0]

    def gradient(self, x: FloatArray) -> FloatArray:
        """d objective / dx: the regressor's derivative in each joint's q, q̇ (forward differences) and q̈."""
        _, g_w, w, (q, v, a) = self._evaluate(x)
        n, count, base = self.robot.nv, q.shape[0], list(self.base_columns)
        grad = np.zeros((n, self.psi[0].shape[1]))
        for j in range(n):
            for kind, (psi, step) in enumerate(zip(self.psi, (_STEP, _STEP, 1.0), strict=True)):
                state = [q, v, a]
                moved = state[kind].copy()
                moved[:, j] += step  # exact for q̈, in which W is linear
                state[kind] = moved
                dw = (self.stacked(*state)[:, base] - w) / step
                if kind == 1:
                    dw[:, self._coulomb] = 0.0  # sign(q̇): zero derivative almost everywhere
                per_sample = np.einsum("ij,ij->i", g_w, dw).reshape(count, n).sum(axis=1)
                grad[j] += psi.T @ per_sample
        return grad.reshape(-1)

    def constraints(self) -> tuple[FloatArray, FloatArray]:
        """A, c with A x ≤ c: the position, speed and acceleration limits at the samples, joint by joint."""
        blocks, bounds = [], []
        psi_q, psi_v, psi_a = self.psi
        for j in range(self.robot.nv):
            rows = [psi_q, -psi_q]
            rhs = [np.full(len(psi_q), self.upper[j] - self.q0[j]), np.full(len(psi_q), self.q0[j] - self.lower[j])]
            for psi, limit in ((psi_v, self.v_lim[j]), (psi_a, self.a_lim[j])):
                if math.isfinite(limit):
                    rows += [psi, -psi]
                    rhs += [np.full(2 * len(psi), limit)]
            blocks.append(np.vstack(rows))
            bounds.append(np.concatenate(rhs))
        return scipy.linalg.block_diag(*blocks), np.concatenate(bounds)

    def reference(self, z: FloatArray) -> Fourier:
        c = self.null @ z
        return Fourier(1.0 / self.period, c[: self.h].T, c[self.h :].T, self.q0)

    def fit(self, z: FloatArray) -> FloatArray:
        """z with each joint scaled down, where needed, so that every limit holds at every t (module docstring)."""
        grid = _CHECK_PER_HARMONIC * self.h
        eps = math.pi * self.h / grid
        t = np.arange(grid) * self.period / grid
        dq, v, a = (basis @ self.null @ z for basis in _bases(t, self.wk))

        def reach(f: FloatArray) -> tuple[FloatArray, FloatArray]:  # bounds on max f and min f over all t
            slack = eps * np.abs(f).max(axis=0) / (1.0 - eps)
            return f.max(axis=0) + slack, f.min(axis=0) - slack

        scale = np.ones(z.shape[1])
        hi, lo = reach(dq)
        for bound, room in ((hi, self.upper - self.q0), (-lo, self.q0 - self.lower)):
            scale = np.minimum(scale, np.where(bound > 0.0, room / np.maximum(bound, 1e-300), 1.0))
        for f, limit in ((v, self.v_lim), (a, self.a_lim)):
            hi, lo = reach(f)
            bound = np.maximum(hi, -lo)
            scale = np.minimum(scale, np.where(bound > 0.0, limit / np.maximum(bound, 1e-300), 1.0))
        return z * (scale * (1.0 - 1e-9))


def _bases(t: FloatArray, wk: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The maps from [a; b] (2H) to q − q0, q̇ and q̈ at the times t (``Fourier``'s formulas): (len t, 2H) each."""
    x = np.outer(t, wk)
    s, c = np.sin(x), np.cos(x)
    return np.hstack([s / wk, -c / wk]), np.hstack([c, s]), np.hstack([-s * wk, c * wk])
