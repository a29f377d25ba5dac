"""Detection's slots: a mode learnt after another keeps adapting, and where a new payload's slot starts (slow; their
own file, so that the test workers share them out)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.simulation.sampled import simulate_sampled
from piecewise_adaptive.studies import detection


def _adapting_fraction(law: str, duration: float, window: tuple[float, float]) -> float:
    """The fraction of control samples in ``window`` [s] at which the detecting law adapted its slot."""
    sc = detection.scenario_for("ur5", law, "detected", duration)  # type: ignore[arg-type]
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    flags: list[bool] = []
    observe = ctrl.observe

    def recorded(*args: object, **kwargs: object) -> bool:
        out = observe(*args, **kwargs)  # type: ignore[arg-type]
        flags.append(ctrl._adapting)
        return out

    ctrl.observe = recorded  # type: ignore[method-assign]
    simulate_sampled(sc.modes, sc.schedule, sc.reference, ctrl, sc.q0, sc.v0, sc.simulation)
    t = (np.arange(len(flags)) + 1) / sc.simulation.control_rate
    inside = (t >= window[0]) & (t < window[1])
    return float(np.mean(np.array(flags)[inside]))


@pytest.mark.slow
def test_a_mode_learnt_after_another_keeps_adapting() -> None:
    """The carrying mode, taken up at 8.1 s, becomes a candidate at 10.1 s. With one noise floor for all modes, set
    by the empty mode learnt to 1.8e-5, its index was 10–100× that. It was then distrusted, stopped adapting, and
    never improved: 5 % of the samples in 10–12 s adapted, 0 % in 12–16 s. Each mode is now judged against its
    own floor: measured 100 % in 10.5–12 s (bound 90 %)."""
    assert _adapting_fraction("slotine_li_bank", 12.0, (10.5, 12.0)) >= 0.9


@pytest.mark.slow
def test_a_new_payload_starts_from_the_closest_learnt_mode_if_asked() -> None:
    """The payload of 8 s is taken up at 8.105 s; with new_from = "closest" its slot starts from the empty slot's
    estimate at that instant, not from its own initial estimate (0.8 θ* of the part, the default "prior"; measured
    first-visit RMS 62 mrad against 18.8: the empty model lacks the 2 kg part)."""
    new_from = "closest"
    sc = detection.scenario_for("ur5", "mode_bank", "detected", 8.3)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, detection=dataclasses.replace(sc.controller.detection, new_from=new_from)))
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    starts: list[tuple[int, np.ndarray, np.ndarray]] = []
    begin = ctrl.begin_segment

    def recorded(mode: int, start: np.ndarray | None = None) -> np.ndarray:
        z = begin(mode, start)
        starts.append((mode, z[: ctrl.bank.n_parameters].copy(), ctrl.bank.estimates.copy()))
        return z

    ctrl.begin_segment = recorded  # type: ignore[method-assign]
    prior = ctrl.bank.estimates[1].copy()
    simulate_sampled(sc.modes, sc.schedule, sc.reference, ctrl, sc.q0, sc.v0, sc.simulation)
    taken = [(theta, bank) for mode, theta, bank in starts if mode == 1]
    assert len(taken) == 1  # detected once, never told (the sampled loop tells only the first mode)
    theta, bank = taken[0]
    assert np.array_equal(theta, bank[0])
    assert not np.array_equal(prior, bank[0])  # the two starts differ, so the test can tell them apart
