"""Mode detection on arms of our own (3 s visits, three payloads), told against detected, as the study runs its
cases (``studies.detection.detecting``: sampled at 1 kHz, logged at every sample, hint-free).

    .venv/bin/python benchmarks/detection_own_arm.py [FILE] [--law L] [--noise] [--learning M] [--duration S]

FILE is a scenario file (default: detection_own_arm/arm4_light_wrist.toml, a 0.25 kg wrist; arm5.toml, arm6.toml
(an independent check's 6-joint arm, a 2 kg payload) and arm4_coulomb.toml, with joint friction, are beside it);
``--noise`` adds the study's measurement noise (q 1e-4 rad, q̇ 1e-3 rad/s); the file's own ``[detection]`` settings
and law (``[controller] kind``, unless ``--law`` is given) are kept. Prints per visit the RMS ‖q − q_d‖ [mrad] told
and detected and their ratio, the detection delay [ms] and the time on a wrong slot [ms] (a visit whose mode was
served by another slot from its first sample has delay 0 and wrong 3000), and the false switches (switches of the
mode used beyond the true ones) with the share of the samples on a wrong slot (two swapped slots switch when the
modes do: no false switch, half of the time wrong). ``--seed`` draws another noise.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.studies import detection

HERE = Path(__file__).resolve().parent / "detection_own_arm"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?", default=str(HERE / "arm4_light_wrist.toml"))
    parser.add_argument("--law", default=None, choices=["mode_bank", "slotine_li_bank"],
                        help="the law (default: the file's [controller] kind)")
    parser.add_argument("--noise", action="store_true")
    parser.add_argument("--learning", default=None, choices=["gradient", "composite", "concurrent"])
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--seed", type=int, default=None, help="the noise's seed (default: the study's, 1)")
    args = parser.parse_args()
    base = pa.load_scenario(Path(args.file))
    runs = {}
    for how in ("told", "detected"):
        sc = detection.detecting(base, how, noise=args.noise, law=args.law, learning=args.learning)
        if args.seed is not None:
            sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, seed=args.seed))
        learning, law = sc.controller.learning_method, sc.controller.kind
        runs[how] = sc.replace(duration=args.duration).run()
    told, detected = runs["told"].visits(), runs["detected"].visits()
    result = runs["detected"]
    false = int(np.count_nonzero(np.diff(result.mode_used))) - int(np.count_nonzero(np.diff(result.mode)))
    wrong = float(np.mean(result.mode_used != result.found_as[result.mode]))  # (a swapped slot switches rightly)
    print(f"{Path(args.file).name}, {law}, learning {learning}, "
          f"{'noise' if args.noise else 'clean'}, {result.t[-1]:.0f} s: {false} false switches, "
          f"{100 * wrong:.1f} % of the samples on a wrong slot")
    print(f"{'visit':>5} {'mode':>10} {'told':>9} {'detected':>9} {'ratio':>6} {'delay [ms]':>10} {'wrong [ms]':>10}")
    for k, (a, b) in enumerate(zip(told, detected, strict=True), start=1):
        print(f"{k:5d} {b.mode:>10} {a.rms_error * 1e3:9.3f} {b.rms_error * 1e3:9.3f} "
              f"{b.rms_error / a.rms_error:6.2f} {b.detection_delay * 1e3:10.1f} {b.wrong_time * 1e3:10.1f}")


if __name__ == "__main__":
    main()
