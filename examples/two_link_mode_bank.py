"""The thesis's Case I: mode bank against single estimate
======================================================

The thesis's two-link arm switches between a heavy and a light second link every 10 s. The mode bank keeps one
estimate per mode and only the active one learns; the single estimate (the "existing" law of sec. 5.5) is shared by
both modes and re-learns at every switch. The script prints the per-visit table of both laws and writes
``DIR/two_link_mode_bank.png``: ‖q − q_d‖ of both on one axis, the modes shaded.

Run ``python examples/two_link_mode_bank.py [--duration S] [--out DIR]``. The default 40 s are two visits of each
mode; ``--duration 100`` is the thesis's whole run (five visits each, the reproduction study's tables).
"""

import argparse
import contextlib
from pathlib import Path

import matplotlib.pyplot as plt

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_error_comparison


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=40.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    runs = {}  # the two bundled scenarios differ only in the controller's kind
    for label, name in [("mode bank", "thesis_case1_adaptive"), ("single estimate", "thesis_case1_existing")]:
        scenario = pa.load_scenario(name).replace(duration=args.duration)
        runs[label] = scenario.run()
        print(f"\n{label}:\n{runs[label].visits()}")  # a row per visit: from the 1st switch, the bank is lower

    path = args.out / "two_link_mode_bank.png"
    fig = plot_error_comparison(runs, path, "Thesis Case I: mode bank vs single estimate")
    print(f"\nwrote {path}")
    with contextlib.suppress(ValueError):  # matplotlib >= 3.11: pyplot adopts the figure (the docs' gallery shows it)
        plt.figure(fig)


if __name__ == "__main__":
    main()
