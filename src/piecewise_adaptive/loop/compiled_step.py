"""The realtime step on the compiled core: one call for a told mode's step, with the learner or without.

``RealtimeController.step`` runs a told mode's step here when its law has a compiled kernel (``native.law_kernel``),
or one with the learner (``native.learning_kernel``: filter, composite gain, torque and update, composite or
concurrent learning, in one call); a stack row is offered after it and a reload started, as Learner.observe does
(every 1/a and 5/a seconds), and a reload's stages run before it. A step the kernel refuses is redone in Python.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.learning import RELOAD

if TYPE_CHECKING:
    from piecewise_adaptive import native
    from piecewise_adaptive.controllers.learning import Learner


def step(
    ctrl: Any, kernel: native.LawKernel, learns: bool, mode: int, slot: int, t: float, fresh: float,  # noqa: ANN401
    h_euler: float, q: FloatArray, v: FloatArray, measured: bool, a: FloatArray, qd: FloatArray, vd: FloatArray,
    ad: FloatArray, tau_meas: FloatArray | None, tau: FloatArray,
) -> tuple[int, Callable[[], None] | None]:
    """``ctrl``'s compiled step at t [s], ``fresh`` [s] after the last fresh sample, the update's Euler step
    ``h_euler`` [s]: (its code, saturated | adapted << 1 | repeated << 2, and the learner's commit to run once the step
    commits), or (-1, None) where the step is Python's. The torque goes into ``tau`` [N·m], the new state into
    ``ctrl._z_next``."""
    if not learns:
        return kernel.step(mode, slot, fresh, h_euler, q, v, measured, a, ctrl._v_prev, ctrl._q_prev, qd, vd, ad,
                           ctrl._z, ctrl.law._ref, ctrl.limit, ctrl._limited,
                           fresh <= ctrl._gap, tau, ctrl._z_next), None
    law = ctrl.law
    learner: Learner = law.learner
    bandwidth = learner.settings.bandwidth
    # a reload under way: its next stage first, as Learner.observe does, on the side until the step commits
    staged = None if learner.pending is None else learner.next_stage(law.metric_roots)
    a_matrix, b_vector, rho_c = (learner.a_matrix, learner.b_vector, learner.rho_c) if staged is None else staged[1:4]
    flt = learner.filter
    p1, p2, l1, l2, t1, t2 = flt.states
    mom0, rest0 = flt.last
    n, p = ctrl.n, ctrl._p
    block, vectors = np.empty((7 * n, p)), np.empty(3 * n)
    tau0, tau1 = ctrl._applied(tau_meas, t)
    z_before = ctrl._z  # the estimate a reload starts at (observe's z): intact until the next step writes it
    code, rho, peak = kernel.learn_step(
        mode, slot, fresh, h_euler, q, v, measured, a, ctrl._v_prev, ctrl._q_prev, qd, vd, ad, ctrl._z,
        law._ref, ctrl.limit, ctrl._limited,
        fresh <= ctrl._gap, tau0, tau1, p1, p2, l1, l2, t1, t2, mom0, rest0, learner.peak, a_matrix, b_vector, rho_c,
        block, vectors, tau, ctrl._z_next)
    if code < 0 or code & 4:  # failed (Python redoes it whole), or a repeated sample: not observed, the stage waits
        return code, None

    def commit() -> None:  # TorqueFilter.step's and Learner.observe's state, replaced as they replace it
        if staged is not None:
            learner.apply_stage(staged)
        rows = block.reshape(7, n, p)
        flt.states = (rows[0], rows[1], rows[2], rows[3], vectors[:n], vectors[n : 2 * n])
        flt.last = (rows[4], rows[5])
        flt.phi, flt.y = rows[6], vectors[2 * n :]
        learner.rho, learner.peak = rho, peak
        if learner.concurrent:  # as Learner.observe: the offer changes the stack, not this step's A_w
            learner.since += fresh
            learner.loaded += fresh
            if learner.since >= 1.0 / bandwidth:
                learner.since = 0.0
                if law._adapting:
                    learner.offer()
            if learner.stale and learner.loaded >= RELOAD / bandwidth:
                learner.begin_reload(z_before)

    return code, commit
