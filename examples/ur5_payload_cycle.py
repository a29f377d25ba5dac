"""A UR5 that picks up a 3 kg part every 8 s
=========================================

The scenario of ``scenarios/ur5_payload_cycle.toml``, built in Python: the arm, its two modes (empty, carrying a
3 kg part at the tool), the schedule, an 8 s periodic motion of all six joints and a mode bank. It prints one row
per visit of a mode and writes ``DIR/ur5_payload_cycle.png``, the standard figure (errors, input, estimates).

Run ``python examples/ur5_payload_cycle.py [--duration S] [--out DIR]``. The default 24 s are three visits (the
empty mode's second one already tracks better than its first); ``--duration 80`` shows ten, each mode's error
falling visit after visit.
"""

import argparse
import contextlib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=24.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    arm = pa.Robot.from_example("ur5")
    carrying = arm.with_payload(3.0, com=[0.0, 0.0, 0.12], inertia=[0.005] * 3, frame="tool0")  # [kg], [m], [kg·m²]
    home = np.array([0.0, -1.2, 1.5, -1.9, -np.pi / 2, 0.0])  # [rad]
    reference = pa.Sinusoid(  # 8 s periodic: every visit of a mode sees the same motion
        6, amplitude=[0.6, 0.4, 0.5, 0.5, 0.5, 0.8], frequency=[0.125, 0.25, 0.125, 0.25, 0.375, 0.25],
        phase=[0.0, 0.5, 1.0, 1.5, 2.0, 2.5], offset=home,
    )
    q0, v0, _ = reference.evaluate(0.0)
    scenario = pa.Scenario(
        robot=arm, modes=[pa.Mode("empty", arm), pa.Mode("carrying", carrying)],
        schedule=pa.PeriodicSchedule(["empty", "carrying"], period=8.0), reference=reference,
        controller=pa.ControllerSettings(kind="mode_bank", k0=100.0, k1=20.0, q_weight=1.0, gamma=0.1,
                                         freeze=("armature",)),
        simulation=pa.SimulationSettings(dt=1e-3, duration=args.duration, log_every=5),
        q0=q0, v0=v0, name="ur5_payload_cycle",
    )
    result = scenario.run()
    print(result.visits())
    fig = plot_result(result, args.out / "ur5_payload_cycle.png")
    print(f"wrote {args.out / 'ur5_payload_cycle.png'}")
    with contextlib.suppress(ValueError):  # matplotlib >= 3.11: pyplot adopts the figure (the docs' gallery shows it)
        plt.figure(fig)


if __name__ == "__main__":
    main()
