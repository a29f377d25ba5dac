"""What a real-time loop's steps were, one row per stay in a mode (``RealtimeController.visits()``).

Each step a ``RealtimeController`` takes is counted in the visit of the mode it used: the steps that adapted, and
those that only controlled because their sample was repeated, came after too long a gap, or had a torque clipped;
steps that came late adapted with a shorter step; refused steps (an error raised, nothing changed) are counted in
the visit they fell in. The table is what a loop with faulty samples needs to show which samples it learnt from.
A loop keeps its last ``KEPT`` visits in records allocated once, so that a long run's memory does not grow.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the visits a loop keeps (the oldest are forgotten)
KEPT = 256


@dataclass
class LoopVisit:
    """One stay of a loop in a mode, over [start, end] [s] (the times of its first and last steps)."""

    mode: str
    number: int  # 1 for the mode's first visit, 2 for its second...
    start: float
    end: float
    steps: int = 0  # steps that returned a torque
    adapted: int = 0  # of them, the steps that updated the estimate
    repeated: int = 0  # q and q̇ exactly those of the last fresh sample (a stale sample): control only
    late: int = 0  # more than ``LATE`` typical periods after the last fresh sample: adapted over ``LATE`` periods
    skipped: int = 0  # more than ``max_gap`` typical periods after it: control only
    clipped: int = 0  # a torque at its limit: control only (anti-windup)
    refused: int = 0  # steps that raised (bad input, a failure inside the step, a health stop): nothing changed

    def restart(self, mode: str, number: int, t: float) -> None:
        """This record reused for a new visit starting at t [s] (a loop's records are allocated once)."""
        self.mode, self.number, self.start, self.end = mode, number, t, t
        self.steps = self.adapted = self.repeated = self.late = self.skipped = self.clipped = self.refused = 0


class LoopVisits(list[LoopVisit]):
    """The visits of a loop, printed as a table."""

    def totals(self) -> dict[str, int]:
        """Each count summed over the visits."""
        keys = ("steps", "adapted", "repeated", "late", "skipped", "clipped", "refused")
        return {k: sum(getattr(v, k) for v in self) for k in keys}

    def __str__(self) -> str:
        head = (f"{'mode':<14}{'visit':>6}{'start':>9}{'end':>9}{'steps':>8}{'adapted':>9}{'repeated':>9}"
                f"{'late':>6}{'skipped':>8}{'clipped':>8}{'refused':>8}")
        rows = [head, "-" * len(head)]
        for v in self:
            rows.append(f"{v.mode:<14}{v.number:>6}{v.start:>9.2f}{v.end:>9.2f}{v.steps:>8d}{v.adapted:>9d}"
                        f"{v.repeated:>9d}{v.late:>6d}{v.skipped:>8d}{v.clipped:>8d}{v.refused:>8d}")
        return "\n".join(rows)
