"""The controller contract: a LoopState refilled without copies, whose version tells a law when it is stale."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import shortened

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.base import Trace


def test_loop_state_refers_and_counts() -> None:
    state = pa.LoopState(3)
    assert np.all(np.isnan(state.a))
    q, v, qd, vd, ad = np.ones((5, 3))
    before = state.version
    assert state.set(0.5, q, v, qd, vd, ad) is state
    assert state.version == before + 1
    assert state.q is q  # referenced, not copied
    assert state.a_des is ad
    q[:] = 2.0
    assert np.array_equal(state.error, np.ones(3))
    state.set(0.6, q, v, qd, vd, ad)
    assert state.version == before + 2


class _Constant(pa.Controller):
    kind = "constant"

    def torque(self, state: pa.LoopState, z: np.ndarray) -> np.ndarray:
        return np.full(state.q.shape, 1.0)

    def lyapunov(self, state: pa.LoopState, z: np.ndarray, theta_true: np.ndarray) -> float:
        return 0.0


def test_default_hooks_of_a_law_without_estimates() -> None:
    law = _Constant()
    assert law.begin_segment(2).shape == (0,)
    saved = law.segment_state()
    law.begin_segment(1)
    law.restore_segment(saved)
    assert law.mode == 2
    assert law.estimate_shape == (0, 0)
    assert law.state_derivative(pa.LoopState(2), np.zeros(0)).shape == (0,)
    assert not law.reads_acceleration


@pytest.mark.parametrize(("scenario", "kind", "consistency"), [
    ("ur5_payload_cycle", "mode_bank", "logdet"), ("ur5_payload_cycle", "computed_torque", "logdet"),
    ("ur5_payload_cycle", "slotine_li_bank", "logdet"), ("ur5_payload_cycle", "slotine_li", "logdet"),
    ("thesis_case1_adaptive", "mode_bank", "none"), ("thesis_case1_adaptive", "slotine_li", "none"),
    ("ur5_payload_cycle", "nominal", "none"), ("thesis_case1_adaptive", "passivity_nominal", "none"),
])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_the_batched_lyapunov_function_equals_the_one_sample_at_a_time(scenario: str, kind: str,
                                                                       consistency: str) -> None:
    """Each law's batched V over a run (what Result.V holds) equals its ``lyapunov`` evaluated sample by sample
    (eᵀPe or ½sᵀDs, plus Σ θ̃ᵀΓ⁻¹θ̃ or the Bregman term) with the bank as it was at that sample: two codes, one V.
    Without a bank, the loop is the base class's own ``lyapunov_many``."""
    sc = shortened(scenario, period=0.25, duration=0.6, kind=kind, consistency=consistency)
    law = sc.build_controller()
    result = sc.run(controller=law)
    trace = Trace(result.t, result.q, result.v, result.q_des, result.v_des, result.mode, result.theta_hat)
    batched = law.lyapunov_many(trace, result.theta_true)
    assert np.array_equal(batched, result.V)
    bank = getattr(law, "bank", None)
    if bank is None or bank.n_slots == 1:
        one_by_one = pa.Controller.lyapunov_many(law, trace, result.theta_true)
    else:  # the bank's other slots as logged at each sample (the base loop would see the bank's final state)
        state, slots, out = pa.LoopState(sc.robot.nv), law.slot_of_mode(), []
        for k in range(len(result.t)):
            bank.estimates[:] = result.theta_hat[k]
            law.begin_segment(int(result.mode[k]))  # the active mode and its slot
            out.append(law.lyapunov(state.set(float(result.t[k]), result.q[k], result.v[k], result.q_des[k],
                                              result.v_des[k], np.zeros(sc.robot.nv)),
                                    result.theta_hat[k, slots[law.mode]], result.theta_true))
        one_by_one = np.array(out)
    assert np.allclose(one_by_one, batched, rtol=1e-9, atol=1e-12 * np.abs(batched).max())
    assert np.unique(batched).size > len(batched) // 2  # V moves: the check is not vacuous
    assert len(set(result.mode.tolist())) == 2  # and both modes (both slots) are in it


class _Recorder(_Constant):
    """Records what the loop over samples hands its ``lyapunov``."""

    def __init__(self) -> None:
        self.seen: list[tuple[int, float, int, np.ndarray]] = []

    def lyapunov(self, state: pa.LoopState, z: np.ndarray, theta_true: np.ndarray) -> float:
        self.seen.append((self.mode, state.t, z.size, state.a_des.copy()))
        return float(state.t)


def test_a_law_of_ones_own_gets_the_default_rate_no_estimates_and_each_samples_state() -> None:
    """The hooks a law without estimates need not write: no rate for the step check to resolve, nothing logged;
    the loop over samples hands its ``lyapunov`` each sample's mode and time, an empty z and a zero q̈_d."""
    law = _Recorder()
    assert law.fastest_rate(0, np.eye(2)) == (0.0, "")
    assert law.estimates(np.zeros(0)).shape == (0, 0)
    t = np.array([0.0, 0.25, 0.5])
    q = np.arange(6.0).reshape(3, 2)
    trace = Trace(t, q, q + 1.0, q + 2.0, q + 3.0, np.array([0, 1, 0]), np.zeros((3, 0, 0)))  # estimate_shape (0, 0)
    assert law.lyapunov_many(trace, np.zeros((2, 0))).tolist() == t.tolist()
    assert [(m, time, size) for m, time, size, _ in law.seen] == [(0, 0.0, 0), (1, 0.25, 0), (0, 0.5, 0)]
    assert all(np.array_equal(a_des, np.zeros(2)) for *_, a_des in law.seen)


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_the_base_loop_over_samples_reads_each_samples_mode_slot(kind: str) -> None:
    """Controller.lyapunov_many (the loop a law without a batched V gets) on a two-slot bank, over a trace whose
    logged estimates are the bank's: each sample's z is its mode's slot, so it equals the law's batched V."""
    sc = shortened("ur5_payload_cycle", period=0.25, duration=0.6, kind=kind, consistency="logdet")
    law = sc.build_controller()
    assert isinstance(law, pa.BankLaw)
    rng = np.random.default_rng(5)
    law.bank.estimates[:] *= rng.uniform(0.9, 1.1, law.bank.estimates.shape[0])[:, None]
    samples, n = 8, sc.robot.nv
    q, v, q_des, v_des = rng.uniform(-1.0, 1.0, (4, samples, n))
    modes = np.array([0, 1, 1, 0, 1, 0, 0, 1])
    trace = Trace(np.linspace(0.0, 0.7, samples), q, v, q_des, v_des, modes,
                  np.broadcast_to(law.bank.estimates, (samples, *law.bank.estimates.shape)).copy())
    theta_true = np.array([m.robot.parameters() for m in sc.modes])
    batched = law.lyapunov_many(trace, theta_true)
    np.testing.assert_allclose(pa.Controller.lyapunov_many(law, trace, theta_true), batched, rtol=1e-10)
    assert np.unique(batched).size == samples


class _OneSlot(_Constant):
    """A law of one's own with one estimate slot and no bank: V reads z, so the slot it is handed shows."""

    n_state = 3

    @property
    def estimate_shape(self) -> tuple[int, int]:
        return (1, 3)

    def lyapunov(self, state: pa.LoopState, z: np.ndarray, theta_true: np.ndarray) -> float:
        return float(z @ np.array([1.0, 10.0, 100.0]))


def test_a_law_without_a_bank_learns_nothing_and_reads_its_one_slot_by_an_integer_index() -> None:
    """The defaults a law of one's own inherits: ``observe`` reports no change (nothing learnt, z untouched, so a
    continuous loop may reuse f(x_new)) whatever it is handed; ``slot_of_mode`` is the integer index 0, which
    the base loop over samples and ``Trace.active`` index the logged estimates with: each sample's V is that of
    its own logged estimate, θ̂ = (k, 2k, 3k) at sample k, computed here as k·(1 + 20 + 300)."""
    law = _OneSlot()
    z = np.array([1.0, 2.0, 3.0])
    for rest in ((), ((0.5, None), np.ones(2), None), ((0.5, np.ones(4)), np.ones(2), "closed")):
        assert law.observe(np.zeros(2), np.ones(2), z, 1e-3, *rest) is False
    assert z.tolist() == [1.0, 2.0, 3.0]
    slots = law.slot_of_mode()
    assert slots.dtype.kind == "i"
    assert slots.tolist() == [0]
    samples = 4
    t = np.linspace(0.0, 0.3, samples)
    q = np.zeros((samples, 2))
    estimates = (np.arange(samples, dtype=float)[:, None] * np.array([1.0, 2.0, 3.0]))[:, None, :]
    trace = Trace(t, q, q, q, q, np.zeros(samples, dtype=np.int64), estimates)
    assert np.array_equal(trace.active(slots), estimates[:, 0])
    assert law.lyapunov_many(trace, np.zeros((1, 3))).tolist() == [321.0 * k for k in range(samples)]


def test_a_law_without_a_bank_has_its_one_slot_in_every_mode() -> None:
    """A law of one's own with estimates and no bank, in a run of several modes: its one slot is every mode's (the
    result's torques raised IndexError: ``Trace.active`` indexed the one-entry ``slot_of_mode`` by mode)."""
    law = _OneSlot()
    samples = 5
    t = np.linspace(0.0, 0.4, samples)
    q = np.zeros((samples, 2))
    estimates = (np.arange(samples, dtype=float)[:, None] * np.array([1.0, 2.0, 3.0]))[:, None, :]
    trace = Trace(t, q, q, q, q, np.array([0, 1, 2, 1, 0]), estimates)
    assert np.array_equal(trace.active(law.slot_of_mode()), estimates[:, 0])
    assert law.lyapunov_many(trace, np.zeros((3, 3))).tolist() == [321.0 * k for k in range(samples)]


def test_a_fresh_loop_state_is_at_rest_at_the_origin() -> None:
    """Before its first ``set`` a LoopState of n joints is t = 0 with q, q̇, q_d, q̇_d, q̈_d all n zeros (so its error
    is n zeros) and q̈ NaN, at version 0."""
    state = pa.LoopState(4)
    assert state.t == 0.0
    assert state.version == 0
    for value in (state.q, state.v, state.q_des, state.v_des, state.a_des, state.error):
        assert isinstance(value, np.ndarray)
        assert value.shape == (4,)
        assert not value.any()
    assert np.all(np.isnan(state.a))
