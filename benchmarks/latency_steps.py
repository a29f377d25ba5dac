"""Where the slow steps' time goes: ``benchmarks/latency.py``'s loop, each step tagged by what it did.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/latency_steps.py [--arm panda] [--steps 20000] [--told]

One case (``mode_bank``, concurrent learning, detecting unless ``--told``; gc frozen), each ``step`` timed and
tagged: a stack reload's stage (``stage0`` ...), an offer of stack rows, a switch of the mode used, a reload begun,
or ``plain``. Printed per tag: count, median and max [µs], steps over 1 ms; then, for each reload stage, its first
call inside the loop against two more calls at once on the same state (what a cold cache costs it). To compare two
versions of the library, run it with ``PYTHONPATH=<the other checkout>/src`` too, one run after the other.
"""

from __future__ import annotations

import argparse
import gc
import os
import time
from collections import defaultdict
from typing import Any

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one BLAS thread, as a real-time loop runs (README)
import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.controllers import learning
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.simulation.sampled import HeldTorque

RATE, VISIT, SUBSTEPS = 1000.0, 2.0, 4  # as benchmarks/latency.py


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", default="panda", help="a bundled arm")
    parser.add_argument("--steps", type=int, default=20_000, help="closed-loop steps (1 kHz)")
    parser.add_argument("--told", action="store_true", help="told the mode (no detection)")
    args = parser.parse_args()
    robot = pa.Robot.from_example(args.arm)
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(1.0, [0.0, 0.0, 0.05]))]
    draft = Fourier.within_limits(robot, 0.25, 3, 0.3)
    scale = np.minimum(1.0, 1.0 / draft.bounds()[1])[:, None]
    ref = Fourier(0.25, draft.a * scale, draft.b * scale, draft.offset)
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent",
                                     detection=Detection(enabled=not args.told))
    ctrl = pa.make_controller(robot=robot, modes=modes, settings=settings, reference=ref)
    plant = HeldTorque([m.robot.copy() for m in modes], np.zeros(robot.nv), np.zeros(robot.nv))
    law: Any = ctrl.law
    learner = law.learner
    calls: dict[int, list[tuple[float, float, float]]] = defaultdict(list)
    original = learning.Learner.next_stage

    def timed(self: learning.Learner, roots: learning.Roots) -> learning.Staged:  # the first call, then two more
        stage = self.pending[0]  # type: ignore[index]
        start = time.perf_counter_ns()
        out = original(self, roots)
        first = time.perf_counter_ns()
        original(self, roots)
        second = time.perf_counter_ns()
        original(self, roots)
        calls[stage].append(((first - start) / 1e3, (second - first) / 1e3, (time.perf_counter_ns() - second) / 1e3))
        return out

    q, v, _ = ref.evaluate(0.0)
    q, v = q.copy(), v.copy()
    times, tags = np.empty(args.steps), []
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        for k in range(args.steps):
            t = k / RATE
            mode = int(t // VISIT) % 2
            q_d, v_d, a_d = ref.evaluate(t)
            stage = None if learner.pending is None else learner.pending[0]
            rows, used = learner.bank.stacks[learner.slot].count, law.mode
            told = modes[mode].name if args.told or k == 0 else None
            start = time.perf_counter_ns()
            tau = ctrl.step(t, q, v, told, q_des=q_d, v_des=v_d, a_des=a_d)
            times[k] = (time.perf_counter_ns() - start) / 1e3
            tag = [f"stage{stage}"] if stage is not None else []
            tag += ["offer"] if learner.bank.stacks[learner.slot].count != rows else []
            tag += ["switch"] if law.mode != used else []
            tag += ["begin"] if stage is None and learner.pending is not None else []
            tags.append("+".join(tag) or "plain")
            q, v = plant.advance(mode, q, v, tau, 1.0 / (RATE * SUBSTEPS), SUBSTEPS)
    finally:
        gc.enable()
        gc.unfreeze()
    print(f"{args.arm}, mode_bank, concurrent, {'told' if args.told else 'detecting'}: median {np.median(times):.1f} "
          f"µs, p99.9 {np.percentile(times, 99.9):.1f} µs, {(times > 1e3).sum()} steps over 1 ms in {args.steps}")
    labels = np.array(tags)
    for tag in sorted(set(tags)):
        x = times[labels == tag]
        print(f"  {tag:22} {len(x):6d} steps  median {np.median(x):7.1f}  max {x.max():7.1f}  "
              f"over 1 ms {(x > 1e3).sum()}")
    learning.Learner.next_stage = timed  # type: ignore[method-assign]
    try:  # 6 s more of the same loop, each reload stage timed three times in a row
        for k in range(args.steps, args.steps + 6000):
            t = k / RATE
            mode = int(t // VISIT) % 2
            q_d, v_d, a_d = ref.evaluate(t)
            tau = ctrl.step(t, q, v, modes[mode].name if args.told else None, q_des=q_d, v_des=v_d, a_des=a_d)
            q, v = plant.advance(mode, q, v, tau, 1.0 / (RATE * SUBSTEPS), SUBSTEPS)
    finally:
        learning.Learner.next_stage = original  # type: ignore[method-assign]
    for stage, values in sorted(calls.items()):
        first, second, third = np.median(np.array(values), axis=0)
        print(f"  reload stage {stage}: {len(values)} calls, median first {first:.1f} µs, second {second:.1f}, "
              f"third {third:.1f}")


if __name__ == "__main__":
    main()
