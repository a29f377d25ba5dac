"""The thesis's Case I: the mode bank against the single estimate on the two-link arm.

Run ``python examples/two_link_mode_bank.py [--duration S] [--out DIR]``: prints the per-visit
table of both laws and writes ``DIR/two_link_mode_bank.png``.
"""

import argparse
from pathlib import Path

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_error_comparison


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=100.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    runs = {}
    for label, name in [("mode bank", "thesis_case1_adaptive"), ("single estimate", "thesis_case1_existing")]:
        scenario = pa.load_scenario(name).replace(duration=args.duration)
        runs[label] = scenario.run(progress=True)
        print(f"\n{label}:\n{runs[label].visits()}")

    path = args.out / "two_link_mode_bank.png"
    plot_error_comparison(runs, path, "Thesis Case I: mode bank vs single estimate")
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
