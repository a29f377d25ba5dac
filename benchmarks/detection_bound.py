"""What any causal detector can reach: the told-mode bank told each switch D seconds late, against told on time.

An oracle detector that is never wrong and needs D to see a switch: the sampled loop of the detection study's
scenario (``studies.detection.scenario_for``), told the mode of ``t − D`` at each sample instead of the mode of t
(``RealtimeController.step`` wrapped). A switch at a sample instant leaves no trace in that sample's q and q̇, so
the earliest a detector at the control samples can act is one period after it (D = 1 ms at 1 kHz). Prints each
visit's RMS tracking error [mrad] and its ratio to told on time, then the study's detector on the same run.

    python benchmarks/detection_bound.py [CASE [LAW [DURATION]]]   # default: ur5 mode_bank 32
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("PIECEWISE_ADAPTIVE_CORE", "python")  # the wrapped step must run for every sample

import numpy as np

from piecewise_adaptive.loop import realtime
from piecewise_adaptive.studies import detection

DELAYS = (0.0, 1e-3, 2e-3, 5e-3)  # [s]


def main(case: str = "ur5", law: str = "mode_bank", duration: float = 32.0) -> None:
    sc = detection.scenario_for(case, law, "told", duration=duration)  # type: ignore[arg-type]
    segments = sc.schedule.segments(duration)
    starts, names = np.array([s.start for s in segments]), [s.mode for s in segments]
    step, late = realtime.RealtimeController.step, [0.0]

    def told_late(self: realtime.RealtimeController, t: float, q: object, v: object, mode: object = None,
                  a_meas: object = None, **kwargs: object) -> object:
        if mode is not None:
            mode = names[max(0, int(np.searchsorted(starts, float(t) - late[0] + 1e-12, side="right")) - 1)]
        return step(self, t, q, v, mode, a_meas, **kwargs)  # type: ignore[arg-type]

    realtime.RealtimeController.step = told_late  # type: ignore[assignment,method-assign]
    rows: dict[str, list[float]] = {}
    try:
        for d in DELAYS:
            late[0] = d
            rows[f"told {1e3 * d:g} ms late"] = [1e3 * v.rms_error for v in sc.run().visits()]
    finally:
        realtime.RealtimeController.step = step  # type: ignore[method-assign]
    run = detection.run_one(case, law, "detected", None, duration=duration)  # type: ignore[arg-type]
    rows["detected"] = [1e3 * v[1] for v in run.visits]
    delays = " ".join(f"{1e3 * v[2]:6.1f}" for v in run.visits)
    base = rows["told 0 ms late"]
    print(f"{case}, {law}, {duration:g} s; visits: {' '.join(s.mode for s in segments)}")
    print("per-visit RMS |e| [mrad] (ratio to told on time)")
    for label, rms in rows.items():
        print(f"  {label:<16}" + " ".join(f"{r:7.3f} ({r / b:5.2f})" for r, b in zip(rms, base, strict=True)))
    print(f"  detection delay of each visit [ms]: {delays}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(*args[:2], *(float(a) for a in args[2:3]))  # type: ignore[arg-type]
