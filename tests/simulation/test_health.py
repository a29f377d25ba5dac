"""The health monitor: a failing loop says so once per kind, naming the joint, or stops; a healthy one says nothing."""

from __future__ import annotations

import pickle
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.simulation.health import HealthMonitor

JOINTS = ["a", "b", "c"]
LOWER, UPPER = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 2.0, 0.0])  # joint c: no limits (lower = upper)


def _monitor(**settings: object) -> HealthMonitor:
    return HealthMonitor(pa.HealthSettings(**settings), JOINTS, LOWER, UPPER, np.array([10.0, 10.0, 10.0]),  # type: ignore[arg-type]
                         [f"p{k}" for k in range(4)], ["empty", "part"])


def _run(monitor: HealthMonitor, seconds: float, error: np.ndarray | None = None, *, h: float = 1e-3,
         t0: float = 0.0, amplitude: float = 0.5, clipped: bool = False, theta: np.ndarray | None = None,
         ) -> list[pa.HealthEvent]:
    """Steps of h [s] on q_d(t) = amplitude · sin(t) per joint, q = q_d + error: the events to warn of."""
    out: list[pa.HealthEvent] = []
    tau = np.array([10.0, 3.0, 1.0]) if clipped else np.zeros(3)
    for k in range(1, round(seconds / h) + 1):
        t = t0 + k * h
        q_des = np.full(3, amplitude * np.sin(t))
        position = q_des + (0.0 if error is None else error)
        out += monitor.step(t, h, position, q_des, clipped, tau, theta, 0)
    return out


def test_a_healthy_loop_is_quiet() -> None:
    monitor = _monitor()
    assert _run(monitor, 5.0, np.array([0.01, -0.02, 0.03]), theta=np.ones(4)) == []
    assert monitor.events == []
    assert monitor.windows == 5  # windows of 1000 steps of 1 ms


def test_tracking_error_beyond_the_bound_names_the_joint_and_warns_once() -> None:
    monitor = _monitor()
    assert _run(monitor, 2.0, np.array([0.001, 0.001, 0.001])) == []
    warned = _run(monitor, 2.0, np.array([0.001, 0.3, 0.001]), t0=2.0)
    assert [(e.kind, e.joint) for e in warned] == [("tracking", "b")]
    event = warned[0]
    # bound: max(error_floor 0.1, min(10 × the first window's RMS ‖e‖ = 0.0173, 0.5 × q_d's span so far)) = 0.1
    assert event.value == pytest.approx(0.3)
    assert event.bound == pytest.approx(0.1)
    assert "joint 'b'" in event.message
    assert event.message.startswith("health: tracking error at t = 3")
    assert _run(monitor, 2.0, np.zeros(3), t0=4.0) == []  # recovered
    assert _run(monitor, 2.0, np.array([0.001, 0.001, -0.4]), t0=6.0) == []  # fails again: counted, not warned
    assert monitor.counts["tracking"] == 2
    first, second = monitor.events
    assert (first.joint, first.windows, second.joint) == ("b", 2, "c")
    assert second.end - second.start == pytest.approx(2.0, abs=2e-3)  # two windows of one failure


def test_the_floor_keeps_a_perfect_start_from_tightening_the_bound() -> None:
    monitor = _monitor()
    assert _run(monitor, 1.5, np.zeros(3)) == []  # RMS 0 in the first window
    assert _run(monitor, 2.0, np.array([0.09, 0.0, 0.0]), t0=1.5) == []  # under error_floor = 0.1 rad
    assert [e.kind for e in _run(monitor, 2.0, np.array([0.11, 0.0, 0.0]), t0=3.5)] == ["tracking"]


def test_an_absolute_error_bound_is_judged_from_the_first_window() -> None:
    monitor = _monitor(error_bound=0.05)
    assert [(e.kind, e.joint, e.bound) for e in _run(monitor, 1.5, np.array([0.0, 0.0, 0.06]))] == \
        [("tracking", "c", 0.05)]


def test_clipping_on_more_than_its_share_of_samples() -> None:
    monitor = _monitor(clip_share=0.5)
    warned = _run(monitor, 1.2, clipped=True)  # every sample clipped, from the first window on
    assert [(e.kind, e.joint, e.value) for e in warned] == [("clipping", "a", 1.0)]  # a: |τ| = 10, its limit
    assert "1000 of the last 1000 samples (100%) clipped" in warned[0].message
    quiet = _monitor(clip_share=0.5)
    for k in range(1, 1201):  # clipped on every third sample: 33 % < 50 %
        t = k * 1e-3
        quiet.step(t, 1e-3, np.zeros(3), np.zeros(3), k % 3 == 0, np.full(3, 10.0), None, 0)
    assert quiet.events == []


def test_a_joint_past_its_range_by_more_than_the_margin() -> None:
    monitor = _monitor(error_bound=100.0)
    assert _run(monitor, 1.2, np.array([1.09, 0.0, 50.0]), amplitude=0.0) == []  # a: within 0.1; c: no limits
    warned = _run(monitor, 1.2, np.array([0.0, -2.15, 0.0]), t0=1.2, amplitude=0.0)
    assert [(e.kind, e.joint) for e in warned] == [("range", "b")]
    assert warned[0].value == pytest.approx(0.15)
    assert "reached -2.15 rad" in warned[0].message


@pytest.mark.parametrize("last", [2e3, np.nan])
def test_an_estimate_drifting_without_bound(last: float) -> None:
    monitor = HealthMonitor(pa.HealthSettings(), ["j1", "j2"], np.zeros(2), np.zeros(2), None,
                            [f"link{j}.{p}" for j in (1, 2) for p in range(10)] + ["j1.armature", "j2.armature"],
                            ["only"])
    theta = np.ones(22)  # ‖θ̂(0)‖ = √22
    for k in range(1, 1200):
        theta[13] = 1.0 if k < 500 else last * np.sqrt(22)  # 2000 × ‖θ̂(0)‖, or not a number
        monitor.step(k * 1e-3, 1e-3, np.zeros(2), np.zeros(2), False, np.zeros(2), theta, 0)
    assert [(e.kind, e.joint) for e in monitor.events] == [("estimate", "j2")]  # parameter 13: link2's
    assert "'link2.3'" in monitor.events[0].message


def test_stop_raises_before_anything_changes() -> None:
    monitor = _monitor(on_failure="stop")
    _run(monitor, 0.999, np.array([0.0, 2.5, 0.0]), amplitude=0.0)
    before = (monitor.windows, monitor._time, monitor._acc.copy(), monitor._qmax.copy(), monitor._dmax.copy())
    for _ in range(2):  # the step that ends the window, twice: refused alike
        with pytest.raises(pa.HealthError, match=r"joint 'b' reached 2\.5 rad") as stop:
            monitor.step(1.0, 1e-3, np.array([0.0, 2.5, 0.0]), np.zeros(3), False, np.zeros(3), None, 1)
        assert (stop.value.what, stop.value.joint, stop.value.value, stop.value.mode) == ("range", "b", 0.5, "part")
        assert stop.value.t == 1.0
        assert isinstance(stop.value, pa.SimulationError)
        after = (monitor.windows, monitor._time, monitor._acc, monitor._qmax, monitor._dmax)
        assert before[:2] == after[:2]
        assert all(np.array_equal(x, y) for x, y in zip(before[2:], after[2:], strict=True))
    assert monitor.events == []
    back = pickle.loads(pickle.dumps(stop.value))  # noqa: S301 (our own bytes)
    assert (back.what, back.joint, back.value, str(back)) == ("range", "b", 0.5, str(stop.value))


def test_a_step_within_the_window_allocates_nothing() -> None:
    monitor = _monitor()
    q, q_des, tau, theta = np.full(3, 0.1), np.zeros(3), np.full(3, 10.0), np.ones(4)
    monitor.step(1e-3, 1e-3, q, q_des, True, tau, theta, 0)
    tracemalloc.start()
    try:
        start = tracemalloc.take_snapshot()
        for k in range(2, 900):
            monitor.step(k * 1e-3, 1e-3, q, q_des, True, tau, theta, 0)
        end = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    # the library's own lines only: a thread another test left running in this worker allocates too (a fresh clone's
    # run under load counted 328 bytes)
    mine = [tracemalloc.Filter(True, str(Path(pa.__file__).parent / "*"))]
    grown = sum(stat.size_diff for stat in end.filter_traces(mine).compare_to(start.filter_traces(mine), "filename"))
    assert grown < 200  # a byte per step would be 900


def test_rows_reach_the_verdicts_of_steps() -> None:
    t = 1e-3 * np.arange(3001)
    q_des = np.tile(0.5 * np.sin(t)[:, None], (1, 3))
    q = q_des + np.where(t[:, None] > 1.0, [0.0, 0.0, 0.5], 0.001)
    by_steps, by_rows = _monitor(), _monitor()
    for k in range(1, len(t)):
        by_steps.step(t[k], 1e-3, q[k], q_des[k], False, np.zeros(3), None, 0)

    def feed() -> None:
        for a in range(0, len(t), 700):  # in pieces, as a loop's log grows
            b = min(a + 700, len(t))
            by_rows.rows(t[a:b], q[a:b], q_des[a:b], np.zeros(b - a, dtype=int), None, None, np.zeros(b - a, int),
                         1e-3, 1)

    with pytest.warns(pa.HealthWarning, match="joint 'c' tracked") as caught:
        feed()
    assert len(caught) == 1
    assert [(e.kind, e.joint) for e in by_rows.events] == [(e.kind, e.joint) for e in by_steps.events] == \
        [("tracking", "c")]
    assert by_rows.events[0].value == pytest.approx(by_steps.events[0].value, rel=1e-3)


def test_settings_are_checked() -> None:
    for bad in ({"on_failure": "halt"}, {"clip_share": 1.0}, {"drift": 1.0}, {"window": 0.0},
                {"error_bound": -1.0}, {"enabled": 1}):
        with pytest.raises(pa.PiecewiseAdaptiveError, match="health"):
            pa.HealthSettings(**bad)  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match="a HealthSettings"):
        pa.SimulationSettings(duration=1.0, health={"on_failure": "stop"})  # type: ignore[arg-type]


# ---------------------------------------------------------------- the loops
def _scenario(tmp_path: Path, effort: float = 150.0, control: str = "sampled", **health: object) -> pa.Scenario:
    """A 3-joint arm of our own (joint 2 lifts 5 kg at 0.4 m: ~20 N·m), empty and carrying 1 kg, 3 s at 1 kHz."""
    (tmp_path / "own.urdf").write_text(arm_urdf(3).replace('effort="150"', f'effort="{effort:g}"'))
    simulation: dict[str, object] = {"duration": 3.0, "control": control}
    if health:
        simulation["health"] = health
    return pa.Scenario.from_dict({
        "robot": {"urdf": "own.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.0, "com": [0.0, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 1.5},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "fraction": 0.3},
        "simulation": simulation,
    }, tmp_path)


@pytest.mark.parametrize("control", ["sampled", "continuous"])
@pytest.mark.slow
def test_a_healthy_run_does_not_warn(tmp_path: Path, control: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        result = _scenario(tmp_path, control=control).run()
    assert result.info.health == ()
    assert [v.health for v in result.visits()] == [0, 0]


def test_a_saturating_run_warns_once_per_kind_and_says_which_joint(tmp_path: Path) -> None:
    with pytest.warns(pa.HealthWarning) as caught:
        result = _scenario(tmp_path, effort=4.0).run()  # 4 N·m: clipped on every sample
    kinds = [str(w.message).split(" at t")[0] for w in caught]
    assert kinds == ["health: torque limit below gravity", "health: a joint past its range", "health: torque clipped",
                     "health: tracking error"]
    clipping = next(e for e in result.info.health if e.kind == "clipping")
    assert (clipping.joint, clipping.t, clipping.windows, clipping.value) == ("joint2", 1.0, 3, 1.0)
    assert "joint 'joint2''s torque most often at its limit of 4 N·m" in str(caught[2].message)
    gravity = result.info.health[0]  # named before the run, at the pose that needs the most
    assert (gravity.kind, gravity.joint, gravity.mode, gravity.bound) == ("gravity", "joint2", "part", 4.0)
    assert gravity.value > 4.0
    # the three failures of the run go on through both visits; the gravity pose is in the second
    assert [v.health for v in result.visits()] == [3, 4]
    assert "health" in str(result.visits())
    again = pa.Result.load(result.save(tmp_path / "run.npz"))
    assert again.info.health == result.info.health


def test_a_saturating_run_stops_where_asked(tmp_path: Path) -> None:
    """Below the gravity torque of a pose of the reference (4 N·m; joint 2 holds up to 6.1 N·m in "part"): stopped
    before the first step, naming the pose; above it but below what the motion needs (6.5 N·m): stopped by the
    clipping the first window saw, naming the joint and its limit."""
    with pytest.raises(pa.HealthError, match=r"joint 'joint2' needs 6\.093 N·m to hold") as stop:
        _scenario(tmp_path, effort=4.0, on_failure="stop").run()
    assert (stop.value.what, stop.value.joint, stop.value.mode) == ("gravity", "joint2", "part")
    assert str(stop.value).startswith("stopped before the first step: health: torque limit below gravity")
    assert "1.52 × its limit of 4 N·m" in str(stop.value)
    with pytest.raises(pa.HealthError, match=r"joint 'joint2''s torque most often at its limit of 6\.5 N·m") as stop:
        _scenario(tmp_path, effort=6.5, on_failure="stop").run()
    assert (stop.value.what, stop.value.joint, stop.value.t, stop.value.mode) == ("clipping", "joint2", 1.0, "empty")


def test_the_monitor_can_be_turned_off(tmp_path: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        result = _scenario(tmp_path, effort=4.0, enabled=False).run()
    assert result.info.health == ()
    assert result.saturations.sum() == 3001  # clipped on every sample, and counted still


# ---------------------------------------------------------------- a robot's own loop
def test_the_realtime_controller_warns_and_stays_transactional_when_it_stops(tmp_path: Path) -> None:
    sc = _scenario(tmp_path)
    ctrl = pa.make_controller(sc)
    offset = np.array([0.0, 0.0, 0.4])  # joint 3 off its reference by 0.4 rad after 1 s

    def drive() -> None:
        for k in range(2101):
            t = k * 1e-3
            q, v, _ = sc.reference.evaluate(t)
            ctrl.step(t, q + (offset if t > 1.0 else 0.0), v, "empty")

    with pytest.warns(pa.HealthWarning, match="joint 'joint3' tracked with an RMS error of 0.4 rad"):
        drive()
    assert [(e.kind, e.joint) for e in ctrl.health.events] == [("tracking", "joint3")]

    ctrl.set_health(pa.HealthSettings(on_failure="stop"))
    assert ctrl.health.events == []
    k, stopped = 2101, None
    while stopped is None:
        t = k * 1e-3
        q, v, _ = sc.reference.evaluate(t)
        state = (ctrl.estimate, ctrl.bank.estimates.copy(), ctrl.mode, ctrl.skipped)  # type: ignore[union-attr]
        try:
            ctrl.step(t, q + offset, v, "empty")
        except pa.HealthError as error:
            stopped = error
        k += 1
    assert (stopped.what, stopped.joint) == ("tracking", "joint3")
    assert np.array_equal(ctrl.estimate, state[0])
    assert np.array_equal(ctrl.bank.estimates, state[1])  # type: ignore[union-attr]
    assert (ctrl.mode, ctrl.skipped) == state[2:]
    with pytest.raises(pa.HealthError):  # refused again: the monitor did not change either
        ctrl.step(t, q + offset, v, "empty")
    with pytest.raises(pa.ConfigError, match="strictly later"):  # the clock did not move: this time is still free
        ctrl.step(t - 1e-3 - 1e-9, q, v, "empty")


def test_the_realtime_controller_checks_its_period_once_it_knows_it(tmp_path: Path) -> None:
    sc = _scenario(tmp_path)
    fast = sc.replace(controller=pa.ControllerSettings(k0=1e4, k1=200.0))  # a double pole at 100 1/s
    for period, warns in ((1e-3, False), (0.02, True)):
        ctrl = pa.make_controller(fast)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for k in range(round(1.5 / period)):
                q, v, _ = fast.reference.evaluate(k * period)
                ctrl.step(k * period, q, v, "empty")
        steps = [e for e in ctrl.health.events if e.kind == "step"]
        assert bool(steps) == warns, period
        if warns:
            assert steps[0].value == pytest.approx(100.0 * 0.02, rel=0.05)  # |λ| T
            assert any("period too long" in str(w.message) for w in caught)


def test_the_closed_loop_rate_is_taken_at_the_first_step(tmp_path: Path) -> None:
    """The period check needs the closed loop's rate (an eigenvalue problem: up to 1 ms inside a step, the first time
    in a process): taken at the loop's first step, in its mode, and used where the first window ends in that mode;
    computed there only for another mode. The decision is the same (the previous test)."""
    sc = _scenario(tmp_path)
    for switch_at, calls in ((2.0, 1), (0.5, 2)):
        ctrl = pa.make_controller(sc)
        rate, taken = ctrl.health.rate, []
        assert rate is not None
        ctrl.health.rate = lambda mode, q, rate=rate, taken=taken: taken.append(mode) or rate(mode, q)  # type: ignore[method-assign]
        for k in range(1500):
            q, v, _ = sc.reference.evaluate(k * 1e-3)
            ctrl.step(k * 1e-3, q, v, "empty" if k * 1e-3 < switch_at else sc.mode_names[1])
            if k == 0:
                assert taken == [0]  # at the first step, its mode
        assert len(taken) == calls, taken  # (a window ended in another mode: its rate then)
        assert ctrl.health.windows >= 1


# ---------------------------------------------------------------- MuJoCo
def _on_mujoco(sc: pa.Scenario, rate: float = 1000.0, **kwargs: object) -> pa.Result:
    from piecewise_adaptive.simulation.mujoco import simulate_on_mujoco  # noqa: PLC0415

    segments = sc.schedule.segments(sc.simulation.duration)
    return simulate_on_mujoco(sc.robot, sc.modes, [s.mode for s in segments], [s.start for s in segments],
                              pa.make_controller(sc), sc.q0, sc.v0, sc.simulation.duration, rate, **kwargs)  # type: ignore[arg-type]


@pytest.mark.slow
def test_the_mujoco_loop_warns_stops_and_checks_its_step(tmp_path: Path) -> None:
    pytest.importorskip("mujoco", reason="the [mujoco] extra")
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        healthy = _on_mujoco(_scenario(tmp_path))
    assert healthy.info.health == ()
    weak = _scenario(tmp_path, effort=4.0)
    with pytest.warns(pa.HealthWarning) as caught:
        result = _on_mujoco(weak)
    assert any("torque clipped" in str(w.message) for w in caught)
    assert {e.kind for e in result.info.health} >= {"clipping", "tracking"}
    assert sum(v.health for v in result.visits()) >= 2
    with pytest.raises(pa.HealthError, match="joint 'joint2'"):
        _on_mujoco(weak, health=pa.HealthSettings(on_failure="stop"))
    fast = weak.replace(controller=pa.ControllerSettings(k0=1e4, k1=200.0))
    with pytest.raises(pa.ConfigError, match="control_rate"):  # the pre-run step check: 100 1/s at 50 Hz
        _on_mujoco(fast, rate=50.0)


def test_the_compiled_accumulation_is_numpys(monkeypatch: pytest.MonkeyPatch) -> None:
    """A window's accumulation in one compiled call (``native.accumulate``) against NumPy's (the monitor built with
    the Python core): Σ(q − q_d)² to N·ε relative after N steps (each step's square and sum rounded once; a compiler
    that fuses them rounds once less), the extremes exactly, a NaN carried into both as NumPy's maximum carries it."""
    from piecewise_adaptive import native  # noqa: PLC0415

    if native.accumulate_function() is None:
        pytest.skip("the compiled core is not built")
    compiled = _monitor()
    with native.using("python"):
        numpy = _monitor()
    calls: list[bool] = []
    accumulate = native.accumulate
    monkeypatch.setattr(native, "accumulate", lambda *args: calls.append(accumulate(*args)) or calls[-1])
    rng = np.random.default_rng(3)
    steps = 400
    for k in range(1, steps + 1):
        q_des = rng.uniform(-0.5, 0.5, 3)
        q = q_des + rng.normal(0.0, 1e-3, 3)
        if k == steps:
            q[1] = np.nan
        for monitor in (compiled, numpy):
            assert monitor.step(k * 1e-3, 1e-3, q, q_des, False, np.zeros(3), None, 0) == ()
    assert calls == [True] * steps  # the compiled monitor's steps only, each taken by the core
    np.testing.assert_allclose(compiled._acc[[0, 2]], numpy._acc[[0, 2]], rtol=steps * np.finfo(float).eps, atol=0)
    assert np.isnan(compiled._acc[1])
    assert np.isnan(numpy._acc[1])
    for name in ("_qmax", "_qmin", "_dmax", "_dmin"):
        np.testing.assert_array_equal(getattr(compiled, name), getattr(numpy, name))
    assert np.isnan(compiled._qmax[1])
    assert np.isnan(compiled._qmin[1])
    assert (compiled._time, compiled._samples) == (numpy._time, numpy._samples)
    assert pickle.loads(pickle.dumps(compiled))._compiled  # noqa: S301 (our own bytes)
