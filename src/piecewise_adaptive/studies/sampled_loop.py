"""What a digital loop costs the method: the four adaptive laws on the UR5 cycle under four conditions.

(a) continuous time, exact q̈ (the thesis's setting); (b) sampled at 1 kHz, q̈ by finite differences;
(c) (b) with encoder noise, velocity noise, joint friction the model omits, and σ-modification on;
(d) (c) at 500 Hz with the URDF's torque limits; Slotine–Li's K_D by bandwidth (KD_bandwidth = 10, the
default), since the cycle's absolute K_D = 10 puts a 597 1/s pole on the wrist, which the pre-run check
refuses at 500 Hz.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path

from piecewise_adaptive._typing import ControllerKind
from piecewise_adaptive.studies import _report
from piecewise_adaptive.studies._conditions import CONDITIONS, condition_scenario
from piecewise_adaptive.sweep import SweepRun, sweep

LAWS: tuple[ControllerKind, ...] = ("mode_bank", "computed_torque", "slotine_li_bank", "slotine_li")
@dataclass(frozen=True)
class ConditionRun:
    law: str
    condition: str
    rms: dict[str, list[float]]
    saturations: int
    stopped: str | None


def realtime_report(path: str | Path, duration: float | None = None, workers: int = -1) -> Path:
    """Run every law under every condition and write the table to ``path``; ``duration`` [s] of each run (None: the
    cycle's), ``workers``: joblib jobs (-1: every core). Returns ``path``. Raises ConfigError (a report path that
    cannot be written: checked before any run)."""
    path = _report.check_path(path)
    start = time.perf_counter()
    jobs = [SweepRun({"law": law, "condition": c}, functools.partial(condition_scenario, law, c, duration))
            for c in CONDITIONS for law in LAWS]
    table = sweep(jobs, n_jobs=workers, progress=False)
    runs = [ConditionRun(str(r.labels["law"]), str(r.labels["condition"]), r.rms, r.saturations, r.stopped)
            for r in table.runs()]
    _report.write(path, _render(runs, time.perf_counter() - start))
    return path


def _render(runs: list[ConditionRun], seconds: float) -> str:
    lines = ["# The method in a digital loop", "",
             _report.generated("piecewise-adaptive realtime", seconds)
             + " UR5 payload cycle, recommended settings, 80 s. Conditions:", ""]
    lines += [f"- ({k}) {v}" for k, v in CONDITIONS.items()]
    lines += ["", "| law | condition | empty 1st | empty 5th | carrying 1st | carrying 5th | saturated samples | "
              "bounded |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in runs:
        if r.stopped:
            lines.append(f"| {r.law} | {r.condition} | – | – | – | – | – | no: {r.stopped} |")
            continue
        cells = []
        for mode in ("empty", "carrying"):
            v = r.rms.get(mode, [])
            cells += [f"{v[0]:.2e}" if v else "–", f"{v[4]:.2e}" if len(v) > 4 else "–"]
        lines.append(f"| {r.law} | {r.condition} | " + " | ".join(cells) + f" | {r.saturations} | yes |")
    lines.append("")
    by = {(r.law, r.condition): r for r in runs}
    sl = by.get(("slotine_li_bank", "b"))
    ratios = {m: v[4] / v[0] for m, v in sl.rms.items() if len(v) > 4} if sl and not sl.stopped else {}
    if ratios:  # a shortened run may have no fifth visit
        lines.append("- Under (b), `slotine_li_bank` fifth / first visit: "
                     + ", ".join(f"{m} {x:.3f}" for m, x in ratios.items())
                     + (" — within the 25 % floor." if all(x <= 0.25 for x in ratios.values()) else " — ABOVE 25 %."))
    stopped = [f"{r.law} ({r.condition})" for r in runs if r.stopped]
    lines.append(f"- Runs that did not stay bounded: {', '.join(stopped) if stopped else 'none'}.")
    lines.append("")
    return "\n".join(lines) + "\n"
