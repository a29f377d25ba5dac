"""Closed-loop runs: the Lyapunov property, the mode bank's bookkeeping, convergence, guards."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from helpers import arm_urdf, segments, shortened
from scipy.integrate import simpson

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.base import Controller, LoopState
from piecewise_adaptive.controllers.computed_torque import AdaptiveComputedTorque
from piecewise_adaptive.controllers.lyapunov import error_matrices
from piecewise_adaptive.errors import EstimateConsistencyError
from piecewise_adaptive.simulation.continuous import ClosedLoop
from piecewise_adaptive.simulation.integrators import DormandPrince, StepSizeError, rk4_step


def _q_weight(sc: pa.Scenario) -> np.ndarray:
    n = sc.robot.nv
    q = np.asarray(sc.controller.q_weight, dtype=float)
    return q * np.eye(2 * n) if q.ndim == 0 else (np.diag(q) if q.ndim == 1 else q)


# (scenario, law, step [s], controller overrides); the thesis's K = 1000 mode is stiff, hence its finer step; the
# gradient law's V (learning adds its own dissipation: tests/controllers/test_learning.py)
_G = {"learning": "gradient"}
LYAPUNOV_CASES = [
    ("thesis_case1_adaptive", "mode_bank", 5e-4, {"gamma": 0.001, "gamma_convention": "inverse"} | _G),
    ("thesis_case1_adaptive", "computed_torque", 5e-4, {"gamma": 0.001, "gamma_convention": "inverse"} | _G),
    ("ur5_payload_cycle", "mode_bank", 1e-3, {"gamma": 0.2, "consistency": "none"} | _G),
    ("ur5_payload_cycle", "computed_torque", 1e-3, {"gamma": 0.2, "consistency": "none"} | _G),
    ("ur5_payload_cycle", "mode_bank", 1e-3, {"gamma": 10.0, "consistency": "logdet"} | _G),  # V with the Bregman term
    ("ur5_payload_cycle", "computed_torque", 1e-3, {"gamma": 10.0, "consistency": "logdet"} | _G),
]

#: |balance| measured in each case above (quadrature and integration error); each test bound is 1.6× it, so
#: twice the error fails
BALANCE = [4.23e-5, 4.23e-5, 2.37e-8, 2.52e-9, 1.34e-7, 6.39e-8]


def _balance(sc: pa.Scenario, result: pa.Result) -> list[float]:
    """Per segment, (V(t0) − V(t1)) / ∫ eᵀQe dt − 1: zero when V̇ = −eᵀQe (eq. 5.38)."""
    qw = _q_weight(sc)
    e = np.hstack([result.error, result.velocity_error])
    power = np.einsum("ti,ij,tj->t", e, qw, e)
    return [
        (result.V[i0] - result.V[i1 - 1]) / float(simpson(power[i0:i1], x=result.t[i0:i1])) - 1.0
        for i0, i1 in segments(result)[:-1]
    ]


@pytest.mark.parametrize(("name", "kind", "dt", "extra", "measured"),
                         [(*case, m) for case, m in zip(LYAPUNOV_CASES, BALANCE, strict=True)])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_lyapunov_never_increases_inside_a_segment(
    name: str, kind: str, dt: float, extra: dict[str, object], measured: float,
) -> None:
    sc = shortened(name, period=1.0, duration=4.0, dt=dt, kind=kind, **extra)
    result = sc.run()
    for i0, i1 in segments(result)[:-1]:
        v = result.V[i0:i1]
        assert np.diff(v).max() <= 1e-10 * v.max()
    # and the drop is exactly the dissipation, up to integration and quadrature error
    assert np.abs(_balance(sc, result)).max() < 1.6 * measured
    moved = np.abs(result.theta_hat[-1] - result.theta_hat[0]).max()
    assert moved > 1e-3  # the estimates really adapted, so the θ̃ terms of V were exercised


class _NoInverse(AdaptiveComputedTorque):
    """A plausible bug: θ̂̇ = −Γ Wᵀ Bᵀ P e, forgetting D̂⁻¹."""

    def state_derivative(self, state, z):  # type: ignore[no-untyped-def]
        r = self.gains[self.mode].projected_error(state)
        return -self._gamma_active * (self.robot.regressor(state.q, state.v, state.a).T @ r)


@pytest.mark.parametrize(("name", "dt", "extra"), [(c[0], c[2], c[3]) for c in LYAPUNOV_CASES[0:4:2]])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_lyapunov_balance_catches_a_law_without_the_inverse_inertia(
    name: str, dt: float, extra: dict[str, object]
) -> None:
    sc = shortened(name, period=1.0, duration=2.0, dt=dt, **extra)
    good = sc.build_controller()
    assert isinstance(good, AdaptiveComputedTorque)
    bad = _NoInverse(sc.robot, good.bank, good.gains, good.gamma, learning=good.learning)
    result = pa.simulate(sc.modes, sc.schedule, sc.reference, bad, sc.q0, sc.v0, sc.simulation)
    # measured 0.061 (thesis arm) and 0.39 (UR5), where the right law is within 4.2e-5: 1e-2 sits between them
    assert np.abs(_balance(sc, result)).max() > 1e-2


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_inactive_estimates_do_not_move_and_active_ones_do() -> None:
    sc = shortened("ur5_payload_cycle", period=0.5, duration=2.0, gamma=1.0)
    result = sc.run()
    for i0, i1 in segments(result)[:-1]:
        active = int(result.slot_of_mode[result.mode[i0]])
        block = result.theta_hat[i0:i1]
        for slot in range(block.shape[1]):
            if slot == active:
                assert np.abs(block[-1, slot] - block[0, slot]).max() > 1e-6
            else:
                assert np.array_equal(block[:, slot], np.broadcast_to(block[0, slot], block[:, slot].shape))
    # across the whole run, a slot changes only while its own mode is active
    for slot in range(result.theta_hat.shape[1]):
        change = np.flatnonzero(np.any(np.diff(result.theta_hat[:, slot], axis=0) != 0, axis=1))
        assert np.all(result.slot_of_mode[result.mode[change]] == slot)


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_bank_of_one_reproduces_the_single_estimate_law_exactly() -> None:
    base = shortened("ur5_payload_cycle", period=1.0, duration=1.5, gamma=1.0)
    one_mode = dataclasses.replace(base, modes=base.modes[:1], schedule=pa.PeriodicSchedule(["empty"], 10.0))
    bank = one_mode.replace(controller=dataclasses.replace(one_mode.controller, kind="mode_bank")).run()
    single = one_mode.replace(controller=dataclasses.replace(one_mode.controller, kind="computed_torque")).run()
    assert np.array_equal(bank.q, single.q)
    assert np.array_equal(bank.tau, single.tau)
    assert np.array_equal(bank.theta_hat, single.theta_hat)
    # while with two modes they differ: the single estimate carries what it learnt across the switch
    two_bank = base.replace(controller=dataclasses.replace(base.controller, kind="mode_bank")).run()
    two_single = base.replace(controller=dataclasses.replace(base.controller, kind="computed_torque")).run()
    assert not np.array_equal(two_bank.q, two_single.q)


@pytest.mark.slow
@pytest.mark.mutation
def test_nominal_case1_converges() -> None:
    result = pa.load_scenario("thesis_case1_nominal").run()
    last = result.t >= result.t[-1] - 10.0
    assert np.abs(result.error[last]).max() < 7e-9  # measured 4.4e-9 rad over the last 10 s (1.6× margin)
    assert np.abs(result.error[0]).max() > 0.5  # it started far from the reference


def test_steps_end_exactly_on_switch_instants() -> None:
    """The log has a sample at every switch instant (0.3337 s apart, off the 1 ms grid), and the state there is the
    exact solution of the nominal law's error dynamics ė = A_i e carried across the segments before it: a time stamp
    on the instant with a state that ran past it would miss it by about 1e-3."""
    sc = shortened("thesis_case1_nominal", period=0.3337, duration=2.0, integrator="rk4")
    result = sc.run()
    switches = np.flatnonzero(np.diff(result.mode) != 0) + 1
    assert np.allclose(result.t[switches], 0.3337 * np.arange(1, len(switches) + 1), rtol=0.0, atol=1e-12)
    assert np.diff(result.t).max() <= 1e-3 + 1e-15
    gains = sc.builder.mode_gains()
    e = np.concatenate([sc.q0 - result.q_des[0], sc.v0 - result.v_des[0]])
    segments = sc.schedule.segments(2.0)
    assert len(segments) == len(switches) + 1 == 6
    for seg, i in zip(segments, switches, strict=False):
        g = gains[sc.mode_names.index(seg.mode)]
        e = scipy.linalg.expm(error_matrices(g.k0, g.k1)[0] * (seg.end - seg.start)) @ e
        # measured: q within 3.0e-9 rad and q̇ within 4.0e-7 rad/s at the five switches; bounds 1.5× those
        assert np.abs(result.error[i] - e[:2]).max() < 4.5e-9, seg.end
        assert np.abs(result.velocity_error[i] - e[2:]).max() < 6e-7, seg.end


def test_many_segments_off_the_step_grid_are_logged_whole() -> None:
    """60 segments of 33.7 ms at dt = 1 ms: rk4 takes 34 steps in each (the last, 11.7 ms, 12), every one logged.
    The log used to be sized for one rounded-up step per mode, not per segment, and overflowed (IndexError)."""
    sc = shortened("thesis_case1_nominal", period=0.0337, duration=2.0, integrator="rk4")
    result = sc.run()
    assert result.t.size == 59 * 34 + 12 + 1
    switches = result.t[np.flatnonzero(np.diff(result.mode) != 0) + 1]
    assert np.allclose(switches, 0.0337 * np.arange(1, 60), rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("log_every", [1, 2])
def test_segments_just_over_a_step_are_logged_whole(log_every: int) -> None:
    """The worst case of rounding up: 20 segments of 1.001 ms at dt = 1 ms take two steps each (40 in 20 ms),
    all logged every log_every-th step and at the end."""
    sc = shortened("thesis_case1_nominal", period=1.001e-3, duration=0.02002, integrator="rk4")
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, log_every=log_every))
    result = sc.run()
    steps = 0.5005e-3 * np.arange(40)
    assert np.allclose(result.t, np.append(steps[::log_every], 0.02002), rtol=0.0, atol=1e-15)


def test_switch_table_schedule_runs() -> None:
    sc = pa.load_scenario("thesis_case1_nominal")
    table = pa.SwitchTable([(0.0, "light"), (0.25, "heavy"), (0.7, "light")])
    result = dataclasses.replace(sc, schedule=table).replace(duration=1.0).run()
    names = [result.mode_names[m] for m in result.mode]
    assert names[0] == "light"
    assert names[int(np.searchsorted(result.t, 0.5))] == "heavy"
    assert names[-1] == "light"


@pytest.mark.slow
def test_singular_estimate_stops_with_time_mode_joint_and_body() -> None:
    # the plain law (no metric) at Γ = 1 drives the forearm's estimate out of the consistent set at 44 s; with
    # error control that is the law's own doing, not the step's (rk4 at 1 ms already failed at Γ = 100 in 0.17 s,
    # which rk45 integrates without trouble)
    sc = shortened("ur5_payload_cycle", period=8.0, duration=50.0, gamma=1.0, consistency="none", learning="gradient")
    with pytest.raises(pa.SingularInertiaError, match=r"in mode 'carrying': D̂ is not positive definite at joint "
                                                      r"'wrist_3_joint': body 'forearm_link' is not physically "
                                                      r"consistent.*Use consistency = 'logdet'") as info:
        sc.run()
    assert 40.0 < info.value.t < 48.0
    assert shortened("ur5_payload_cycle", period=8.0, duration=50.0, gamma=1.0,
                     learning="gradient").run().t[-1] == pytest.approx(50.0)
    negative = shortened("ur5_payload_cycle", period=8.0, duration=1.0, estimate_scale=-1.0, consistency="none")
    with pytest.raises(pa.SingularInertiaError, match="t = 0 s in mode 'empty'"):
        negative.run()


def test_a_step_floor_names_the_state_component_and_its_advice_works() -> None:
    """A min_step (5 ms) that the loop cannot keep at rtol = 1e-6 stops at the first step, naming what forces
    it, the mode and the settings; the advice, followed (a lower min_step), runs to the end."""
    sc = shortened("thesis_case1_adaptive", period=0.5, duration=1.0)
    floor = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, min_step=0.005))
    with pytest.raises(pa.DivergenceError, match=r"the step fell below min_step = 0.005 s: the (estimate of parameter "
                                                 r"'link2\.\w+' \(mode 'heavy'\)|velocity of joint 'joint\d') changes "
                                                 r"faster than rtol = 1e-06 can follow; .*or lower min_step") as info:
        floor.run()
    assert (info.value.t, info.value.mode) == (0.0, "heavy")
    assert sc.run().t[-1] == pytest.approx(1.0)  # min_step back at its default


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_stage_that_keeps_failing_names_the_bodies_and_its_advice_works() -> None:
    """The plain law at Γ = 1e4 on the UR5 takes D̂ out of the positive definite set within 9 ms: every retried
    stage fails, and the stop names the bodies; each remedy it gives, followed, runs."""
    sc = shortened("ur5_payload_cycle", period=0.5, duration=0.3, gamma=1e4, consistency="none")
    with pytest.raises(pa.SingularInertiaError, match=r"in mode 'empty': D̂ is not positive definite at joint "
                                                      r"'wrist_3_joint': body 'upper_arm_link' is not physically "
                                                      r"consistent.*Use consistency = 'logdet'.*or a lower gamma"):
        sc.run()
    assert shortened("ur5_payload_cycle", period=0.5, duration=0.3, gamma=100.0, consistency="none").run().t[-1] \
        == pytest.approx(0.3)
    assert shortened("ur5_payload_cycle", period=0.5, duration=0.3, gamma=1e4).run().t[-1] == pytest.approx(0.3)


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_step_too_coarse_for_the_gains_is_refused_before_the_run() -> None:
    # K0 = K1 = 1000 in the heavy mode: poles at -1 and -999 1/s, which RK4 at 10 ms cannot follow
    sc = pa.load_scenario("thesis_case1_nominal").replace(dt=0.01, duration=15.0)
    with pytest.raises(pa.ConfigError, match=r"dt \[s\]: got 0.01, expected at most 0.0025 s: in mode 'heavy' "
                                             r"the closed loop has a rate of 999 1/s \(set by K0 and K1\)"):
        sc.run()
    assert sc.replace(dt=0.0025).run().t[-1] == pytest.approx(15.0)  # the advice, followed


def test_a_joint_too_fast_stops_with_time_mode_and_speed() -> None:
    sc = pa.load_scenario("thesis_case1_nominal").replace(duration=1.0)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, max_speed=2.0))
    with pytest.raises(pa.DivergenceError, match=r"t = .* s in mode 'light': joint 'joint\d' reached a speed of "
                                                 r".* > max_speed = 2") as info:
        sc.run()
    assert info.value.t == pytest.approx(1e-3)  # q̇(0) = -π: the first step (dt = 1 ms) is already too fast


def test_progress_bar_goes_to_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    pa.load_scenario("thesis_case1_nominal").replace(duration=0.2).run(progress=True)
    captured = capsys.readouterr()
    assert "100%" in captured.err
    assert captured.out == ""


@pytest.mark.parametrize("integrator", ["rk4", "rk45"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_switches_off_the_step_grid_follow_the_exact_error_dynamics(integrator: str) -> None:
    """Under the nominal law e obeys ė = A_i e exactly inside each mode, so across switches every 0.3337 s
    (not a multiple of dt) e(T) = Π expm(A_i τ_i) e(0). A step that straddles a switch uses the wrong A
    for part of it and misses this by about 1e-3."""
    sc = shortened("thesis_case1_nominal", period=0.3337, duration=2.0, integrator=integrator)
    result = sc.run()
    gains = sc.builder.mode_gains()
    e = np.concatenate([sc.q0 - result.q_des[0], sc.v0 - result.v_des[0]])
    for seg in sc.schedule.segments(2.0):
        a, _ = error_matrices(gains[sc.mode_names.index(seg.mode)].k0, gains[sc.mode_names.index(seg.mode)].k1)
        e = scipy.linalg.expm(a * (seg.end - seg.start)) @ e
    # measured at 2 s: q within 2.66e-9 (rk4) and 5.23e-9 rad (rk45); q̇ within 5.14e-7 and 1.12e-6 rad/s (rk45: rtol
    # = 1e-6 on the -999 1/s pole of the heavy mode); bounds 1.5× those, so twice the error fails; a straddled switch
    # is off by about 1e-3
    q_bound, v_bound = {"rk4": (4e-9, 7.7e-7), "rk45": (7.8e-9, 1.7e-6)}[integrator]
    assert np.abs(result.error[-1] - e[:2]).max() < q_bound
    assert np.abs(result.velocity_error[-1] - e[2:]).max() < v_bound


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_fixed_steps_keep_the_bounds_log_every_nth_step_and_draw_seeded_noise() -> None:
    """The RK4 path (mutation survivors): a bound holds after every step and binds (the estimate sits on it), the log
    keeps every log_every-th step exactly, and q̈ noise is drawn per step with the seed."""
    sc = shortened("ur5_payload_cycle", period=0.1, duration=0.3, integrator="rk4")
    j = sc.robot.parameter_names().index("wrist_3_link.m")
    bounded = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller,
                                                                     bounds={"wrist_3_link.m": [0.15, 2.56]})).run()
    # the active slot after each step (the slots start at 0.150 and 2.55 kg, inside; unbounded: up to 2.78 kg)
    stepped = np.ones(bounded.t.size, dtype=bool)
    stepped[[i0 for i0, _ in bounded.segments()]] = False
    mass = bounded.active_estimate()[stepped, j]
    assert mass.min() >= 0.15
    assert mass.max() == 2.56
    every = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, log_every=3)).run()
    np.testing.assert_allclose(np.diff(every.t), 3e-3, rtol=0, atol=1e-12)
    assert every.t.size == 101  # 300 steps, every third and the end

    def noisy(seed: int, noise: float = 0.5) -> pa.Result:
        return dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, acceleration_noise=noise,
                                                                      seed=seed)).run()

    quiet, a, b = sc.run(), noisy(1), noisy(2)
    assert np.array_equal(a.theta_hat, noisy(1).theta_hat)
    for x, y in [(a, quiet), (b, a)]:
        assert np.abs(x.theta_hat[-1] - y.theta_hat[-1]).max() > 1e-6


def test_error_control_logs_every_estimate_inside_the_bounds_after_a_segments_start() -> None:
    """With rk45, a logged sample after a segment's first is an estimate the run kept: inside the bounds, whether
    it falls on a step's end (logged after the projection; before the fix the first step's end, t = dt, showed the
    estimate still outside) or inside a step (the interpolant projected). At a segment's start the log shows the
    slot as stored (the slots start at 0.150 and 2.55 kg, inside [0.15, 2.56]; unbounded the carrying one rises
    to 2.78 kg)."""
    sc = shortened("ur5_payload_cycle", period=0.1, duration=0.3)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, log_every=1),
                             controller=dataclasses.replace(sc.controller, bounds={"wrist_3_link.m": [0.15, 2.56]}))
    result = sc.run()
    mass = result.active_estimate()[:, sc.robot.parameter_names().index("wrist_3_link.m")]
    starts = [i0 for i0, _ in result.segments()]
    assert mass[starts[:2]] == pytest.approx([0.15032, 2.55032])
    later = np.delete(mass, starts)
    assert later.min() >= 0.15
    assert later.max() == 2.56


def test_the_closed_loop_rate_applies_the_plants_friction_and_feeds_the_noise_to_the_law_only() -> None:
    """ẋ = (q̇, FD(q, q̇, τ − F_v q̇ − F_c sign q̇), θ̂̇) with τ the law's torque (kept for the log); the q̈ noise
    reaches the q̈ the law reads, not the plant; a joint at rest feels no Coulomb torque."""
    sc = pa.load_scenario("thesis_case1_adaptive")
    robot, law = sc.modes[0].robot, sc.build_controller()
    z = law.begin_segment(0)
    q, v = np.array([0.3, -0.4]), np.array([0.0, 1.5])  # joint 1 at rest
    x = np.concatenate([q, v, z])
    read: list[np.ndarray] = []
    derivative = law.state_derivative

    def spy(state: LoopState, z_: np.ndarray) -> np.ndarray:
        assert state.a is not None
        read.append(state.a.copy())
        return derivative(state, z_)

    law.state_derivative = spy  # type: ignore[method-assign]
    torque = law.torque(LoopState(2).set(0.25, q, v, *sc.reference.evaluate(0.25)), z).copy()
    for viscous, coulomb in [(0.7, 0.0), (0.0, 0.9), (0.7, 0.9), (0.0, 0.0)]:
        f_v, f_c = np.array([viscous, 0.5 * viscous]), np.full(2, coulomb)
        rhs = ClosedLoop(robot, law, sc.reference, f_v, f_c)
        dx = rhs(0.25, x)
        assert np.array_equal(rhs.tau, torque)
        plant = robot.forward_dynamics(q, v, torque - f_v * v - f_c * np.sign(v))
        assert np.array_equal(dx[:2], v)
        assert np.allclose(dx[2:4], plant, rtol=0.0, atol=1e-12)
        assert np.allclose(read[-1], plant, rtol=0.0, atol=1e-12)
    rhs.noise = np.array([0.5, -0.25])
    dx = rhs(0.25, x)
    assert np.allclose(dx[2:4], plant, rtol=0.0, atol=1e-12)
    assert np.allclose(read[-1], plant + rhs.noise, rtol=0.0, atol=1e-12)


def test_a_fixed_step_run_is_rk4_of_the_closed_loop_with_the_plants_friction() -> None:
    """Five RK4 steps of the run against five of our own on ClosedLoop, the plant's friction given per joint."""
    sc = shortened("thesis_case1_adaptive", period=0.5, duration=0.005, integrator="rk4")
    f_v, f_c = np.array([0.7, 0.2]), np.array([0.0, 0.9])
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, viscous=tuple(f_v), coulomb=tuple(f_c),
                                                                log_every=1))
    result = sc.run()
    law = sc.build_controller()
    mode = sc.mode_names.index(sc.schedule.segments(0.005)[0].mode)
    rhs = ClosedLoop(sc.modes[mode].robot, law, sc.reference, f_v, f_c)
    x = np.concatenate([sc.q0, sc.v0, law.begin_segment(mode)])
    for k in range(5):
        x = rk4_step(rhs, k * 1e-3, 1e-3, x, rhs(k * 1e-3, x))
        law.post_step(x[4:])
    assert np.allclose(result.q[-1], x[:2], rtol=0.0, atol=1e-13)
    assert np.allclose(result.v[-1], x[2:4], rtol=0.0, atol=1e-12)
    assert np.allclose(result.active_estimate()[-1], x[4:], rtol=0.0, atol=1e-12)


def test_error_control_logs_every_output_time_on_the_exact_error_trajectory() -> None:
    """rk45 logs at k·dt·log_every and at the end; under the nominal law every logged e is
    Π expm(A_i τ_i) e(0) (interpolated inside the steps), in the mode of its segment."""
    sc = shortened("thesis_case1_nominal", period=0.3337, duration=1.0)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, log_every=3))
    result = sc.run()
    grid = 3e-3 * np.arange(334)
    assert np.allclose(result.t, np.append(grid, 1.0), rtol=0.0, atol=1e-12)
    gains = sc.builder.mode_gains()
    e = np.concatenate([sc.q0 - result.q_des[0], sc.v0 - result.v_des[0]])
    worst = np.zeros(2)
    for seg in sc.schedule.segments(1.0):
        m = sc.mode_names.index(seg.mode)
        a, _ = error_matrices(gains[m].k0, gains[m].k1)
        for k in np.flatnonzero((result.t >= seg.start) & (result.t < seg.end)):
            assert result.mode[k] == m
            expected = scipy.linalg.expm(a * (result.t[k] - seg.start)) @ e
            worst = np.maximum(worst, [np.abs(result.error[k] - expected[:2]).max(),
                                       np.abs(result.velocity_error[k] - expected[2:]).max()])
        e = scipy.linalg.expm(a * (seg.end - seg.start)) @ e
    # measured: 1.5e-8 rad and 1.3e-6 rad/s at worst (rtol = 1e-6 on the heavy mode's -999 1/s pole, the
    # interpolant's 4th order inside the steps); bounds 2×, far below what the state at a step's start or end
    # would miss by (q̇ · 3 ms, about 1e-3 rad)
    assert worst[0] < 3e-8
    assert worst[1] < 2.6e-6


@pytest.mark.parametrize("integrator", ["rk4", "rk45"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_run_is_quiet_unless_asked_and_its_bar_ends_on_the_simulated_time(
    integrator: str, capsys: pytest.CaptureFixture[str]
) -> None:
    sc = shortened("thesis_case1_adaptive", period=0.4, duration=1.0, integrator=integrator)
    args = (sc.modes, sc.schedule, sc.reference, sc.build_controller(), sc.q0, sc.v0, sc.simulation)
    result = pa.simulate(*args)
    assert capsys.readouterr().err == ""
    assert result.info.name == "run"
    assert result.parameter_names == sc.robot.parameter_names()
    named = pa.simulate(*args, progress=True, name="mine")
    assert named.info.name == "mine"
    assert named.info.controller == sc.controller.kind
    final = capsys.readouterr().err.split("\r")[-1]
    assert final.startswith("mine")
    assert "1000/1000" in final  # the bar counts ms of simulated time
    short = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, duration=1e-3))
    pa.simulate(*args[:-1], short.simulation, progress=True)
    assert "1/1 " in capsys.readouterr().err.split("\r")[-1]


def test_a_bad_initial_state_is_refused_by_name() -> None:
    sc = pa.load_scenario("thesis_case1_nominal")
    args = (sc.modes, sc.schedule, sc.reference, sc.build_controller())
    for q0, v0, what in [(np.zeros(3), sc.v0, "initial q [rad]"), (sc.q0, [0.0, np.nan], "initial v [rad/s]")]:
        with pytest.raises(pa.ConfigError) as info:
            pa.simulate(*args, q0, v0, sc.simulation)
        assert info.value.what == what


def test_error_control_stops_a_joint_too_fast_at_the_steps_end_naming_it() -> None:
    sc = shortened("thesis_case1_nominal", period=0.5, duration=1.0)  # rk45
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, max_speed=2.0))
    with pytest.raises(pa.DivergenceError, match=r"in mode 'light': joint 'joint\d' reached a speed of") as info:
        sc.run()
    assert info.value.mode == "light"
    assert info.value.t == pytest.approx(1e-3)  # q̇(0) = -π: the first step (h = dt) is already too fast


def test_a_segment_shorter_than_dt_is_one_fixed_step() -> None:
    sc = shortened("thesis_case1_nominal", period=0.5, duration=0.004, integrator="rk4")
    table = pa.SwitchTable([(0.0, "light"), (0.0010, "heavy"), (0.0015, "light")])
    result = dataclasses.replace(sc, schedule=table).run()
    # every step is logged (log_every = 1): 1 ms, one step of 0.5 ms, then 2.5 ms in 3 steps of 5/6 ms
    expected = np.concatenate([[0.0, 0.001], 0.0015 + 0.0025 / 3 * np.arange(3), [0.004]])
    assert np.allclose(result.t, expected, rtol=0.0, atol=1e-15)


def _failing_after(law: Controller, t_fail: float, error: Exception | None) -> None:
    """From t_fail on, the law's θ̂̇ raises ``error`` (None: its torque turns NaN): a stage that keeps failing."""
    derivative, torque = law.state_derivative, law.torque

    def failing_derivative(state: LoopState, z: np.ndarray) -> np.ndarray:
        if error is not None and state.t >= t_fail:
            raise error
        return derivative(state, z)

    def failing_torque(state: LoopState, z: np.ndarray) -> np.ndarray:
        return torque(state, z) * (np.nan if error is None and state.t >= t_fail else 1.0)

    law.state_derivative = failing_derivative  # type: ignore[method-assign]
    law.torque = failing_torque  # type: ignore[method-assign]


def test_a_stage_that_keeps_failing_stops_the_run_with_its_cause() -> None:
    """A law's own stage error that retrying smaller cannot cure: an inconsistent estimate stops with its message,
    the time and the mode; a stage that turns non-finite stops naming it as a stage, with why."""
    sc = shortened("thesis_case1_adaptive", period=0.5, duration=0.2)
    args = (sc.modes, sc.schedule, sc.reference)
    law = sc.build_controller()
    _failing_after(law, 0.05, EstimateConsistencyError("body 'link2' left the consistent set"))
    with pytest.raises(pa.InconsistentEstimateError, match="body 'link2' left the consistent set") as info:
        pa.simulate(*args, law, sc.q0, sc.v0, sc.simulation)
    assert info.value.mode == sc.schedule.segments(0.2)[0].mode
    assert 0.04 < info.value.t <= 0.05
    law = sc.build_controller()
    _failing_after(law, 0.05, None)
    with pytest.raises(pa.DivergenceError, match=r"the step fell below min_step = 1e-09 s: a stage of the step "
                                                 r"changes faster than rtol = 1e-06 can follow \(a stage became "
                                                 r"non-finite\); lower the adaptation gain or the gain that drives "
                                                 r"it, raise rtol, or lower min_step$") as stop:
        pa.simulate(*args, law, sc.q0, sc.v0, sc.simulation)
    assert 0.04 < stop.value.t <= 0.05


@pytest.mark.parametrize(("name", "forced", "named"), [
    # component 2n, the first of θ̂
    ("thesis_case1_adaptive", "estimate", r"the estimate of parameter 'link1\.m' \(mode 'heavy'\)"),
    ("thesis_case1_nominal", "torque", r"the velocity of joint 'joint2'"),  # a joint's velocity: no mode
])
def test_a_step_floor_names_the_component_that_forces_it(name: str, forced: str, named: str) -> None:
    """A law whose θ̂̇ of the first parameter, or (the nominal law, without estimates) whose torque on joint 2,
    oscillates at 1e6 rad/s: the floor names that component, with the mode whose slot it is for an estimate."""
    sc = shortened(name, period=0.5, duration=0.2)
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, min_step=1e-4))
    law = sc.build_controller()
    derivative, torque = law.state_derivative, law.torque

    def oscillating_derivative(state: LoopState, z: np.ndarray) -> np.ndarray:
        out = derivative(state, z).copy()
        out[0] += 1e3 * np.sin(1e6 * state.t)
        return out

    def oscillating_torque(state: LoopState, z: np.ndarray) -> np.ndarray:
        out = torque(state, z).copy()
        out[1] += 1e3 * np.sin(1e6 * state.t)
        return out

    if forced == "estimate":
        law.state_derivative = oscillating_derivative  # type: ignore[method-assign]
    else:
        law.torque = oscillating_torque  # type: ignore[method-assign]
    with pytest.raises(pa.DivergenceError, match=f"min_step = 0.0001 s: {named} changes faster"):
        pa.simulate(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)


def test_fixed_step_noise_is_drawn_per_step_and_joint_with_the_set_deviation() -> None:
    """rk4 with acceleration_noise = 0.5 rad/s²: the law reads the plant's q̈ plus one N(0, 0.5²) draw per joint
    and step, the same at the step's four stages."""
    sc = shortened("thesis_case1_adaptive", period=0.5, duration=0.2, integrator="rk4")
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, acceleration_noise=0.5, seed=7))
    law = sc.build_controller()
    robots = {m.name: m.robot for m in sc.modes}
    mode = sc.schedule.segments(0.2)[0].mode
    derivative = law.state_derivative
    noise: list[np.ndarray] = []

    def spy(state: LoopState, z: np.ndarray) -> np.ndarray:
        assert state.a is not None
        tau = law.torque(state, z)
        noise.append(state.a - robots[mode].forward_dynamics(state.q, state.v, tau))
        return derivative(state, z)

    law.state_derivative = spy  # type: ignore[method-assign]
    pa.simulate(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)
    stages = np.array(noise).reshape(200, 4, 2)
    assert np.allclose(stages, stages[:, :1], rtol=0.0, atol=1e-9)  # one draw per step
    draws = stages[:, 0]
    # 400 draws (seed 7): measured std 0.461 (-7.7 %) and mean -0.053; bounds 2.4-2.6× those: std within 20 %,
    # mean within 0.125 (5 standard errors), while a deviation of n (2) or a mean of 1 fails
    assert draws.std() == pytest.approx(0.5, rel=0.2)
    assert abs(draws.mean()) < 0.125
    assert np.ptp(draws, axis=1).min() > 0.0  # each joint its own draw


@pytest.mark.parametrize(("component", "named"), [
    (-1, "a stage of the step"),  # no component: a stage kept failing
    (0, "the position of joint 'joint1'"),  # the first component of x is a component like any other
    (1, "the position of joint 'joint2'"),
    (2, "the velocity of joint 'joint1'"),
], ids=["stage", "q1", "q2", "v1"])
def test_a_step_floor_at_each_component_names_it(component: int, named: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The error control's floor as the loop reports it, for the index the integrator gives: −1 is a stage, any
    index from 0 on names its entry of x = (q, q̇, θ̂) of the 2-joint thesis arm."""
    sc = shortened("thesis_case1_adaptive", period=0.5, duration=0.2)

    def floored(self: DormandPrince, t0: float, *rest: object) -> None:
        raise StepSizeError(t0, 1e-9, component, None)

    monkeypatch.setattr(DormandPrince, "segment", floored)
    with pytest.raises(pa.DivergenceError, match=rf"min_step = 1e-09 s: {named} changes faster than rtol") as info:
        sc.run()
    assert info.value.t == 0.0


def test_the_compiled_closed_loop_rate_is_pythons_with_the_plants_friction_and_serves_a_law_built_compiled() -> None:
    """The compiled core's ẋ (law and plant, friction F_v and F_c passed to the compiled plant) is Python's: with
    each friction alone and both (measured: 1.7e-21 of max|ẋ| and below, bound 1e-12 as tests/test_native.py's; a
    friction term lost or doubled moves q̈ by 2.4 to 2.8 rad/s² here). A law built compiled in a loop built for
    Python (``native.using``: the choice is the loop's own) has no compiled plant: its rate is the same ẋ, not a
    call of the compiled law on a missing plant."""
    assert native.available(), native.unavailable_reason()
    sc = pa.load_scenario("thesis_case1_adaptive")
    robot = sc.modes[1].robot
    x = np.empty(0)
    for f_v, f_c in [((0.7, 0.35), (0.0, 0.0)), ((0.0, 0.0), (0.9, 0.4)), ((0.7, 0.35), (0.9, 0.4))]:
        viscous, coulomb = np.array(f_v), np.array(f_c)
        rates, loops = [], []
        for core in ("python", "native"):
            with native.using(core):
                law = sc.build_controller()
                rhs = ClosedLoop(robot, law, sc.reference, viscous, coulomb)
            loops.append((law, rhs))
            z = law.begin_segment(1)
            x = np.concatenate([[0.3, -0.4], [0.6, -1.5], 1.05 * z])  # both joints moving: Coulomb acts
            rates.append((rhs(0.25, x), rhs.tau.copy()))
        (python, tau_python), (compiled, tau_compiled) = rates
        assert loops[0][1]._plant is None
        assert loops[1][1]._plant is not None  # the compiled path was taken
        assert np.abs(compiled - python).max() <= 1e-12 * np.abs(python).max()
        assert np.abs(tau_compiled - tau_python).max() <= 1e-12 * np.abs(tau_python).max()
        free = robot.forward_dynamics(x[:2], x[2:4], tau_python - viscous * x[2:4] - coulomb * np.sign(x[2:4]))
        assert np.allclose(python[2:4], free, rtol=0.0, atol=1e-12)
    with native.using("python"):
        mixed = ClosedLoop(robot, loops[1][0], sc.reference, viscous, coulomb)
    assert mixed._plant is None
    np.testing.assert_allclose(mixed(0.25, x), compiled, rtol=1e-12, atol=0.0)


def _rubbing_joint(k: int, parent: str, x: float, mass: float, lc: float, inertia: float) -> str:
    """Joint k of the thesis's elbow arm (mode "3 kg") and the link it moves, with its own <dynamics>: damping
    0.4 k N·m·s/rad and Coulomb friction 1.1 − 0.4 k N·m."""
    return (f'<joint name="joint{k}" type="revolute"><parent link="{parent}"/><child link="link{k}"/>'
            f'<origin xyz="{x} 0 0"/><axis xyz="0 -1 0"/><limit lower="-6.3" upper="6.3" effort="1e4" velocity="100"/>'
            f'<dynamics damping="{0.4 * k:g}" friction="{1.1 - 0.4 * k:g}"/></joint>'
            f'<link name="link{k}"><inertial><origin xyz="{lc} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="0.001" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>')


RUBBING_ELBOW = ('<robot name="rubbing_elbow"><link name="base"/>' + _rubbing_joint(1, "base", 0.0, 1.0, 0.5, 0.0833)
                 + _rubbing_joint(2, "link1", 1.0, 3.0, 1.0, 0.4) + "</robot>")


def test_the_compiled_plant_adds_the_urdfs_joint_friction_exactly_when_the_robot_models_it() -> None:
    """A plant loaded with friction = true feels its URDF's <dynamics> damping and friction on top of [simulation]'s
    F_v and F_c; loaded without, it feels only those (Pinocchio still reads the values into the model, and Python's
    ABA ignores them): the compiled closed loop's ẋ is Python's in all four cases, and Python's is
    FD(q, q̇, τ − (F_v + d) q̇ − (F_c + f) sign q̇) with (d, f) the URDF's or zero. Measured: compiled against Python
    within 2.8e-16 of max|ẋ| (about 410 rad/s²; bound 1e-12 as tests/test_native.py's), Python against the formula
    within 2.8e-16 of it (bound 1e-14); the URDF's damping lost, its friction's sign flipped, or its friction felt
    by the robot that does not model it moves q̈ by 4.4, 4.3 and 2.2 rad/s² here, 1.1e-2 to 5.3e-3 of max|ẋ|."""
    assert native.available(), native.unavailable_reason()
    sc = pa.load_scenario("thesis_case1_adaptive")
    plain = pa.Robot.from_urdf_text(RUBBING_ELBOW, name="rubbing_elbow")
    assert np.array_equal(plain.model.damping, [0.4, 0.8])
    assert np.array_equal(plain.model.friction, [0.7, 0.3])  # read, though this robot does not model it
    for own in (True, False):
        plant = pa.Robot.from_urdf_text(RUBBING_ELBOW, name="rubbing_elbow", friction=own)
        d, f = (plant.model.damping, plant.model.friction) if own else (np.zeros(2), np.zeros(2))
        for viscous, coulomb in [(np.zeros(2), np.zeros(2)), (np.array([0.7, 0.35]), np.array([0.9, 0.4]))]:
            rates = []
            for core in ("python", "native"):
                with native.using(core):
                    law = sc.build_controller()
                    rhs = ClosedLoop(plant, law, sc.reference, viscous, coulomb)
                assert (rhs._plant is not None) == (core == "native")
                x = np.concatenate([[0.3, -0.4], [0.6, -1.5], 1.05 * law.begin_segment(1)])  # both joints moving
                rates.append((rhs(0.25, x), rhs.tau.copy()))
            (python, tau), (compiled, tau_compiled) = rates
            scale = np.abs(python).max()
            assert np.abs(compiled - python).max() <= 1e-12 * scale, (own, viscous)
            assert np.abs(tau_compiled - tau).max() <= 1e-12 * np.abs(tau).max()
            v = x[2:4]
            formula = plain.forward_dynamics(x[:2], v, tau - (viscous + d) * v - (coulomb + f) * np.sign(v))
            assert np.abs(python[2:4] - formula).max() <= 1e-14 * scale, (own, viscous)


@pytest.mark.parametrize(("gap", "mode_at_50ms"), [(1.5e-12, "light"), (0.5e-12, "heavy")])
def test_an_output_time_just_before_a_switch_is_logged_in_the_mode_it_lies_in(gap: float, mode_at_50ms: str) -> None:
    """rk45 logs the output time 50 ms in the mode active then: with the switch 1.5e-12 s later that is the mode
    before the switch, interpolated in the segment's last step; only within the rounding allowance, 1e-12 s below
    1 s (1e-12 of the time above), is an output time taken as the switch instant itself, and logged at the next
    segment's start in its mode. (A tolerance twice as wide logs the first case in the next mode as well.)"""
    sc = shortened("thesis_case1_nominal", period=0.5, duration=0.06)
    result = dataclasses.replace(sc, schedule=pa.SwitchTable([(0.0, "light"), (0.05 + gap, "heavy")])).run()
    assert np.array_equal(result.t, np.append(1e-3 * np.arange(60), 0.06))  # the same grid either way
    names = [result.mode_names[m] for m in result.mode]
    assert names == ["light"] * 50 + [mode_at_50ms] + ["heavy"] * 10


def test_rk45_is_refused_with_coulomb_friction_in_the_plant() -> None:
    """Found by an independent check: a 4-joint arm loaded with friction = true crawled under rk45 (0.13 s of a 3 s
    run in 29 s of wall time, no warning), as the plant-only coulomb key would, which is refused; so is this, naming
    the mode and the remedy, and rk4 runs it."""
    text = arm_urdf(3).replace("</joint>", '<dynamics damping="0.2" friction="0.5"/></joint>')
    arm = pa.Robot.from_urdf_text(text, name="rough3", friction=True)
    modes = [pa.Mode("empty", arm)]
    reference = pa.Sinusoid(3, amplitude=0.3, frequency=0.5)
    ctrl = pa.build_controller(pa.ControllerSettings(kind="nominal"), arm, modes)
    q0, v0, _ = reference.evaluate(0.0)
    schedule = pa.PeriodicSchedule(["empty"], 1.0)
    with pytest.raises(pa.ConfigError, match=r"integrator: got 'rk45', expected 'rk4'.*mode 'empty' has Coulomb"):
        pa.simulate(modes, schedule, reference, ctrl, q0, v0, pa.SimulationSettings(duration=0.1))
    run = pa.simulate(modes, schedule, reference, ctrl, q0, v0,
                      pa.SimulationSettings(duration=0.1, integrator="rk4", dt=1e-3))
    assert run.t[-1] == pytest.approx(0.1)
    smooth = pa.Robot.from_urdf_text(text, name="rough3")  # the same file without its friction modelled: rk45 runs
    modes = [pa.Mode("empty", smooth)]
    ctrl = pa.build_controller(pa.ControllerSettings(kind="nominal"), smooth, modes)
    assert pa.simulate(modes, schedule, reference, ctrl, q0, v0, pa.SimulationSettings(duration=0.1)).t[-1] > 0.09
