"""Small builders shared by the tests: shortened bundled scenarios."""

from __future__ import annotations

import dataclasses

import piecewise_adaptive as pa


def shortened(
    name: str,
    *,
    period: float,
    duration: float,
    dt: float = 1e-3,
    **controller: object,
) -> pa.Scenario:
    """A bundled scenario with a faster periodic schedule, a shorter run and controller overrides."""
    sc = pa.load_scenario(name)
    assert isinstance(sc.schedule, pa.PeriodicSchedule)
    settings = dataclasses.replace(sc.controller, **controller)  # type: ignore[arg-type]
    return dataclasses.replace(
        sc,
        controller=settings,
        schedule=pa.PeriodicSchedule(sc.schedule.sequence, period),
        simulation=pa.SimulationSettings(dt=dt, duration=duration),
    )


def segments(result: pa.Result) -> list[tuple[int, int]]:
    """[i0, i1) index ranges of the logged samples of each visit (the last sample ends the run)."""
    return result.segments()
