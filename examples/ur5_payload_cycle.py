"""A UR5 that picks up and puts down a 3 kg part every 8 s, controlled by a mode bank.

Builds the scenario in Python (the same as ``scenarios/ur5_payload_cycle.toml``), prints one row per
visit of a mode and writes ``DIR/ur5_payload_cycle.png``.
Run ``python examples/ur5_payload_cycle.py [--duration S] [--out DIR]``.
"""

import argparse
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=80.0, help="simulated time [s]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    arm = pa.Robot.from_example("ur5")
    carrying = arm.with_payload(3.0, com=[0.0, 0.0, 0.12], inertia=[0.005] * 3, frame="tool0")
    home = np.array([0.0, -1.2, 1.5, -1.9, -np.pi / 2, 0.0])
    reference = pa.Sinusoid(  # 8 s periodic: every visit of a mode sees the same motion
        6, amplitude=[0.6, 0.4, 0.5, 0.5, 0.5, 0.8], frequency=[0.125, 0.25, 0.125, 0.25, 0.375, 0.25],
        phase=[0.0, 0.5, 1.0, 1.5, 2.0, 2.5], offset=home,
    )
    q0, v0, _ = reference.evaluate(0.0)
    scenario = pa.Scenario(
        robot=arm,
        modes=[pa.Mode("empty", arm), pa.Mode("carrying", carrying)],
        schedule=pa.PeriodicSchedule(["empty", "carrying"], period=8.0),
        reference=reference,
        controller=pa.ControllerSettings(kind="mode_bank", k0=100.0, k1=20.0, q_weight=1.0, gamma=0.1,
                                         freeze=("armature",)),
        simulation=pa.SimulationSettings(dt=1e-3, duration=args.duration, log_every=5),
        q0=q0, v0=v0, name="ur5_payload_cycle",
    )
    result = scenario.run(progress=True)
    print(result.visits())
    path = args.out / "ur5_payload_cycle.png"
    plot_result(result, path)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
