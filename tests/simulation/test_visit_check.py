"""The pre-run warning of a detecting run whose modes' first visits are shorter than learn_time."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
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


@pytest.mark.parametrize("core", ["python", "native"])
def test_a_users_loop_warns_once_when_a_mode_is_left_before_learn_time(monkeypatch: pytest.MonkeyPatch, core: str
                                                                       ) -> None:
    """In a loop of one's own (no schedule to check before), the first switch away from a mode used for less than
    learn_time warns (HealthWarning naming the mode and its time of use, at the user's own line on either core),
    once per controller; none where the run's check said it before."""
    for said_before in (False, True):
        sc = _scenario(2.0)
        with native.using(core):  # type: ignore[arg-type]
            ctrl = pa.make_controller(sc)
        law = ctrl.law
        law.warned_early = said_before  # type: ignore[attr-defined]
        q, v, _ = sc.reference.evaluate(0.0)
        ctrl.step(0.0, q, v)
        detector = law.detector  # type: ignore[attr-defined]
        for k, target in enumerate((1, 0, 1)):
            detector.used_for[law.mode] = 0.5  # type: ignore[attr-defined]
            monkeypatch.setattr(detector, "observe", lambda *args, target=target, **kwargs: target)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                ctrl.step(1e-3 * (k + 1), q + 1e-4 * (k + 1), v)
            early = [w for w in caught if "was left after 0.5 s of use" in str(w.message)]
            assert len(early) == (1 if k == 0 and not said_before else 0)
            assert all(issubclass(w.category, pa.HealthWarning) for w in early)
            assert all(w.filename == __file__ for w in early), [w.filename for w in early]  # (the step's caller)
            assert ctrl.mode == sc.mode_names[target]
