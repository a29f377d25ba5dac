"""Online learning from a real robot's log: the public Franka Emika Panda exciting trajectory (Gaz, Cognetti,
Oliva, Robuffo Giordano & De Luca, RA-L 2019; github.com/marcocognetti/FrankaEmikaPandaDynModel, GPL-3: read
from where it lies, never copied here) replayed once through ``RealtimeController.step``.

    python benchmarks/replay.py PATH     # PATH: a clone of that repository (or its rbt_log folder)

Every sample of the log's first 70 % is handed to ``step(t, q, v, q_des=q, v_des=v, a_des=0, tau_meas=τ)`` as
the robot logged it (its own stamps, repeats and lagged velocity included); the torque ``step`` returns is not
applied (the robot was driven by its own controller). The estimate at the end of that pass predicts the torque of
the last 30 %, which it never saw, scored as ``benchmarks/identify.py`` scores a fit (``Holdout.overall``: zero-phase
filtered signals, q̇ and q̈ derived from q). Starting point: the URDF's values (example-robot-data's Panda, friction
columns at 0). Floor (issue 32): concurrent learning with ``tau_meas`` at most 3 %. Downloads nothing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.identification import JointLog
from piecewise_adaptive.identification.signals import filtered, zero_phase
from piecewise_adaptive.identification.ticks import to_ticks

sys.path.insert(0, str(Path(__file__).parent))
from identify import panda_log  # the sibling benchmark's reader

FIT = 0.7  # the share of the log replayed; the rest is the hold-out
FLOOR = 0.03


class Holdout:
    """The identification's scoring of any θ on the log's last 30 %: W on the zero-phase filtered ticks (q̇, q̈ from
    q), filtered again (the same filter on both sides), against the filtered τ of the measured ticks."""

    def __init__(self, robot: pa.Robot, log: JointLog) -> None:
        sig = filtered(to_ticks(log))
        split = round(FIT * sig.q.shape[0])
        rows = split + np.flatnonzero(sig.measured[split:])
        n, p = robot.nv, robot.n_parameters
        w = np.zeros((sig.q.shape[0], n, p))
        block = np.zeros((n, p))
        for k in range(sig.q.shape[0]):
            w[k] = robot.regressor_into(block, sig.q[k], sig.v[k], sig.a[k])
        w = zero_phase(w.reshape(w.shape[0], -1), sig.cutoff, sig.period).reshape(w.shape)
        self.w, self.tau = w[rows], sig.tau[rows]

    def __call__(self, theta: np.ndarray) -> float:
        """‖W θ − τ‖ / ‖τ‖ over the hold-out [-]."""
        return float(np.linalg.norm(self.w @ theta - self.tau) / np.linalg.norm(self.tau))


def replay(robot: pa.Robot, log: JointLog, kind: str, learning: str, measured: bool) -> tuple[np.ndarray, float]:
    """θ̂ after one pass over the first 70 % of the log, and the seconds the pass took."""
    settings = pa.ControllerSettings(kind=kind, learning=learning, estimate_source="robot",  # type: ignore[arg-type]
                                     estimate_scale=1.0)
    ctrl = pa.make_controller(robot=robot, modes={"arm": robot}, settings=settings, q0=log.q[0],
                              torque_limit="none")
    ctrl.set_health(pa.HealthSettings(enabled=False))  # the loop is not closed: nothing to judge
    end = log.t[0] + FIT * (log.t[-1] - log.t[0])
    zero = np.zeros(robot.nv)
    last = -np.inf
    started = time.perf_counter()
    for t, q, v, tau in zip(log.t, log.q, log.v, log.tau, strict=True):
        if t > end:
            break
        if t <= last:  # a stamp that does not advance: step refuses it
            continue
        last = t
        ctrl.step(float(t), q, v, "arm", q_des=q, v_des=v, a_des=zero, tau_meas=tau if measured else None)
    return ctrl.estimate, time.perf_counter() - started


def main(path: Path) -> None:
    robot = pa.Robot.from_example("panda", friction=True)
    log = panda_log(path, robot.joint_names)
    print(f"{log.n_samples} samples, {log.t[-1] - log.t[0]:.2f} s, from {log.source}; replayed: the first "
          f"{100 * FIT:.0f} %")
    holdout = Holdout(robot, log)
    urdf = holdout(robot.parameters())
    print("\n| start, law, learning | τ learnt from | hold-out torque error | pass |\n| --- | --- | --- | --- |")
    print(f"| the URDF's values, not replayed | – | {100 * urdf:.2f} % | – |")
    results = {}
    for kind in ("slotine_li_bank", "mode_bank"):
        for learning, measured in (("gradient", True), ("concurrent", False), ("concurrent", True)):
            theta, seconds = replay(robot, log, kind, learning, measured)
            error = holdout(theta)
            results[(kind, learning, measured)] = error
            source = "`tau_meas` (the log's)" if measured else "the torque `step` commanded"
            if learning == "gradient":
                source = "– (gradient: the tracking error)"
            print(f"| {kind}, {learning} | {source} | {100 * error:.2f} % | {seconds:.1f} s |")
    print()
    for kind in ("slotine_li_bank", "mode_bank"):
        error = results[(kind, "concurrent", True)]
        print(f"{'PASS' if error <= FLOOR else 'FAIL'}  {kind}, concurrent, tau_meas: hold-out {100 * error:.2f} % "
              f"<= {100 * FLOOR:.0f} %")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", type=Path, help="a clone of marcocognetti/FrankaEmikaPandaDynModel (or its rbt_log)")
    main(parser.parse_args().path)
