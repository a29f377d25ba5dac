"""The detection study: one run reduced to its figures, its figure, the report; and the floors on the UR5 cycle."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.studies import detection


@pytest.mark.slow
def test_a_new_payload_is_taken_up_and_the_report_says_so(tmp_path: Path) -> None:
    """9 s of the UR5 cycle: the first mode told, the payload at 8 s never seen: its declared mode's prior predicts
    it better than the learnt empty model, and wins the sequential test in 4 ms (measured; bound 5× that, and at
    least the two steps the test's cap needs), no false switch."""
    run = detection.run_one("ur5", "mode_bank", "detected", tmp_path, duration=9.0)
    assert run.stopped is None
    assert [v[0] for v in run.visits] == ["empty", "carrying"]
    assert run.visits[0][2] == 0.0
    assert 0.002 - 1e-9 <= run.visits[1][2] <= 0.02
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
    """The issue's floors on 32 s of the cycle (each mode's 2nd visit; the study runs 80 s, and 40 s here put the whole
    suite past 5 minutes): from each mode's 2nd visit on, every switch found within two control periods with clean
    measurements and within 15 ms with the noise of q 1e-4 rad and q̇ 1e-3 rad/s; no false switch. Measured (80 s):
    2 ms at every return (clean: the two steps the sequential test's cap allows, each step's evidence far above
    it), 2–5 ms (slotine_li_bank, noisy); the clean bound is that arithmetic, the noisy one the issue's 15 ms."""
    run = detection.run_one(case, law, "detected", None, duration=32.0)  # type: ignore[arg-type]
    assert run.stopped is None
    later = [v[2] for v in run.visits[2:]]
    assert len(later) == 2
    assert max(later) <= (0.002 + 1e-9 if case == "ur5" else 0.015)
    assert run.false_switches == 0
    assert np.isfinite(later).all()


@pytest.mark.slow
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


def test_the_unseen_payload_case_and_its_validation_line() -> None:
    """The payload never seen before comes at 40 s and 64 s; the report lists each visit's validation error."""
    sc = detection.scenario_for("ur5_unseen", "mode_bank", "detected")
    assert sc.mode_names == ["empty", "carrying", "unseen"]
    assert [m.declared for m in sc.modes] == [True, True, False]  # the detecting controller is not told it
    segments = sc.schedule.segments(80.0)
    assert [s.start for s in segments if s.mode == "unseen"] == [40.0, 64.0]
    assert sc.controller.detection.new_slots == 1
    assert sc.controller.detection.new_from == "prior"  # the created slot starts from the closest model anyway
    told = detection.scenario_for("ur5_unseen", "mode_bank", "told")
    assert [m.declared for m in told.modes] == [True, True, True]
    assert told.controller.detection.new_slots == 0
    run = detection.DetectionRun("ur5_unseen", "mode_bank", "detected", [("empty", 1e-3, 0.0, 0.0),
                                 ("unseen", 2e-3, 0.1, 0.1)], 0, None, None, (0.0023, 0.0079))
    text = detection.render([run], 1.0, Path("figures"))
    assert "Validation error [%] of the visited slot at the end of each visit (empty → unseen):" in text
    assert "- mode_bank, detected: 0.23 → 0.79" in text


@pytest.mark.slow
def test_a_first_visit_is_found_by_the_first_prior_that_wins_on_our_light_wrist_arm() -> None:
    """Our own 4-joint light-wrist arm, priors at 0.8 of the truth, clean: the part's first visit is found within 20
    control periods (measured 2) and no wrong mode is used. A 2 kg box's prior fitted the 1 kg part's first two steps
    better than the part's own, so ranking tied priors by those steps took the box, taught its slot the part and the
    run failed (the part never found, 1.2 rad in the box's visit); of priors that win at once the first declared is
    taken."""
    toml = Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm4_light_wrist.toml"
    sc = detection.detecting(pa.load_scenario(toml), "detected").replace(duration=6.5)
    result = sc.run()
    visits = result.visits()
    assert [v.mode for v in visits] == ["empty", "part", "tool"]
    assert visits[1].detection_delay <= 0.02
    assert visits[1].wrong_time <= 0.02
    changes = result.mode_used[np.flatnonzero(np.diff(result.mode_used)) + 1]
    assert set(changes.tolist()) <= {1, 2}  # the part, then the tool: the box (3) never taken


@pytest.mark.slow
def test_coulomb_friction_in_plant_and_model_causes_no_false_switch() -> None:
    """Issue 36's Coulomb case, clean: our own 4-joint arm with viscous and Coulomb friction in plant and model
    (benchmarks/detection_own_arm/arm4_coulomb.toml, its joints sticking at reversals), slotine_li_bank with detection
    and concurrent learning, 14.5 s: empty, part, tool, box, then empty again. Measured (and over 80 s): every return
    found in 2 ms (2 control periods, the floor), no wrong mode used after the last new payload was found (the box's
    first visit uses the part for 53 ms before its slot is created). Bounds: 2 periods; from 9.1 s on (the box found)
    no sample in a wrong mode but the return's two periods.
    mode_bank fails this (63-105 switches in 36 s): its friction estimate is biased (docs: learning, "Coulomb
    friction")."""
    toml = Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm4_coulomb.toml"
    sc = pa.load_scenario(toml)
    settings = dataclasses.replace(sc.controller, kind="slotine_li_bank", learning="concurrent",
                                   detection=Detection(enabled=True))
    result = dataclasses.replace(sc, controller=settings).replace(duration=14.5).run()
    visits = result.visits()
    assert [v.mode for v in visits] == ["empty", "part", "tool", "box", "empty"]
    assert visits[-1].detection_delay <= 2e-3 + 1e-9
    assert visits[-1].wrong_time <= 2e-3 + 1e-9
    after = result.t >= 9.1
    wrong = result.mode_used[after] != result.found_as[result.mode[after]]
    assert np.count_nonzero(wrong) * (result.t[1] - result.t[0]) <= 2e-3 + 1e-9


@pytest.mark.slow
@pytest.mark.mutation
def test_velocity_noise_on_a_light_wrist_does_not_make_the_lighter_model_win() -> None:
    """Our own 4-joint arm with a 0.25 kg wrist and three payloads (3 s visits), the study's noise (q 1e-4 rad, q̇
    1e-3 rad/s), 18 s: velocity noise enters each model's residual scaled by its own inertia, and a lighter model won
    on noise alone until the candidates were carried into the mode in use's noise (``change_test.carried``): 8 false
    switches before, 1 now (the box's first visit taken for the part 53 ms before it is found, as clean); the returns
    found in 2 ms (measured; bound 15 ms, the issue's)."""
    sc = pa.load_scenario(Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm4_light_wrist.toml")
    sc = detection.detecting(sc, "detected", noise=True, learning="concurrent").replace(duration=18.0)
    result = sc.run()
    switches = np.count_nonzero(np.diff(result.mode_used)) - np.count_nonzero(np.diff(result.mode))
    assert switches <= 2
    visits = result.visits()
    assert [v.mode for v in visits[4:]] == ["empty", "part"]
    assert max(v.detection_delay for v in visits[4:]) <= 0.015


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize("core", ["python", "native"])
def test_a_heavy_return_first_taken_for_a_lighter_mode_is_left_within_the_dwell(core: str) -> None:
    """An independent check's own 6-joint arm (0.3 kg last link; 2.0, 0.9 and 0.25 kg payloads, 3 s visits), the
    study's noise, ``slotine_li_bank``, 15.5 s: the heavy payload's return at 15 s is first taken for the medium one,
    whose evidence against the empty mode grew the steadier. Within the dwell (50 ms) a switch between learnt modes is
    now taken on the raw channel's evidence (the filtered one still remembers the samples before the switch): found in
    15 ms (measured), 60 ms before. Bound: 30 ms."""
    sc = pa.load_scenario(Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm6.toml")
    sc = detection.detecting(sc, "detected", noise=True, law="slotine_li_bank").replace(duration=15.5)
    with native.using(core):  # (the Python reference and the compiled core: the same rule)
        visits = sc.run().visits()
    assert [(v.mode, v.number) for v in visits[4:]] == [("empty", 2), ("heavy", 2)]
    assert visits[-1].detection_delay <= 0.03
    assert visits[-1].wrong_time <= 0.03


@pytest.mark.slow
@pytest.mark.parametrize("core", ["python", "native"])
def test_within_the_dwell_two_wrong_models_do_not_alternate(core: str) -> None:
    """The UR5 cycle to 40.4 s, the payload never seen before from 40 s: neither learnt model explains it, and until
    its slot is created (118 ms, measured) the raw channel's evidence against whichever is in use grows for the
    other. The switch within the dwell may not go back to the mode the last one left: 1 false switch (measured),
    19 when it could (empty and carrying alternating every 2 ms). Bound: 2."""
    sc = detection.scenario_for("ur5_unseen", "mode_bank", "detected", duration=40.4)
    with native.using(core):  # (sc.run, not run_one: a detector whose observe is wrapped runs in Python)
        result = sc.run()
    assert [v.mode for v in result.visits()][-2:] == ["empty", "unseen"]
    assert np.count_nonzero(np.diff(result.mode_used)) - np.count_nonzero(np.diff(result.mode)) <= 2


@pytest.mark.slow
def test_clean_slotine_li_returns_on_the_ur5_cycle_are_within_the_floor_of_the_two_period_oracle() -> None:
    """Issue 36's clean floor: the UR5 cycle, ``slotine_li_bank``, 20 s (its first return, to the empty mode at
    16 s): RMS within 1.5× of the told bank told two control periods late. Measured: 0.078 against 0.059 mrad
    (1.32×); 0.103 (1.74×) while a learnt mode switched to did not adapt until it settled."""
    told = detection.scenario_for("ur5", "slotine_li_bank", "told", duration=20.0)
    oracle = detection.told_late(told, 2e-3).visits()
    visits = detection.scenario_for("ur5", "slotine_li_bank", "detected", duration=20.0).run().visits()
    assert [v.mode for v in visits] == [v.mode for v in oracle] == ["empty", "carrying", "empty"]
    assert visits[2].detection_delay <= 2e-3 + 1e-9
    assert visits[2].rms_error <= 1.5 * oracle[2].rms_error, (visits[2].rms_error, oracle[2].rms_error)


@pytest.mark.slow
def test_clean_returns_on_an_independent_checks_7_joint_arm_take_two_periods() -> None:
    """An independent check's own 7-joint arm (0.3 kg last link; 1.0, 2.8 and 0.25 kg payloads in that order, 3 s
    visits), clean, ``mode_bank``, 21.5 s: every return found in 2 control periods (measured; the cap's floor), one
    extra switch, the light payload's first visit served by the empty slot for 140 ms before its prior wins. Bound:
    2 periods, 2 extra switches. (With the study's noise this arm fails: docs, detection, "What is not reached
    yet".)"""
    sc = pa.load_scenario(Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm7_B.toml")
    result = detection.detecting(sc, "detected").replace(duration=21.5).run()
    visits = result.visits()
    assert [v.mode for v in visits] == ["empty", "medium", "heavy", "light"] * 2
    assert all(v.detection_delay <= 2e-3 + 1e-9 and v.wrong_time <= 2e-3 + 1e-9 for v in visits[4:])
    assert np.count_nonzero(np.diff(result.mode_used)) - np.count_nonzero(np.diff(result.mode)) <= 2


def _transferred(sc: pa.Scenario) -> pa.Scenario:
    """``sc`` with ``[detection] new_from = "transferred"``."""
    detection_settings = dataclasses.replace(sc.controller.detection, new_from="transferred")
    return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=detection_settings))


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["arm6", "arm7_A"])
def test_transferred_priors_find_every_first_visit_on_two_independent_checks_arms(arm: str) -> None:
    """Two independent checks' own arms (6 and 7 joints, 0.3 kg last links; heavy, light and medium payloads in 3 s
    visits), clean, ``mode_bank``, 12 s: with new_from = "transferred" a declared mode never used is tested as the
    learnt arm plus its declared payload, and every first visit is found within 52 ms (measured: heavy and
    medium 2 ms, light 52 ms; RMS at most 28 mrad). With "prior" (0.8 of the whole model: wrong at the light wrist)
    the light and medium slots were swapped, 2899 ms on a wrong slot, up to 527 mrad. Bound: 60 ms on a wrong
    slot."""
    sc = pa.load_scenario(Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / f"{arm}.toml")
    visits = _transferred(detection.detecting(sc, "detected")).replace(duration=12.0).run().visits()
    assert [v.mode for v in visits] == ["empty", "heavy", "light", "medium"]
    assert all(v.wrong_time <= 0.06 for v in visits), [(v.mode, v.wrong_time) for v in visits]


@pytest.mark.slow
@pytest.mark.parametrize("core", ["python", "native"])
def test_transferred_priors_carried_into_the_noise_find_a_heavy_payload_on_a_light_wrist(core: str) -> None:
    """The 7-joint arm (arm7_A: 2.8 kg after the empty mode), the study's noise, ``mode_bank``, 6 s: with
    "transferred" the heavy payload is found in 3 ms (measured). With "prior" the light prior won and the heavy
    payload was found after 1752 ms; with the transferred priors but not carried into the mode in use's noise, the
    same 1752 ms (a heavier model's residual carries more velocity noise). Bound: 10 ms."""
    sc = pa.load_scenario(Path(__file__).parents[2] / "benchmarks" / "detection_own_arm" / "arm7_A.toml")
    sc = _transferred(detection.detecting(sc, "detected", noise=True)).replace(duration=6.0)
    with native.using(core):  # (the Python reference and the compiled core: the same rule)
        visits = sc.run().visits()
    assert [v.mode for v in visits] == ["empty", "heavy"]
    assert visits[1].detection_delay <= 0.01


def test_any_scenario_is_run_the_studys_way_with_its_own_detection_settings() -> None:
    """``detecting`` keeps a scenario's own ``[detection]`` settings and hints (an independent check's
    ``bandwidth = 50`` ran at 200 through ``benchmarks/detection_own_arm.py``); told runs detect nothing and create no
    slot."""
    sc = detection.load_scenario("ur5_payload_cycle")
    own = Detection(enabled=True, bandwidth=50.0, learn_time=1.0, new_slots=1, hints={"gripped": ["carrying"]})
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=own))
    detected = detection.detecting(sc, "detected", noise=True).controller.detection
    assert (detected.enabled, detected.bandwidth, detected.learn_time, detected.new_slots) == (True, 50.0, 1.0, 1)
    assert dict(detected.hints) == {"gripped": ["carrying"]}
    assert not detected.give_hint
    told = detection.detecting(sc, "told").controller.detection
    assert (told.enabled, told.new_slots, told.bandwidth) == (False, 0, 50.0)
    plain = detection.detecting(detection.load_scenario("ur5_payload_cycle"), "detected + hint").controller.detection
    assert plain.give_hint
    assert dict(plain.hints) == {"open": ["empty"], "closed": ["carrying"]}
