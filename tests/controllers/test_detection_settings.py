"""The ``[detection]`` settings: each bad value refused with its name and unit, the created slots' range."""

from __future__ import annotations

import re

import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection_settings import MAX_NEW, Detection, auto_names


def test_detection_settings_are_checked() -> None:
    with pytest.raises(pa.ConfigError, match="hysteresis"):
        Detection(hysteresis=1.0)
    with pytest.raises(pa.ConfigError, match="alpha"):
        Detection(alpha=0.0, beta=0.0)
    with pytest.raises(pa.ConfigError, match="forgetting"):
        Detection(forgetting=-1.0)
    with pytest.raises(pa.UnknownNameError, match=re.escape(
            "unknown [detection] hints.closed mode 'tool'; valid choices: 'carrying', 'empty'")):
        Detection(hints={"closed": ["tool"]}).candidates(["empty", "carrying"])


@pytest.mark.parametrize(("key", "value", "message"), [
    ("bandwidth", 0.0, "detection bandwidth [1/s]"), ("hysteresis", 1.0, "detection hysteresis"),
    ("margin", -1.0, "detection margin [noise floors]"), ("learn_time", -0.1, "detection learn_time [s]"),
    ("novelty", 0.0, "detection novelty [noise floors]"), ("novelty", 0.5, "detection novelty [noise floors]"),
    ("novelty", 1.0, "detection novelty [noise floors]"), ("novelty_dwell", -1.0, "detection novelty_dwell [s]"),
])
def test_each_bad_detection_setting_is_named_with_its_unit(key: str, value: float, message: str) -> None:
    with pytest.raises(pa.ConfigError, match=re.escape(f"{message}: got {value:g}")):
        Detection(enabled=True, **{key: value})


def test_new_slots_takes_every_whole_number_up_to_max_new_and_refuses_one_more() -> None:
    """The documented range 0..MAX_NEW includes MAX_NEW itself (16 created slots); 17 and -1 are refused naming
    the setting and the value."""
    assert MAX_NEW == 16
    assert Detection(enabled=True, new_slots=MAX_NEW).new_slots == MAX_NEW
    for bad in (MAX_NEW + 1, -1):
        with pytest.raises(pa.ConfigError, match=re.escape(f"detection new_slots: got {bad}, expected a whole "
                                                           f"number in 0..{MAX_NEW}")):
            Detection(enabled=True, new_slots=bad)


def test_the_created_slots_are_named_in_order() -> None:
    assert auto_names(3) == ["auto-1", "auto-2", "auto-3"]
    assert auto_names(0) == []


def test_give_hint_without_hints_is_refused() -> None:
    """An independent check set ``give_hint = true`` with no hints: it was accepted and did nothing."""
    with pytest.raises(pa.ConfigError, match=re.escape("detection give_hint: got True, expected false unless hints")):
        Detection(enabled=True, give_hint=True)
    assert Detection(enabled=True, give_hint=True, hints={"closed": ["part"]}).give_hint
