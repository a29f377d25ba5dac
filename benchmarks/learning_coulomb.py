"""Concurrent learning with Coulomb friction in the plant and the model: our own 4-joint arm of the detection study
(benchmarks/detection_own_arm/arm4_coulomb.toml: viscous and Coulomb friction on every joint, a 0.25 kg wrist, three
payloads in 3 s visits, 36 s), told its mode.

    .venv/bin/python benchmarks/learning_coulomb.py [mode_bank|slotine_li_bank] [--extra] [--noise] [--stick S]

``--extra``: the plant has more friction than the model's prior (viscous +0.3…0.02, Coulomb +0.5…0.05 per joint), so
friction must be learnt; the learnt friction is printed against the plant's (the validation error compares with the
model's θ* and is not printed then). ``--noise``: measurement noise 1e-4 rad, 1e-3 rad/s. ``--stick S``: the
controller's ``stick_speed`` [rad/s] (default 0: every row to the stack).

Prints the per-visit RMS, the validation errors, and the rows of the filtered torque equation Φθ* = y along the run
(replayed through the learner's filter): their error at θ* over all rows and over those ``TorqueFilter.sliding``
keeps, and the share kept per joint. The joints stick at reversals (the plant's F_c sign q̇ chatters about q̇ = 0: a
friction anywhere in ±F_c), and rows there miss by up to 2 F_c.

Measured (3rd visits, told), with the default stick_speed 0 (as 1735e40) and with --stick 0.01:
- rows at θ*: 2e-3 to 1.3e-2 N·m RMS over all rows, 5e-6 to 6e-5 N·m over the sliding ones (50-79 % kept);
- slotine_li_bank: RMS 0.24-0.39 → 0.09-0.26 mrad, validation errors 0.04-0.06 → 0.01-0.04 %; with --extra
  0.27-0.78 → 0.10-0.25 mrad (friction learnt to 0.1 %, then to the printed digits); with --noise 0.08-0.28 mrad;
- mode_bank: 1.9-15 → 1.2-14.5 mrad, 0.07-2.3 → 0.07-2.0 %. Its tracking error's gradient biases F̂_c by 10-30 % (its
  feed-forward F̂_c sign q̇_r leaves F̂_c (sign q̇_r − sign q̇) in the error equation at every reversal). Leaving
  friction to the stack once in use gave 0.07-0.20 mrad here, but 1.53 mrad against 0.68 on the Menagerie's FR3 (its
  stack's F̂_c of joint 2 at 0.81 N·m against 1.14), so it was not kept.
The FR3 (benchmarks/menagerie.py, 20 s) is why stick_speed is 0 by default: its joints reverse cleanly in MuJoCo
(one sign change per reversal) and those rows are where F_c is told from the rest; with 0.01, mode_bank's part visits
drifted 0.71 → 1.88 → 2.25 mrad (0.63-0.71 with 0).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.torque_filter import TorqueFilter

HERE = Path(__file__).resolve().parent / "detection_own_arm"
EXTRA = {"viscous": (0.3, 0.2, 0.1, 0.02), "coulomb": (0.5, 0.4, 0.3, 0.05)}


def rows(result: pa.Result, robot: pa.Robot, bandwidth: float, stick: float) -> None:
    """The filtered torque equation's error at the plant's θ* over the run, all rows and those sliding at ``stick``."""
    flt = TorqueFilter(robot, bandwidth, stick_speed=stick)
    t, q, v, tau, mode = result.t, result.q, result.v, result.tau, result.mode
    theta = result.theta_true
    flt.restart(q[0], v[0])
    errors, kept = [], []
    for i in range(1, len(t)):
        if mode[i] != mode[i - 1]:
            flt.restart(q[i], v[i])
            continue
        flt.step(q[i], v[i], t[i] - t[i - 1], tau[i - 1], tau[i - 1])
        errors.append(flt.phi @ theta[mode[i]] - flt.y)
        kept.append(flt.sliding)
    error, sliding = np.array(errors), np.array(kept)
    print("rows at θ*, RMS per joint [N·m]: all", np.sqrt(np.mean(error**2, axis=0)).round(6),
          "sliding", np.sqrt((np.where(sliding, error, 0.0) ** 2).sum(axis=0) / sliding.sum(axis=0)).round(6),
          "kept", sliding.mean(axis=0).round(2))


def main(law: str = "mode_bank", extra: bool = False, noise: bool = False, stick: float = 0.0) -> None:
    sc = pa.load_scenario(HERE / "arm4_coulomb.toml")
    sim = sc.simulation
    if extra:
        sim = dataclasses.replace(sim, **EXTRA)
    if noise:
        sim = dataclasses.replace(sim, position_noise=1e-4, velocity_noise=1e-3)
    sc = dataclasses.replace(sc, simulation=sim, controller=dataclasses.replace(sc.controller, kind=law,
                                                                                 stick_speed=stick))
    result = sc.run()
    print(result.visits())
    if extra:
        lay = sc.robot.layout
        plant = sc.robot.parameters()
        plant[lay.viscous] += EXTRA["viscous"]
        plant[lay.coulomb] += EXTRA["coulomb"]
        for m, name in enumerate(result.mode_names):
            last = np.flatnonzero(result.mode == m)[-1]
            est = result.theta_hat[last, result.slot_of_mode[m]]
            print(f"{name}: viscous {est[lay.viscous].round(3)} coulomb {est[lay.coulomb].round(3)}")
        print(f"plant: viscous {plant[lay.viscous].round(3)} coulomb {plant[lay.coulomb].round(3)}")
    else:
        print(pa.validation_errors(result, sc.robot))
        rows(result, sc.robot, sc.controller.filter_bandwidth, stick or 0.01)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("law", nargs="?", default="mode_bank", choices=["mode_bank", "slotine_li_bank"])
    parser.add_argument("--extra", action="store_true", help="more friction in the plant than in the model's prior")
    parser.add_argument("--noise", action="store_true", help="measurement noise 1e-4 rad, 1e-3 rad/s")
    parser.add_argument("--stick", type=float, default=0.0, help="the controller's stick_speed [rad/s]")
    args = parser.parse_args()
    main(args.law, args.extra, args.noise, args.stick)
