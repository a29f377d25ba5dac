"""SimulationSettings: every value checked at construction, naming the key and the valid range."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"dt": 2.0}, pa.ConfigError, "at most the duration"),
        ({"dt": 0.0}, pa.ConfigError, "dt"),
        ({"control": "digital"}, pa.UnknownNameError, "'continuous', 'sampled'"),
        ({"acceleration": "measured"}, pa.UnknownNameError, "'exact', 'finite_difference', 'noisy'"),
        ({"viscous": -0.5}, pa.ConfigError, "viscous"),
        ({"log_every": 2.5}, pa.ConfigError, "log_every"),
        ({"delay": 2}, pa.ConfigError, "delay"),
        ({"torque_limit": "max"}, pa.UnknownNameError, "urdf"),
        ({"control_rate": -1.0}, pa.ConfigError, "control_rate"),
        ({"coulomb": (0.0, 0.2)}, pa.ConfigError,
         r"coulomb \[N·m\]: got .* use integrator = 'rk4'.* or control = 'sampled'"),
    ],
)
def test_bad_settings(changes: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        pa.SimulationSettings(**{"dt": 1e-3, "duration": 1.0, **changes})  # type: ignore[arg-type]


def test_plant_friction_per_joint() -> None:
    viscous, coulomb = pa.SimulationSettings(dt=1e-3, duration=1.0, viscous=0.5, coulomb=(0.1, 0.2),
                                             integrator="rk4").plant_friction(2)
    assert np.array_equal(viscous, [0.5, 0.5])
    assert np.array_equal(coulomb, [0.1, 0.2])


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"on_failure": "halt"}, pa.UnknownNameError, "'stop', 'warn'"),
        ({"window": -1.0}, pa.ConfigError, r"health window \[s\]"),
        ({"error_bound": 0.0}, pa.ConfigError, "error_bound"),
        ({"clip_share": 1.5}, pa.ConfigError, r"a share in \[0, 1\)"),
        ({"drift": 0.5}, pa.ConfigError, "a factor > 1"),
        ({"range_margin": -0.1}, pa.ConfigError, "range_margin"),
        ({"enabled": "yes"}, pa.ConfigError, "true or false"),
    ],
)
def test_bad_health_settings(changes: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        pa.HealthSettings(**changes)  # type: ignore[arg-type]


def test_health_settings_are_part_of_the_simulations() -> None:
    assert pa.SimulationSettings(duration=1.0).health == pa.HealthSettings()
    stop = pa.HealthSettings(on_failure="stop", error_bound=0.2)
    assert pa.SimulationSettings(duration=1.0, health=stop).health is stop
