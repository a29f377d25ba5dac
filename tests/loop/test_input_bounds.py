"""Finite measurements beyond physical sense are refused by joint before any work (``input_bounds``)."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.loop.input_bounds import InputBounds

#: an arm of our own: three revolute joints (range ±3 rad, 3 rad/s) and a slide (±0.2 m, 1 m/s)
ARM = arm_urdf(4, prismatic=(3,))


def _loop(core: native.Core) -> pa.RealtimeController:
    """Our arm's loop with the default (concurrent) learning, on the ``core`` it is built on."""
    arm = pa.Robot.from_urdf_text(ARM)
    modes = {"empty": arm, "part": arm.with_payload(0.5, [0.0, 0.0, 0.05])}
    with native.using(core):
        return pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="mode_bank"))


def _steps(loop: pa.RealtimeController, times: list[float]) -> list[np.ndarray]:
    out = []
    for t in times:
        q = np.array([0.1, -0.2, 0.3, 0.05]) + 0.01 * t
        out.append(loop.step(t, q, np.full(4, 0.01), "empty", q_des=q + 1e-3, v_des=np.zeros(4), a_des=np.zeros(4)))
    return out


def test_the_defaults_come_from_the_model() -> None:
    arm = pa.Robot.from_urdf_text(ARM)
    bounds = InputBounds.of_robot(arm)
    assert bounds.speed.tolist() == [30.0, 30.0, 30.0, 10.0]  # ten times the velocity limits
    assert bounds.low.tolist() == [-6.0, -6.0, -6.0, -0.4]  # the range widened by half its width on each side
    assert bounds.high.tolist() == [6.0, 6.0, 6.0, 0.4]
    open_arm = arm.copy()
    open_arm.model.velocityLimit = np.zeros(4)  # a file without velocity limits
    assert InputBounds.of_robot(open_arm).speed.tolist() == [100.0, 100.0, 100.0, 10.0]
    assert InputBounds.of_robot(arm, speed=50.0).speed.tolist() == [50.0] * 4
    with pytest.raises(pa.ConfigError, match=r"max_speed \[rad/s or m/s\]: got \[-1.0, 1.0, 1.0, 1.0\]"):
        InputBounds.of_robot(arm, speed=[-1.0, 1.0, 1.0, 1.0])
    with pytest.raises(pa.ShapeError, match="max_speed"):
        InputBounds.of_robot(arm, speed=[1.0, 2.0])


@pytest.mark.parametrize("core", ["auto", "python"], ids=["compiled", "python"])
@pytest.mark.parametrize(("joint", "what", "value", "message"), [
    (1, "v", 1e200, r"v of joint 'joint2' \[rad/s\]: got 1e\+200, expected \|v\| at most 30 "),
    (3, "v", -12.5, r"v of joint 'joint4' \[m/s\]: got -12.5, expected \|v\| at most 10 "),
    (2, "q", 40.0, r"q of joint 'joint3' \[rad\]: got 40.0, expected within \[-6, 6\]"),
    (3, "q", -0.5, r"q of joint 'joint4' \[m\]: got -0.5, expected within \[-0.4, 0.4\]"),
])
def test_an_absurd_state_is_refused_by_joint_and_changes_nothing(
        core: native.Core, joint: int, what: str, value: float, message: str) -> None:
    """The bad step raises our error naming the joint, with no NumPy warning, and the loop goes on as a twin that
    never saw it (bit for bit: the same computation)."""
    loop, twin = _loop(core), _loop(core)
    assert native.compiled(loop.law) == (core == "auto" and native.available())
    before = _steps(loop, [0.0, 0.001])
    q, v = np.array([0.1, -0.2, 0.3, 0.05]), np.full(4, 0.01)
    (q if what == "q" else v)[joint] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(pa.ConfigError, match=message):
            loop.step(0.002, q, v, "empty", q_des=q, v_des=np.zeros(4), a_des=np.zeros(4))
    after = _steps(loop, [0.002, 0.003])
    expected = _steps(twin, [0.0, 0.001, 0.002, 0.003])
    for ours, theirs in zip(before + after, expected, strict=True):
        assert np.array_equal(ours, theirs)
    assert np.array_equal(loop.estimate, twin.estimate)


@pytest.mark.parametrize("core", ["auto", "python"], ids=["compiled", "python"])
def test_a_time_step_of_hours_is_a_clock_fault(core: native.Core) -> None:
    loop = _loop(core)
    _steps(loop, [0.0, 0.001])
    with pytest.raises(pa.ConfigError, match=r"t \[s\]: got 3600.001, expected at most max_time_step = 60 s after "
                                             r"the previous step's 0.001 s \(a clock in µs\?"):
        _steps(loop, [3600.001])
    _steps(loop, [0.002])  # the loop goes on


def test_a_speed_bound_of_the_users_and_none_for_a_simulated_plant() -> None:
    arm = pa.Robot.from_urdf_text(ARM)
    modes = {"empty": arm}
    loop = pa.make_controller(robot=arm, modes=modes, max_speed=1.0)
    with pytest.raises(pa.ConfigError, match="at most 1 "):
        loop.step(0.0, np.zeros(4), np.array([0.0, 1.5, 0.0, 0.0]), "empty", q_des=np.zeros(4), v_des=np.zeros(4),
                  a_des=np.zeros(4))
    free = pa.RealtimeController(loop.law, None, ["empty"], n=4, max_speed=np.inf, range_slack=np.inf)
    free.step(0.0, np.array([0.0, 0.0, 40.0, 0.0]), np.full(4, 1e3), "empty", q_des=np.zeros(4), v_des=np.zeros(4),
              a_des=np.zeros(4))


@pytest.mark.parametrize("core", ["auto", "python"], ids=["compiled", "python"])
def test_a_measured_torque_no_drive_applies_is_refused_by_joint(core: native.Core) -> None:
    """Found by the independent check: one tau_meas of 1e12 N·m was learnt from and ruined the estimate. Beyond
    TORQUE_FACTOR × a joint's effort limit (150 N·m, 200 N on the slide) it is refused, nothing changed; within,
    taken."""
    from piecewise_adaptive.loop.input_bounds import TORQUE_FACTOR  # noqa: PLC0415

    loop, twin = _loop(core), _loop(core)
    assert loop.bounds is not None
    assert loop.bounds.torque is not None
    assert loop.bounds.torque.tolist() == [TORQUE_FACTOR * 150.0] * 3 + [TORQUE_FACTOR * 200.0]
    for each in (loop, twin):
        _steps(each, [0.0, 0.001])
    q = np.array([0.1, -0.2, 0.3, 0.05])
    bad = np.array([1.0, 1e12, 1.0, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(pa.ConfigError, match=r"tau_meas of joint 'joint2' \[N·m\]: got 1000000000000.0, expected "
                                                 r"\|tau_meas\| at most 1500 "):
            loop.step(0.002, q, np.full(4, 0.01), "empty", q_des=q, v_des=np.zeros(4), a_des=np.zeros(4),
                      tau_meas=bad)
        with pytest.raises(pa.ConfigError, match=r"tau_meas of joint 'joint4' \[N\]"):
            loop.step(0.002, q, np.full(4, 0.01), "empty", q_des=q, v_des=np.zeros(4), a_des=np.zeros(4),
                      tau_meas=np.array([1.0, 1.0, 1.0, -2001.0]))
    np.testing.assert_array_equal(loop.estimate, twin.estimate)
    assert loop.visits().totals()["refused"] == 2
    loop.step(0.002, q, np.full(4, 0.01), "empty", q_des=q, v_des=np.zeros(4), a_des=np.zeros(4),
              tau_meas=np.array([1.0, 1499.0, 1.0, 1.0]))  # within the bound: taken


def test_the_compiled_test_is_numpys() -> None:
    """``inside`` on the compiled core (one call) and in NumPy agree on every case: inside, on a bound, beyond one by a
    hair, NaN and inf in q or q̇, an unbounded range."""
    arm = pa.Robot.from_urdf_text(ARM)
    with native.using("native"):
        compiled = InputBounds.of_robot(arm)
    python = dataclasses.replace(compiled, compiled=None)
    assert compiled.compiled is not None
    unbounded = dataclasses.replace(compiled, low=np.full(4, -np.inf), high=np.full(4, np.inf))
    rng = np.random.default_rng(2)
    q0, v0 = np.array([0.1, -0.2, 0.3, 0.05]), np.full(4, 0.01)
    cases = [(q0, v0), (compiled.high.copy(), -compiled.speed), (compiled.low.copy(), compiled.speed.copy())]
    for j in range(4):
        for value in (np.nan, np.inf, -np.inf, np.nextafter(compiled.high[j], np.inf)):
            q = q0.copy()
            q[j] = value
            cases.append((q, v0))
        for value in (np.nan, np.inf, np.nextafter(compiled.speed[j], np.inf)):
            v = v0.copy()
            v[j] = value
            cases.append((q0, v))
    cases += [(rng.uniform(-8.0, 8.0, 4), rng.uniform(-40.0, 40.0, 4)) for _ in range(200)]
    for q, v in cases:
        assert compiled.inside(q, v) == python.inside(q, v), (q, v)
        assert dataclasses.replace(unbounded, compiled=None).inside(q, v) == unbounded.inside(q, v), (q, v)
    assert any(compiled.inside(q, v) for q, v in cases)
    assert not all(compiled.inside(q, v) for q, v in cases)
