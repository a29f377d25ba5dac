"""A loop's visit table (loop_visits.py): one record per stay, reused once KEPT are held, counts that add up."""

from __future__ import annotations

import tracemalloc

from piecewise_adaptive.loop.visits import KEPT, LoopVisit, LoopVisits, VisitLog


def test_each_step_lands_in_its_visit_as_one_kind() -> None:
    log = VisitLog()
    log.refuse()  # before the first visit: nowhere to count it
    log.step(0.0, 0, "a", 0, False, False)        # controlled only (the first step)
    log.step(0.1, 0, "a", 2, False, False)        # adapted
    log.step(0.2, 0, "a", 2, True, False)         # adapted late
    log.step(0.3, 0, "a", 1 | 4, False, False)    # clipped (and repeated): counted clipped
    log.step(0.4, 0, "a", 4, False, False)        # repeated
    log.step(0.5, 0, "a", 0, False, True)         # skipped
    log.refuse()
    log.step(0.6, 1, "b", 2, False, False)
    log.steps(0.9, 10, 2, 1, 3, 4)                # a compiled block: 1 adapted, 1 of them late
    log.step(1.0, 0, "a", 2, False, False)
    rows = [(v.mode, v.number, v.start, v.end, v.steps, v.adapted, v.repeated, v.late, v.skipped, v.clipped,
             v.refused) for v in log.table()]
    assert rows == [("a", 1, 0.0, 0.5, 6, 2, 1, 1, 1, 1, 1), ("b", 1, 0.6, 0.9, 11, 2, 2, 1, 3, 4, 0),
                    ("a", 2, 1.0, 1.0, 1, 1, 0, 0, 0, 0, 0)]
    totals = log.table().totals()
    assert totals == {"steps": 18, "adapted": 5, "repeated": 3, "late": 2, "skipped": 4, "clipped": 5, "refused": 1,
                      "shortened": 0}
    assert totals["steps"] == sum(totals[k] for k in ("adapted", "repeated", "skipped", "clipped")) + 1  # + the first


def test_a_long_run_keeps_the_last_visits_in_records_allocated_once() -> None:
    """Memory traced over 2 KEPT visits, then over 2 KEPT more (the first window replaces what each record held
    from before tracing began): the second grows nothing (measured 0 bytes); a record per visit would be ~100 kB."""
    log = VisitLog()

    def visits(k0: int, k1: int) -> None:
        for k in range(k0, k1):
            log.step(float(k), k % 2, "ab"[k % 2], 2, False, False)

    visits(0, 2 * KEPT)
    tracemalloc.start()
    try:
        visits(2 * KEPT, 4 * KEPT)
        first = tracemalloc.get_traced_memory()[0]
        visits(4 * KEPT, 6 * KEPT)
        second = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert second - first < 1000
    table = log.table()
    assert len(table) == KEPT
    assert (table[0].start, table[0].number, table[-1].start, table[-1].number) == (
        float(5 * KEPT), 5 * KEPT // 2 + 1, float(6 * KEPT - 1), 3 * KEPT)


def test_the_table_prints_a_row_per_visit() -> None:
    table = LoopVisits([LoopVisit("empty", 1, 0.0, 2.0, 2000, 1990, 5, 3, 1, 4, 2)])
    lines = str(table).splitlines()
    assert lines[0].split()[4:] == ["steps", "adapted", "repeated", "late", "skipped", "clipped", "refused",
                                    "shortened"]
    assert lines[2].split() == ["empty", "1", "0.00", "2.00", "2000", "1990", "5", "3", "1", "4", "2", "0"]
