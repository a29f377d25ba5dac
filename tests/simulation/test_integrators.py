"""The integrators against exact solutions: Dormand–Prince within its tolerance, its dense output, a
rejected stage retried smaller, the step floor naming its component; RK4's order."""

from __future__ import annotations

import re

import numpy as np
import pytest
import scipy.linalg

from piecewise_adaptive.errors import EstimateInertiaError
from piecewise_adaptive.simulation.integrators import DormandPrince, StepSizeError, rk4_step

A = np.array([[0.0, 1.0], [-100.0, -20.0]])  # a double pole at -10 1/s, like K0 = 100, K1 = 20


def _linear(t: float, x: np.ndarray) -> np.ndarray:
    return A @ x


def _solver(rhs: object, rtol: float = 1e-8, max_step: float = 0.1) -> DormandPrince:
    return DormandPrince(rhs, np.full(2, 1e-12), rtol, max_step, 1e-9)  # type: ignore[arg-type]


def test_dormand_prince_meets_its_tolerance_and_lands_on_the_end() -> None:
    x0 = np.array([1.0, -3.0])
    ends = []
    solver = _solver(_linear)
    x, f = solver.segment(0.0, 0.7331, x0, _linear(0.0, x0), lambda t, h, a, b: ends.append(t + h))
    exact = scipy.linalg.expm(0.7331 * A) @ x0
    # measured: 3.4e-10 from expm at rtol = 1e-8; at most 6e-10 (1.75× margin), so twice the error fails
    assert np.allclose(x, exact, rtol=0.0, atol=6e-10)
    assert ends[-1] == 0.7331  # exactly, so that no step straddles a switch
    # the rate returned is the rate at x: measured equal (0.0, |f| = 0.31); bound 1e-14 (~100 ε·|f|, round-off)
    assert np.allclose(f, A @ x, rtol=0.0, atol=1e-14)
    assert solver.accepted == len(ends)
    # it adapts: measured 73 accepted steps; 50–100 (±35 %), so a controller taking twice or half as many fails
    assert 50 <= solver.accepted <= 100


def test_dense_output_inside_a_step() -> None:
    x0 = np.array([1.0, 0.0])
    seen: list[tuple[float, float, np.ndarray]] = []
    solver = _solver(_linear, rtol=1e-9, max_step=0.05)

    def accept(t: float, h: float, x_old: np.ndarray, x_new: np.ndarray) -> None:
        seen.append((t, h, solver.dense(x_old, h, 0.37)))

    solver.segment(0.0, 0.5, x0, _linear(0.0, x0), accept)
    # measured: at most 5.0e-10 from expm over the 94 steps (|x| up to 3.7); bound 1.5×, so twice the error fails
    for t, h, x_mid in seen:
        assert np.allclose(x_mid, scipy.linalg.expm((t + 0.37 * h) * A) @ x0, rtol=0.0, atol=7.5e-10)


def test_a_failing_stage_is_retried_with_a_smaller_step() -> None:
    def decay(t: float, x: np.ndarray) -> np.ndarray:
        if x[0] < 0.0:  # like an estimate leaving the consistent set in a trial stage
            raise EstimateInertiaError("trial stage outside the valid set")
        return -x

    solver = _solver(decay, max_step=10.0)
    solver.h = 10.0
    x0 = np.array([1.0, 1.0])
    x, _ = solver.segment(0.0, 2.0, x0, decay(0.0, x0), lambda *args: None)
    assert solver.rejected == 2  # measured: the failed stage, then one step too coarse for the tolerance
    # measured: relative error 4.6e-9 from e⁻² (rtol 1e-8 per step); bound 1.5×, so twice the error fails
    assert np.allclose(x, np.exp(-2.0), rtol=7e-9, atol=0.0)


def test_the_step_floor_names_the_component_that_forces_it() -> None:
    def blow_up(t: float, x: np.ndarray) -> np.ndarray:
        return np.array([0.0, 1.0 / (1.0 - t) ** 2])  # x1 = 1/(1 - t): infinite at t = 1

    solver = _solver(blow_up)
    with pytest.raises(StepSizeError) as info:
        solver.segment(0.0, 2.0, np.array([0.0, 1.0]), blow_up(0.0, np.zeros(2)), lambda *args: None)
    assert info.value.component == 1
    assert 0.99 < info.value.t < 1.0
    assert info.value.cause is None  # no stage failed: the error alone forced the step down
    found = re.fullmatch(r"step ([0-9.e+-]+) s at t = ([0-9.e+-]+) s", str(info.value))
    assert found is not None
    assert float(found.group(1)) == pytest.approx(info.value.h, rel=1e-2)
    assert float(found.group(2)) == pytest.approx(info.value.t, rel=1e-5)


def test_a_projection_is_kept_and_its_rate_evaluated_again() -> None:
    """accept() may move x_new (bounds on θ̂): the step goes on from the moved state, whose rate is computed anew."""
    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return np.array([1.0 + t, -x[1] + t * x[0]])

    ceiling = 0.3
    moved = []

    def project(t: float, h: float, x_old: np.ndarray, x_new: np.ndarray) -> np.ndarray | None:
        if x_new[0] <= ceiling:
            return None
        moved.append(t + h)
        return np.array([ceiling, x_new[1]])

    solver = _solver(rhs, max_step=0.05)
    x, f = solver.segment(0.0, 1.0, np.zeros(2), rhs(0.0, np.zeros(2)), project)
    assert moved  # the projection was exercised
    assert x[0] == ceiling
    assert np.array_equal(f, rhs(1.0, x))  # the rate at the projected end state, not the unprojected one
    t_hit = -1.0 + np.sqrt(1.0 + 2.0 * ceiling)  # x0 = t + t²/2 reaches the ceiling at 0.2649 s
    assert t_hit < moved[0] < t_hit + 0.05  # at the end of the step that crosses it (max_step 0.05 s)


@pytest.mark.parametrize("h", [0.1, 0.05])
def test_rk4_is_fourth_order(h: float) -> None:
    def grow(t: float, x: np.ndarray) -> np.ndarray:
        return x

    x = np.ones(1)
    steps = round(1.0 / h)
    for k in range(steps):
        x = rk4_step(grow, k * h, h, x, grow(k * h, x))
    error = abs(float(x[0]) - np.e)
    # the leading term of the global error: measured error / (e h⁴/120) = 0.920 (h = 0.1) and 0.959 (h = 0.05), the
    # next term's O(h) share 0.80 h; bound 1.2 h (1.5×), so a doubled error (or an order lost) fails
    assert error == pytest.approx(np.e * h**4 / 120.0, rel=1.2 * h)


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_every_accepted_step_meets_the_tolerance(rtol: float) -> None:
    """The embedded error of each accepted step, recomputed from its stages, is within atol + rtol·|x|; at
    rtol = 1e-4 a rejected step's error ratio is 1.22, so accepting up to 2 would fail."""
    ratios: list[float] = []
    solver = _solver(_linear, rtol=rtol)

    def accept(t: float, h: float, x_old: np.ndarray, x_new: np.ndarray) -> None:
        err = h * (solver._e @ solver.k)
        ratios.append(float((np.abs(err) / (solver.atol + solver.rtol * np.maximum(abs(x_old), abs(x_new)))).max()))

    x0 = np.array([1.0, -3.0])
    solver.segment(0.0, 3.0, x0, _linear(0.0, x0), accept)
    assert len(ratios) > 20
    assert max(ratios) <= 1.0
    assert max(ratios) > 0.5  # and the steps are not needlessly small (measured 0.84, 0.88, 0.71)


@pytest.mark.parametrize(("rtol", "accepted"), [(1e-4, 47), (1e-6, 96), (1e-8, 187)])
def test_the_step_control_takes_the_measured_steps(rtol: float, accepted: int) -> None:
    """The step sequence of the controller (safety 0.9, growth ≤ 5, cut ≥ 0.2, exponent 1/5) on the double pole
    over 3 s, as measured: any change to its constants or its bookkeeping changes these counts."""
    solver = _solver(_linear, rtol=rtol)
    x0 = np.array([1.0, -3.0])
    solver.segment(0.0, 3.0, x0, _linear(0.0, x0), lambda *args: None)
    assert (solver.accepted, solver.rejected) == (accepted, 2)


def test_an_exact_step_grows_by_the_largest_factor() -> None:
    """x' = 0: every step's error is exactly 0, so the step grows by 5 (capped by max_step) and never fails."""
    solver = _solver(lambda t, x: np.zeros(2), max_step=0.4)
    solver.h = 0.01
    sizes: list[float] = []
    x, _ = solver.segment(0.0, 1.0, np.ones(2), np.zeros(2), lambda t, h, a, b: sizes.append(h))
    assert np.array_equal(x, np.ones(2))
    assert sizes[:3] == [0.01, 0.05, 0.25]
    assert solver.rejected == 0


def test_a_failed_stage_cuts_the_step_to_a_quarter() -> None:
    calls = 0

    def once(t: float, x: np.ndarray) -> np.ndarray:
        nonlocal calls
        calls += 1
        if calls == 1:  # the first stage of the first trial step
            raise EstimateInertiaError("trial stage outside the valid set")
        return np.zeros(2)

    solver = _solver(once, max_step=10.0)
    solver.h = 8.0
    sizes: list[float] = []
    solver.segment(0.0, 20.0, np.ones(2), np.zeros(2), lambda t, h, a, b: sizes.append(h))
    assert solver.rejected == 1
    assert sizes[0] == 2.0  # 8 s × 0.25


def test_a_first_step_that_cannot_get_small_enough_has_no_cause() -> None:
    solver = DormandPrince(_linear, np.full(2, 1e-14), 1e-12, 0.1, 0.05)  # min_step 0.05: one cut is too many
    with pytest.raises(StepSizeError) as info:
        solver.segment(0.0, 1.0, np.array([1.0, -3.0]), _linear(0.0, np.array([1.0, -3.0])), lambda *args: None)
    assert info.value.cause is None
    assert info.value.t == 0.0
