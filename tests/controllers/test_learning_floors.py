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
    """The cycle's first 48 s (8 s visits, the whole motion, three each; 4 s visits see half of it and leave the
    carrying mode at 0.62 % after the 3rd). Measured (make learning, the same first
    48 s): mode_bank 0.24/0.24 % → 0.20/0.19 %, slotine_li_bank 0.29/0.24 % → 0.24/0.21 % (empty/carrying, 1st → 3rd
    visit); the gradient law alone: 8.1/9.3 % after the 1st."""
    sc = pa.load_scenario("ur5_payload_cycle").replace(duration=48.0)
    run = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, learning="concurrent"))
    _floors(pa.validation_errors(run.run(), run.robot).by_mode())


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_concurrent_learning_meets_the_validation_floors_on_an_arm_of_our_own(kind: str, tmp_path: Path) -> None:
    """Measured (1st → 3rd visit): mode_bank 0.12/0.09/0.13 % → 0.06/0.07/0.09 %, slotine_li_bank 0.09/0.14/0.14 %
    → 0.05/0.06/0.10 % (part/heavy/tool)."""
    run = three_payload_arm(kind, tmp_path)
    _floors(pa.validation_errors(run.run(), run.robot).by_mode())
