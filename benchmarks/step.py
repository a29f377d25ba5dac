"""Time one mode-bank controller step for the UR5 against one bare Pinocchio regressor call.

A step is what the controller does per control instant: u = W(q, q̇, a_q) θ̂, then the update
θ̂̇ = −Γ Wᵀ D̂⁻¹ Bᵀ P e (write θ̂ into the estimate model, D̂ by CRBA, Cholesky, one solve, a
second regressor at the measured q̈). Prints medians [µs] and the ratio. Run ``make bench``.
"""

import argparse
import dataclasses
import statistics
import timeit

import numpy as np
import pinocchio as pin

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.computed_torque import AdaptiveComputedTorque
from piecewise_adaptive.model.consistency import natural_direction
from piecewise_adaptive.model.parameters import set_model_parameters

REPEAT, NUMBER = 15, 2000


def median_us(stmt: object) -> float:
    runs = timeit.repeat(stmt, number=NUMBER, repeat=REPEAT)  # type: ignore[arg-type]
    return statistics.median(runs) / NUMBER * 1e6


def main() -> None:
    scenario = pa.load_scenario("ur5_payload_cycle")
    ctrl = scenario.build_controller()
    if not isinstance(ctrl, AdaptiveComputedTorque):
        raise TypeError(f"expected the mode-bank controller, got {type(ctrl).__name__}")
    robot = scenario.robot
    rng = np.random.default_rng(0)
    q, v, a = rng.uniform(-1.0, 1.0, (3, robot.nv))
    qd, vd, ad = scenario.reference.evaluate(0.3)
    z = ctrl.begin_segment(1)
    state = pa.LoopState(robot.nv).set(0.3, q, v, qd, vd, ad)
    state.a = a

    plain_sc = scenario.replace(controller=dataclasses.replace(scenario.controller, consistency="none", gamma=0.1))
    plain = plain_sc.build_controller()
    plain.begin_segment(1)

    def step(c: object = ctrl) -> None:
        c.torque(state, z)  # type: ignore[attr-defined]
        c.state_derivative(state, z)  # type: ignore[attr-defined]

    model, data = robot.model, robot.data
    theta = z[: robot.n_parameters]  # (z also holds the learner's filtered torque)
    inertial = theta[robot.layout.inertial].copy()
    est = robot.with_parameters(theta)
    figures = {
        "mode-bank step (torque + update)": median_us(step),
        "  same, plain law (consistency = none)": median_us(lambda: step(plain)),
        "  torque u = W(q, q̇, a_q) θ̂": median_us(lambda: ctrl.torque(state, z)),
        "  update θ̂̇ (D̂ solve + W at q̈)": median_us(lambda: ctrl.state_derivative(state, z)),
        "    write θ̂ into the estimate model": median_us(lambda: set_model_parameters(est.model, est.layout, theta)),
        "    D̂⁻¹ r (write θ̂ + CRBA + Cholesky + solve)": median_us(lambda: ctrl.solve_inertia(q, theta, a)),
        "    log-det natural direction H⁻¹g": median_us(lambda: natural_direction(inertial, inertial)),
        "bare pin.computeJointTorqueRegressor": median_us(
            lambda: pin.computeJointTorqueRegressor(model, data, q, v, a)
        ),
    }
    width = max(len(k) for k in figures)
    print(f"UR5 (nv = {robot.nv}, {robot.n_parameters} parameters), median of {REPEAT} x {NUMBER} calls")
    for name, value in figures.items():
        print(f"{name:<{width}}  {value:8.2f} µs")
    ratio = figures["mode-bank step (torque + update)"] / figures["bare pin.computeJointTorqueRegressor"]
    print(f"{'ratio step / bare regressor':<{width}}  {ratio:8.2f}")
    print()
    print("RealtimeController.step() (input checks, reference, torque, discrete update), every law")
    print("(each call also evaluates the reference once more for its fake measurement):")
    for kind in ("nominal", "computed_torque", "mode_bank", "passivity_nominal", "slotine_li", "slotine_li_bank"):
        loop = pa.make_controller(scenario.replace(controller=dataclasses.replace(scenario.controller, kind=kind)))
        clock = iter(range(10**9))
        loop.step(0.0, qd, vd, "carrying")

        def one(loop: pa.RealtimeController = loop, clock: object = clock) -> None:
            # no plant here: the measurements sit on the reference (the law's work is the same)
            t = 1e-3 * (1 + next(clock))  # type: ignore[call-overload]
            qt, vt, _ = scenario.reference.evaluate(t)
            loop.step(t, qt, vt, "carrying")

        print(f"  {kind:<{width - 2}}  {median_us(one):8.2f} µs")


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
