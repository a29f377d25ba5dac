"""The filtered torque equation Φ θ* = y [n rows], free of q̈, over the steps of a loop.

τ = W(q, q̇, q̈) θ* is rewritten through the momentum p = D(q) q̇ as τ = ṗ − ℓ (no q̈), and both sides pass through
one low-pass filter H = (a/(s + a))ᵏ: Φ = s·H[Y_p] − H[Y_ℓ], y = H[τ], exact for any motion while θ* is constant.
Each section is discretised exactly for inputs linear over a step (first-order hold), the filter restarts at rest
with every segment, and its state is replaced, never changed in place (snapshots are references). The derivation
and how each term is computed: docs/site/explanation/learning.md ("The torque equation without q̈").
"""

from __future__ import annotations

import math
from typing import Generic, Literal, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.momentum import MomentumRegressor
from piecewise_adaptive.model.robot import Robot

Order = Literal[1, 2]
#: [rad/s or m/s] the default ``stick_speed``: 0, every row is ``sliding`` (a joint's reversals are where its rows
#: tell F_c from the rest; left out, the Menagerie FR3's estimate drifted: docs/learning.md, "Coulomb friction")
STICK_SPEED = 0.0
#: with ``stick_speed`` > 0, a joint's row is ``sliding`` while H[stuck] ≤ TAINT, stuck = 1 over a step that ended or
#: began below ``stick_speed`` or reversed: its error from friction is then at most 2 F_c TAINT, H's kernel being
#: positive. Measured on an arm that sticks at reversals (benchmarks/learning_coulomb.py, stick_speed 0.01): the rows'
#: error at θ* 2e-3-1.3e-2 → 5e-6-6e-5 N·m RMS, 50-79 % of them kept
TAINT = 1e-3


T = TypeVar("T")


class _View(Generic[T]):
    """A ``TorqueFilter`` state attribute: entry ``index`` of its views (of its packed buffers, made when first read);
    set, it replaces that entry and the state is no longer the buffers."""

    def __init__(self, index: int) -> None:
        self.index = index

    def __get__(self, flt: TorqueFilter | None, owner: type | None = None) -> T:
        return cast("T", self if flt is None else flt._view()[self.index])  # (on the class: the descriptor)

    def __set__(self, flt: TorqueFilter, value: T) -> None:
        flt._replace(self.index, value)


class TorqueFilter:
    """Φ [n × p, N·m per unit parameter] and y [n, N·m] of one filter of bandwidth a [1/s] and order k."""

    def __init__(self, robot: Robot, bandwidth: float, order: Order = 2, stick_speed: float = STICK_SPEED) -> None:
        self.robot = robot
        self.bandwidth = bandwidth
        self.order = order
        n, p = robot.nv, robot.n_parameters
        self._n, self._p = n, p
        self.regressor = MomentumRegressor(robot)  # the pieces' source (the compiled core's where it has one)
        #: whether it watches for sticking (a model with Coulomb friction, ``stick_speed`` > 0): ``sliding`` then
        #: follows each joint's stick indicator
        self.watches = robot.layout.coulomb is not None and stick_speed > 0.0
        self.stick_speed = stick_speed
        zero_np, zero_n = np.zeros((n, p)), np.zeros(n)
        #: the state packed as the compiled step takes it, where it is (None: it is not): its buffers, states, last and
        #: Φ in rows of [7n × p], t1, t2, y and taint's H¹, H², q̇ in [6n] (``pack``)
        self.packed: tuple[FloatArray, FloatArray] | None = None
        # states, last, phi, y, taint (the properties below; None after a pack: made from the buffers when first read)
        self._views: list[object] | None = [(zero_np,) * 4 + (zero_n,) * 2, (zero_np, zero_np), zero_np, zero_n,
                                            (zero_n, zero_n, zero_n)]

    def pack(self, block: FloatArray, vectors: FloatArray) -> None:
        """Take the compiled step's new state: ``block`` [7n × p] and ``vectors`` [6n] in ``packed``'s layout."""
        self.packed, self._views = (block, vectors), None

    def _view(self) -> list[object]:
        if self._views is None:  # views of the packed buffers, made once
            block, vectors = self.packed  # type: ignore[misc]
            n = self._n
            rows = block.reshape(7, n, self._p)
            self._views = [(rows[0], rows[1], rows[2], rows[3], vectors[:n], vectors[n : 2 * n]), (rows[4], rows[5]),
                           rows[6], vectors[2 * n : 3 * n],
                           (vectors[3 * n : 4 * n], vectors[4 * n : 5 * n], vectors[5 * n :])]
        return self._views

    def buffers(self) -> tuple[FloatArray, FloatArray]:
        """The state in ``packed``'s layout: the buffers where it is them, else packed now from the attributes."""
        return self.packed or self.repacked()

    def repacked(self) -> tuple[FloatArray, FloatArray]:
        """The state's attributes packed anew into ``packed``'s layout (y's place left 0: the step computes it)."""
        p1, p2, l1, l2, t1, t2 = self.states
        g1, g2, v0 = self.taint
        return np.concatenate((p1, p2, l1, l2, *self.last)), np.concatenate((t1, t2, np.zeros(self._n), g1, g2, v0))

    def _replace(self, index: int, value: object) -> None:  # (a new list: snapshots hold the old one)
        views = list(self._view())
        views[index] = value
        self._views, self.packed = views, None

    #: the sections' states: H¹, H² of Y_p, Y_ℓ and τ
    states = _View[tuple[FloatArray, ...]](0)
    #: the last samples of Y_p and Y_ℓ, the sections' inputs
    last = _View[tuple[FloatArray, FloatArray]](1)
    #: Φ [n × p] and y [n, N·m]
    phi = _View[FloatArray](2)
    y = _View[FloatArray](3)
    #: H¹, H² of each joint's stick indicator [-] and the last sample's q̇ [rad/s]
    taint = _View[tuple[FloatArray, FloatArray, FloatArray]](4)

    def pieces(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(Y_p, Y_ℓ) at (q, q̇) [n × p each]: p = Y_p θ [N·m·s], ℓ = Y_ℓ θ [N·m], τ = ṗ − ℓ (``MomentumRegressor``)."""
        return self.regressor.at(q, v)

    def restart(self, q: FloatArray, v: FloatArray, pieces: tuple[FloatArray, FloatArray] | None = None) -> None:
        """Start at rest at (q [rad], q̇ [rad/s]): Φ = 0, y = 0 (``pieces``: ``self.pieces(q, v)`` where known)."""
        momentum, rest = self.pieces(q, v) if pieces is None else pieces
        zero_np, zero_n = np.zeros((self._n, self._p)), np.zeros(self._n)
        self.states = (momentum, momentum, zero_np, zero_np, zero_n, zero_n)
        self.last = (momentum, rest)
        self.phi, self.y = zero_np, zero_n
        self.taint = (zero_n, zero_n, np.array(v, dtype=float))

    def step(self, q: FloatArray, v: FloatArray, h: float, tau0: FloatArray | None, tau1: FloatArray) -> None:
        """Absorb a step of h [s] that ended at (q, q̇), the joint torque going linearly from τ0 to τ1 [N·m]
        over it (held: τ0 = τ1); ``tau0=None``: y is τ1 itself, H[τ] carried outside (a continuous loop's z)."""
        momentum, rest = self.pieces(q, v)
        keep = math.exp(-self.bandwidth * h)
        c = -math.expm1(-self.bandwidth * h) / (self.bandwidth * h)  # (1 − λ)/(a h)
        now, before = 1.0 - c, c - keep  # x ← λ x + (1 − c) u1 + (c − λ) u0: exact for u linear over the step

        def section(x: FloatArray, u0: FloatArray, u1: FloatArray) -> FloatArray:
            out: FloatArray = keep * x + now * u1 + before * u0
            return out

        p1, p2, l1, l2, t1, t2 = self.states
        p0, r0 = self.last
        p1_new, l1_new = section(p1, p0, momentum), section(l1, r0, rest)
        p2_new, l2_new = section(p2, p1, p1_new), section(l2, l1, l1_new)
        if tau0 is None:
            t1_new, t2_new = t1, t2
        else:
            t1_new = section(t1, tau0, tau1)
            t2_new = section(t2, t1, t1_new)
        self.states = (p1_new, p2_new, l1_new, l2_new, t1_new, t2_new)
        self.last = (momentum, rest)
        a = self.bandwidth
        if self.order == 1:
            self.phi = a * (momentum - p1_new) - l1_new
            self.y = t1_new if tau0 is not None else tau1
        else:
            self.phi = a * (p1_new - p2_new) - l2_new
            self.y = t2_new if tau0 is not None else tau1
        if self.watches:
            g1, g2, v0 = self.taint
            stuck = ((np.minimum(np.abs(v0), np.abs(v)) < self.stick_speed) | (np.sign(v0) != np.sign(v))).astype(float)
            g1_new = section(g1, stuck, stuck)  # held over the step
            g2_new = section(g2, g1, g1_new)
            self.taint = (g1_new, g2_new, np.array(v, dtype=float))

    @property
    def sliding(self) -> NDArray[np.bool_]:
        """Per joint, whether its row of Φ θ* = y is free of friction the model cannot describe: H[stuck] ≤ TAINT
        (all True for a model without Coulomb friction, or with ``stick_speed`` 0)."""
        if not self.watches:
            return np.ones(self._n, dtype=bool)
        out: NDArray[np.bool_] = self.taint[self.order - 1] <= TAINT
        return out

    def snapshot(self) -> tuple[object, ...]:
        return (self._views, self.packed)  # (the buffers as they are: no views made)

    def restore(self, saved: tuple[object, ...]) -> None:
        self._views, self.packed = saved  # type: ignore[assignment]
