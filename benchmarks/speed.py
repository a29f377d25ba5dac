"""Speed, as ratios measured in one process: the floors of the speed issue and a table against DOF.

Run ``python benchmarks/speed.py [--quick]`` (``make bench``). Times are medians of repeated runs on this
machine; what is compared is a ratio within the run (real time over wall time, or the cost of one
``RealtimeController.step`` in bare ``computeJointTorqueRegressor`` calls of the same arm), so that the
figures mean the same on a faster or a slower machine. Each figure is measured with the pure-Python path and with
the compiled core (``piecewise_adaptive.native``) side by side, in this one process.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import statistics
import time
import timeit

import numpy as np
import pinocchio as pin

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.model import bundled
from piecewise_adaptive.reference import Fourier

FLOORS = {"continuous": 25.0, "sampled": 25.0, "step": 10.0, "modes": 1.10}
LAWS = ("mode_bank", "slotine_li_bank", "computed_torque", "slotine_li", "nominal", "passivity_nominal")


def bare_regressor_us(robot: pa.Robot) -> float:
    """One bare computeJointTorqueRegressor call [µs], best of 7 × 2000."""
    q, v, a = np.random.default_rng(0).uniform(-1.0, 1.0, (3, robot.nv))
    runs = timeit.repeat(lambda: pin.computeJointTorqueRegressor(robot.model, robot.data, q, v, a),
                         number=2000, repeat=7)
    return min(runs) / 2000 * 1e6


def in_calls(step: float, robot: pa.Robot) -> float:
    """``step`` [µs] in bare regressor calls timed right after it: the machine's speed drifts from one minute to the
    next (a bare call took 2.4–4.2 µs within one run here), so a unit timed once for a whole run skews the rows."""
    return step / bare_regressor_us(robot)


def _stepper(scenario: pa.Scenario, mode: str) -> object:
    """A function doing one RealtimeController.step of ``scenario``'s law on the measurements of a closed-loop run
    of the same law in the sampled loop at 1 kHz, held in ``mode`` (precomputed, so that only the step is timed).
    Closed-loop measurements keep the estimate where a real loop keeps it: offsets added to the reference instead
    make the Slotine–Li estimates drift until the torques saturate, and a saturated step does not adapt."""
    steps = 9 * 2000 + 2
    held = dataclasses.replace(scenario, schedule=pa.PeriodicSchedule([mode], 1e3))
    run = _sampled(held.replace(duration=steps * 1e-3))
    run = dataclasses.replace(run, simulation=dataclasses.replace(run.simulation, dt=1e-3, log_every=1)).run()
    qs, vs, t = run.q, run.v, run.t
    ctrl = pa.make_controller(scenario)
    clock = [0]
    ctrl.step(float(t[0]), qs[0], vs[0], mode)

    def one() -> None:
        clock[0] += 1
        k = clock[0]
        ctrl.step(float(t[k]), qs[k], vs[k], mode)
        if ctrl.saturated or ctrl.skipped:
            raise RuntimeError("the benchmark's steps saturated or were skipped: they would not measure the update")

    return one


def step_us(scenario: pa.Scenario, mode: str) -> float:
    """One RealtimeController.step of ``scenario``'s law [µs], best of 7 × 2000 (see ``_stepper``)."""
    return min(timeit.repeat(_stepper(scenario, mode), number=2000, repeat=7)) / 2000 * 1e6  # type: ignore[arg-type]


def step_ratio(first: pa.Scenario, first_mode: str, second: pa.Scenario, second_mode: str) -> float:
    """The cost of a step of ``first`` over one of ``second``, timed in turns (best of 9 × 2000 each), so that the
    machine's load changes between the two do not enter the ratio."""
    one, two = _stepper(first, first_mode), _stepper(second, second_mode)
    a, b = [], []
    for _ in range(9):
        a.append(timeit.timeit(one, number=2000))  # type: ignore[arg-type]
        b.append(timeit.timeit(two, number=2000))  # type: ignore[arg-type]
    return min(a) / min(b)


def real_time_factor(scenario: pa.Scenario, repeat: int = 3) -> float:
    """Simulated seconds per wall-clock second (median of ``repeat`` runs)."""
    walls = []
    for _ in range(repeat):
        start = time.perf_counter()
        scenario.run()
        walls.append(time.perf_counter() - start)
    return scenario.simulation.duration / statistics.median(walls)


def _kind(scenario: pa.Scenario, kind: str) -> pa.Scenario:
    return scenario.replace(controller=dataclasses.replace(scenario.controller, kind=kind))  # type: ignore[arg-type]


def _sampled(scenario: pa.Scenario) -> pa.Scenario:
    return dataclasses.replace(scenario, simulation=dataclasses.replace(
        scenario.simulation, control="sampled", control_rate=1000.0))


Row = tuple[str, float, float, float, bool]  # (figure, Python path, compiled core, floor, the compiled one holds)


def _both(measure: object) -> tuple[float, float]:
    """``measure()`` with the Python path, then with the compiled core."""
    values = []
    for core in ("python", "native"):
        with native.using(core):  # type: ignore[arg-type]
            values.append(float(measure()))  # type: ignore[operator]
    return values[0], values[1]


def _learning(scenario: pa.Scenario, method: str) -> pa.Scenario:
    return scenario.replace(controller=dataclasses.replace(scenario.controller, learning=method))  # type: ignore[arg-type]


def floors(quick: bool) -> list[Row]:
    """(figure, Python, compiled, floor, holds) for each floor of the speed issues, on the UR5 cycle: the real-time
    floors with gradient learning (what they were set on; the default learning's for reference), the step floor of
    every adaptive law with gradient and with concurrent learning (the default)."""
    ur5 = pa.load_scenario("ur5_payload_cycle")
    duration = 16.0 if quick else 80.0
    rows: list[Row] = []
    repeat = 1 if quick else 3
    for kind, method, floor in (("mode_bank", "gradient", FLOORS["continuous"]),
                                ("slotine_li_bank", "gradient", FLOORS["continuous"]),
                                ("mode_bank", "concurrent", math.nan)):
        run = _learning(_kind(ur5, kind), method).replace(duration=duration)
        py, nat = _both(lambda run=run: real_time_factor(run, repeat))
        rows.append((f"UR5 {kind} {method}, continuous (rk45, default tolerances): × real time", py, nat, floor,
                     math.isnan(floor) or nat >= floor))
    for method, floor in (("gradient", FLOORS["sampled"]), ("concurrent", math.nan)):
        run = _learning(_kind(ur5, "mode_bank"), method).replace(duration=duration)
        py, nat = _both(lambda run=run: real_time_factor(_sampled(run), repeat))
        rows.append((f"UR5 mode_bank {method}, sampled at 1 kHz: × real time", py, nat, floor,
                     math.isnan(floor) or nat >= floor))
    for kind in LAWS:  # the floor is the adaptive laws'; the nominal ones (no estimate, not compiled) for reference
        adaptive = "nominal" not in kind
        for method in ("gradient", "concurrent") if adaptive else ("gradient",):
            run = _learning(_kind(ur5, kind), method)
            py, nat = _both(lambda run=run: in_calls(step_us(run, "carrying"), ur5.robot))
            label = f"{kind}, {method}" if adaptive else kind
            rows.append((f"RealtimeController.step, {label}: bare regressor calls", py, nat,
                         FLOORS["step"] if adaptive else math.nan, nat <= FLOORS["step"] or not adaptive))
    many = _many_modes(_learning(ur5, "gradient"), 50)
    py, nat = _both(lambda: step_ratio(many, "m49", _learning(_kind(ur5, "mode_bank"), "gradient"), "carrying"))
    rows.append(("step with 50 modes / with 2 modes (gradient)", py, nat, FLOORS["modes"], nat <= FLOORS["modes"]))
    return rows


def _many_modes(scenario: pa.Scenario, count: int) -> pa.Scenario:
    arm = scenario.robot
    modes = [pa.Mode(f"m{k}", arm.with_payload(0.1 * k, [0.0, 0.0, 0.1])) for k in range(count)]
    schedule = pa.PeriodicSchedule([m.name for m in modes], 1.0)
    return dataclasses.replace(scenario, modes=modes, schedule=schedule)


def _dof_arms() -> dict[str, pa.Robot]:
    baxter = bundled.robots_dir() / "baxter_description" / "urdf" / "baxter.urdf"
    share = str(bundled.robots_dir().parent.parent)
    arms = {name: pa.Robot.from_example(name) for name in ("two_link", "ur5", "xarm7", "panda")}
    # Baxter's right fingers mimic the left ones: they are locked (a mimic joint is not controlled)
    mimics = {"l_gripper_r_finger_joint": 0.0, "r_gripper_r_finger_joint": 0.0}
    arms["baxter"] = pa.Robot.from_urdf(baxter, package_dirs=[share], name="baxter", tool_frame="left_gripper",
                                        locked_joints=mimics)
    return arms


def dof_table(quick: bool) -> list[tuple[str, int, float, float, float, float, float]]:
    """(arm, DOF, bare regressor [µs], step of mode_bank [regressor calls] and continuous × real time, each with the
    Python path and the compiled core)."""
    rows = []
    for name, arm in _dof_arms().items():
        mass = float(sum(i.mass for i in arm.model.inertias))
        modes = [pa.Mode("empty", arm), pa.Mode("part", arm.with_payload(0.1 * mass, [0.0, 0.0, 0.05]))]
        reference = Fourier.within_limits(arm, base_frequency=0.25, harmonics=3, fraction=0.4)
        q0, v0, _ = reference.evaluate(0.0)
        scenario = pa.Scenario(robot=arm, modes=modes, schedule=pa.PeriodicSchedule(["empty", "part"], 2.0),
                               reference=reference, controller=pa.ControllerSettings(),
                               # no torque limits: Baxter's URDF efforts (50 N·m at the shoulders; the real arm
                               # holds its weight on springs) saturate on every sample with this payload
                               simulation=pa.SimulationSettings(duration=4.0 if quick else 8.0, torque_limit="none"),
                               q0=q0, v0=v0, name=name)
        unit = bare_regressor_us(arm)
        cost = _both(lambda scenario=scenario, arm=arm: in_calls(step_us(scenario, "part"), arm))
        rtf = _both(lambda scenario=scenario: real_time_factor(scenario, 1))
        rows.append((name, arm.nv, unit, *cost, *rtf))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter runs (16 s instead of 80 s)")
    args = parser.parse_args()
    if not native.available():
        raise SystemExit(f"the compiled core is not installed: {native.unavailable_reason()}")
    print("Floors (UR5 cycle), the pure-Python path and the compiled core:")
    print(f"  {'figure':<78} {'Python':>8} {'compiled':>9}   floor")
    for figure, py, nat, floor, holds in floors(args.quick):
        verdict = "(no floor: for reference)" if math.isnan(floor) else ("ok" if holds else "NOT MET")
        print(f"  {figure:<78} {py:8.2f} {nat:9.2f}   {floor:6.2f}   {verdict}")
    print("\nAgainst DOF (mode_bank, two modes, a Fourier reference inside the limits), Python / compiled:")
    print(f"  {'arm':<10} {'DOF':>4} {'regressor [µs]':>15} {'step [regressor calls]':>24} {'× real time':>16}")
    for name, dof, unit, cost_py, cost_nat, rtf_py, rtf_nat in dof_table(args.quick):
        print(f"  {name:<10} {dof:>4} {unit:>15.2f} {cost_py:>11.1f} / {cost_nat:<10.1f} "
              f"{rtf_py:>7.1f} / {rtf_nat:<7.1f}")


if __name__ == "__main__":
    main()
