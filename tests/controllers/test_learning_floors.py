"""The validation floors of concurrent learning (slow; their own file, so that the test workers share them out):
the UR5 cycle and an own 7-joint arm with three payloads, both bank laws."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from helpers import three_payload_arm

import piecewise_adaptive as pa


def _floors(errors: dict[str, list[float]]) -> None:
    for mode, values in errors.items():
        assert values[0] <= 0.02, (mode, values)  # the floors: 2 % after the 1st visit
        assert values[2] <= 0.005, (mode, values)  # and 0.5 % after the 3rd


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_concurrent_learning_meets_the_validation_floors_on_the_ur5_cycle(kind: str) -> None:
    """The cycle with 4 s visits, three each (24 s): each visit sees half of the motion, so the floors are met on
    less data than the cycle's 8 s visits give (make learning, 80 s: below 0.005 % after the 1st visit for both
    laws). Measured (empty/carrying, 1st → 3rd visit): mode_bank 0.004/0.007 % → 0.004/0.006 %, slotine_li_bank
    0.005/0.013 % → 0.006/0.007 % (the power balance and a D-optimal stack: 0.50/0.65 % → 0.017/0.012 %); the
    gradient law alone is at 8.1/9.3 % after a whole 8 s 1st visit."""
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(sc, schedule=pa.PeriodicSchedule(["empty", "carrying"], 4.0)).replace(duration=24.0)
    run = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, learning="concurrent"))
    _floors(pa.validation_errors(run.run(), run.robot).by_mode())


#: the 5th-visit RMS bound [rad] per law on the own arm: about 2× the worst mode measured (0.014 and 0.013 mrad), so
#: that a 2× regression fails (issue 13's floor for the computed-torque bank is 1.5 mrad)
FIFTH_VISIT = {"mode_bank": 3e-5, "slotine_li_bank": 3e-5}
SINGLE = {"mode_bank": "computed_torque", "slotine_li_bank": "slotine_li"}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_concurrent_learning_meets_the_floors_on_an_arm_of_our_own(kind: str, tmp_path: Path) -> None:
    """Five visits of each payload (45 s). Measured (1st → 3rd visit validation error, part/heavy/tool): mode_bank
    0.002/0.005/0.001 % → below 0.0005 %, slotine_li_bank 0.002/0.002/0.001 % → below 0.0005 %; 5th-visit RMS
    mode_bank 0.014/0.013/0.005 mrad, slotine_li_bank 0.012/0.013/0.006 mrad (the power balance and a D-optimal
    stack: 0.14–0.62 mrad; with its old fixed ridge, 10⁻⁴ λ_max, mode_bank stayed at 13.0–14.6 mrad)."""
    run = three_payload_arm(kind, tmp_path, duration=45.0)
    result = run.run()
    _floors(pa.validation_errors(result, run.robot).by_mode())
    bank = result.visits().rms_by_mode()
    for mode, rms in bank.items():
        assert len(rms) == 5, (mode, rms)
        assert rms[4] <= FIFTH_VISIT[kind], (mode, rms)
    # the single estimate with the same learning loses to the bank on every return, by at least 769× (computed
    # torque) and 4081× (slotine_li) measured: at least 300× (under half the smallest ratio)
    single = three_payload_arm(SINGLE[kind], tmp_path, duration=45.0).run().visits().rms_by_mode()
    for mode, rms in bank.items():
        assert all(s >= 300.0 * b for s, b in zip(single[mode][1:], rms[1:], strict=True)), (mode, single[mode], rms)
