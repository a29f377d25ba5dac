"""Learning the model, not just the task: composite and concurrent-learning terms from the filtered torque equation.

``Learner`` adds to a law's gradient g the prediction error ε = Φ θ̂ − y [N·m] of ``torque_filter``'s rows
Φ θ* = y (composite: ρ Φᵀε, so that ε decays at most at κ [1/s]) and of the slot's history stack of those rows,
whitened and ridge-regularised (concurrent: every direction the stack identifies converges at about κ_c [1/s]);
both only add dissipation to V. The derivation, the stack, the ridge and the measurements behind each constant:
docs/site/explanation/learning.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.linalg.lapack

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import LEARNING_METHODS, FloatArray, LearningMethod
from piecewise_adaptive.controllers.base import Applied
from piecewise_adaptive.controllers.torque_filter import STICK_SPEED, Order, TorqueFilter
from piecewise_adaptive.estimators import ModeBank, Stack
from piecewise_adaptive.model.robot import Robot

#: the filter's first-order hold is handed steps of at most HOLD / a [s] (a continuous loop splits longer ones): its
#: error is O((a h)²)-small then, ~4e-7 of the filtered torque on the UR5 cycle at 1 ms (a = 10 1/s)
HOLD = 0.01
#: A_w is recomputed at most every RELOAD filter time constants (1/a) while the stack changes
RELOAD = 5.0
#: a reload's stages, one per step after it starts (the metric's root; the whitened stack; its ridge; one Cholesky
#: factorisation and its solves; A_w, installed: 0.04-0.12 ms each on the Panda warm, 0.07-0.26 ms as a running
#: loop's first call, benchmarks/latency_steps.py), so that no step does all of it: the new A_w is read from the
#: RELOAD_STAGES-th step after the one that started it
RELOAD_STAGES = 5
#: a stack with fewer rows than twice its rank cannot tell its noise: directions below this fraction of its largest
#: eigenvalue then converge more slowly (λ/(λ+ε))
_WHITEN = 1e-4
#: the ridge ε = _NOISE σ̂² / s² of a stack that can tell its noise: σ̂² its least-squares residual per degree of
#: freedom [normalised (N·m)²], s² the prior variance of a whitened parameter (_PRIOR² ‖S⁺θ̂‖² / p: a 20 % error).
#: The residual misses the noise in the rows φ themselves (errors in variables): _NOISE inflates it. Measured: at
#: 10 the light-wrist arm's computed-torque bank under noise left the consistent set (docs/learning.md's case), at
#: 100 and 1000 it ran through; the noisy UR5 cycle was insensitive from 10 to 1000.
_NOISE, _PRIOR = 100.0, 0.2
#: the ridge falls at most by this factor per reload of the stack (every RELOAD filter time constants while it
#: changes): freed all at once, a light wrist's directions moved the estimate so fast that a detecting law took
#: the transient for a new payload
_EASE = 0.01
#: eigenvalues below this fraction of the largest are rounding, not information (the pivots of the whitened stack's
#: pivoted Cholesky factorisation, below it, end its rank)
_RANK = 1e-12
#: λ_max by at most _POWER power iterations, stopped once the Rayleigh quotient rises by less than _POWER_TOL of itself
_POWER, _POWER_TOL = 32, 1e-10


@dataclass(frozen=True)
class Learning:
    """How each slot learns its mode's model besides the tracking error (TOML ``[controller]`` keys).

    ``method``: "gradient" (the tracking error only), "composite" (+ the prediction error of the filtered torque
    equation), "concurrent" (the default: + the prediction errors of the slot's history stack as well).
    ``bandwidth`` a [1/s]: the filter's; ``rate`` κ [1/s]: how fast the prediction error decays;
    ``stack_rate`` κ_c [1/s]: how fast the estimate moves to what the stack says; ``stick_speed`` [rad/s or m/s]:
    with Coulomb friction in the model and above 0 (the default: off), a joint's rows go to the stack only once it has
    been faster than this for the filter's memory, for arms whose joints stick at reversals (docs: "Coulomb
    friction"); above 3× the velocity noise.

    Raises UnknownNameError (another method), ConfigError (bandwidth <= 0, a negative rate or stick_speed).
    """

    method: LearningMethod = "concurrent"
    bandwidth: float = 10.0
    rate: float = 5.0
    stack_rate: float = 20.0
    stick_speed: float = STICK_SPEED

    def __post_init__(self) -> None:
        _checks.choice(self.method, LEARNING_METHODS, "learning")
        _checks.positive(self.bandwidth, "filter_bandwidth [1/s]")
        _checks.nonnegative(self.rate, "prediction_rate [1/s]")
        _checks.nonnegative(self.stack_rate, "stack_rate [1/s]")
        _checks.nonnegative(self.stick_speed, "stick_speed [rad/s]")


Directions = Callable[[FloatArray, FloatArray], FloatArray]
#: a reload stage's result: (pending, A_w, b_w, ρ_c, ridges), see ``Learner.next_stage``
Staged = tuple[tuple[Any, ...] | None, FloatArray, FloatArray, float, FloatArray]
Roots = Callable[[FloatArray], tuple[FloatArray, FloatArray]]
Absorb = Callable[[Stack, FloatArray, FloatArray], Stack]
#: the filter's order k in H = (a/(s + a))ᵏ
ORDER: Order = 2


class Learner:
    """The filter, the composite gain and the stacks of one law; its state is replaced, never changed in place,
    so that ``snapshot``/``restore`` undo a step that failed."""

    def __init__(self, robot: Robot, settings: Learning, bank: ModeBank) -> None:
        self.robot = robot
        self.settings = settings
        p, n = robot.n_parameters, robot.nv
        #: the states a continuous loop carries after θ̂ in z: H¹[τ], …, Hᵏ[τ] [N·m] per joint
        self.tail = ORDER * n
        self.concurrent = settings.method == "concurrent"
        self._p, self._n = p, n
        self.bank = bank
        #: slots several modes share (a single estimate): their stack restarts with every segment, since the rows
        #: of the last mode hold other parameters (kept across visits, it made the single estimates diverge)
        self._shared = np.bincount(bank.slot_of_mode, minlength=bank.n_slots) > 1
        #: one per law: only the active slot's mode runs
        self.filter = TorqueFilter(robot, settings.bandwidth, ORDER, settings.stick_speed)
        #: tr(Φ Γ Φᵀ) of (θ̂, slot, Φ) compiled (the core's, NaN where it refuses): None, Python's ``directions``
        self.trace: Callable[[FloatArray, int, FloatArray], float] | None = None
        self.hold_step = HOLD / settings.bandwidth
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
        #: a reload under way (RELOAD_STAGES): (its next stage, the stack and θ̂ it was started at, what the stages
        #: before computed), or None; replaced, never changed in place
        self.pending: tuple[Any, ...] | None = None

    def __getstate__(self) -> dict[str, object]:  # (the compiled trace is the law's kernel's: set again on load)
        return {**self.__dict__, "trace": None}

    @property
    def phi(self) -> FloatArray:
        """The filtered regressor Φ [N·m per unit parameter, n × p]."""
        return self.filter.phi

    @property
    def y(self) -> FloatArray:
        """The filtered torque y [N·m, n]: Φ θ* = y inside a mode."""
        return self.filter.y

    # ------------------------------------------------------------------ the loop's side
    def tail_rate(self, tail: FloatArray, tau: FloatArray) -> FloatArray:
        """d/dt of z's tail, the filter's torque sections: a(τ − H¹τ), a(H¹τ − H²τ), … [N·m/s]."""
        a, n = self.settings.bandwidth, self._n
        inputs = np.concatenate([tau, tail[: (ORDER - 1) * n]])
        out: FloatArray = a * (inputs - tail)
        return out

    def restart(
        self, slot: int, q: FloatArray, v: FloatArray, directions: Directions, roots: Roots, z: FloatArray,
        pieces: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        """A segment of ``slot``'s mode starts at (q, q̇): the filter starts at rest (``pieces``: its regressors there,
        where the caller has them), the stack is the slot's (its A_w in place from the RELOAD_STAGES-th step: until
        then the segment learns without the stack term)."""
        self.slot = slot
        if self._shared[slot]:  # one estimate for several modes: the stack holds the current parameters only
            self.bank.stacks[slot] = Stack.empty(self._p)
            self.ridges = _set(self.ridges, slot, 0.0)
        self.filter.restart(q, v, pieces)
        self.rho, self.since = 0.0, 0.0
        self.a_matrix, self.b_vector, self.rho_c = np.zeros((0, 0)), np.zeros(0), 0.0  # not the last slot's
        self.begin_reload(z)  # its stages run over the segment's first steps

    def observe(
        self, q: FloatArray, v: FloatArray, h: float, applied: Applied | None, tail: FloatArray | None,
        directions: Directions, roots: Roots, z: FloatArray, record: bool = True,
    ) -> None:
        """One step of length h [s] ended at (q, q̇): ``applied`` the torque over it (a digital loop), or ``tail``
        the filtered torque carried in z (a continuous loop); ``record``: may offer stack rows."""
        if h <= 0.0:
            return
        if self.pending is not None:  # a reload under way: its next stage (the last installs A_w for this step)
            self.advance(roots)
        if applied is not None:
            self.filter.step(q, v, h, applied[0], applied[1])
        else:
            self.filter.step(q, v, h, None, tail[-self._n :])  # type: ignore[index]
        self.rho, self.peak = self._gain(z, directions)
        if self.concurrent:
            self.since += h
            self.loaded += h
            if self.since >= 1.0 / self.settings.bandwidth:
                self.since = 0.0
                if record:  # not while a detecting law distrusts the mode in use
                    self.offer()
            if self.stale and self.loaded >= RELOAD / self.settings.bandwidth:
                self.begin_reload(z)

    def _gain(self, z: FloatArray, directions: Directions) -> tuple[float, float]:
        """The composite gain ρ = rate / tr(Φ Γ(θ̂) Φᵀ) at θ̂ = ``z`` and the largest trace seen."""
        phi = self.phi
        seen = math.nan if self.trace is None else self.trace(z, self.slot, phi)  # tr(Φ Γ Φᵀ)
        if math.isnan(seen):  # (the core refused it: Python's)
            seen = float(np.einsum("jp,jp->", phi, directions(z, phi)))
        peak = max(self.peak, seen)
        return (self.settings.rate / (seen + 1e-6 * peak) if seen > 0.0 else 0.0), peak

    def regain(self, z: FloatArray, directions: Directions) -> None:
        """ρ at another θ̂ = ``z`` for this step's update (a settled mode's estimate put back), the peak kept."""
        self.rho = self._gain(z, directions)[0]

    def add_gradient(self, theta: FloatArray, gradient: FloatArray) -> None:
        """gradient += ρ Φᵀε (+ ρ_c (A θ̂ − b)), in place."""
        if self.rho > 0.0:
            eps = self.phi @ theta - self.y
            gradient += self.rho * (eps @ self.phi)
        if self.rho_c > 0.0:
            gradient += self.rho_c * (self.a_matrix @ theta - self.b_vector)

    def dissipation(self, theta: FloatArray, theta_true: FloatArray) -> float:
        """ρ‖ε‖² + ρ_c Σ_k (φ_k θ̃)² [per unit of V̇]: what the learning terms take from V (analysis only)."""
        eps = self.phi @ theta - self.y
        out = self.rho * float(eps @ eps)
        if self.rho_c > 0.0:
            err = theta - theta_true
            out += self.rho_c * float(err @ self.a_matrix @ err)
        return out

    def snapshot(self) -> object:
        return (self.slot, self.filter.snapshot(), self.rho, self.since, self.peak,
                self.stale, self.loaded, self.a_matrix, self.b_vector, self.rho_c, list(self.bank.stacks), self.ridges,
                self.pending)

    def restore(self, saved: object) -> None:
        values = cast("tuple[Any, ...]", saved)
        (self.slot, flt, self.rho, self.since, self.peak,
         self.stale, self.loaded, self.a_matrix, self.b_vector, self.rho_c, stacks, self.ridges, self.pending) = values
        self.filter.restore(flt)
        self.bank.stacks[:] = stacks

    # ------------------------------------------------------------------ the stack
    def finish_reload(self, roots: Roots) -> None:
        """The reload under way, to its end at once (analysis and tests; a loop runs a stage per step)."""
        while self.pending is not None:
            self.advance(roots)

    def begin_reload(self, z: FloatArray) -> None:
        """Start reloading the active slot's stack at θ̂ = z [θ units] as the quadratic ½ ρ_c θ̃ᵀ A_w θ̃ the concurrent
        term descends: A = Σ φ_kᵀφ_k whitened in the metric at θ̂, so that every direction the stack identifies
        converges at κ_c. ``advance`` does the work, a stage per step."""
        self.stale, self.loaded = False, 0.0
        self.pending = (0, self.bank.stacks[self.slot], z[: self._p].copy())

    def advance(self, roots: Roots) -> None:
        """One stage of the reload under way (``next_stage``), applied."""
        self.apply_stage(self.next_stage(roots))

    def apply_stage(self, staged: Staged) -> None:
        """Take what ``next_stage`` computed as the learner's state."""
        self.pending, self.a_matrix, self.b_vector, self.rho_c, self.ridges = staged

    def next_stage(self, roots: Roots) -> Staged:
        """One stage of the reload under way (RELOAD_STAGES, each of bounded cost): the metric's root S at its θ̂;
        the whitened stack M = Sᵀ A S; its ridge ε (from λ_max, the rank and the residual); (M + ε I)⁻¹ [M, Sᵀb] by
        one Cholesky factorisation; then A_w and its target. Computed on the side, nothing changed: the new
        (pending, A_w, b_w, ρ_c, ridges), which ``apply_stage`` takes."""
        stage, stack, z, *done = self.pending  # type: ignore[misc]
        unchanged = (self.a_matrix, self.b_vector, self.rho_c, self.ridges)
        if not self.concurrent or stack.rows == 0 or self.settings.stack_rate == 0.0:
            return None, np.zeros((0, 0)), np.zeros(0), 0.0, self.ridges
        if stage == 0:
            return (1, stack, z, *roots(z)), *unchanged
        half, inverse_half = done[:2]
        if stage == 1:
            whitened = stack.phi @ half  # the stack's square root in ξ = S⁺θ: M = Sᵀ A S, Sᵀ b
            return (2, stack, z, half, inverse_half, whitened.T @ whitened, whitened.T @ stack.y), *unchanged
        gram, target = done[2:4]
        if stage == 2:
            return (3, stack, z, half, inverse_half, gram, target, self._ridge(stack, gram, target, inverse_half @ z)
                    ), *unchanged
        ridge = done[4]
        if stage == 3:  # (M + εI)⁻¹ [M, Sᵀb]: one factorisation, two solves, no eigendecomposition
            shifted = gram + ridge * np.eye(self._p)  # LAPACK's own calls: SciPy's wrappers cost more than the work
            factor, info = scipy.linalg.lapack.dpotrf(shifted, lower=1, overwrite_a=1)
            solved, info_solve = scipy.linalg.lapack.dpotrs(factor, np.column_stack([gram, target]), lower=1,
                                                            overwrite_b=1)
            if info != 0 or info_solve != 0:  # ε > 0 makes M + εI positive definite: only a non-finite M fails
                raise FloatingPointError(f"the whitened stack is not finite (dpotrf {info}, dpotrs {info_solve})")
            return (4, stack, z, half, inverse_half, gram, target, ridge, solved), *unchanged
        # A_w = S⁺ᵀ M (M + εI)⁻¹ S⁺ and b_w = S⁺ᵀ (M + εI)⁻¹ Sᵀ b: in M's eigenbasis (M = U diag(λ) Uᵀ),
        # S⁺ᵀ U diag(λ/(λ+ε)) Uᵀ S⁺ and S⁺ᵀ U diag(1/(λ+ε)) Uᵀ Sᵀb
        solved = done[5]
        shrunk = 0.5 * (solved[:, : self._p] + solved[:, : self._p].T)  # symmetric in exact arithmetic
        return (None, inverse_half.T @ shrunk @ inverse_half, inverse_half.T @ solved[:, self._p],
                self.settings.stack_rate, _set(self.ridges, self.slot, ridge))

    def _ridge(self, stack: Stack, gram: FloatArray, target: FloatArray, xi: FloatArray) -> float:
        """The ridge ε of the whitened stack M [normalised (N·m)²]: from the stack's noise where it has rows to tell it
        (count ≥ 2 rank), else _WHITEN λ_max; eased down from the slot's last (``_EASE``). The rank counts the pivots
        of M's pivoted Cholesky factorisation above _RANK λ_max, the residual is the least squares on those pivots."""
        top = max(_largest_eigenvalue(gram), 1e-300)
        factor, pivots, rank, info = scipy.linalg.lapack.dpstrf(gram, tol=_RANK * top, lower=1)
        if info < 0:  # an argument LAPACK refused: not reachable with a finite square matrix
            raise FloatingPointError(f"dpstrf refused argument {-info}")
        if stack.count >= 2 * rank:  # the residual can tell the noise
            explained = (scipy.linalg.lapack.dtrtrs(factor[:rank, :rank], target[pivots[:rank] - 1], lower=1)[0]
                         if rank else np.zeros(0))
            noise = max(float(stack.y @ stack.y - explained @ explained), 0.0) / (stack.count - rank)
            prior = _PRIOR * _PRIOR * max(float(xi @ xi), 1e-300) / self._p
            ridge = max(_NOISE * noise / prior, _RANK * top)
        else:
            ridge = _WHITEN * top
        last = float(self.ridges[self.slot])
        if last > 0.0:  # eased down, a factor _EASE per reload: the directions it frees are learnt a few at a time
            ridge = max(ridge, _EASE * last)
        return float(ridge)

    def offer(self, absorb: Absorb = Stack.absorb) -> None:
        """Add the rows of the current Φ, y to the active slot's stack, those of joints that may have stuck within
        the filter's memory zeroed (``TorqueFilter.sliding``); ``absorb``: the stack's update, or the compiled
        core's, ``native.absorb``."""
        if not np.abs(self.phi).max(initial=0.0) > 0.0:
            return
        sliding = self.filter.sliding
        phi, y = (self.phi, self.y) if sliding.all() else (self.phi * sliding[:, None], self.y * sliding)
        self.bank.stacks[self.slot] = absorb(self.bank.stacks[self.slot], phi, y)
        self.stale = True


def _largest_eigenvalue(gram: FloatArray) -> float:
    """λ_max of the PSD ``gram`` by power iteration from its heaviest column (at most _POWER products; the Rayleigh
    quotient rises to λ_max and stops within _POWER_TOL of its last value): a bounded cost, no eigendecomposition;
    compiled where the core is there."""
    compiled = native.largest_eigenvalue(gram, _POWER, _POWER_TOL)
    if compiled is not None:
        return compiled
    column = int(np.argmax(np.diag(gram)))
    top = float(gram[column, column])
    vector = gram[:, column]
    for _ in range(_POWER):
        norm = float(np.linalg.norm(vector))
        if not norm > 0.0:
            break
        vector = vector / norm
        image = gram @ vector
        quotient = float(vector @ image)
        converged = quotient - top <= _POWER_TOL * quotient
        top, vector = max(top, quotient), image
        if converged:
            break
    return float(top)


def _set(values: FloatArray, index: int, value: float) -> FloatArray:
    """A copy of ``values`` with ``values[index] = value`` (snapshots keep the old array)."""
    out = values.copy()
    out[index] = value
    return out
