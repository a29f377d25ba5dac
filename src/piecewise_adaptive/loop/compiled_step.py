"""The realtime step on the compiled core: one call for a told mode's step, with the learner or without.

``RealtimeController.step`` runs a told mode's step here when its law has a compiled kernel (``native.law_kernel``),
or one with the learner (``native.learning_kernel``: filter, composite gain, torque and update, composite or
concurrent learning, in one call); a stack row is offered after it and a reload started, as Learner.observe does
(every 1/a and 5/a seconds), and a reload's stages run before it. A detecting law's step (``native.detecting_kernel``)
runs the same way, then its detector (compiled: ``compiled_detector``) on the regressors the step computed: a decision
that keeps the mode in use and the trust lets the compiled step stand, one that changes either (a switch, a novelty,
settle's end) is undone and the step redone in Python. A step the kernel refuses is redone in Python.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from piecewise_adaptive import native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.learning import RELOAD
from piecewise_adaptive.kernel_types import LawKernel
from piecewise_adaptive.loop.compiled_detector import compiled_detector

if TYPE_CHECKING:
    from piecewise_adaptive.controllers.learning import Learner


class Compiled(NamedTuple):
    """The compiled law a realtime step may use now: its kernel, whether it carries the learner, whether it detects."""

    kernel: LawKernel
    learns: bool
    detects: bool


def compiled_for(law: object) -> Compiled | None:
    """The kernel ``RealtimeController.step`` runs ``law``'s step on (None: Python's): the plain law, the one with the
    learner, or a detecting law's (``native``'s ``*_kernel_of``: none once one of its methods is replaced)."""
    kernel = native.kernel_of(law)
    if kernel is not None:
        return Compiled(kernel, False, False)
    kernel = native.learning_kernel_of(law)
    if kernel is not None:
        return Compiled(kernel, True, False)
    kernel = native.detecting_kernel_of(law)
    if kernel is not None:
        return Compiled(kernel, getattr(law, "learner", None) is not None, True)
    return None


class Outcome(NamedTuple):
    """A compiled step's result: its ``code`` (saturated | adapted << 1 | repeated << 2; -1: the step is Python's),
    the commit to run once it commits, the undo of what it did already if it is refused after all, the ``mode`` it
    used and, after a switch, the estimate it ``started`` from (the new slot's: the state where it did not adapt)."""

    code: int
    commit: Callable[[], None] | None = None
    undo: Callable[[], None] | None = None
    mode: int = -1
    started: FloatArray | None = None


PYTHON = Outcome(-1)


def told(compiled: Compiled, mode: object, last: object, current: int | None, names: Sequence[str]
         ) -> tuple[bool, int | None]:
    """Whether ``RealtimeController.step`` told ``mode`` (the last step's ``last``, run in mode ``current``) may run
    compiled, and the mode it switches to (None: none): the mode told before, or for a law that does not detect another
    one by name or index (a detecting law decides with ``mode=None``)."""
    if type(mode) is type(last) and mode == last:
        return mode is None or not compiled.detects, None
    if compiled.detects or mode is None:
        return False, None
    index = names.index(mode) if type(mode) is str and mode in names else \
        mode if type(mode) is int and 0 <= mode < len(names) else None
    return index is not None, None if index == current else index  # (another name of the mode in use: no switch)


def step(
    ctrl: Any, compiled: Compiled, mode: int, slot: int, t: float, fresh: float,  # noqa: ANN401
    h_euler: float, q: FloatArray, v: FloatArray, measured: bool, a: FloatArray, qd: FloatArray, vd: FloatArray,
    ad: FloatArray, tau_meas: FloatArray | None, tau: FloatArray, hint: str | None = None,
) -> Outcome:
    """``ctrl``'s compiled step at t [s], ``fresh`` [s] after the last fresh sample, the update's Euler step
    ``h_euler`` [s], in ``mode`` (its ``slot``) unless its detector switches: the torque goes into ``tau`` [N·m], the
    new state into ``ctrl._z_next``; ``hint``: the detector's."""
    law, kernel = ctrl.law, compiled.kernel
    may_adapt = fresh <= ctrl._gap
    if not compiled.learns:
        plain = _law_step(ctrl, kernel, fresh, h_euler, q, v, measured, a, qd, vd, ad, tau)
        code = plain(mode, slot, ctrl._z, ctrl._z_next, law._adapting)
        if code < 0 or not compiled.detects or code & 4:
            return Outcome(-1 if code & 4 and hint is not None else code, mode=mode)  # (a hinted sample is news)
        pieces = native.momentum_pieces(kernel, q, v)
        if pieces is None:
            return PYTHON
        def again(adapting: bool, z: FloatArray) -> int:
            return plain(mode, slot, z, ctrl._z_next, adapting)

        return _detected(ctrl, code, pieces, q, v, fresh, ctrl._applied(tau_meas, t), None, hint, again, plain)
    learner: Learner = law.learner
    bandwidth = learner.settings.bandwidth
    # a reload under way: its next stage first, as Learner.observe does, on the side until the step commits
    staged = None if learner.pending is None else learner.next_stage(functools.partial(_roots, law))
    a_matrix, b_vector, rho_c = (learner.a_matrix, learner.b_vector, learner.rho_c) if staged is None else staged[1:4]
    flt = learner.filter
    n, p = ctrl.n, ctrl._p
    state, state_vectors = flt.buffers()
    block, vectors = np.empty((7 * n, p)), np.empty(6 * n)
    tau0, tau1 = ctrl._applied(tau_meas, t)
    begun = [ctrl._z]  # the estimate the step starts from, and a reload (observe's z); a settle's end replaces it

    def learn(adapting: bool) -> tuple[int, float, float]:  # the filter's step, then the law's with the learner
        return kernel.learn_step(
            mode, slot, fresh, h_euler, q, v, measured, a, ctrl._v_prev, ctrl._q_prev, qd, vd, ad, begun[0],
            law._ref, ctrl.limit, ctrl._limited, may_adapt, adapting, tau0, tau1, state, state_vectors, learner.peak,
            a_matrix, b_vector, rho_c, block, vectors, tau, ctrl._z_next)

    code, rho, peak = learn(law._adapting)
    if code < 0 or code & 4:  # failed (Python redoes it whole), or a repeated sample: not observed, the stage waits
        return Outcome(-1 if code & 4 and hint is not None else code, mode=mode)  # (Python's: a hinted one is news)

    def commit() -> None:  # TorqueFilter.step's and Learner.observe's state, replaced as they replace it
        if staged is not None:
            learner.apply_stage(staged)
        flt.pack(block, vectors)  # (not watching for sticking: the buffer's taint is flt.taint's values, unchanged)
        learner.rho, learner.peak = rho, peak
        if learner.concurrent:  # as Learner.observe: the offer changes the stack, not this step's A_w
            learner.since += fresh
            learner.loaded += fresh
            if learner.since >= 1.0 / bandwidth:
                learner.since = 0.0
                if law._recording:
                    learner.offer(native.absorb)
            if learner.stale and learner.loaded >= RELOAD / bandwidth:
                learner.begin_reload(begun[0])

    if not compiled.detects:
        return Outcome(code, commit, mode=mode)
    rows = block.reshape(7, n, p)
    plain = _law_step(ctrl, kernel, fresh, h_euler, q, v, measured, a, qd, vd, ad, tau)  # (a switch's new mode)
    def again_learning(adapting: bool, z: FloatArray) -> int:
        begun[0] = z
        return learn(adapting)[0]

    return _detected(ctrl, code, (rows[4], rows[5]), q, v, fresh, (tau0, tau1), commit, hint, again_learning,
                     _fresh_start(plain, learner, p, h_euler, tau))


def switched(
    ctrl: Any, compiled: Compiled, mode: int, fresh: float, h_euler: float, q: FloatArray,  # noqa: ANN401
    v: FloatArray, measured: bool, a: FloatArray, qd: FloatArray, vd: FloatArray, ad: FloatArray, tau: FloatArray,
) -> Outcome:
    """A told switch to ``mode`` on the compiled core: the new segment begun as ``_step_python`` begins it
    (``BankLaw.begin_segment``, the learner restarted on the regressors the kernel computes), then its first step
    compiled (a restarted learner adds nothing to it); ``step``'s other arguments. Outcome.started: the segment's
    estimate; Python's (-1) for a repeated sample or a step the kernel refuses, the law as it was."""
    law, kernel = ctrl.law, compiled.kernel
    plain = _law_step(ctrl, kernel, fresh, h_euler, q, v, measured, a, qd, vd, ad, tau)
    saved = law.segment_state()
    try:
        z = law.begin_segment(mode)
        if not compiled.learns:
            code = plain(mode, law._slot, z, ctrl._z_next, True)
        elif (pieces := native.momentum_pieces(kernel, q, v)) is None:
            code = -1
        else:
            law.restart(q, v, z, pieces)
            code = _fresh_start(plain, law.learner, ctrl._p, h_euler, tau)(mode, law._slot, z, ctrl._z_next, True)
    except BaseException:
        law.restore_segment(saved)
        raise
    if code < 0 or code & 4:
        law.restore_segment(saved)
        return PYTHON
    return Outcome(code, None, lambda: law.restore_segment(saved), mode, z)


def _law_step(ctrl: Any, kernel: LawKernel, fresh: float, h_euler: float, q: FloatArray,  # noqa: ANN401
              v: FloatArray, measured: bool, a: FloatArray, qd: FloatArray, vd: FloatArray, ad: FloatArray,
              tau: FloatArray) -> Start:
    """The kernel's step of the law alone at this sample, in a mode and slot from z into z_out, adapting or not."""
    law, may_adapt = ctrl.law, fresh <= ctrl._gap

    def plain(mode: int, slot: int, z: FloatArray, z_out: FloatArray, adapting: bool) -> int:
        return kernel.step(mode, slot, fresh, h_euler, q, v, measured, a, ctrl._v_prev, ctrl._q_prev, qd, vd, ad, z,
                           law._ref, ctrl.limit, ctrl._limited, may_adapt, adapting, tau, z_out)

    return plain


def _fresh_start(plain: Start, learner: Learner, p: int, h_euler: float, tau: FloatArray) -> Start:
    """A new segment's first step: the learner restarted (ρ = ρ_c = 0), the law alone, z's tail by Euler."""

    def start(mode: int, slot: int, z: FloatArray, z_out: FloatArray, adapting: bool) -> int:
        out = plain(mode, slot, z[:p], z_out[:p], adapting)
        if out >= 0 and out & 2:  # (adapted: not clipped, so ``tau`` is the law's own torque)
            z_out[p:] = z[p:] + h_euler * learner.tail_rate(z[p:], tau)
        return out

    return start


def _roots(law: Any, theta: FloatArray) -> tuple[FloatArray, FloatArray]:  # noqa: ANN401
    """``law.metric_roots(theta)`` (a reload's first stage), compiled where the core takes it."""
    gains = np.ascontiguousarray(law._body_gain[law._slot, law._inertial][::10]) if law._logdet else np.zeros(0)
    out = native.metric_roots(theta, law._gamma_active, gains)
    return law.metric_roots(theta) if out is None else out


Again = Callable[[bool, FloatArray], int]  # the step again, adapting or not, from z
Start = Callable[[int, int, FloatArray, FloatArray, bool], int]


def _detected(
    ctrl: Any, code: int, pieces: tuple[FloatArray, FloatArray], q: FloatArray, v: FloatArray,  # noqa: ANN401
    fresh: float, applied: tuple[FloatArray, FloatArray], learnt: Callable[[], None] | None, hint: str | None,
    again: Again, start: Start,
) -> Outcome:
    """The detector's step after a compiled one (``pieces``: the regressors at the step's state; ``applied``: the
    torque at the start and end of the step, ``RealtimeController._applied``; ``learnt``: the learner's commit):
    ``step``'s outcome. Where its decision changes the mode or the trust, the step is taken again (``again`` with the
    new trust, from the estimate z goes back to where a settling mode settles; ``start`` a new mode's first step)
    after the switch."""
    law = ctrl.law
    detector = law.detector
    tau0, tau1 = applied
    torque = tau0 if tau0 is tau1 else 0.5 * (tau0 + tau1)
    z_before = ctrl._z
    saved = detector.snapshot()
    kernel = compiled_detector(detector)
    estimates = law._mode_estimates(z_before)
    chosen = (detector.observe(q, v, fresh, torque, estimates, hint, pieces) if kernel is None
              else kernel.observe(detector, q, v, fresh, torque, estimates, hint, pieces, python=False))
    if chosen < 0:  # the compiled detector leaves the decision to Python's, on the same state
        try:
            chosen = detector.observe(q, v, fresh, torque, estimates, hint, pieces)
        except Exception:  # noqa: BLE001  (the step is Python's, which says what is wrong)
            detector.restore(saved)
            return PYTHON
    if _unchanged(law, chosen):

        def commit() -> None:  # BankLaw.observe's, after the detector's step
            if learnt is not None:
                learnt()
            if law._recording:
                law._trusted = z_before[: ctrl._p].copy()

        return Outcome(code, commit, lambda: detector.restore(saved), law.mode)
    return _decided(ctrl, chosen, q, v, saved, learnt, again, start)


def _unchanged(law: Any, mode: int) -> bool:  # noqa: ANN401
    """Whether ``law.decided(mode, ...)`` after its detector's step leaves the mode, the adaptation, the recording
    and z as they are (a settling mode's provisional adaptation ends with z back to the estimate switched to)."""
    if mode != law.mode:
        return False
    detector = law.detector
    if law._provisional is not None:  # (it adapts from dwell on)
        return bool(detector.settling and law._adapting == (detector.since >= detector.settings.dwell))
    return bool(detector.trusts == law._adapting)


def _decided(
    ctrl: Any, chosen: int, q: FloatArray, v: FloatArray, saved: object,  # noqa: ANN401
    learnt: Callable[[], None] | None, again: Again, start: Start,
) -> Outcome:
    """A detector's decision that switches to ``chosen`` or changes the trust (``saved``: the detector before its
    step): the learner's commit and the switch now (``BankLaw.decided``, in Python's order), then the step again."""
    law, detector = ctrl.law, ctrl.law.detector
    segment = law.segment_state()

    def undo() -> None:
        law.restore_segment(segment)
        detector.restore(saved)

    try:
        if learnt is not None:
            learnt()  # Learner.observe's, in the mode it leaves (its offers while it was trusted)
        z = ctrl._z.copy()
        settled = chosen == law.mode and law._provisional is not None and not detector.settling  # z goes back
        if law.decided(chosen, q, v, z):
            code = start(law.mode, law._slot, z, ctrl._z_next, law._adapting)
        else:
            code = again(law._adapting, z)
            z = z if settled else None
    except BaseException:
        undo()
        raise
    if code < 0 or code & 4:
        undo()
        return PYTHON
    return Outcome(code, None, undo, law.mode, z)


@contextmanager
def undone_on_error(undo: Callable[[], None] | None) -> Iterator[None]:
    """Run ``undo`` (a detector's step) if the block raises, then raise."""
    try:
        yield
    except BaseException:
        if undo is not None:
            undo()
        raise
