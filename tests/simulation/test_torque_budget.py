"""A torque limit below the gravity torque of a reference's pose, named before the first step
(simulation/torque_budget.py): on a loop built with a reference, on an arm written here."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.simulation import torque_budget


def _arm() -> tuple[pa.Robot, dict[str, pa.Robot], Fourier]:
    arm = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = {"empty": arm, "part": arm.with_payload(2.0, [0.0, 0.0, 0.05])}
    ref = Fourier(0.5, [[0.2], [0.3], [0.2]], [[0.0], [0.0], [0.1]], [0.0, 0.8, 0.3])  # joint 2 tilted: it lifts
    return arm, modes, ref


def _hold(arm: pa.Robot, ref: Fourier, theta: np.ndarray) -> np.ndarray:
    """The largest |g_j| over the reference's poses, every 1 ms of its period, on the estimate θ [N·m]."""
    t = np.arange(0.0, ref.period, 1e-3)
    zero = np.zeros(arm.nv)
    return np.max([np.abs(arm.regressor(q, zero, zero) @ theta) for q in ref.evaluate_many(t)[0]], axis=0)


def test_a_limit_below_every_modes_gravity_is_named_before_the_first_step() -> None:
    arm, modes, ref = _arm()
    quiet = pa.make_controller(robot=arm, modes=modes, reference=ref, torque_limit="none")
    assert quiet.bank is not None
    need = np.min([_hold(arm, ref, theta) for theta in quiet.bank.estimates], axis=0)  # the lighter mode's
    assert need[1] > 1.0
    limit = np.array([1e3, 0.9 * need[1], 1e3])
    with pytest.warns(pa.HealthWarning, match=r"in every mode \(on the controller's estimates\): joint 'joint2' "
                                              r"needs [0-9.]+ N·m to hold the reference's pose there, 1.1[0-9] ×"):
        loop = pa.make_controller(robot=arm, modes=modes, reference=ref, torque_limit=tuple(limit))
    assert [e.kind for e in loop.health.events] == ["gravity"]
    assert loop.health.events[0].bound == pytest.approx(limit[1])
    with warnings.catch_warnings():  # a limit only the heavier mode needs more than: the mode is unknown, no word
        warnings.simplefilter("error", pa.HealthWarning)
        pa.make_controller(robot=arm, modes=modes, reference=ref, torque_limit=(1e3, 1.05 * need[1], 1e3))
    with pytest.raises(pa.HealthError, match="joint 'joint2' needs") as stop:  # stop: refused before any step
        pa.RealtimeController(quiet.law, ref, ["empty", "part"], torque_limit=limit,
                              health=pa.HealthSettings(on_failure="stop"))
    assert (stop.value.what, stop.value.joint) == ("gravity", "joint2")
    assert "in every mode (on the controller's estimates)" in str(stop.value)  # (no "simulation stopped": none ran)
    assert str(stop.value).startswith("stopped before the first step: ")


def test_without_a_reference_or_a_limit_nothing_is_checked() -> None:
    arm, modes, ref = _arm()
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        pa.make_controller(robot=arm, modes=modes, torque_limit=(1e-3, 1e-3, 1e-3))  # no reference: poses unknown
        pa.make_controller(robot=arm, modes=modes, reference=ref, torque_limit="none")
    assert torque_budget.of_reference(arm, object(), np.zeros((1, arm.n_parameters)), np.ones(3), arm.joint_names,
                                      ["rad"] * 3) is None  # a reference of no known length


def test_the_times_checked_span_the_stretch_and_are_bounded() -> None:
    t = torque_budget.times(0.0, 3.0, 3.0)
    assert (t[0], t[-1], len(t)) == (0.0, 3.0, 301)
    t = torque_budget.times(5.0, 1e5, 1e5)
    assert (t[0], t[-1]) == (5.0, 1e5)
    assert len(t) <= torque_budget.MAX_POSES


def test_make_controller_takes_health_settings_and_limits_of_the_right_shape() -> None:
    arm, modes, ref = _arm()
    with pytest.raises(pa.HealthError, match="torque limit below gravity"):
        pa.make_controller(robot=arm, modes=modes, reference=ref, torque_limit=(1e3, 1e-2, 1e3),
                           health=pa.HealthSettings(on_failure="stop"))
    for bad in ((1.0, 2.0), ((1.0, 2.0), (3.0, 4.0))):
        with pytest.raises(pa.ShapeError, match=r"torque_limit \[N·m\]"):
            pa.make_controller(robot=arm, modes=modes, torque_limit=bad)  # type: ignore[arg-type]
    loop = pa.make_controller(robot=arm, modes=modes, torque_limit=(np.inf, 5.0, np.inf))  # inf: no limit
    np.testing.assert_array_equal(loop.limit, [np.inf, 5.0, np.inf])
