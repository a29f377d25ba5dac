"""The real loop's policy for faulty samples (realtime.py, issue 34): a repeated sample only controls and is not
read as zero acceleration, a late one adapts over at most LATE periods, and visits() counts every kind; on an arm
written here, on the compiled path (gradient learning) and the Python one (concurrent)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.loop.estimate_update import SHORTENINGS
from piecewise_adaptive.loop.realtime import LATE
from piecewise_adaptive.model import consistency

T = 2.0**-10  # [s] the period: a binary fraction, so that times and their differences are exact


def _loop(kind: str = "mode_bank", learning: str = "gradient") -> pa.RealtimeController:
    """Our 3-joint arm, empty and carrying 1 kg, no torque limit; the desired state is passed to each step."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind=kind, learning=learning)  # type: ignore[arg-type]
    return pa.make_controller(robot=arm, modes=modes, settings=settings, torque_limit="none")


def _sample(k: float) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A measurement off the desired state at time k periods, both moving."""
    t = k * T
    q_d = np.array([0.3 * np.sin(t), 0.5 + 0.2 * np.cos(2 * t), -0.4 * np.sin(3 * t)])
    v_d = np.array([0.3 * np.cos(t), -0.4 * np.sin(2 * t), -1.2 * np.cos(3 * t)])
    a_d = np.array([-0.3 * np.sin(t), -0.8 * np.cos(2 * t), 3.6 * np.sin(3 * t)])
    desired = {"q_des": q_d, "v_des": v_d, "a_des": a_d}
    return q_d + 0.02 + 0.001 * np.sin(40 * t), v_d - 0.1 + 0.3 * np.sin(50 * t + np.arange(3)), desired


def _step(loop: pa.RealtimeController, k: float, mode: str = "part", at: float | None = None) -> np.ndarray:
    """Step at time k periods with the sample of time ``at`` periods (default k)."""
    q, v, desired = _sample(k if at is None else at)
    return loop.step(k * T, q, v, mode, **desired)


LEARNINGS = [("mode_bank", "gradient"), ("slotine_li_bank", "gradient"), ("mode_bank", "concurrent")]


@pytest.mark.parametrize(("kind", "learning"), LEARNINGS)
def test_a_repeated_sample_only_controls_and_the_next_difference_spans_it(kind: str, learning: str) -> None:
    """The loop that is handed a stale sample at k = 6 (k = 5's q and q̇ again) ends at k = 7 exactly where a loop
    that never saw k = 6 does: the stale sample changed no estimate, and the next fresh one was differenced over
    the two periods since k = 5 (read as zero acceleration, it would have moved the estimate)."""
    stale, missed = _loop(kind, learning), _loop(kind, learning)
    for k in range(6):
        for loop in (stale, missed):
            _step(loop, k)
    assert stale.bank is not None
    before = stale.bank.estimates.copy()
    tau = _step(stale, 6, at=5)
    assert np.all(np.isfinite(tau))
    np.testing.assert_array_equal(stale.bank.estimates, before)
    for loop in (stale, missed):
        _step(loop, 7)
    if learning == "gradient":  # (a learning law also reads the torque commanded at k = 6, which the other lacks)
        np.testing.assert_array_equal(stale.bank.estimates, missed.bank.estimates)  # type: ignore[union-attr]
    assert not np.array_equal(stale.bank.estimates, before)
    counts, missed_counts = stale.visits().totals(), missed.visits().totals()
    assert (counts["steps"], counts["repeated"], counts["adapted"]) == (8, 1, 6)  # the first step does not adapt
    assert (missed_counts["repeated"], missed_counts["late"]) == (0, 1)  # two periods: later than LATE = 1.5


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_a_late_sample_adapts_over_at_most_late_periods(kind: str) -> None:
    """With q̈ measured (so the update's rate does not depend on the step), a sample 5 periods late moves the
    estimate exactly as one LATE = 1.5 periods late, and one period late moves it 1/1.5 of that (to rounding)."""
    loops = [_loop(kind) for _ in range(3)]
    for k in range(6):
        for loop in loops:
            _step(loop, k)
    q, v, desired = _sample(5.5)
    a = np.array([1.0, -2.0, 0.5])
    before = loops[0].estimate
    for loop, late in zip(loops, (5.0, LATE, 1.0), strict=True):
        loop.step((5 + late) * T, q, v, "part", a, **desired)
    moves = [loop.estimate - before for loop in loops]
    np.testing.assert_array_equal(moves[0], moves[1])
    assert np.abs(moves[0]).max() > 0.0
    np.testing.assert_allclose(moves[2], moves[1] / LATE, rtol=1e-9, atol=1e-12 * np.abs(moves[1]).max())
    assert [loop.visits().totals()["late"] for loop in loops] == [1, 0, 0]


@pytest.mark.parametrize(("kind", "learning"), LEARNINGS)
def test_visits_count_each_kind_of_step_per_stay(kind: str, learning: str) -> None:
    loop = _loop(kind, learning)
    for k in range(4):
        _step(loop, k)                    # 4 steps, 3 adapt (the first starts the loop)
    _step(loop, 4, at=3)                  # repeated
    _step(loop, 7)                        # late: 4 periods after the last fresh sample
    _step(loop, 20)                       # skipped: 13 periods, more than max_gap = 10 typical ones
    _, v, desired = _sample(21)
    with pytest.raises(pa.ConfigError, match="finite"):
        loop.step(21 * T, np.full(3, np.nan), v, "part", **desired)  # refused: nothing changes
    loop.set_torque_limit(1e-3)
    _step(loop, 21)                       # clipped
    loop.set_torque_limit(None)
    for k in range(22, 25):
        _step(loop, k, mode="empty")      # a second mode
    _step(loop, 25)                       # back: the second visit of "part"
    rows = [(v.mode, v.number, v.steps, v.adapted, v.repeated, v.late, v.skipped, v.clipped, v.refused)
            for v in loop.visits()]
    assert rows == [("part", 1, 8, 4, 1, 1, 1, 1, 1), ("empty", 1, 3, 3, 0, 0, 0, 0, 0),
                    ("part", 2, 1, 1, 0, 0, 0, 0, 0)]
    first = loop.visits()[0]
    assert (first.start, first.end) == (0.0, 21 * T)
    assert loop.refused == 1
    assert loop.skipped == 1
    table = str(loop.visits())
    assert table.splitlines()[0].split() == ["mode", "visit", "start", "end", "steps", "adapted", "repeated", "late",
                                             "skipped", "clipped", "refused", "shortened"]
    assert len(table.splitlines()) == 5


def test_visits_are_copies_and_a_long_run_keeps_the_last_ones() -> None:
    from piecewise_adaptive.loop.visits import KEPT  # noqa: PLC0415

    loop = _loop()
    for k in range(KEPT + 10):
        _step(loop, k, mode=("empty", "part")[k % 2])
    visits = loop.visits()
    assert len(visits) == KEPT
    assert (visits[0].mode, visits[0].number) == ("empty", 6)  # visits 1-5 of each mode forgotten
    assert (visits[-1].mode, visits[-1].number) == ("part", (KEPT + 10) // 2)
    visits[-1].steps = 99
    assert loop.visits()[-1].steps == 1


def test_a_bad_torque_limit_is_refused_and_nothing_changes() -> None:
    loop = _loop()
    _step(loop, 0)
    for bad, error in (([1.0, -1.0, 1.0], pa.ConfigError), (0.0, pa.ConfigError), ([1.0, 2.0], pa.ShapeError),
                       ("big", pa.ConfigError), ([np.nan] * 3, pa.ConfigError)):
        with pytest.raises(error, match=r"torque_limit \[N·m\]"):
            loop.set_torque_limit(bad)  # type: ignore[arg-type]
        assert np.all(np.isinf(loop.limit))
    loop.set_torque_limit([1.0, 2.0, np.inf])
    np.testing.assert_array_equal(loop.limit, [1.0, 2.0, np.inf])
    tau = _step(loop, 1)
    assert np.all(np.abs(tau[:2]) <= [1.0, 2.0])


def test_after_a_repeated_sample_a_learning_law_reads_the_mean_of_the_torques_held() -> None:
    """Over the two periods from k = 5 to k = 7 the drive held k = 5's command, then the stale k = 6's: the loop
    hands its learner their time-weighted mean, exactly what a loop that never saw k = 6 reads when told that mean
    was the torque held over the span (measured_torque = "held")."""
    stale, told = _loop("mode_bank", "concurrent"), _loop("mode_bank", "concurrent")
    told.measured_torque = "held"
    for k in range(6):
        taus = [_step(loop, k) for loop in (stale, told)]
    np.testing.assert_array_equal(taus[0], taus[1])
    tau5 = taus[0]
    tau6 = _step(stale, 6, at=5)
    _step(stale, 7)
    mean = ((6 * T - 5 * T) * tau5 + (7 * T - 6 * T) * tau6) / (7 * T - 5 * T)
    q, v, desired = _sample(7)
    told.step(7 * T, q, v, "part", tau_meas=mean, **desired)
    np.testing.assert_array_equal(stale.bank.estimates, told.bank.estimates)  # type: ignore[union-attr]
    assert not np.array_equal(tau5, tau6)


@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
@pytest.mark.parametrize("scale", [1e4, 1e9])
def test_an_update_that_would_leave_the_consistent_set_is_shortened(learning: str, scale: float) -> None:
    """A measured q̈ of 1e4 (1e9) rad/s² 0.5 rad off the reference: the whole step's update leaves the consistent
    set; a halved one (2^-k, k ≤ SHORTENINGS) is taken instead, counted, and the estimate stays consistent. Far
    beyond that (1e200) the step is refused: test_realtime's failed-step cases."""
    loop = _loop("mode_bank", learning)
    for k in range(6):
        _step(loop, k)
    q, v, desired = _sample(6)
    before = loop.estimate
    loop.step(6 * T, q + 0.5, v + 5.0, "part", np.full(3, scale), **desired)
    assert loop.visits().totals()["shortened"] == 1
    assert consistency.is_consistent(loop.estimate[:30])
    assert not np.array_equal(loop.estimate, before)
    assert SHORTENINGS == 20


@pytest.mark.parametrize(("kind", "learning"), LEARNINGS)
def test_a_health_warning_made_an_error_refuses_the_step_whole(kind: str, learning: str) -> None:
    """Found by the independent check: with warnings as errors the warning was raised after the step committed.
    It is now raised before: the step that ends a failing window is refused whole, as any failing step."""
    import warnings  # noqa: PLC0415

    loop = _loop(kind, learning)
    loop.set_torque_limit(1e-3)  # clipped on every sample: the first window's clipping fails
    k = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", pa.HealthWarning)
        while True:
            q, v, desired = _sample(k)
            before, counts = loop.estimate, loop.visits().totals()
            try:
                loop.step(k * T, q, v, "part", **desired)
            except pa.HealthWarning as warning:
                said = str(warning)
                break
            k += 1
            assert k < 3000
    assert "torque clipped" in said
    assert k * T >= 1.0  # the end of the first window
    np.testing.assert_array_equal(loop.estimate, before)
    after = loop.visits().totals()
    assert (after["steps"], after["refused"]) == (counts["steps"], counts["refused"] + 1)
    loop.step(k * T, q, v, "part", **desired)  # the same step again: taken (the warning was given)
    assert loop.visits().totals()["steps"] == counts["steps"] + 1
