"""The UR5 cycle on a plant we did not write: MuJoCo
==================================================

MuJoCo builds the arm from the same URDF and steps it at 1 kHz with its own integrator; at each sample the
controller's ``step()`` reads MuJoCo's joint state and the mode, and the payload is put on MuJoCo's body at each
switch (``[simulation] plant = "mujoco"``, with ``control = "sampled"``). It prints the RMS tracking error of every
visit and writes ``DIR/mujoco_loop.png``, the standard figure of the run. Needs the extra:
``pip install 'piecewise_adaptive[mujoco]'``.

Run ``python examples/mujoco_loop.py [--duration S] [--kind slotine_li_bank] [--out DIR]``. The default 16 s are one
visit of each mode; ``--duration 80`` shows the cycle learning on MuJoCo as it does on Pinocchio, visit after visit.
"""

import argparse
import contextlib
import dataclasses
from pathlib import Path

import matplotlib.pyplot as plt

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=16.0, help="run time [s]")
    parser.add_argument("--kind", default="slotine_li_bank", help="controller kind")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    scenario = pa.load_scenario("ur5_payload_cycle")  # the bundled cycle: empty ↔ 3 kg every 8 s
    scenario = dataclasses.replace(
        scenario, controller=dataclasses.replace(scenario.controller, kind=args.kind),
        simulation=dataclasses.replace(scenario.simulation, duration=args.duration, control="sampled", plant="mujoco"),
    )
    result = scenario.run()  # MuJoCo's q, q̇ and the mode are all the controller sees
    for visit in result.visits():
        print(f"{visit.mode:<10} visit {visit.number}: RMS |q - q_d| = {visit.rms_error:.3e} rad")
    fig = plot_result(result, args.out / "mujoco_loop.png", f"UR5 cycle on MuJoCo ({args.kind})")
    print(f"wrote {args.out / 'mujoco_loop.png'}")
    with contextlib.suppress(ValueError):  # matplotlib >= 3.11: pyplot adopts the figure (the docs' gallery shows it)
        plt.figure(fig)


if __name__ == "__main__":
    main()
