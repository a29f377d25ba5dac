"""Monte Carlo: the UR5 cycle with the payload's mass and centre of mass and the initial estimate drawn at random.

``montecarlo_report(path, runs=200)`` draws ``runs`` payloads and initial estimates, runs both bank laws
on each (the same draws for both, through ``pa.sweep``), and reports the distribution of the 5th/1st
visit RMS ratio per law and mode (median, 5th and 95th percentiles) and the fraction of runs that stop.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from piecewise_adaptive._typing import ControllerKind
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._conditions import STUDY_LEARNING
from piecewise_adaptive.sweep import SweepRun, SweepTable, draws, sweep

LAWS: tuple[ControllerKind, ...] = ("mode_bank", "slotine_li_bank")
#: what is drawn, uniformly: the part's mass [kg], its centre of mass [m] in the tool frame, θ̂(0)/θ*
DISTRIBUTIONS = {
    "modes.1.payloads.0.mass": (0.5, 5.0),
    "modes.1.payloads.0.com.0": (-0.05, 0.05),
    "modes.1.payloads.0.com.1": (-0.05, 0.05),
    "modes.1.payloads.0.com.2": (0.02, 0.2),
    "controller.initial_estimate.scale": (0.6, 1.2),
}


def montecarlo_runs(runs: int, seed: int = 0, duration: float | None = None) -> list[SweepRun]:
    """The draws, once per law (the same draw for both laws)."""
    out = []
    for law in LAWS:
        for run in draws("ur5_payload_cycle", DISTRIBUTIONS, runs, seed):
            data = dict(run.scenario)  # type: ignore[arg-type]
            data["controller"] = {**data["controller"], "kind": law, "learning": STUDY_LEARNING}
            if duration is not None:
                data["simulation"] = {**data["simulation"], "duration": duration}
            out.append(SweepRun({"law": law, **run.labels}, data, run.base_dir))
    return out


def ratios(table: SweepTable, law: str, mode: str) -> tuple[list[float], int, int]:
    """(5th/1st visit RMS ratios of ``mode`` per run, runs that stopped, runs) for one law."""
    runs = [r for r in table.runs() if r.labels["law"] == law]
    out = [r.rms[mode][4] / r.rms[mode][0] for r in runs if r.stopped is None and len(r.rms.get(mode, [])) >= 5]
    return out, sum(r.stopped is not None for r in runs), len(runs)


def montecarlo_report(path: str | Path, runs: int = 200, seed: int = 0, workers: int = -1,
                      duration: float | None = None, table_path: str | Path | None = None) -> Path:
    """Run the study and write the report (and the whole table as CSV next to it, or at ``table_path``).

    ``runs`` draws from ``seed``; ``duration`` [s] of each run (None: the cycle's); ``workers``: joblib jobs (-1:
    every core). Returns ``path``. Raises ConfigError (a report or table path that cannot be written: checked
    before any run).
    """
    path = _report.check_path(path)
    csv = _report.check_path(table_path if table_path is not None else path.with_suffix(".csv"), "table path")
    start = time.perf_counter()
    table = sweep(montecarlo_runs(runs, seed, duration), n_jobs=workers, progress=True)
    table.to_csv(csv)
    return _report.write(path, render(table, runs, seed, time.perf_counter() - start, csv.name))


def render(table: SweepTable, runs: int, seed: int, seconds: float, csv: str) -> str:
    """The Markdown report."""
    lines = ["# Monte Carlo: the UR5 cycle with random payloads and initial estimates", "",
             _report.generated(f"piecewise-adaptive montecarlo --runs {runs}", seconds)
             + f" {runs} draws (seed {seed}), each run with both bank laws on the bundled `ur5_payload_cycle` "
             f"(80 s, five visits per mode) with learning `{STUDY_LEARNING}`, every other setting as bundled. Drawn "
             "uniformly:", ""]
    lines += [f"- `{key}` in [{low:g}, {high:g}]" for key, (low, high) in DISTRIBUTIONS.items()]
    lines += ["", "| law | mode | runs | stopped | 5th/1st RMS: 5th percentile | median | 95th percentile |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for law in LAWS:
        for mode in ("empty", "carrying"):
            values, stopped, total = ratios(table, law, mode)
            cells = _percentiles(values)
            lines.append(f"| {law} | {mode} | {total} | {stopped} ({stopped / max(total, 1):.0%}) | {cells} |")
    lines += ["", f"Every visit of every run is in `{csv}` (one row per visit; the drawn values are its first "
              "columns).", ""]
    return "\n".join(lines)


def _percentiles(values: Sequence[float]) -> str:
    if not values:
        return "– | – | –"
    p5, p50, p95 = np.percentile(np.asarray(values), [5, 50, 95])
    return f"{p5:.3f} | {p50:.3f} | {p95:.3f}"
