"""Identification from a real robot's log: the public Franka Emika Panda exciting trajectory (Gaz, Cognetti, Oliva,
Robuffo Giordano & De Luca, RA-L 2019; github.com/marcocognetti/FrankaEmikaPandaDynModel, GPL-3: read from where it
lies, never copied here).

    python benchmarks/identify.py PATH     # PATH: a clone of that repository (or its rbt_log folder)

Prints the hold-out torque error (fit on the first 70 %, checked on the last 30 %) of the URDF's own values and of
``pa.identify`` (defaults plus friction; least squares, and the physically consistent fit), the edge ratio, the
masses against the URDF's, and the run time, each against its floor of issue 31. Downloads nothing.
"""

from __future__ import annotations

import argparse
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.identification import JointLog, identify

FILES = "matlab/data/Exciting_Traj/Trajectory_1/rbt_log/exciting_traj_{}.txt"


def panda_log(path: Path, names: list[str]) -> JointLog:
    """The log's four text files (one value a line, 7 a sample, sample-major) as a JointLog."""
    folder = path if (path / "exciting_traj_time.txt").is_file() else path / Path(FILES).parent
    if not (folder / "exciting_traj_time.txt").is_file():
        sys.exit(f"{path}: not a clone of marcocognetti/FrankaEmikaPandaDynModel (no {FILES.format('time')})")

    def read(what: str) -> np.ndarray:
        return np.loadtxt(folder / f"exciting_traj_{what}.txt")

    t = read("time")
    q, v, tau = (read(w).reshape(t.size, 7) for w in ("positions", "velocity", "torques"))
    return JointLog(t, q, v, tau, tuple(names), source=str(folder))


def without_hand(robot: pa.Robot) -> np.ndarray:
    """θ of the same URDF with the hand and fingers removed (what the log's arm carried: nothing)."""
    root = ET.fromstring(robot.urdf_xml or "")  # noqa: S314  (example-robot-data's own URDF)
    hand = {"panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"}
    for element in list(root):
        child = element.find("child")
        if element.get("name") in hand or (child is not None and child.get("link") in hand):
            root.remove(element)
    arm = pa.Robot.from_urdf_text(ET.tostring(root, encoding="unicode"), name="panda (no hand)", friction=True)
    if arm.parameter_names() != robot.parameter_names():
        sys.exit("the URDF without its hand has another parameter layout")
    return arm.parameters()


def main(path: Path) -> None:
    robot = pa.Robot.from_example("panda", friction=True)
    log = panda_log(path, robot.joint_names)
    print(f"{log.n_samples} samples, {log.t[-1] - log.t[0]:.2f} s, from {log.source}")
    rows = []
    for consistent in (False, True):
        started = time.perf_counter()
        ident = identify(robot, log, consistent=consistent)
        seconds = time.perf_counter() - started
        rows.append((ident, seconds))
        print()
        print(ident.summary())
    started = time.perf_counter()
    armonly = identify(robot, log, prior=without_hand(robot))
    rows.append((armonly, time.perf_counter() - started))
    print()
    print("the same, with the URDF's arm without its hand as the prior:")
    print(armonly.summary())
    ident, seconds = rows[1]
    ratio = ident.masses()[:, 0] / ident.masses()[:, 1]
    print("\n| torque prediction on the last 30 % (fit on the first 70 %) | overall | raw τ | edge ratio |")
    print("| --- | --- | --- | --- |")
    prior = ident.prior_holdout
    print(f"| the URDF's values (`Robot.from_example('panda')`, hand included) | {100 * prior.overall:.2f} % "
          f"| {100 * prior.raw:.2f} % | {prior.edge_ratio:.2f} |")
    labels = ["`pa.identify(robot, log, consistent=False)`: base parameters, WLS", "`pa.identify(robot, log)`: "
              "consistent, the URDF (hand included) as the prior", "the same, prior: the URDF's arm without the hand"]
    for label, (r, s) in zip(labels, rows, strict=True):
        print(f"| {label} (friction, offsets; {s:.1f} s) | {100 * r.holdout.overall:.2f} % "
              f"| {100 * r.holdout.raw:.2f} % | {r.holdout.edge_ratio:.2f} |")
    print()
    checks = [
        ("hold-out <= 1.5 % (consistent)", ident.holdout.overall <= 0.015, f"{100 * ident.holdout.overall:.2f} %"),
        ("physically consistent", bool(np.all(ident.smallest_eigenvalues() > 0.0)),
         f"smallest eigenvalue {ident.smallest_eigenvalues().min():.3g}"),
        ("every mass within 0.5-2x the URDF's", bool(np.all((ratio >= 0.5) & (ratio <= 2.0))),
         "ratios " + ", ".join(f"{x:.2f}" for x in ratio)),
        ("edges: last 0.3 s within 1.5x the interior", ident.holdout.edge_ratio <= 1.5,
         f"{ident.holdout.edge_ratio:.2f}"),
        ("under 30 s", seconds < 30.0, f"{seconds:.1f} s"),
    ]
    for what, ok, value in checks:
        print(f"{'PASS' if ok else 'FAIL'}  {what}: {value}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", type=Path, help="a clone of marcocognetti/FrankaEmikaPandaDynModel (or its rbt_log)")
    main(parser.parse_args().path)
