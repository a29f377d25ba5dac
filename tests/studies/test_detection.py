"""The detection study: one run reduced to its figures, its figure, the report; and the floors on the UR5 cycle."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.simulation.sampled import simulate_sampled
from piecewise_adaptive.studies import detection


@pytest.mark.slow
def test_a_new_payload_is_taken_up_and_the_report_says_so(tmp_path: Path) -> None:
    """9 s of the UR5 cycle: the first mode told, the payload at 8 s never seen: measured 105 ms until the
    unexplained residual hands the payload to the unused slot (bound 150 ms), no false switch."""
    run = detection.run_one("ur5", "mode_bank", "detected", tmp_path, duration=9.0)
    assert run.stopped is None
    assert [v[0] for v in run.visits] == ["empty", "carrying"]
    assert run.visits[0][2] == 0.0
    assert 0.0 < run.visits[1][2] <= 0.15
    assert run.false_switches == 0
    assert run.figure is not None
    assert (tmp_path / run.figure).stat().st_size > 10_000
    text = detection.render([run], 1.0, Path("figs"))
    row = next(line for line in text.splitlines() if line.startswith("| mode_bank | detected |"))
    assert f"{1e3 * run.visits[1][2]:.0f}" in row.split("|")[4]
    assert "figs/detection_mode_bank.png" in text


@pytest.mark.slow
@pytest.mark.parametrize(("case", "law"), [("ur5", "mode_bank"), ("ur5_noise", "slotine_li_bank")])
def test_detection_floors_on_the_ur5_cycle(case: str, law: str) -> None:
    """The issue's floors on 40 s of the cycle (the study runs 80 s): from each mode's 2nd visit on, a delay ≤ 100
    ms after every switch; no false switch, with the noise of q 1e-4 rad and q̇ 1e-3 rad/s. Measured (40 s): 5–15 ms
    (mode_bank, clean), 10–15 ms (slotine_li_bank, noisy), no false switch (35–65 ms with the detection filter's
    earlier 40 1/s); bound the issue's 100 ms and 2× the slowest."""
    run = detection.run_one(case, law, "detected", None, duration=40.0)  # type: ignore[arg-type]
    assert run.stopped is None
    later = [v[2] for v in run.visits[2:]]
    assert len(later) == 3
    assert max(later) <= 0.03
    assert run.false_switches == 0
    assert np.isfinite(later).all()


def test_every_case_builds_a_sampled_scenario_with_the_hint_it_says() -> None:
    for case in detection.CASES:
        told = detection.scenario_for(case, "slotine_li_bank", "told", duration=0.1)
        hinted = detection.scenario_for(case, "slotine_li_bank", "detected + hint", duration=0.1)
        assert told.simulation.control == hinted.simulation.control == "sampled"
        assert not told.controller.detection.enabled
        assert hinted.controller.detection.give_hint
        assert hinted.controller.detection.hint_of(hinted.mode_names[0]) == "open"
        assert hinted.controller.detection.hint_of(hinted.mode_names[1]) == "closed"
    assert detection.scenario_for("ur5_noise", "mode_bank", "told").simulation.position_noise == 1e-4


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
@pytest.mark.parametrize("new_from", ["prior", "closest"])
def test_a_new_payload_starts_from_its_prior_or_from_the_closest_learnt_mode(new_from: str) -> None:
    """The payload of 8 s is taken up at 8.105 s; its slot starts from its own initial estimate (0.8 θ* of the part,
    as a told mode does) or, with new_from = "closest", from the empty slot's estimate at that instant (measured
    first-visit RMS 62 mrad against 18.8: the empty model lacks the 2 kg part)."""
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
    expected = prior if new_from == "prior" else bank[0]
    assert np.array_equal(theta, expected)
    assert not np.array_equal(prior, bank[0])  # the two starts differ, so the test can tell them apart
