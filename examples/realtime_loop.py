"""Your own real-time loop
=======================

The controller's ``step()`` driving a simulated UR5 sample by sample, as it would drive a real arm. It prints the
RMS tracking error of every visit, plots ‖q − q_d‖ into ``DIR/realtime_loop.png`` and saves the learnt bank, which
``pa.make_controller(..., bank=pa.ModeBank.load(...))`` starts the next shift from.

Run ``python examples/realtime_loop.py [--duration S] [--rate HZ] [--out DIR]``: 16 s are a visit of each mode (the
UR5 cycle: empty ↔ 3 kg every 8 s), ``--duration 32`` each mode's return. One BLAS thread, as a real-time loop wants.
"""

import argparse
import os
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before NumPy loads OpenBLAS (README, "Performance")
import matplotlib.pyplot as plt
import numpy as np

import piecewise_adaptive as pa


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=16.0, help="run time [s]")
    parser.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot and the saved bank")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scenario = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(scenario)
    plants = {m.name: m.robot for m in scenario.modes}  # stands in for the real arm in each mode
    q, v = scenario.q0.copy(), scenario.v0.copy()
    period, h = 1.0 / args.rate, 0.25 / args.rate  # the plant takes 4 steps of h per control period
    visits: list[tuple[str, list[tuple[float, float]]]] = []  # per visit: its mode, (t [s], ‖q − q_d‖ [rad])
    for k in range(int(args.duration * args.rate)):
        t = k * period
        mode = scenario.schedule.mode_at(t, args.duration)
        tau = ctrl.step(t, q, v, mode=mode)  # read the encoders, compute, ...
        for _ in range(4):  # ... send the torques: the plant moves for one period
            v = v + h * plants[mode].forward_dynamics(q, v, tau)
            q = q + h * v
        if not visits or visits[-1][0] != mode:
            visits.append((mode, []))
        visits[-1][1].append((t + period, float(np.linalg.norm(q - scenario.reference.evaluate(t + period)[0]))))

    fig, ax = plt.subplots(figsize=(8, 3), layout="constrained")
    for k, (mode, samples) in enumerate(visits):
        times, errors = np.array(samples).T
        print(f"{mode:<10} RMS |q - q_d| = {np.sqrt(np.mean(errors**2)):.3e} rad")
        ax.semilogy(times, errors, color=f"C{scenario.mode_names.index(mode)}", label=mode if k < 2 else None)
    ax.set(xlabel="time t [s]", ylabel="‖q − q_d‖ [rad]", title="UR5 driven by step(), 1 kHz")
    ax.legend()
    fig.savefig(args.out / "realtime_loop.png", dpi=90)
    ctrl.bank.save(args.out / "shift1.bank")  # the scenario's law is a mode bank: one slot per mode


if __name__ == "__main__":
    main()
