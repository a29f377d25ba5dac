"""What any causal detector can reach: the told-mode bank told each switch D seconds late, against told on time.

An oracle detector that is never wrong and needs D to see a switch: the sampled loop of the detection study's
scenario (``studies.detection.scenario_for``), told the mode of ``t − D`` at each sample instead of the mode of t
(``RealtimeController.step`` wrapped). A switch at a sample instant leaves no trace in that sample's q and q̇, so
the earliest a detector at the control samples can act is one period after it (D = 1 ms at 1 kHz). Prints each
visit's RMS tracking error [mrad] and its ratio to told on time, then the study's detector on the same run.

    python benchmarks/detection_bound.py [CASE [LAW [DURATION [noise]]]]   # default: ur5 mode_bank 32

CASE is a case of the study (ur5, ur5_noise, ...) or a scenario file of your own arm, run as the study runs its
cases (``studies.detection.detecting``: sampled at 1 kHz, logged at every sample, its learning kept); ``noise``
adds the study's measurement noise to a scenario file's runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.studies import detection

DELAYS = (0.0, 1e-3, 2e-3, 5e-3)  # [s]


def _scenario(case: str, law: str, how: str, duration: float, noise: bool) -> pa.Scenario:
    if case.endswith(".toml"):
        own = detection.detecting(pa.load_scenario(Path(case)), how, noise=noise, law=law)  # type: ignore[arg-type]
        return own.replace(duration=duration)
    return detection.scenario_for(case, law, how, duration=duration)  # type: ignore[arg-type]


def main(case: str = "ur5", law: str = "mode_bank", duration: float = 32.0, noise: bool = False) -> None:
    sc = _scenario(case, law, "told", duration, noise)
    segments = sc.schedule.segments(duration)
    rows = {f"told {1e3 * d:g} ms late": [1e3 * v.rms_error for v in detection.told_late(sc, d).visits()]
            for d in DELAYS}
    result = _scenario(case, law, "detected", duration, noise).run()
    visits = result.visits()
    rows["detected"] = [1e3 * v.rms_error for v in visits]
    delays = " ".join(f"{1e3 * v.detection_delay:6.1f}" for v in visits)
    false = max(0, int(np.count_nonzero(np.diff(result.mode_used))) - int(np.count_nonzero(np.diff(result.mode))))
    base = rows["told 0 ms late"]
    print(f"{case}{' with noise' if noise else ''}, {law}, {duration:g} s; visits: "
          f"{' '.join(s.mode for s in segments)}")
    print("per-visit RMS |e| [mrad] (ratio to told on time)")
    for label, rms in rows.items():
        print(f"  {label:<16}" + " ".join(f"{r:7.3f} ({r / b:5.2f})" for r, b in zip(rms, base, strict=True)))
    print(f"  detection delay of each visit [ms]: {delays}; false switches: {false}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("case", nargs="?", default="ur5", help="a case of the study or a scenario file (.toml)")
    parser.add_argument("law", nargs="?", default="mode_bank", choices=detection.LAWS)
    parser.add_argument("duration", nargs="?", type=float, default=32.0, help="[s]")
    parser.add_argument("noise", nargs="?", choices=["noise"], help="the study's measurement noise (scenario files)")
    args = parser.parse_args()
    main(args.case, args.law, args.duration, args.noise == "noise")
