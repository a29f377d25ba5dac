"""The controller contract: one ``LoopState`` in, torques and the estimate's rate out."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from piecewise_adaptive._typing import FloatArray, IntArray

#: the torque over a step of a digital loop, at its start and its end [N·m] (held: the same twice)
Applied = tuple[FloatArray, FloatArray]


class LoopState:
    """What a law sees at one instant: t [s], measured q [rad], q̇ [rad/s], the desired q_d [rad], q̇_d [rad/s],
    q̈_d [rad/s²] and, for the laws that read it, the measured q̈ [rad/s²] (``a``; NaN until the caller sets it).
    [m], [m/s] and [m/s²] for prismatic joints; ``n``: the number of joints.

    The loop owns one LoopState and refills it with ``set`` (no copy, no allocation); each ``set``
    advances ``version``, so a law may keep work done in ``torque`` for ``state_derivative`` at the
    same state and knows when that work is stale.
    """

    __slots__ = ("a", "a_des", "q", "q_des", "t", "v", "v_des", "version")

    def __init__(self, n: int) -> None:
        zero = np.zeros(n)
        self.t = 0.0
        self.q = self.v = self.q_des = self.v_des = self.a_des = zero
        self.a: FloatArray = np.full(n, np.nan)
        self.version = 0

    def set(
        self, t: float, q: FloatArray, v: FloatArray, q_des: FloatArray, v_des: FloatArray, a_des: FloatArray
    ) -> LoopState:
        """Point the state at new values (the arrays are referenced, not copied); returns self."""
        self.t, self.q, self.v = t, q, v
        self.q_des, self.v_des, self.a_des = q_des, v_des, a_des
        self.version += 1
        return self

    @property
    def error(self) -> FloatArray:
        """q − q_d [rad]."""
        out: FloatArray = self.q - self.q_des
        return out

    def __repr__(self) -> str:
        return f"LoopState(t={self.t!r}, q={self.q!r}, v={self.v!r}, q_des={self.q_des!r})"


@dataclass(frozen=True)
class Trace:
    """Logged samples a law's Lyapunov function is evaluated on after a run: t [s], q, q̇, q_d, q̇_d
    [samples × n], the active mode [samples] and every slot's estimate [samples × slots × parameters]."""

    t: FloatArray
    q: FloatArray
    v: FloatArray
    q_des: FloatArray
    v_des: FloatArray
    mode: IntArray
    estimates: FloatArray

    def active(self, slot_of_mode: IntArray) -> FloatArray:
        """The active slot's estimate at each sample [samples × parameters] (empty without estimates)."""
        if self.estimates.shape[1] == 0:
            return np.zeros((len(self.t), 0))
        # a law without a bank has one slot for every mode (``Controller.slot_of_mode``: one entry)
        slots = slot_of_mode[np.minimum(self.mode, len(slot_of_mode) - 1)]
        out: FloatArray = self.estimates[np.arange(len(self.t)), slots]
        return out


class Controller(ABC):
    """A law u = κ(state, z) with a continuous internal state z (the active estimate, empty if none).

    The loop calls ``begin_segment`` when a mode becomes active, ``torque`` at each state, then
    ``state_derivative`` at the same state (with ``state.a`` set for the laws that read q̈) and
    ``post_step`` after each step; ``end_segment`` hands z back when the mode ends.
    """

    kind: str = ""
    n_state: int = 0
    reads_acceleration: bool = False
    mode: int = 0
    #: the longest step [s] ``observe`` should be handed: a continuous loop splits a longer one (dense output)
    observe_step: float = math.inf

    def begin_segment(self, mode: int) -> FloatArray:
        """Make ``mode`` the active one; return the state z it starts from."""
        self.mode = mode
        return np.zeros(0)

    def restart(self, q: FloatArray, v: FloatArray, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """The segment ``begin_segment`` started begins at (q [rad], q̇ [rad/s]) with state z."""

    def observe(
        self, q: FloatArray, v: FloatArray, z: FloatArray, h: float, applied: Applied | None = None,
        torque: FloatArray | None = None, hint: str | None = None, told: bool = False,
    ) -> bool:
        """A step of h [s] ended at (q [rad], q̇ [rad/s]) with state z, which a detecting law may change (the slot
        in use). ``applied``: the joint torque at the step's start and end [N·m] where the loop knows it (a digital
        loop: held, or measured); None where z carries the filtered torque (a continuous loop). ``torque`` [N·m]:
        the torque over the step (digital loops; what detection needs); ``hint``: the detection hint; ``told``: the
        loop was told this step's mode, which a detecting law then keeps (its detector observes, decides nothing).
        True if ż's law or z changed (learning, detection). Raises UnknownNameError (a detecting law given a hint its
        ``hints`` lack)."""
        return False

    def end_segment(self, mode: int, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """Store the state reached at the end of the mode's segment."""

    def select_mode(self, mode: int) -> None:
        """Use ``mode``'s gains, touching no estimate (for analysis after a run)."""
        self.mode = mode

    def segment_state(self) -> object:
        """What ``begin_segment`` changes, for ``restore_segment`` to undo a step that failed."""
        return self.mode

    def restore_segment(self, saved: object) -> None:
        """Undo ``begin_segment`` calls since ``segment_state`` returned ``saved``."""
        self.mode = int(saved)  # type: ignore[call-overload]

    @abstractmethod
    def torque(self, state: LoopState, z: FloatArray) -> FloatArray:
        """Joint torques u [N·m] (forces [N] for prismatic joints)."""

    def state_derivative(self, state: LoopState, z: FloatArray) -> FloatArray:
        """ż [units of z per s] at ``state`` (called after ``torque`` at the same state)."""
        return np.zeros(0)

    def post_step(self, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """Called after every step with the state z, which it may change in place (bounds)."""

    def project(self, z: FloatArray) -> None:  # noqa: B027 (optional hook)
        """Put z back inside its bounds, in place (no check): for states interpolated inside a step."""

    def fastest_rate(self, mode: int, inertia: FloatArray) -> tuple[float, str]:
        """(The fastest closed-loop rate [1/s] of ``mode`` where the plant's inertia is D(q) = ``inertia`` [kg·m²], the
        gain that sets it, "KD #j" for a gain on joint j): what the step must resolve; (0, "") if unknown."""
        return 0.0, ""

    @property
    def estimate_shape(self) -> tuple[int, int]:
        """Shape of ``estimates()``: (n_slots, n_parameters), (0, 0) for a law without estimates."""
        return (0, 0)

    def estimates(self, z: FloatArray) -> FloatArray:
        """Every estimate slot [n_slots × n_parameters, units of θ], the active one taken from z (for logging)."""
        return np.zeros((0, 0))

    @abstractmethod
    def lyapunov(self, state: LoopState, z: FloatArray, theta_true: FloatArray) -> float:
        """The law's Lyapunov function V at ``state``; ``theta_true`` [n_modes × n_parameters, units of θ] holds each
        mode's true parameters (analysis only)."""

    def slot_of_mode(self) -> IntArray:
        """Which estimate slot each mode uses (all 0 for a law without a bank)."""
        return np.zeros(1, dtype=np.int64)

    def lyapunov_many(self, trace: Trace, theta_true: FloatArray) -> FloatArray:
        """V at every logged sample (analysis only); laws may override it with a batched computation."""
        saved = self.segment_state()
        state = LoopState(trace.q.shape[1])
        active = trace.active(self.slot_of_mode())  # each sample's estimate: its mode's slot
        zero = np.zeros(trace.q.shape[1])
        out = np.empty(len(trace.t))
        try:
            for k in range(len(trace.t)):
                self.select_mode(int(trace.mode[k]))  # the mode's gains and slot, as analysis needs
                z = active[k]
                out[k] = self.lyapunov(state.set(float(trace.t[k]), trace.q[k], trace.v[k], trace.q_des[k],
                                                 trace.v_des[k], zero), z, theta_true)
        finally:
            self.restore_segment(saved)
        return out
