"""This machine's own tail: fixed work with nothing of the library around it, timed call by call.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/fixed_work.py [--arms ur5,panda] [--blocks 100000]

Blocks of k bare ``computeJointTorqueRegressor`` calls (k = 1, 4, 10: 10 is the latency floor's largest median,
in regressor calls), each block timed with ``time.perf_counter_ns``, gc frozen. Printed: median, p99, p99.9 (and its
ratio to the median), max and the blocks over 1 ms. Where even this misses ``benchmarks/latency.py``'s floors (p99.9
≤ 3× the median, no step over 1 ms in 10⁵), the machine cannot show a step that meets them.
"""

from __future__ import annotations

import argparse
import gc
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np
import pinocchio as pin

import piecewise_adaptive as pa

CALLS = (1, 4, 10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arms", default="ur5,panda", help="comma-separated bundled arms")
    parser.add_argument("--blocks", type=int, default=100_000, help="blocks timed per row")
    args = parser.parse_args()
    gc.collect()
    gc.freeze()
    gc.disable()
    for name in args.arms.split(","):
        robot = pa.Robot.from_example(name)
        model, data = robot.model, robot.model.createData()
        q, v, a = np.random.default_rng(0).uniform(-1.0, 1.0, (3, robot.nv))
        for k in CALLS:
            ns = np.empty(args.blocks, dtype=np.int64)
            for i in range(args.blocks):
                start = time.perf_counter_ns()
                for _ in range(k):
                    pin.computeJointTorqueRegressor(model, data, q, v, a)
                ns[i] = time.perf_counter_ns() - start
            us = ns / 1e3
            p50, p99, p999 = np.percentile(us, [50.0, 99.0, 99.9])
            print(f"{name:6} {k:2d} calls: median {p50:6.1f} µs, p99 {p99:6.1f}, p99.9 {p999:6.1f} "
                  f"({p999 / p50:4.1f}× median), max {us.max():7.1f}, over 1 ms {int((us > 1e3).sum())}", flush=True)


if __name__ == "__main__":
    main()
