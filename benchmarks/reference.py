"""Time one Reference.evaluate(t) call of every reference kind for a 7-joint arm (the Panda).

evaluate is called at every integrator stage, so it must stay a few microseconds. Prints the
median [µs] per call over random times, per time of one evaluate_many over 10 000 times, and
the construction time [ms] (for Samples: 60 000 samples, 7 joints, smoothing "auto").
Run ``.venv/bin/python benchmarks/reference.py``.
"""

import argparse
import statistics
import time
import timeit
from collections.abc import Callable

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive import reference as ref

REPEAT, NUMBER = 7, 5000
N = 7


def kinds() -> dict[str, Callable[[], ref.Reference]]:
    rng = np.random.default_rng(0)
    robot = pa.Robot.from_example("panda")
    times = np.linspace(0.0, 20.0, 11)
    points = rng.uniform(-1.0, 1.0, (times.size, N))
    ts = np.linspace(0.0, 60.0, 60_001)  # a 60 s log at 1 kHz
    qs = np.sin(np.outer(ts, np.linspace(0.5, 1.5, N)))
    vs = np.cos(np.outer(ts, np.linspace(0.5, 1.5, N))) * np.linspace(0.5, 1.5, N)
    home, pick, place = np.zeros(N), rng.uniform(-1, 1, N), rng.uniform(-1, 1, N)
    return {
        "sinusoid": lambda: ref.Sinusoid(N, 0.5, 0.25),
        "waypoints quintic (10 pieces)": lambda: ref.Waypoints(times, points),
        "waypoints cubic (10 pieces)": lambda: ref.Waypoints(times, points, "cubic"),
        "samples smoothed (60 000 pieces)": lambda: ref.Samples(ts, qs + rng.normal(0, 1e-4, qs.shape)),
        "samples q, v, a quintic Hermite (60 000 pieces)": lambda: ref.Samples(ts, qs, vs, -qs),
        "fourier (5 harmonics)": lambda: ref.Fourier.within_limits(robot, harmonics=5),
        "segments (4 moves)": lambda: ref.Segments(
            home, [(pick, 2.0, "minimum_jerk", 0.5), (place, 2.0, "quintic"), (pick, 2.0, "quintic"), (home, 2.0)]
        ),
        "pick and place (10 cycles, 60 pieces)": lambda: ref.PickAndPlace(home, pick, place, 2.0, 0.5, 10),
    }


def main() -> None:
    rng = np.random.default_rng(1)
    print(f"{'kind':50s} {'build [ms]':>11s} {'evaluate [µs]':>14s} {'evaluate_many [µs/time]':>24s}")
    for name, build in kinds().items():
        start = time.perf_counter()
        reference = build()
        built = (time.perf_counter() - start) * 1e3
        duration = getattr(reference, "duration", 20.0)
        times = [float(t) for t in rng.uniform(0.0, duration, NUMBER)]
        it = iter(times * (REPEAT + 1))

        def one(r: ref.Reference = reference, it=it) -> None:
            r.evaluate(next(it))

        runs = timeit.repeat(one, number=NUMBER, repeat=REPEAT)
        many = np.array(times * 2)
        runs_many = timeit.repeat(lambda r=reference, m=many: r.evaluate_many(m), number=3, repeat=3)
        per_call = statistics.median(runs) / NUMBER * 1e6
        per_time = min(runs_many) / 3 / many.size * 1e6
        print(f"{name:50s} {built:11.1f} {per_call:14.2f} {per_time:24.3f}")


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
