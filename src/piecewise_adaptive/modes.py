"""Working modes and the schedule χ(t) that says which one is active."""

from __future__ import annotations

import itertools
import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ConfigError, UnknownNameError
from piecewise_adaptive.model.robot import Robot


@dataclass(frozen=True)
class Mode:
    """A working mode: its name and the arm's true dynamics while it is active. ``declared``: whether the controller
    is told the mode exists; a mode that is not (a payload never seen) is the plant's only, and only a detecting bank
    law with slots to create (``[detection] new_slots``) can take it up."""

    name: str
    robot: Robot
    declared: bool = True


@dataclass(frozen=True)
class Segment:
    """An interval [start, end) [s] during which one mode (``mode``, its name) is active."""

    start: float
    end: float
    mode: str


class Schedule(ABC):
    """The mode indicator χ(t): which mode is active at each time."""

    @abstractmethod
    def segments(self, duration: float) -> list[Segment]:
        """Consecutive segments covering [0, duration] [s]; adjacent segments have different modes. ConfigError
        unless ``duration`` > 0."""

    @abstractmethod
    def mode_names(self) -> list[str]:
        """Modes the schedule names."""

    def mode_at(self, t: float, duration: float) -> str:
        """The name of the mode active at time t [s] of a run of ``duration`` [s] (the last segment's for a t outside
        [0, duration))."""
        for seg in self.segments(duration):
            if seg.start <= t < seg.end:
                return seg.mode
        return self.segments(duration)[-1].mode

    def check_modes(self, known: Sequence[str]) -> None:
        """UnknownNameError if the schedule names a mode that is not defined."""
        for name in self.mode_names():
            if name not in known:
                raise UnknownNameError("mode in schedule", name, known)


class PeriodicSchedule(Schedule):
    """Cycle through ``sequence``, staying ``period`` [s] in each entry (one value or one per entry).

    Raises ConfigError (an empty sequence, not one period or one per entry, a period ≤ 0)."""

    def __init__(self, sequence: Sequence[str], period: float | Sequence[float]) -> None:
        if len(sequence) == 0:
            raise ConfigError("schedule sequence", list(sequence), "at least one mode name")
        self.sequence = [str(s) for s in sequence]
        several = isinstance(period, (list, tuple, np.ndarray))  # anything else is one period, checked below
        periods = list(period) if several else [period] * len(self.sequence)  # type: ignore[arg-type]
        if len(periods) != len(self.sequence):
            raise ConfigError("schedule period", period, f"one number or {len(self.sequence)} numbers")
        self.periods = [_checks.positive(p, "schedule period [s]") for p in periods]

    def mode_names(self) -> list[str]:
        return list(dict.fromkeys(self.sequence))

    def segments(self, duration: float) -> list[Segment]:
        duration = _checks.positive(duration, "duration [s]")
        cycle = sum(self.periods)
        starts: list[tuple[float, str]] = []
        for k in range(math.ceil(duration / cycle) + 1):
            t = k * cycle
            for p, name in zip(self.periods, self.sequence, strict=True):
                starts.append((t, name))
                t += p
        return _merge(starts, duration)


class SwitchTable(Schedule):
    """Explicit switches: ``[(t0, mode0), (t1, mode1), ...]`` with t0 = 0 and increasing times [s].

    Raises ConfigError (no switch, a first time other than 0, times negative or not strictly increasing)."""

    def __init__(self, switches: Sequence[tuple[float, str]]) -> None:
        if len(switches) == 0:
            raise ConfigError("switch table", list(switches), "at least one (time, mode) pair")
        times = [_checks.nonnegative(t, "switch time [s]") for t, _ in switches]
        if times[0] != 0.0:
            raise ConfigError("first switch time [s]", times[0], "0.0 (a mode must be active from the start)")
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise ConfigError("switch times [s]", times, "strictly increasing times")
        self.switches = [(t, str(name)) for t, (_, name) in zip(times, switches, strict=True)]

    def mode_names(self) -> list[str]:
        return list(dict.fromkeys(name for _, name in self.switches))

    def segments(self, duration: float) -> list[Segment]:
        return _merge(self.switches, _checks.positive(duration, "duration [s]"))


def _merge(starts: Sequence[tuple[float, str]], duration: float) -> list[Segment]:
    """Segments from (start, mode) pairs, clipped to [0, duration], merging repeats of a mode."""
    out: list[Segment] = []
    for i, (t0, name) in enumerate(starts):
        if t0 >= duration:
            break
        t1 = starts[i + 1][0] if i + 1 < len(starts) else duration
        t1 = min(t1, duration)
        if out and out[-1].mode == name:
            out[-1] = Segment(out[-1].start, t1, name)
        elif t1 > t0:
            out.append(Segment(t0, t1, name))
    return out
