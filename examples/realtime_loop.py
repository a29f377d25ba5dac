"""A real-time loop: the controller's step() driving our simulated UR5, as it would drive a real arm.

Run ``python examples/realtime_loop.py [--duration S] [--rate HZ] [--out DIR]``. It prints the RMS
tracking error of every visit and saves the learnt bank, which ``--bank-in`` (or
``pa.make_controller(..., bank=pa.ModeBank.load(...))``) starts the next shift from.
"""

import argparse
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=32.0, help="run time [s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the saved bank")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    scenario = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(scenario)
    plants = {m.name: m.robot for m in scenario.modes}  # stands in for the real arm in each mode
    q, v = scenario.q0.copy(), scenario.v0.copy()
    period, substeps = 1.0 / args.rate, 4
    visits: list[tuple[str, list[float]]] = []
    for k in range(int(args.duration * args.rate)):
        t = k * period
        mode = scenario.schedule.mode_at(t, args.duration)
        tau = ctrl.step(t, q, v, mode=mode)  # read the encoders, compute, ...
        h = period / substeps  # ... send the torques: the plant moves for one period
        for _ in range(substeps):
            v = v + h * plants[mode].forward_dynamics(q, v, tau)
            q = q + h * v
        if not visits or visits[-1][0] != mode:
            visits.append((mode, []))
        visits[-1][1].append(float(np.linalg.norm(q - scenario.reference.evaluate(t + period)[0])))

    for mode, errors in visits:
        print(f"{mode:<10} RMS |q - q_d| = {np.sqrt(np.mean(np.square(errors))):.3e} rad")
    bank = ctrl.bank
    if bank is not None:
        bank.save(args.out / "shift1.bank")
        print(f"wrote {args.out / 'shift1.bank'}")


if __name__ == "__main__":
    main()
