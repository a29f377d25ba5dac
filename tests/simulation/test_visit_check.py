"""The pre-run warning of a detecting run whose modes' first visits are shorter than learn_time."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.estimators import Stack
from piecewise_adaptive.simulation.visit_check import short_first_visit

ARM4 = Path(__file__).resolve().parents[2] / "benchmarks" / "detection_own_arm" / "arm4_light_wrist.toml"


def _scenario(learn_time: float, enabled: bool = True) -> pa.Scenario:
    """Our 4-joint arm's three payloads, visits of 3 s (the schedule's), detecting with ``learn_time`` [s]."""
    sc = pa.load_scenario(ARM4)
    settings = dataclasses.replace(sc.controller, detection=Detection(enabled=enabled, learn_time=learn_time))
    return dataclasses.replace(sc, controller=settings).replace(duration=10.0)


def test_every_first_visit_below_learn_time_is_named() -> None:
    """3 s visits against learn_time 3.5 s: each mode's first visit is named with its length (the three before the
    run's last segment, cut at 10 s, which is not a visit that ends early); at 2.5 s, or told, or for modes whose
    slots have stack rows (a saved bank: learnt), nothing."""
    sc = _scenario(3.5)
    segments = sc.schedule.segments(sc.simulation.duration)
    law = sc.build_controller()
    message = short_first_visit(law, segments)
    assert message is not None
    for mode, start in (("empty", 0), ("part", 3), ("tool", 6)):
        assert f"{mode!r} 3 s (from t = {start} s)" in message
    assert "'box'" not in message  # from 9 s: cut at 10 s
    assert "learn_time = 3.5 s" in message
    assert short_first_visit(_scenario(2.5).build_controller(), segments) is None
    assert short_first_visit(_scenario(3.5, enabled=False).build_controller(), segments) is None
    bank = law.bank  # type: ignore[attr-defined]
    p = bank.estimates.shape[1]
    for slot in bank.slot_of_mode[:2]:  # empty and part learnt before
        bank.stacks[int(slot)] = Stack.empty(p).absorb(np.ones((1, p)), np.ones(1))
    message = short_first_visit(law, segments)
    assert message is not None
    assert "'tool'" in message
    assert "'empty'" not in message
    assert "'part'" not in message
    for slot in range(len(bank.stacks)):  # every mode learnt before
        bank.stacks[slot] = Stack.empty(p).absorb(np.ones((1, p)), np.ones(1))
    assert short_first_visit(law, segments) is None
    assert short_first_visit(law, segments[-1:]) is None


def test_a_sampled_run_warns_before_its_first_step() -> None:
    """The warning is a HealthWarning of the sampled loop (detection's only loop), once; none where the first visits
    reach learn_time."""
    with pytest.warns(pa.HealthWarning, match="first visit") as caught:
        _scenario(3.5).replace(duration=3.5).run()
    assert sum("first visit" in str(w.message) for w in caught) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        _scenario(2.5).replace(duration=3.5).run()
