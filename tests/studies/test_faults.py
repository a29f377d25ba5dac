"""The faults study (studies/faults.py): each fault on our own arm, shortened; the run's invariants; the report."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from piecewise_adaptive.studies import faults

#: fault -> the count that must show it (the study's loop injects the fault; the controller must see it)
SEEN = {"repeated": "repeated", "jitter": "late", "dropped": "late", "nan": "refused", "limit": "clipped"}


@functools.cache
def _clean() -> faults.FaultRun:
    return faults.run_one("own", "model", "mode_bank", "none", visits=3)


@pytest.mark.slow
@pytest.mark.parametrize("fault", [f for f in faults.FAULTS if f != "none"])
def test_each_fault_on_our_arm_keeps_the_bank_whole_and_is_counted(fault: str) -> None:
    """Three visits of 3 s on our plant: the run completes (or, for the low limit, stops with our error saying
    why), every estimate stays consistent, the slots not in use are unchanged bit for bit, and the fault shows in
    the loop's counts. The RMS floors are the study's (6 visits, both arms and plants): not checked on 3 visits."""
    run = faults.run_one("own", "model", "mode_bank", fault, visits=3)
    clean = _clean()
    assert clean.stopped == ""
    assert run.consistent
    assert run.untouched
    if fault != "limit":
        assert run.stopped == ""
        assert all(math.isfinite(x) for x in run.rms)
    elif run.stopped:
        assert "refused" in run.stopped or "Error" in run.stopped
    if fault in SEEN:
        assert run.counts[SEEN[fault]] > 0
    if fault == "nan":  # each refused sample is a step not taken; the last torque held, the run tracked as well
        assert run.counts["steps"] + run.counts["refused"] == clean.counts["steps"]
        assert faults.ratio(run, clean) < 1.1  # measured 1.004 (6 visits, both laws)
    assert run.counts["steps"] <= 9000


def test_the_injected_drops_are_at_the_stated_rates() -> None:
    skip = faults._dropped(np.random.default_rng(3), 200_000)
    assert not skip[0]
    assert 0.015 < skip.mean() < 0.025  # 1 % single + 0.1 % × 10 in bursts (less their overlaps)


def _run(fault: str, rms: tuple[float, ...], limit_visit: int = -1, stopped: str = "") -> faults.FaultRun:
    counts = dict.fromkeys(("steps", "adapted", "repeated", "late", "skipped", "clipped", "refused", "shortened"), 1)
    return faults.FaultRun("own", "model", "mode_bank", fault, stopped, rms, limit_visit, True, True, counts, (), 1.0)


def test_the_ratio_is_from_the_third_visit_and_leaves_the_limits_visit_out() -> None:
    clean = _run("none", (1.0, 1.0, 1.0, 2.0))
    assert faults.ratio(_run("outlier", (9.0, 9.0, 1.5, 2.0)), clean) == 1.5
    assert faults.ratio(_run("limit", (9.0, 9.0, 50.0, 2.2), limit_visit=2), clean) == pytest.approx(1.1)
    assert faults.ratio(_run("lag", (1.0, 1.0, 1.0, 1.0), stopped="stopped"), clean) == math.inf


def test_the_report_has_the_faults_the_summary_and_every_run() -> None:
    runs = [_run(f, (1.0, 1.0, 1.0, 1.0), 2 if f == "limit" else -1) for f in faults.FAULTS]
    text = faults.render(runs, 12.0)
    assert text.startswith("# The faults a real loop meets")
    for heading in ("## Faults", "## Summary", "## Every run"):
        assert heading in text
    assert text.count("| own | model | `mode_bank` |") == len(faults.FAULTS)
    assert "(in the limit's visit: 1e+03)" in text
