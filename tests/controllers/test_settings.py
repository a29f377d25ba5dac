"""ControllerSettings: each option checked once, old kind names accepted with a warning."""

from __future__ import annotations

import re

import pytest

import piecewise_adaptive as pa


def test_old_kind_name_is_accepted_with_a_warning() -> None:
    with pytest.warns(FutureWarning, match="'adaptive' is now called 'computed_torque'"):
        settings = pa.ControllerSettings(kind="adaptive")  # type: ignore[arg-type]
    assert settings.kind == "computed_torque"
    assert not settings.is_bank
    assert settings.is_adaptive
    assert pa.ControllerSettings(kind="slotine_li_bank").is_bank
    assert not pa.ControllerSettings(kind="nominal").is_adaptive


@pytest.mark.parametrize(
    "changes", [{"sigma": -0.1}, {"dead_zone": -1.0}, {"gamma_scale": 0.0}, {"estimate_scale": "x"}]
)
def test_bad_numbers_are_refused(changes: dict[str, object]) -> None:
    with pytest.raises(pa.ConfigError, match=next(iter(changes)).split("_")[0]):
        pa.ControllerSettings(**changes)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("changes", "message", "choices"),
    [
        ({"kind": "bank"}, "unknown controller kind 'bank'; ", "valid choices: 'computed_torque'"),
        ({"gamma_convention": "divide"}, "unknown gamma_convention 'divide'; ", "valid choices: 'inverse', 'multiply'"),
        ({"estimate_source": "urdf"}, "unknown initial_estimate source 'urdf'; ", "valid choices: 'robot', 'true'"),
        ({"consistency": "projection"}, "unknown consistency 'projection'; ", "valid choices: 'logdet', 'none'"),
        ({"sigma_target": "last"}, "unknown sigma_target 'last'; ", "valid choices: 'entry', 'prior'"),
    ],
)
def test_a_bad_option_is_refused_naming_its_key_its_value_and_the_valid_choices(
        changes: dict[str, object], message: str, choices: str) -> None:
    with pytest.raises(pa.UnknownNameError, match="^" + re.escape(message)) as error:
        pa.ControllerSettings(**changes)  # type: ignore[arg-type]
    assert choices in str(error.value)
