"""Learning the model, not just the task: composite and concurrent-learning terms from the power balance.

Why the power balance (``energy``) and not the momentum form: both avoid q̈ exactly, but the momentum
form needs the regressor of C(q, q̇)ᵀq̇ = ∂T/∂q, which Pinocchio does not give (2n regressor calls by
polarisation, a loop over joints), while the power balance needs Pinocchio's kinetic and potential
energy regressors (two calls, 1 µs). It yields one equation per instant instead of n, and identifies the
same base parameters (the dynamic model is derived from the same Lagrangian); the history stack makes up
for the single row.

The filter. Over each step [t0, t0 + h] of the loop, (Δe + ∫f) θ* = ∫q̇ᵀu dt holds exactly inside a
mode. The filtered pair is an exponentially weighted average of those step equations,

    φ ← λ φ + (1 − λ)(Δe + ∫f)/h,   y ← λ y + (1 − λ) work/h,   λ = exp(−a h),

so φ θ* = y holds exactly for any sequence of steps (a [1/s] is the filter bandwidth); it restarts
(φ = 0, y = 0) at every switch, so it never mixes two modes. The prediction error is ε = φ θ̂ − y = φ θ̃.

The terms added to the law's gradient g (then θ̂̇ = −Γ g, or the log-det metric's equivalent):

- composite: ρ ε φᵀ with ρ = κ / (φ Γ φᵀ + δ) computed at each step's end, so that the prediction error
  decays at κ [1/s] along the direction it sees;
- concurrent: κ_c A_w(θ̂ − θ_s), the gradient of ½ κ_c θ̃ᵀA_wθ̃ where A = Σ φ_kᵀφ_k is the slot's history
  stack of filtered pairs recorded while its mode was active, whitened in the metric Γ at the stack's last
  change (Γ^½ A_w Γ^½ = U diag(λ/(λ+ε)) Uᵀ from Γ^½ A Γ^½ = U diag(λ) Uᵀ), and A_w θ_s is what the stack
  says A_w θ* is. Plain concurrent learning (A itself) converges at κ_c λ_i/λ_max along each eigenvector; on
  the UR5 cycle λ spans ten decades, which left the stack's information unused (1.3 % validation error where
  the stack's least-squares fit was at 0.2 %). Whitened, every identified direction converges at about κ_c,
  and the term is still the gradient of a fixed quadratic form, so V keeps its property.

  The ridge ε weighs the stack's noise against a prior (ε = σ̂²/s², ridge regression's Bayes choice, inflated
  for the noise in the rows themselves): a direction converges at full rate where the stack knows it better
  than the prior does. A fixed ε = 10⁻⁴ λ_max left a light wrist's directions (10⁻⁸ to 10⁻¹² λ_max, yet known
  to 10⁻⁷ on clean data) unlearnt: the own 7-joint arm's computed-torque bank stayed at 13–15 mrad over five
  visits, at validation errors of 0.1 %.

V gains nothing and loses more: V̇ = (the law's) − c ρ ε² − c κ_c θ̃ᵀA_wθ̃ (c = 2 for computed torque,
1 for Slotine–Li), since ε = φ θ̃ and A_w θ_s = A_w θ* inside the mode.

The stack keeps, among the candidates offered (one every 1/a seconds), the rows that keep it best
conditioned: D-optimality, log det(Σ r_kᵀ r_k + δI) on rows scaled by the parameters' magnitudes
and normalised — the smooth form of "keep the smallest singular value high" that stays meaningful
where directions are not identifiable (σ_min is then 0 whatever the rows). A full stack swaps the
row whose replacement by the candidate raises the log-det most (matrix determinant lemma, all rows at
once), if it raises it by more than 5 %.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.linalg

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import LEARNING_METHODS, FloatArray, LearningMethod
from piecewise_adaptive.controllers.power_filter import PowerFilter
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.estimators import ModeBank, Stack
from piecewise_adaptive.robot import Robot

#: the D-optimal selection's regularisation, on unit rows
_RIDGE = 1e-6
#: a candidate joins a stack that is not full if it adds this much information (rᵀM⁻¹r), and swaps into a full
#: one if it raises det M by this factor
_ADD, _SWAP = 0.05, 1.05
#: A_w is recomputed at most every _RELOAD filter time constants (1/a) while the stack changes
_RELOAD = 5.0
#: a stack with fewer rows than twice its rank cannot tell its noise: directions below this fraction of its largest
#: eigenvalue then converge more slowly (λ/(λ+ε))
_WHITEN = 1e-4
#: the ridge ε = _NOISE σ̂² / s² of a stack that can tell its noise: σ̂² its least-squares residual per degree of
#: freedom [normalised W²], s² the prior variance of a whitened parameter (_PRIOR² ‖G^-½ θ̂‖² / p: a 20 % error).
#: The residual misses the noise in the rows φ themselves (errors in variables) and the rows the D-optimal selection
#: kept because they fit: _NOISE inflates it. Measured window: at 10 the UR5 under noise and friction degrades
#: (validation 0.8 → 3.8 %), at 1000 the own 7-joint arm's computed-torque bank is at 0.5–1.0 mrad on its 5th
#: visits (0.1–0.3 at 100).
_NOISE, _PRIOR = 100.0, 0.2
#: the ridge falls at most by this factor per reload of the stack (every _RELOAD filter time constants while it
#: changes): freed all at once, a light wrist's directions moved the estimate so fast that a detecting law took
#: the transient for a new payload
_EASE = 0.01
#: eigenvalues below this fraction of the largest are rounding, not information
_RANK = 1e-12


@dataclass(frozen=True)
class Learning:
    """How each slot learns its mode's model besides the tracking error (TOML ``[controller]`` keys).

    ``method``: "gradient" (the tracking error only), "composite" (+ the prediction error of the filtered
    power balance), "concurrent" (+ the prediction errors of a history stack per slot as well).
    ``bandwidth`` a [1/s]: the filter's; ``rate`` κ [1/s]: how fast the prediction error decays;
    ``stack_size``: rows kept per slot (0: twice the number of parameters); ``stack_rate`` κ_c [1/s].
    """

    method: LearningMethod = "gradient"
    bandwidth: float = 10.0
    rate: float = 5.0
    stack_size: int = 0
    stack_rate: float = 20.0

    def __post_init__(self) -> None:
        _checks.choice(self.method, LEARNING_METHODS, "learning")
        _checks.positive(self.bandwidth, "filter_bandwidth [1/s]")
        _checks.nonnegative(self.rate, "prediction_rate [1/s]")
        _checks.nonnegative(self.stack_rate, "stack_rate [1/s]")
        if isinstance(self.stack_size, bool) or not isinstance(self.stack_size, int) or self.stack_size < 0:
            raise ConfigError("stack_size", self.stack_size, "a whole number >= 0 (0: twice the parameters)")


Direction = Callable[[FloatArray, FloatArray], FloatArray]
Roots = Callable[[FloatArray], tuple[FloatArray, FloatArray]]


class Learner:
    """The filter, the composite gain and the stacks of one law; its state is replaced, never changed in place,
    so that ``snapshot``/``restore`` undo a step that failed."""

    def __init__(self, robot: Robot, settings: Learning, bank: ModeBank) -> None:
        self.robot = robot
        self.settings = settings
        p, n = robot.n_parameters, robot.nv
        lay = robot.layout
        self.friction = lay.viscous is not None and lay.coulomb is not None
        #: the integrals a continuous loop carries after θ̂ in z: the work [J], then ∫q̇² and ∫|q̇| per joint
        self.tail = 1 + (2 * n if self.friction else 0)
        self.concurrent = settings.method == "concurrent"
        self.size = settings.stack_size or 2 * p
        self._p, self._n = p, n
        self._scale = _scale(robot, bank.estimates)
        self.bank = bank
        #: slots several modes share (a single estimate): their stack restarts with every segment, since the rows
        #: of the last mode hold other parameters (kept across visits, it made the single estimates diverge)
        self._shared = np.bincount(bank.slot_of_mode, minlength=bank.n_slots) > 1
        self.filter = PowerFilter(robot, settings.bandwidth)  # one per law: only the active slot's mode runs
        self.tail_last = np.zeros(self.tail)
        self.rho = 0.0
        self.since = 0.0
        self.peak = 0.0
        self.stale = False  # the stack changed since A_w was computed
        self.loaded = 0.0  # [s] since A_w was computed
        # the stack of the active slot, as A = Σ φ_kᵀφ_k, b = Σ φ_kᵀ y_k and ρ_c
        self.slot = 0
        self.a_matrix = np.zeros((0, 0))
        self.b_vector = np.zeros(0)
        self.rho_c = 0.0
        self.ridges = np.zeros(bank.n_slots)  # each slot's last ridge ε (0: none yet), replaced, never changed in place

    @property
    def phi(self) -> FloatArray:
        """The filtered regressor φ [W per unit parameter]."""
        return self.filter.phi

    @property
    def y(self) -> float:
        """The filtered power y [W]: φ θ* = y inside a mode."""
        return self.filter.y

    # ------------------------------------------------------------------ the loop's side
    def tail_rate(self, v: FloatArray, tau: FloatArray) -> FloatArray:
        """d/dt of the integrals in z's tail: q̇ᵀu [W], q̇² and |q̇|."""
        if not self.friction:
            return np.array([float(v @ tau)])
        return np.concatenate([[float(v @ tau)], v * v, np.abs(v)])

    def restart(
        self, slot: int, q: FloatArray, v: FloatArray, direction: Direction, roots: Roots, z: FloatArray,
    ) -> None:
        """A segment of ``slot``'s mode starts at (q, q̇): the filter starts empty, the stack is the slot's."""
        self.slot = slot
        if self._shared[slot]:  # one estimate for several modes: the stack holds the current parameters only
            self.bank.stacks[slot] = Stack.empty(self._p)
            self.ridges = _set(self.ridges, slot, 0.0)
        self.filter.restart(q, v)
        self.tail_last = np.zeros(self.tail)
        self.rho, self.since = 0.0, 0.0
        self.stale, self.loaded = False, 0.0
        self._load_stack(roots, z)

    def observe(
        self, q: FloatArray, v: FloatArray, h: float, work: float, friction: FloatArray | None,
        direction: Direction, roots: Roots, z: FloatArray, record: bool = True,
    ) -> None:
        """One step of length h [s] ended at (q, q̇) with ``work`` [J] done by the joint torques and, with friction
        columns, ``friction`` = (∫q̇² [rad²/s], ∫|q̇| [rad]) per joint over it; ``record``: may offer a stack row."""
        if h <= 0.0:
            return
        self.filter.step(q, v, h, work, friction)
        seen = float(self.phi @ direction(z, self.phi))
        self.peak = max(self.peak, seen)
        self.rho = self.settings.rate / (seen + 1e-6 * self.peak) if seen > 0.0 else 0.0
        if self.concurrent:
            self.since += h
            self.loaded += h
            if self.since >= 1.0 / self.settings.bandwidth:
                self.since = 0.0
                if record:  # not while a detecting law distrusts the mode in use
                    self._offer()
            if self.stale and self.loaded >= _RELOAD / self.settings.bandwidth:
                self._load_stack(roots, z)

    def add_gradient(self, theta: FloatArray, gradient: FloatArray) -> None:
        """gradient += ρ ε φᵀ (+ ρ_c (A θ̂ − b)), in place."""
        if self.rho > 0.0:
            eps = float(self.phi @ theta) - self.y
            gradient += (self.rho * eps) * self.phi
        if self.rho_c > 0.0:
            gradient += self.rho_c * (self.a_matrix @ theta - self.b_vector)

    def dissipation(self, theta: FloatArray, theta_true: FloatArray) -> float:
        """ρ ε² + ρ_c Σ_k (φ_k θ̃)² [per unit of V̇]: what the learning terms take from V (analysis only)."""
        eps = float(self.phi @ theta) - self.y
        out = self.rho * eps * eps
        if self.rho_c > 0.0:
            err = theta - theta_true
            out += self.rho_c * float(err @ self.a_matrix @ err)
        return out

    def snapshot(self) -> object:
        return (self.slot, self.filter.snapshot(), self.tail_last, self.rho, self.since, self.peak,
                self.stale, self.loaded, self.a_matrix, self.b_vector, self.rho_c, list(self.bank.stacks), self.ridges)

    def restore(self, saved: object) -> None:
        values = cast("tuple[Any, ...]", saved)
        (self.slot, flt, self.tail_last, self.rho, self.since, self.peak,
         self.stale, self.loaded, self.a_matrix, self.b_vector, self.rho_c, stacks, self.ridges) = values
        self.filter.restore(flt)
        self.bank.stacks[:] = stacks

    # ------------------------------------------------------------------ the stack
    def _load_stack(self, roots: Roots, z: FloatArray) -> None:
        """The active slot's stack as the quadratic ½ ρ_c θ̃ᵀ A_w θ̃ the concurrent term descends: A = Σ φ_kᵀφ_k
        whitened in the metric at θ̂ = z, so that every direction the stack identifies converges at κ_c."""
        stack = self.bank.stacks[self.slot]
        self.stale, self.loaded = False, 0.0
        if not self.concurrent or stack.rows == 0 or self.settings.stack_rate == 0.0:
            self.a_matrix, self.b_vector, self.rho_c = np.zeros((0, 0)), np.zeros(0), 0.0
            return
        a, b = stack.phi.T @ stack.phi, stack.phi.T @ stack.y
        half, inverse_half = roots(z)
        lam, u = np.linalg.eigh(half @ a @ half)
        lam = np.maximum(lam, 0.0)
        top = max(float(lam.max()), 1e-300)
        w = u.T @ (half @ b)
        seen = lam > _RANK * top
        rank = int(seen.sum())
        if stack.rows >= 2 * rank:  # the residual can tell the noise
            noise = max(float(stack.y @ stack.y - np.sum(w[seen] ** 2 / lam[seen])), 0.0) / (stack.rows - rank)
            xi = inverse_half @ z[: self._p]
            prior = _PRIOR * _PRIOR * max(float(xi @ xi), 1e-300) / self._p
            ridge = max(_NOISE * noise / prior, _RANK * top)
        else:
            ridge = _WHITEN * top
        last = float(self.ridges[self.slot])
        if last > 0.0:  # eased down, a factor _EASE per reload: the directions it frees are learnt a few at a time
            ridge = max(ridge, _EASE * last)
        self.ridges = _set(self.ridges, self.slot, ridge)
        back = inverse_half @ u
        # Ā_w = U diag(λ/(λ+ε)) Uᵀ and Ā_w ξ* = U diag(1/(λ+ε)) Uᵀ G^½ b, back in θ: A_w = G^-½ Ā_w G^-½
        self.a_matrix = (back * (lam / (lam + ridge))) @ back.T
        self.b_vector = (back * (1.0 / (lam + ridge))) @ w
        self.rho_c = self.settings.stack_rate

    def _offer(self) -> None:
        """Offer the current filtered pair to the stack (kept if it improves its conditioning)."""
        norm = float(np.linalg.norm(self.phi * self._scale))
        if not norm > 0.0:
            return
        row, value = self.phi / norm, self.y / norm
        stack = self.bank.stacks[self.slot]
        r = row * self._scale
        if stack.rows:
            scaled = stack.phi * self._scale
            m = scaled.T @ scaled + _RIDGE * np.eye(self._p)
            factor = scipy.linalg.cho_factor(m)
            u = scipy.linalg.cho_solve(factor, r)
            gain = float(r @ u)
        else:
            scaled, factor, u, gain = np.zeros((0, self._p)), None, r / _RIDGE, float(r @ r) / _RIDGE
        if stack.rows < self.size:
            if gain < _ADD:
                return
            new = Stack(np.vstack([stack.phi, row]), np.append(stack.y, value))
        else:
            mi_rows = scipy.linalg.cho_solve(factor, scaled.T).T  # M⁻¹ r_k for every row
            d = np.einsum("kp,kp->k", scaled, mi_rows)
            c = scaled @ u
            ratio = (1.0 + gain) * (1.0 - d) + c * c
            k = int(np.argmax(ratio))
            if ratio[k] < _SWAP:
                return
            phi, y = stack.phi.copy(), stack.y.copy()
            phi[k], y[k] = row, value
            new = Stack(phi, y)
        self.bank.stacks[self.slot] = new
        self.stale = True


def _set(values: FloatArray, index: int, value: float) -> FloatArray:
    """A copy of ``values`` with ``values[index] = value`` (snapshots keep the old array)."""
    out = values.copy()
    out[index] = value
    return out


def _scale(robot: Robot, estimates: FloatArray) -> FloatArray:
    """A magnitude per parameter [its unit] for the stack's selection: the largest |θ| of its kind over the bodies
    and slots, and for armature and friction at least a thousandth of the largest inertia entry."""
    theta = np.abs(estimates).max(axis=0)
    lay = robot.layout
    scale = np.empty_like(theta)
    for group in [slice(i, lay.inertial.stop, 10) for i in range(10)]:
        scale[group] = max(float(theta[group].max()), 1e-9)
    floor = 1e-3 * max(float(theta[lay.inertial].max()), 1e-9)
    scale[lay.inertial.stop :] = max(float(theta[lay.inertial.stop :].max(initial=0.0)), floor)
    out: FloatArray = scale
    return out
