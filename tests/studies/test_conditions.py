"""The digital-loop conditions the realtime and learning studies share."""

from __future__ import annotations

import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.studies._conditions import CONDITIONS, condition_scenario


def test_each_condition_sets_what_its_description_says() -> None:
    a, b, c, d = (condition_scenario("slotine_li_bank", k) for k in "abcd")
    assert a.simulation.control == "continuous"
    assert (b.simulation.control, b.simulation.control_rate, b.simulation.acceleration) == (
        "sampled", 1000.0, "finite_difference")
    assert (c.simulation.position_noise, c.simulation.velocity_noise) == (1e-5, 1e-3)
    assert (c.simulation.viscous, c.simulation.coulomb, c.controller.sigma) == (0.5, 0.5, 0.05)
    assert (d.simulation.control_rate, d.simulation.torque_limit, d.controller.kd) == (500.0, "urdf", None)
    assert condition_scenario("mode_bank", "b", duration=3.0).simulation.duration == 3.0
    assert sorted(CONDITIONS) == ["a", "b", "c", "d"]


def test_an_unknown_condition_is_refused() -> None:
    with pytest.raises(pa.ConfigError, match="condition"):
        condition_scenario("mode_bank", "e")
