"""Schedules: segments cover the run, repeat periodically, merge repeats, reject bad input."""

from __future__ import annotations

import pytest

import piecewise_adaptive as pa


def test_periodic_schedule_alternates_and_clips() -> None:
    segs = pa.PeriodicSchedule(["a", "b"], 10.0).segments(35.0)
    assert [(s.start, s.end, s.mode) for s in segs] == [
        (0.0, 10.0, "a"), (10.0, 20.0, "b"), (20.0, 30.0, "a"), (30.0, 35.0, "b"),
    ]


def test_periodic_schedule_with_one_period_per_entry() -> None:
    segs = pa.PeriodicSchedule(["a", "b", "c"], [1.0, 2.0, 0.5]).segments(4.0)
    assert [(s.start, s.end, s.mode) for s in segs] == [
        (0.0, 1.0, "a"), (1.0, 3.0, "b"), (3.0, 3.5, "c"), (3.5, 4.0, "a"),
    ]


def test_repeated_entries_merge_into_one_segment() -> None:
    segs = pa.SwitchTable([(0.0, "a"), (1.0, "a"), (2.0, "b")]).segments(3.0)
    assert [(s.start, s.end, s.mode) for s in segs] == [(0.0, 2.0, "a"), (2.0, 3.0, "b")]


def test_mode_at() -> None:
    sched = pa.SwitchTable([(0.0, "a"), (1.5, "b")])
    assert sched.mode_at(1.49, 3.0) == "a"
    assert sched.mode_at(1.5, 3.0) == "b"


def test_schedule_naming_an_unknown_mode() -> None:
    with pytest.raises(pa.UnknownNameError, match="'carrying'") as info:
        pa.PeriodicSchedule(["empty", "carying"], 1.0).check_modes(["empty", "carrying"])
    assert info.value.name == "carying"


@pytest.mark.parametrize(
    "build",
    [
        lambda: pa.PeriodicSchedule([], 1.0),
        lambda: pa.PeriodicSchedule(["a"], 0.0),
        lambda: pa.PeriodicSchedule(["a", "b"], [1.0]),
        lambda: pa.SwitchTable([(1.0, "a")]),
        lambda: pa.SwitchTable([(0.0, "a"), (2.0, "b"), (1.0, "a")]),
    ],
)
def test_bad_schedules(build: object) -> None:
    with pytest.raises(pa.ConfigError):
        build()  # type: ignore[operator]


def test_non_positive_duration() -> None:
    with pytest.raises(pa.ConfigError, match="duration"):
        pa.PeriodicSchedule(["a"], 1.0).segments(0.0)
