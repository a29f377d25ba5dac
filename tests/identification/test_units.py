"""check_units: a log in degrees, milliseconds or of another arm is refused before any work, naming the joint."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.identification.units import FACTOR, check_units
from tests.identification.test_pipeline import own_arm, recorded


@pytest.fixture(scope="module")
def arm_and_log() -> tuple[pa.Robot, pa.identification.JointLog]:
    arm = own_arm()
    return arm, recorded(arm, 3.0, 5)


def test_a_log_in_the_models_units_passes(arm_and_log: tuple[pa.Robot, pa.identification.JointLog]) -> None:
    arm, log = arm_and_log
    check_units(log, arm)  # noise, a 5 ms lag, repeats and jittered stamps are not a unit error
    check_units(dataclasses.replace(log, v=None), arm)


def test_degrees_for_radians_are_refused_by_the_joint_ranges(
        arm_and_log: tuple[pa.Robot, pa.identification.JointLog]) -> None:
    arm, log = arm_and_log
    degrees = dataclasses.replace(log, q=np.degrees(log.q), v=None)
    with pytest.raises(pa.LogError, match=r"joint 'joint\d' is at .* rad at row \d+, outside its range \[-3, 3\] "
                                          r"rad by more than 0\.7: a log in other units \(degrees, mm\)"):
        check_units(degrees, arm)


@pytest.mark.parametrize(("what", "scale"), [("time in ms", 1e3), ("velocity in deg/s", 1.0 / np.degrees(1.0))])
def test_a_velocity_off_dq_dt_by_a_unit_factor_is_refused(
        arm_and_log: tuple[pa.Robot, pa.identification.JointLog], what: str, scale: float) -> None:
    """Time in milliseconds makes v·Δt 1000 × Δq; a velocity in degrees per second, 57 ×; the rule's factor is 2,
    so an honest log's lag and noise (ratio 1 ± 0.01 here) are far inside it."""
    arm, log = arm_and_log
    bad = dataclasses.replace(log, t=log.t * scale) if what.startswith("time") else dataclasses.replace(
        log, v=log.v / scale)  # type: ignore[operator]
    assert FACTOR < 57.0
    with pytest.raises(pa.LogError, match=r"the logged velocity of joint 'joint1' is .* × dq/dt"):
        check_units(bad, arm)
