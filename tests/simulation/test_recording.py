"""What both simulators share: the state check names what diverged; the log keeps what a Result needs."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.simulation.recording import Log, Progress, StateNames, check_state, run_info


def test_check_state_says_what_diverged() -> None:
    names = StateNames(["shoulder", "elbow"], ["link.m", "link.I"])
    x = np.zeros(6)
    check_state(x, 2, 1.0, "empty", 10.0, names)
    x[3] = np.nan
    with pytest.raises(pa.DivergenceError, match="the velocity of joint 'elbow' became non-finite") as info:
        check_state(x, 2, 1.0, "empty", 10.0, names)
    assert (info.value.t, info.value.mode) == (1.0, "empty")
    x[3], x[5] = 0.0, np.inf
    with pytest.raises(pa.DivergenceError, match=r"the estimate of parameter 'link\.I' became non-finite"):
        check_state(x, 2, 1.0, "empty", 10.0, names)
    x[5], x[2] = 0.0, -11.0
    with pytest.raises(pa.DivergenceError, match="joint 'shoulder' reached a speed of 11 > max_speed = 10"):
        check_state(x, 2, 1.0, "empty", 10.0, names)


def test_log_fills_a_result(two_link: pa.Robot) -> None:
    sc = pa.load_scenario("thesis_case1_adaptive")
    law = sc.build_controller()
    log = Log(3, 2, law)
    theta_true = np.array([m.robot.parameters() for m in sc.modes])
    z = law.begin_segment(0)
    log.record(0.0, np.concatenate([sc.q0, sc.v0, z]), 0, np.full(2, 7.0), 0)
    log.record(0.1, np.concatenate([sc.q0, sc.v0, z]), 0, None, 1)
    info = run_info(sc.modes, law, sc.simulation, "x")
    result = log.result(sc.mode_names, sc.robot.parameter_names(), theta_true, info, sc.reference)
    assert result.t.tolist() == [0.0, 0.1]
    assert result.saturations.tolist() == [0, 1]
    assert result.tau[0].tolist() == [7.0, 7.0]  # the torque given is kept, the missing one computed
    state = pa.LoopState(2).set(0.1, sc.q0, sc.v0, *sc.reference.evaluate(0.1))
    assert np.allclose(result.tau[1], law.torque(state, z), rtol=1e-12)
    assert np.allclose(result.q_des[1], sc.reference.evaluate(0.1)[0])
    assert result.V[1] == pytest.approx(law.lyapunov(state, z, theta_true), rel=1e-12)
    assert result.theta_hat.shape == (2, 2, sc.robot.n_parameters)
    assert np.array_equal(result.theta_hat[1, 0], z)
    assert result.info.robot.urdf_xml == sc.robot.urdf_xml
    assert result.info.payloads_of("heavy") == ()
    assert result.V[0] > 0.0


def test_progress_is_silent_when_disabled(capsys: pytest.CaptureFixture[str]) -> None:
    bar = Progress(10, "quiet", enabled=False)
    bar.update(5)
    bar.close()
    assert capsys.readouterr().err == ""
    bar = Progress(10, "loud", enabled=True)
    bar.update(10)
    bar.close()
    assert "loud" in capsys.readouterr().err


def test_the_log_feeds_the_health_monitor_a_window_at_a_time() -> None:
    """LogHealth reads nothing until the log reaches the end of the monitor's window, then every row up to it (q_d
    from the reference at the rows); run_info keeps what the monitor saw."""
    from piecewise_adaptive.simulation.health import HealthMonitor  # noqa: PLC0415
    from piecewise_adaptive.simulation.recording import LogHealth  # noqa: PLC0415

    sc = pa.load_scenario("thesis_case1_nominal")
    law = sc.build_controller()
    log = Log(2001, 2, law)
    monitor = HealthMonitor.of_robot(pa.HealthSettings(error_bound=0.05), sc.robot, sc.mode_names, estimates=False)
    watch = LogHealth(monitor, log, sc.reference, 1e-3)
    fed = []

    def run() -> None:
        for k in range(2001):
            t = k * 1e-3
            q_des = sc.reference.evaluate(t)[0]
            off = np.array([0.0, 0.1 if t > 1.0 else 0.0])
            log.record(t, np.concatenate([q_des + off, np.zeros(2)]), 0)
            watch.poll()
            fed.append(watch.fed)

    with pytest.warns(pa.HealthWarning, match="joint 'joint2' tracked with an RMS error of 0.0999 rad"):
        run()
    assert sorted(set(fed)) == [1, 1001, 2001]  # row 0 (the window starts), then a window at a time
    assert [(e.kind, e.t, e.joint) for e in monitor.events] == [("tracking", 2.0, sc.robot.joint_names[1])]
    info = run_info(sc.modes, law, sc.simulation, "x", monitor.events)
    assert info.health == tuple(monitor.events)
