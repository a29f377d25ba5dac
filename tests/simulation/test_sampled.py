"""The sampled loop: discrete = continuous in the limit, torque limits clipped and counted, seeded noise and delay."""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.base import Controller, LoopState
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.simulation.sampled import _Grid, simulate_sampled, torque_limits
from piecewise_adaptive.studies.sampled_loop import condition_scenario


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_fast_sampling_reproduces_the_continuous_law(kind: str) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(sc, schedule=pa.PeriodicSchedule(["empty", "carrying"], 1.0))
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, learning="gradient"), duration=3.0,
                    dt=5e-4)  # the gradient law: learning's filter has its own hold error (test_learning)
    continuous = sc.run()
    sampled = dataclasses.replace(sc, simulation=dataclasses.replace(
        sc.simulation, control="sampled", control_rate=2000.0, acceleration="exact", torque_limit="none")).run()
    # measured: within 5.2e-4 (mode_bank, exact q̈) and 3.2e-2 (slotine_li_bank) of the continuous visit RMS;
    # bounds 1e-3 and 0.05 (1.9× and 1.6×), so twice the discrepancy fails
    rel = {"mode_bank": 1e-3, "slotine_li_bank": 0.05}[kind]
    for c, s in zip(continuous.visits(), sampled.visits(), strict=True):
        assert s.rms_error == pytest.approx(c.rms_error, rel=rel)


def test_torque_limits_clip_and_are_counted() -> None:
    sc = condition_scenario("slotine_li_bank", "b", duration=1.0)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, torque_limit=40.0))
    result = sc.run()
    assert np.abs(result.tau).max() <= 40.0 + 1e-12
    assert result.saturations.sum() > 0
    assert sum(v.saturations for v in result.visits()) == result.saturations.sum()
    assert result.saturations.sum() < len(result.t) * sc.simulation.log_every  # not every sample
    assert "sat" in str(result.visits()).splitlines()[0]


def test_delay_and_noise_are_seeded() -> None:
    sc = condition_scenario("slotine_li_bank", "c", duration=0.5)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, delay=1))
    a, b = sc.run(), sc.run()
    assert np.array_equal(a.q, b.q)

    def variant(**change: object) -> pa.Result:
        return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, **change)).run()

    # the noise is really drawn, from the seed: measured, another seed moves q by 2.7e-5 rad (asserted above
    # 1.8e-5, 1.5× below), no noise at all by 1.9e-5 rad (1e-5 rad and 1e-3 rad/s of noise through K_D); the window
    # [1.3e-5, 2.6e-5] (±35 %) fails noise ignored (0), noise of half or twice the standard deviation
    assert np.abs(a.q - variant(seed=sc.simulation.seed + 1).q).max() > 1.8e-5
    assert 1.3e-5 < np.abs(a.q - variant(position_noise=0.0, velocity_noise=0.0).q).max() < 2.6e-5
    # and the delay is applied: measured 1.26e-3 rad from the same run without it, asserted above 8.4e-4 (1.5× below)
    assert np.abs(a.q - variant(delay=0).q).max() > 8.4e-4
    # position noise alone counts too (1e-5 rad through Λ·K_D)
    quiet = variant(position_noise=0.0, velocity_noise=0.0).q
    assert not np.array_equal(variant(velocity_noise=0.0).q, quiet)



def _replay(result: pa.Result, robots: dict[str, pa.Robot], switch: float, substeps: int,
            *, per_period: bool = False) -> tuple[np.ndarray, ...]:
    """(q, q̇) at the end of ``result``, re-integrated from its logged (held) torques by our own RK4 of
    ``Robot.forward_dynamics``, ``substeps`` per piece (or, ``per_period``, per period: a piece of a period gets
    its share, rounded up), the plant changing from "empty" to "carrying" at ``switch``."""
    q, v = result.q[0].copy(), result.v[0].copy()
    for k in range(len(result.t) - 1):
        a, b = float(result.t[k]), float(result.t[k + 1])
        pieces = [(a, switch), (switch, b)] if a < switch < b else [(a, b)]
        for s0, s1 in pieces:
            m = max(1, math.ceil(substeps * (s1 - s0) / (b - a) - 1e-9)) if per_period else substeps
            robot, tau, h = robots["empty" if s0 < switch else "carrying"], result.tau[k], (s1 - s0) / m
            for _ in range(m):
                a1 = robot.forward_dynamics(q, v, tau)
                v2 = v + 0.5 * h * a1
                a2 = robot.forward_dynamics(q + 0.5 * h * v, v2, tau)
                v3 = v + 0.5 * h * a2
                a3 = robot.forward_dynamics(q + 0.5 * h * v2, v3, tau)
                v4 = v + h * a3
                a4 = robot.forward_dynamics(q + h * v3, v4, tau)
                q, v = q + h / 6.0 * (v + 2.0 * (v2 + v3) + v4), v + h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_switch_inside_a_sampling_period_reaches_the_plant_at_its_instant() -> None:
    """The payload is gripped at 0.1003 s, inside the period [0.100, 0.101) of a 1 kHz loop. Replaying the
    logged held torques through a fine RK4 (16 substeps a piece) whose plant switches at 0.1003 s must land
    on the run's final state; one switching at the next sample (0.101 s) must not."""
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(
        sc, schedule=pa.SwitchTable([(0.0, "empty"), (0.1003, "carrying")]),
        simulation=pa.SimulationSettings(duration=0.2, dt=1e-3, control="sampled", control_rate=1000.0,
                                         torque_limit="none", log_every=1))
    result = sc.run()
    assert result.t.size == 201  # every held torque is logged
    # measured: within 2.7e-17 s of 1 ms (round-off of t up to 0.2 s); bound 4e-15 (~100 ε·0.2 s)
    assert np.allclose(np.diff(result.t), 1e-3, rtol=0.0, atol=4e-15)
    # the controller sees the switch at its next sample
    assert [sc.mode_names[m] for m in result.mode[100:102]] == ["empty", "carrying"]
    robots = {m.name: m.robot for m in sc.modes}
    q, v = _replay(result, robots, 0.1003, 16)
    # measured: 6.4e-13 rad and 2.3e-12 rad/s (the run's one RK4 step per piece against 16); bounds at ~1.6×
    # and ~1.8× those, so that the plant integrating twice as badly fails
    assert np.abs(q - result.q[-1]).max() < 1e-12
    assert np.abs(v - result.v[-1]).max() < 4e-12
    # the plant switching at the next sample instead: measured 1.20e-3 rad and 1.10e-2 rad/s away, 1e9 times
    # the tolerance; asserted at 8e-4 rad and 7.3e-3 rad/s (1.5× below the measurement)
    q_late, v_late = _replay(result, robots, 0.101, 16)
    assert np.abs(q_late - result.q[-1]).max() > 8e-4
    assert np.abs(v_late - result.v[-1]).max() > 7.3e-3


@pytest.mark.parametrize(("dt", "substeps"), [(1e-3, 1), (2.5e-4, 4), (3e-4, 4)])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_the_plant_takes_whole_rk4_substeps_of_at_most_dt(dt: float, substeps: int) -> None:
    """ceil(period / dt) RK4 substeps per period, a piece cut by the switch getting its share rounded up: the same
    replay lands on the run's final state to rounding (measured at most 6.7e-16 rad and 7.8e-16 rad/s); one
    substep more per period moves it by 3.8e-15 rad and 1.6e-14 rad/s (4 → 5) or 6e-13 and 2e-12 (1 → 2)."""
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(
        sc, schedule=pa.SwitchTable([(0.0, "empty"), (0.1003, "carrying")]),
        simulation=pa.SimulationSettings(duration=0.2, dt=dt, control="sampled", control_rate=1000.0,
                                         torque_limit="none", log_every=1))
    result = sc.run()
    robots = {m.name: m.robot for m in sc.modes}
    q, v = _replay(result, robots, 0.1003, substeps, per_period=True)
    assert np.abs(q - result.q[-1]).max() < 2e-15  # 3× the rounding measured
    assert np.abs(v - result.v[-1]).max() < 3e-15


def test_torque_limits_from_the_urdf_none_or_numbers() -> None:
    text = arm_urdf(3).replace('effort="150"', 'effort="0"', 1)  # joint 1: no limit given (0)
    text = text.replace('effort="150"', 'effort="0.5"', 1)  # joint 2: a small one, still a limit
    arm = pa.Robot.from_urdf_text(text)
    assert np.array_equal(torque_limits(arm, "urdf"), [np.inf, 0.5, 150.0])
    assert np.array_equal(torque_limits(arm, "none"), [np.inf] * 3)
    assert np.array_equal(torque_limits(arm, 0.5), [0.5] * 3)
    assert np.array_equal(torque_limits(arm, (1.0, 2.0, 3.0)), [1.0, 2.0, 3.0])
    assert np.array_equal(torque_limits(arm, np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])  # (an array: NumPy's
    assert np.array_equal(torque_limits(arm, np.float64(2.0)), [2.0] * 3)  # "truth value is ambiguous" before)
    for bad in (0.0, -1.0, (1.0, 0.0, 1.0), (1.0, np.nan, 1.0), np.array([1.0, -1.0, 1.0])):
        with pytest.raises(pa.ConfigError) as info:
            torque_limits(arm, bad)
        assert info.value.what == "torque_limit [N·m]"
    with pytest.raises(pa.ConfigError, match="'urdf', 'none'") as info:
        torque_limits(arm, "strong")
    assert info.value.what == "torque_limit"
    with pytest.raises(pa.ShapeError):
        torque_limits(arm, np.ones(4))


def test_the_sampled_loop_checks_its_start_and_is_quiet_by_default(capsys: pytest.CaptureFixture[str]) -> None:
    sc = condition_scenario("slotine_li_bank", "b", duration=0.01)
    args = (sc.modes, sc.schedule, sc.reference, sc.build_controller())
    for q0, v0, what in [(np.zeros(5), sc.v0, "initial q [rad]"), (sc.q0, np.zeros(7), "initial v [rad/s]")]:
        with pytest.raises(pa.ShapeError) as info:
            simulate_sampled(*args, q0, v0, sc.simulation)
        assert info.value.what == what
    result = simulate_sampled(*args, sc.q0, sc.v0, sc.simulation)
    assert result.info.name == "run"
    assert result.saturations.sum() == 0  # no limit, nothing clipped
    assert capsys.readouterr().err == ""  # no progress bar unless asked
    simulate_sampled(*args, sc.q0, sc.v0, sc.simulation, progress=True, name="mine")
    err = capsys.readouterr().err
    assert "mine" in err
    assert "100%" in err


def test_the_law_reads_the_plants_acceleration_or_a_difference_as_asked() -> None:
    sc = condition_scenario("mode_bank", "b", duration=0.05)  # computed torque: a law that reads q̈
    exact = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, acceleration="exact")).run()
    difference = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation,
                                                                         acceleration="finite_difference")).run()
    assert not np.array_equal(exact.theta_hat, difference.theta_hat)


def test_a_sampled_run_that_diverges_names_the_joint() -> None:
    sc = condition_scenario("slotine_li_bank", "b", duration=0.05)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, max_speed=0.05))
    with pytest.raises(pa.DivergenceError, match=r"joint '\w+_joint' reached a speed of") as info:
        sc.run()
    assert info.value.mode == "empty"
    assert 0.0 < info.value.t < 0.05


def _cycle(**simulation: object) -> pa.Scenario:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(sc, schedule=pa.PeriodicSchedule(["empty", "carrying"], 0.5)).replace(duration=1.0,
                                                                                                    dt=5e-4)
    return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, **simulation))


@pytest.mark.parametrize(("viscous", "coulomb", "rel"), [(0.5, 0.0, 2.1e-3), (0.0, 0.5, 2e-2)])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_the_plants_own_friction_acts_in_the_sampled_loop_as_in_the_continuous_one(
    viscous: float, coulomb: float, rel: float
) -> None:
    """Friction the model lacks, viscous alone or Coulomb alone, in both plants (continuous by fixed-step RK4, whose
    steps follow Coulomb's sign changes): the visit RMS agree (measured 1.43e-3 and 1.01e-2 apart; bounds 1.5× and
    2×), while the friction itself moves them by 2.5–3.7× (a sign error or a friction left out fails)."""
    friction = {"viscous": viscous, "coulomb": coulomb}
    continuous = _cycle(integrator="rk4", **friction).run().visits()
    sampled = _cycle(control="sampled", control_rate=2000.0, acceleration="exact", torque_limit="none",
                     **friction).run().visits()
    frictionless = _cycle(integrator="rk4").run().visits()
    for c, s, f in zip(continuous, sampled, frictionless, strict=True):
        assert s.rms_error == pytest.approx(c.rms_error, rel=rel)
        assert c.rms_error > 1.5 * f.rms_error


def test_a_noisy_acceleration_is_seeded_and_a_difference_follows_the_plant() -> None:
    """q̈ for computed torque: 'noisy' adds seeded noise to the plant's (the same seed gives the same run, another
    seed another), 'finite_difference' differentiates v: its estimate ends within 1.2e-4 of the exact-q̈ run's
    (measured, against a learnt change of 0.73; bound 1.8e-4 (1.5×), so feeding anything but a q̈ close to the
    plant's, or one twice as far from it, fails)."""
    sc = condition_scenario("mode_bank", "b", duration=0.5)
    sc = sc.replace(controller=dataclasses.replace(sc.controller, learning="gradient"))  # the law that reads q̈

    def run(**simulation: object) -> pa.Result:
        return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, **simulation)).run()

    exact = run(acceleration="exact")
    learnt = np.linalg.norm(exact.theta_hat[-1] - exact.theta_hat[0])
    difference = run(acceleration="finite_difference")
    assert np.linalg.norm(difference.theta_hat[-1] - exact.theta_hat[-1]) < 1.8e-4 * learnt
    noisy = run(acceleration="noisy", acceleration_noise=0.5)
    assert np.array_equal(noisy.theta_hat, run(acceleration="noisy", acceleration_noise=0.5).theta_hat)
    other = run(acceleration="noisy", acceleration_noise=0.5, seed=4)
    # measured: the noise moves the estimate by 9.9e-4 from the exact run's, another seed by 9.2e-4; asserted
    # above 6e-4 (1.5× below the smaller), so noise of half the standard deviation fails (planted: 5.0e-4)
    assert np.linalg.norm(noisy.theta_hat[-1] - exact.theta_hat[-1]) > 6e-4
    assert np.linalg.norm(other.theta_hat[-1] - noisy.theta_hat[-1]) > 6e-4


class _Spy:
    """What a law is handed at each sample: the measured q and q̇ (``torque``) and q̈ (``state_derivative``,
    by sample index), recorded by wrapping the two methods of one law instance."""

    def __init__(self, law: Controller) -> None:
        self.q: list[np.ndarray] = []
        self.v: list[np.ndarray] = []
        self.a: dict[int, np.ndarray] = {}
        torque, derivative = law.torque, law.state_derivative

        def spy_torque(state: LoopState, z: np.ndarray) -> np.ndarray:
            self.q.append(state.q.copy())
            self.v.append(state.v.copy())
            return torque(state, z)

        def spy_derivative(state: LoopState, z: np.ndarray) -> np.ndarray:
            assert state.a is not None
            self.a[len(self.q) - 1] = state.a.copy()
            return derivative(state, z)

        law.torque = spy_torque  # type: ignore[method-assign]
        law.state_derivative = spy_derivative  # type: ignore[method-assign]


def _spied(**simulation: object) -> tuple[pa.Scenario, pa.Result, _Spy]:
    """100 samples at 1 kHz of computed torque (a law that reads q̈) on the UR5, every sample logged. The law is the
    Python one, whose methods the spy wraps (the compiled step gets the same arguments: tests/test_native.py)."""
    sc = condition_scenario("mode_bank", "b", duration=0.1)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, log_every=1, **simulation))
    with native.using("python"):
        law = sc.build_controller()
    spy = _Spy(law)
    result = simulate_sampled(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)
    return sc, result, spy


def _plant_acceleration(sc: pa.Scenario, result: pa.Result, k: int) -> np.ndarray:
    """q̈ of the plant at sample k: its state there under the torque held over the period before."""
    return sc.modes[int(result.mode[k])].robot.forward_dynamics(result.q[k], result.v[k], result.tau[k - 1])


def test_the_law_reads_the_plants_acceleration_exact_noisy_or_differenced() -> None:
    sc, exact, spy = _spied(acceleration="exact", acceleration_noise=0.5)  # the noise is for 'noisy' only
    samples = exact.t.size
    assert samples == 101
    assert exact.parameter_names == sc.robot.parameter_names()
    assert sorted(spy.a) == list(range(1, samples))  # every sample but the first adapts
    # measured equal (0.0) on |q̈| up to 5.3 rad/s²; bound 1e-13 (~85 ε·|q̈|, round-off)
    for k in range(1, samples):
        assert np.allclose(spy.a[k], _plant_acceleration(sc, exact, k), rtol=0.0, atol=1e-13)
    # 'noisy': the plant's plus N(0, 0.5²) per joint and sample; of 600 draws (seeded: the same every run) measured
    # std 0.498 and mean -0.0114; bounds: std within 10 % (3.5 standard errors), |mean| below 0.017 (1.5×)
    _, noisy, spy_n = _spied(acceleration="noisy", acceleration_noise=0.5)
    noise = np.array([spy_n.a[k] - _plant_acceleration(sc, noisy, k) for k in range(1, samples)])
    assert noise.std() == pytest.approx(0.5, rel=0.1)
    assert abs(noise.mean()) < 0.017
    assert np.ptp(noise, axis=1).min() > 0.0  # each joint its own draw
    # 'finite_difference': the backward difference of the measured velocities over the period; measured within
    # 2.8e-14 rad/s² (|q̈| up to 5.3; the difference's round-off scale ε·|q̇|/h = 2.4e-13); bound 1e-12 (round-off)
    _, _, spy_d = _spied(acceleration="finite_difference")
    for k in range(1, samples):
        assert np.allclose(spy_d.a[k], (spy_d.v[k] - spy_d.v[k - 1]) / 1e-3, rtol=0.0, atol=1e-12)


def test_measurement_noise_is_gaussian_per_joint_and_the_delay_is_one_sample() -> None:
    _, result, spy = _spied(position_noise=1e-4, velocity_noise=1e-3)
    k = result.t.size
    dq, dv = np.array(spy.q[:k]) - result.q, np.array(spy.v[:k]) - result.v
    # 606 draws each (seeded: the same every run): measured std 0.98e-4 and 0.98e-3, means -3.1e-6 and -3.9e-5;
    # bounds: std within 10 % (3.5 standard errors), |means| below 4.7e-6 and 5.9e-5 (1.5×)
    assert dq.std() == pytest.approx(1e-4, rel=0.1)
    assert dv.std() == pytest.approx(1e-3, rel=0.1)
    assert abs(dq.mean()) < 4.7e-6
    assert abs(dv.mean()) < 5.9e-5
    assert np.ptp(dq, axis=1).min() > 0.0
    assert np.ptp(dv, axis=1).min() > 0.0
    # a channel without noise is measured exactly
    _, quiet, spy_q = _spied(velocity_noise=1e-3)
    assert np.array_equal(np.array(spy_q.q[: quiet.t.size]), quiet.q)
    # delay = 1: each sample the law reads the previous sample's measurement (the first: its own)
    _, late, spy_l = _spied(delay=1)
    assert np.array_equal(np.array(spy_l.q[: late.t.size]), np.vstack([late.q[:1], late.q[:-1]]))
    assert np.array_equal(np.array(spy_l.v[: late.t.size]), np.vstack([late.v[:1], late.v[:-1]]))


def test_clipped_samples_are_counted_whatever_the_logging() -> None:
    sc = condition_scenario("slotine_li_bank", "b", duration=0.3)
    counts = []
    for log_every in (1, 5):
        run = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, torque_limit=40.0,
                                                                     log_every=log_every)).run()
        counts.append(int(run.saturations.sum()))
    assert counts[0] > 0  # measured: 17 clipped samples in 0.3 s
    assert counts[1] == counts[0]


def test_coulomb_friction_from_rest_stays_finite() -> None:
    """sign(0) = 0: a joint at rest feels no Coulomb torque (the plant does not divide by the sign)."""
    sc = condition_scenario("slotine_li_bank", "b", duration=0.02)
    sc = dataclasses.replace(sc, v0=np.zeros(sc.robot.nv),
                             simulation=dataclasses.replace(sc.simulation, coulomb=0.5, acceleration="exact"))
    result = sc.run()
    assert np.isfinite(result.v).all()
    assert np.abs(result.v[-1]).max() > 0.0


def test_the_loops_reference_grid_is_the_reference_at_any_time() -> None:
    """The sampled loop hands its controller the reference read by sample index (blocks of 2048): at sample times,
    off them and many at once it is the reference itself, bit for bit, also across a block's end."""
    reference = pa.load_scenario("ur5_payload_cycle").reference
    period = 1e-3
    grid = _Grid(reference, period)
    for k in (0, 1, 2047, 2048, 5000, 3):  # across the blocks, and back
        for a, b in zip(grid.evaluate(k * period), reference.evaluate_many(np.array([k * period])), strict=True):
            np.testing.assert_array_equal(a, b[0])
    for a, b in zip(grid.evaluate(0.0105), reference.evaluate(0.0105), strict=True):  # not a sample time
        np.testing.assert_array_equal(a, b)
    times = np.linspace(0.0, 3.0, 17)
    for a, b in zip(grid.evaluate_many(times), reference.evaluate_many(times), strict=True):
        np.testing.assert_array_equal(a, b)
    assert grid.n == reference.n == 6


class _OwnDetector(Controller):
    """A law of one's own (a PD) that carries a detector of its own but no detection settings: it records the mode
    it runs in and the hint it gets at each sample."""

    kind = "own_detector"

    def __init__(self, modes: list[str]) -> None:
        self.detector = types.SimpleNamespace(mode_names=modes, auto=np.zeros(len(modes), dtype=bool), allowed=set())
        self.seen: list[tuple[float, int]] = []
        self.hints: list[str | None] = []

    def observe(self, q: np.ndarray, v: np.ndarray, z: np.ndarray, h: float, work: object = None,
                torque: np.ndarray | None = None, hint: str | None = None) -> bool:
        self.hints.append(hint)
        return False

    def torque(self, state: LoopState, z: np.ndarray) -> np.ndarray:
        self.seen.append((state.t, self.mode))
        out: np.ndarray = -400.0 * state.error - 40.0 * (state.v - state.v_des)
        return out

    def lyapunov(self, state: LoopState, z: np.ndarray, theta_true: np.ndarray) -> float:
        return 0.0


def _empty_part_empty(tmp_path: Path) -> pa.Scenario:
    """A 2-joint arm of our own under the nominal law, sampled at 200 Hz: empty, part (0.5 kg), empty, 0.1 s each."""
    (tmp_path / "own2.urdf").write_text(arm_urdf(2))
    return pa.Scenario.from_dict({
        "robot": {"urdf": "own2.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 0.5, "com": [0.0, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 0.1},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "fraction": 0.3},
        "controller": {"kind": "nominal"},
        "simulation": {"duration": 0.3, "control": "sampled", "control_rate": 200.0, "dt": 1e-3},
    }, tmp_path)


def test_a_law_with_a_detector_but_no_detection_settings_is_told_its_mode_at_every_sample(tmp_path: Path) -> None:
    """The loop keeps the mode from a law only by its detection settings (``detection``): a law of one's own that
    has a ``detector`` and no such settings is told the true mode at every one of the 61 samples (the schedule:
    empty, part, empty, 0.1 s each, at 200 Hz) and is given no hint."""
    sc = _empty_part_empty(tmp_path)
    law = _OwnDetector(["empty", "part"])
    result = simulate_sampled(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)
    assert len(law.seen) == 61
    expected = [min(k // 20, 2) % 2 for k in range(61)]  # the last sample, at 0.3 s, ends the third visit
    assert [mode for _, mode in law.seen] == expected
    # measured equal (0.0); bound ~100 ε (round-off), not approx's default 1e-6
    assert [t for t, _ in law.seen] == pytest.approx(0.005 * np.arange(61), rel=2e-14, abs=1e-15)
    assert len(law.hints) == 58  # observed at every sample but the first and the 2 switches
    assert all(hint is None for hint in law.hints)
    assert result.mode.tolist() == expected


def test_a_sampled_run_of_a_single_mode_names_its_parameters(tmp_path: Path) -> None:
    """A scenario with one mode only (a 0.5 kg payload on a 2-joint arm of our own, the bank of one slot): the
    sampled loop runs and its result names the arm's parameters (link1.m, ...: 2 bodies × 10 + 2 armatures), has
    one slot whose estimate adapts, every sample in that mode, and the law tracks."""
    (tmp_path / "two.urdf").write_text(arm_urdf(2))
    sc = pa.Scenario.from_dict({
        "robot": {"urdf": "two.urdf"},
        "modes": [{"name": "only", "payloads": [{"mass": 0.5, "com": [0.0, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["only"], "period": 1.0},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": "mode_bank"},
        "simulation": {"duration": 0.5, "control": "sampled", "control_rate": 500.0, "dt": 1e-3},
    }, tmp_path)
    result = sc.run()
    names = sc.robot.parameter_names()
    assert len(names) == 22
    assert names[0] == "link1.m"
    assert result.parameter_names == names
    assert result.theta_hat.shape == (len(result.t), 1, 22)
    assert set(result.mode.tolist()) == {0}
    assert np.abs(result.theta_hat[-1, 0] - result.theta_hat[0, 0]).max() > 1e-4  # it adapted
    assert np.abs(result.error).max() < 0.04  # measured 0.0258 rad (1.55× margin)


@pytest.mark.parametrize("give_hint", [True, False])
def test_a_detecting_law_is_handed_the_hint_of_the_true_mode_when_asked(tmp_path: Path, give_hint: bool) -> None:
    """A law of one's own with a detector and detection settings (hints {"closed": ["part"]}): with ``give_hint`` it
    is handed, at each of the 60 samples it observes (all but the first), the hint of the plant's true mode ("closed"
    in "part", None in "empty", which no hint holds); without, no hint. It is told its mode only at the first."""
    sc = _empty_part_empty(tmp_path)
    law = _OwnDetector(["empty", "part"])
    law.detector.allowed = {"closed"}
    law.detection = Detection(enabled=True, give_hint=give_hint, hints={"closed": ["part"]})  # type: ignore[attr-defined]
    simulate_sampled(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)
    true_modes = [min(k // 20, 2) % 2 for k in range(1, 61)]  # empty, part, empty: 0.1 s (20 samples) each
    expected = [("closed" if mode == 1 else None) if give_hint else None for mode in true_modes]
    assert law.hints == expected
    assert "closed" in expected or not give_hint
    assert {mode for _, mode in law.seen} == {0}  # not told the switches: it keeps the first mode


class _Gaps(pa.RealtimeController):
    """The sampled loop's controller with max_gap = 0.5: every step a typical period after the last is a gap (does not
    adapt, counted in ``skipped``); the instances built are kept to read their count."""

    built: ClassVar[list[pa.RealtimeController]] = []

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **{**kwargs, "max_gap": 0.5})  # type: ignore[arg-type]
        _Gaps.built.append(self)


def test_the_compiled_blocks_skipped_steps_add_to_the_loops_count(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                                 ) -> None:
    """With max_gap = 0.5 every step from the third on is a gap (the second has no typical period yet): of the 51
    samples (0.1 s at 500 Hz, a switch at 0.05 s), 49 are skipped, in Python as by the compiled core, whose two blocks
    (samples 1-24 and 26-49) add their skipped steps to the loop's count (the second's to the 24 before it) rather
    than replace or subtract them. The test chooses the core itself (``native.using``)."""
    from piecewise_adaptive.simulation import sampled  # noqa: PLC0415  (the loop's own module)

    assert native.available(), native.unavailable_reason()
    (tmp_path / "own3.urdf").write_text(arm_urdf(3))
    sc = pa.Scenario.from_dict({
        "robot": {"urdf": "own3.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.0, "com": [0.0, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 0.05},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "fraction": 0.3},
        "controller": {"kind": "mode_bank", "learning": "gradient"},  # what the compiled core runs
        "simulation": {"duration": 0.1, "control": "sampled", "control_rate": 500.0, "dt": 1e-3,
                       "torque_limit": "none"},
    }, tmp_path)
    monkeypatch.setattr(sampled, "RealtimeController", _Gaps)
    monkeypatch.setattr(_Gaps, "built", [])
    python_steps: list[float] = []
    step = pa.RealtimeController.step

    def counted(self: pa.RealtimeController, t: float, *args: object, **kwargs: object) -> np.ndarray:
        python_steps.append(t)
        return step(self, t, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(pa.RealtimeController, "step", counted)
    for core in ("python", "native"):
        python_steps.clear()
        with native.using(core):
            sc.run()
        assert _Gaps.built[-1].skipped == 49, core
    # the native run left to Python only the first sample, the switch's and the last: the rest ran in two blocks
    assert python_steps == pytest.approx([0.0, 0.05, 0.1])
