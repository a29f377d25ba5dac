"""The worst step, not the median: ``RealtimeController.step`` timed alone in a closed loop at 1 kHz.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/latency.py [--steps 100000] [--arms ur5,panda] [--only detecting]

For each arm (the bundled UR5 and Panda, the Panda's fingers locked), each bank law and each learning
(gradient, composite, concurrent) and detection (``mode_bank`` with concurrent learning, told nothing): a loop on
our own plant (Pinocchio's ABA, RK4 over the held torque, 1 kHz), two modes (empty, 20 % of a 5 kg payload) in turn
every 2 s, a Fourier reference within the arm's limits; the desired state is computed outside the timed call.
Each ``step`` is timed with ``time.perf_counter_ns`` over ``--steps`` steps, once with the garbage collector as
it is and once frozen (``gc.freeze()``, ``gc.disable()``). Printed: median, p99, p99.9 and max [µs], the median
in bare regressor calls (one ``computeJointTorqueRegressor`` of the same arm, timed right after the case), the steps
over 1 ms, and the share of steps run in the plant's mode (a detecting law's detection: a case that detects
badly is timed on steps it does not take, and says so). Floors (issue 35): every median ≤ 10 regressor calls,
p99.9 ≤ 3× its median, no step over 1 ms.
Numbers depend on the machine: run it on a quiet one; ratios within one run are what compares.
"""

from __future__ import annotations

import argparse
import gc
import os
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one BLAS thread, as a real-time loop runs (README)
import numpy as np
import pinocchio as pin

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.simulation.sampled import HeldTorque  # the plant of the library's own sampled loop

RATE = 1000.0  # [Hz]
VISIT = 2.0  # [s] per mode
SUBSTEPS = 4  # RK4 steps of the plant per period
CASES: tuple[tuple[str, str | None, bool], ...] = (
    ("mode_bank", "gradient", False), ("slotine_li_bank", "gradient", False),
    ("mode_bank", "composite", False), ("slotine_li_bank", "composite", False),
    ("mode_bank", "concurrent", False), ("slotine_li_bank", "concurrent", False),
    ("mode_bank", "concurrent", True),
)


@dataclass(frozen=True)
class Timing:
    """Step times [µs] of one case."""

    median: float
    p99: float
    p999: float
    worst: float
    over: int  # steps over 1 ms
    right: float  # the share of steps in the plant's mode (1 for a told law; a detecting one's detection)

    @classmethod
    def of(cls, ns: np.ndarray, right: float) -> Timing:
        us = ns / 1e3
        p50, p99, p999 = np.percentile(us, [50.0, 99.0, 99.9])
        return cls(float(p50), float(p99), float(p999), float(us.max()), int((us > 1e3).sum()), right)


def _arm(name: str) -> pa.Robot:
    return pa.Robot.from_example(name)


def bare_regressor_us(robot: pa.Robot, calls: int = 20000) -> float:
    """The median of one bare ``computeJointTorqueRegressor`` call [µs], timed in blocks of 100."""
    rng = np.random.default_rng(0)
    q, v, a = rng.uniform(-1.0, 1.0, (3, robot.nv))
    model, data = robot.model, robot.model.createData()
    blocks = []
    for _ in range(calls // 100):
        start = time.perf_counter_ns()
        for _ in range(100):
            pin.computeJointTorqueRegressor(model, data, q, v, a)
        blocks.append((time.perf_counter_ns() - start) / 100)
    return float(np.median(blocks)) / 1e3


@contextmanager
def collector(frozen: bool) -> Iterator[None]:
    """The garbage collector as it is, or frozen and disabled for the block."""
    if not frozen:
        yield
        return
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()
        gc.unfreeze()


def run_case(robot: pa.Robot, kind: str, learning: str | None, detect: bool, steps: int, frozen: bool) -> Timing:
    """``steps`` closed-loop steps of one law; the time of each ``step`` call [ns]."""
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(1.0, [0.0, 0.0, 0.05]))]
    draft = Fourier.within_limits(robot, 0.25, 3, 0.3)
    scale = np.minimum(1.0, 1.0 / draft.bounds()[1])[:, None]
    ref = Fourier(0.25, draft.a * scale, draft.b * scale, draft.offset)
    settings = pa.ControllerSettings(kind=kind, learning=learning,  # type: ignore[arg-type]
                                     detection=Detection(enabled=detect))
    ctrl = pa.make_controller(robot=robot, modes=modes, settings=settings, reference=ref)
    plant = HeldTorque([m.robot.copy() for m in modes], np.zeros(robot.nv), np.zeros(robot.nv))
    period, h = 1.0 / RATE, 1.0 / (RATE * SUBSTEPS)
    q, v, _ = ref.evaluate(0.0)
    q, v = q.copy(), v.copy()
    times = np.empty(steps, dtype=np.int64)
    right = 0
    with collector(frozen):
        for k in range(steps):
            t = k * period
            mode = int(t // VISIT) % 2
            q_d, v_d, a_d = ref.evaluate(t)
            start = time.perf_counter_ns()
            tau = ctrl.step(t, q, v, None if detect and k > 0 else modes[mode].name, q_des=q_d, v_des=v_d,
                            a_des=a_d)
            times[k] = time.perf_counter_ns() - start
            right += ctrl.law.mode == mode
            q, v = plant.advance(mode, q, v, tau, h, SUBSTEPS)  # the sampled loop's plant: RK4, the torque held
            if not np.all(np.isfinite(q)):
                raise SystemExit(f"{robot.name} {kind} {learning}: the loop diverged at t = {t:.3f} s")
    return Timing.of(times, right / steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=100_000, help="closed-loop steps per case (1 kHz)")
    parser.add_argument("--arms", default="ur5,panda", help="comma-separated bundled arms")
    parser.add_argument("--only", choices=("all", "told", "detecting"), default="all", help="the cases to time")
    args = parser.parse_args()
    print(f"{'arm':6} {'law':16} {'learning':11} {'detect':6} {'gc':6} {'median':>8} {'[W]':>6} {'W':>6} {'p99':>8} "
          f"{'p99.9':>8} {'max':>8} {'>1ms':>5} {'mode':>5}  (µs; [W]: in bare regressor calls, W one such call timed "
          "right after the case; mode: the share of steps "
          "in the plant's)")
    worst_ratio, worst_tail, over = 0.0, 0.0, 0
    for name in args.arms.split(","):
        robot = _arm(name)
        for kind, learning, detect in CASES:
            if args.only != "all" and detect != (args.only == "detecting"):
                continue
            for frozen in (False, True):
                out = run_case(robot, kind, learning, detect, args.steps, frozen)
                w = bare_regressor_us(robot)  # right after the case: the machine's speed drifts minute to minute
                ratio = out.median / w
                worst_ratio, worst_tail = max(worst_ratio, ratio), max(worst_tail, out.p999 / out.median)
                over += out.over
                print(f"{name:6} {kind:16} {learning or 'default':11} {'yes' if detect else 'no':6} "
                      f"{'frozen' if frozen else 'on':6} {out.median:8.1f} {ratio:6.1f} {w:6.2f} {out.p99:8.1f} "
                      f"{out.p999:8.1f} {out.worst:8.1f} {out.over:5d} {out.right:5.3f}", flush=True)
                if out.right < 0.95:
                    print(f"  the detector was in the plant's mode for {out.right:.1%} of the steps only: these "
                          "times are not those of a working detecting loop", flush=True)
    print(f"floors: median ≤ 10 W: largest {worst_ratio:.1f} W ({'met' if worst_ratio <= 10 else 'not met'}); "
          f"p99.9 ≤ 3× median: largest {worst_tail:.2f}× ({'met' if worst_tail <= 3 else 'not met'}); steps over "
          f"1 ms: {over} ({'met' if over == 0 else 'not met'})")


if __name__ == "__main__":
    main()
