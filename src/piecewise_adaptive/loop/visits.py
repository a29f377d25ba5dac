"""What a real-time loop's steps were, one row per stay in a mode (``RealtimeController.visits()``).

Each step is counted in the visit of the mode it used, as adapted or as control only (repeated, skipped, clipped),
late or shortened, or refused; a loop keeps its last ``KEPT`` visits in records allocated once (memory stays fixed).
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
    shortened: int = 0  # of the adapted, updates shortened (halved) to keep the estimate consistent

    def restart(self, mode: str, number: int, t: float) -> None:
        """This record reused for a new visit starting at t [s] (a loop's records are allocated once)."""
        self.mode, self.number, self.start, self.end = mode, number, t, t
        self.steps = self.adapted = self.repeated = self.late = self.skipped = self.clipped = self.refused = 0
        self.shortened = 0


class LoopVisits(list[LoopVisit]):
    """The visits of a loop, printed as a table."""

    def totals(self) -> dict[str, int]:
        """Each count summed over the visits."""
        keys = ("steps", "adapted", "repeated", "late", "skipped", "clipped", "refused", "shortened")
        return {k: sum(getattr(v, k) for v in self) for k in keys}

    def __str__(self) -> str:
        head = (f"{'mode':<14}{'visit':>6}{'start':>9}{'end':>9}{'steps':>8}{'adapted':>9}{'repeated':>9}"
                f"{'late':>6}{'skipped':>8}{'clipped':>8}{'refused':>8}{'shortened':>10}")
        rows = [head, "-" * len(head)]
        for v in self:
            rows.append(f"{v.mode:<14}{v.number:>6}{v.start:>9.2f}{v.end:>9.2f}{v.steps:>8d}{v.adapted:>9d}"
                        f"{v.repeated:>9d}{v.late:>6d}{v.skipped:>8d}{v.clipped:>8d}{v.refused:>8d}{v.shortened:>10d}")
        return "\n".join(rows)


class VisitLog:
    """A loop's last ``KEPT`` visits, in records allocated once: ``step`` counts one step, ``steps`` a run of them
    (a compiled block), ``refuse`` a refused step; ``table()`` copies them out."""

    def __init__(self) -> None:
        self._ring = [LoopVisit("", 0, 0.0, 0.0) for _ in range(KEPT)]
        self.current = self._ring[0]
        self.count = 0  # visits so far
        self.mode = -1  # the mode (index) of the current visit
        self._numbers: dict[int, int] = {}  # each mode's visits so far

    def step(self, t: float, mode: int, name: str, code: int, late: bool, skipped: bool) -> None:
        """One step at t [s] in ``mode`` (``name``): ``code`` saturated | adapted << 1 | repeated << 2 | shortened << 3,
        ``late``
        (adapted over the capped step), ``skipped`` (after a gap, not adapted)."""
        if not self.count or mode != self.mode:
            number = self._numbers[mode] = self._numbers.get(mode, 0) + 1
            self.current = self._ring[self.count % KEPT]
            self.current.restart(name, number, t)
            self.count += 1
            self.mode = mode
        visit = self.current
        visit.end = t
        visit.steps += 1
        if code & 2:
            visit.adapted += 1
            visit.late += late
            visit.shortened += bool(code & 8)
        elif code & 1:
            visit.clipped += 1
        elif code & 4:
            visit.repeated += 1
        elif skipped:
            visit.skipped += 1

    def steps(self, t: float, steps: int, repeated: int, late: int, skipped: int, clipped: int,
              shortened: int = 0) -> None:
        """``steps`` steps up to t [s] in the current visit's mode, of them ``repeated``, ``late``, ``skipped``,
        ``clipped`` and ``shortened`` (each step repeated, skipped, clipped or adapted; a late or shortened one
        adapted)."""
        visit = self.current
        visit.end = t
        visit.steps += steps
        visit.adapted += steps - repeated - skipped - clipped
        visit.repeated += repeated
        visit.late += late
        visit.skipped += skipped
        visit.clipped += clipped
        visit.shortened += shortened

    def refuse(self) -> None:
        """A step refused, counted in the current visit (none before the first)."""
        if self.count:
            self.current.refused += 1

    def table(self) -> LoopVisits:
        """The visits kept, oldest first (copies)."""
        first = max(0, self.count - KEPT)
        return LoopVisits(LoopVisit(**vars(self._ring[k % KEPT])) for k in range(first, self.count))
