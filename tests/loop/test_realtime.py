"""The digital controller: checked inputs that leave the bank alone, discrete = continuous in the limit,
no growing memory, saturation counts, and the floors of the sampled UR5 cycle."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import Detection

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "realtime_loop.py"


def _warm(kind: str = "mode_bank", learning: str = "concurrent") -> tuple[pa.RealtimeController, pa.Scenario]:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, learning=learning))
    ctrl = pa.make_controller(sc)
    q, v = sc.q0.copy(), sc.v0.copy() + 0.01
    for k in range(5):
        ctrl.step(k * 1e-3, q, v, mode="carrying", a_meas=np.zeros(6))
    return ctrl, sc


@pytest.mark.parametrize(
    ("args", "error", "match"),
    [
        ((0.01, np.zeros(5), np.zeros(6), "empty"), pa.ShapeError, r"\(6,\)"),
        ((0.01, np.full(6, np.nan), np.zeros(6), "empty"), pa.ConfigError, "finite"),
        ((0.01, np.zeros(6), np.zeros(6), "tool"), pa.UnknownNameError, "'carrying', 'empty'"),
        ((0.01, np.zeros(6), np.zeros(6), 7), pa.UnknownNameError, "mode index"),
        ((0.002, np.zeros(6), np.zeros(6), "empty"), pa.ConfigError, "strictly later than the previous step"),
        ((float("inf"), np.zeros(6), np.zeros(6), "empty"), pa.ConfigError, "finite"),
    ],
)
@pytest.mark.slow
@pytest.mark.mutation
def test_bad_input_raises_and_leaves_the_bank_unchanged(args: tuple[object, ...], error: type[Exception],
                                                        match: str) -> None:
    ctrl, _ = _warm()
    assert ctrl.bank is not None
    before = ctrl.bank.estimates.copy()
    with pytest.raises(error, match=match):
        ctrl.step(*args)  # type: ignore[arg-type]
    assert np.array_equal(ctrl.bank.estimates, before)
    ctrl.step(0.01, np.zeros(6), np.zeros(6), mode=1)  # and the loop goes on
    with pytest.raises(pa.ShapeError):
        ctrl.step(0.02, np.zeros(6), np.zeros(6), "empty", a_meas=np.zeros(3))


@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
@pytest.mark.slow
def test_step_does_not_grow_memory(learning: str) -> None:
    """Nothing accumulates with the number of steps once each slot's stack holds its p + 1 rows (a slot's stack
    fills within its first second of offers: 0.5 s visits, 6 rows every 0.1 s, p + 1 = 61 rows): measured 32 bytes
    more after 2000 more steps with gradient learning, and 32 after 4000; at most 1000, so a leak of one byte per
    step fails. Two windows: a one-off allocation in one of them (seen once in a full suite, 1.3 kB with gradient
    learning, not reproduced alone) is not a leak, which grows in both."""
    ctrl, sc = _warm("slotine_li_bank", learning)

    def run(k0: int, k1: int) -> None:
        for k in range(k0, k1):
            t = k * 1e-3
            q, v, _ = sc.reference.evaluate(t)  # no plant here: measurements on the reference
            ctrl.step(t, q, v, mode="empty" if (k // 500) % 2 else "carrying")

    run(5, 3005)  # both stacks full
    tracemalloc.start()
    try:
        run(3005, 4005)
        first = tracemalloc.get_traced_memory()[0]
        run(4005, 6005)
        second = tracemalloc.get_traced_memory()[0]
        run(6005, 8005)
        third = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    if learning == "concurrent":
        assert all(st.rows == ctrl.law.robot.n_parameters + 1 for st in ctrl.bank.stacks)  # type: ignore[union-attr, attr-defined]
    assert min(second - first, third - second) < 1_000


@pytest.mark.slow
def test_example_runs(tmp_path: Path) -> None:
    assert len(EXAMPLE.read_text().splitlines()) < 60
    done = subprocess.run(  # noqa: S603 (our own example)
        [sys.executable, str(EXAMPLE), "--duration", "1", "--out", str(tmp_path)],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "RMS" in done.stdout
    assert pa.ModeBank.load(tmp_path / "shift1.bank").n_slots == 2


def _snapshot(ctrl: pa.RealtimeController) -> tuple[object, ...]:
    assert ctrl.bank is not None
    return (ctrl.bank.estimates.copy(), ctrl.estimate.copy(), ctrl._v_prev.copy(), ctrl._t, ctrl.mode,
            ctrl.law.segment_state(), list(ctrl._periods))


def _same(a: tuple[object, ...], b: tuple[object, ...]) -> None:
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            assert np.array_equal(x, y)  # bit for bit
        elif isinstance(x, tuple):
            assert all(np.array_equal(u, w) if isinstance(u, np.ndarray) else u == w for u, w in zip(x, y, strict=True))
        else:
            assert x == y


def test_the_reported_sequence_leaves_the_bank_physical() -> None:
    """step(0), step(1e-3), then step(1e6, q + 1): the first release wrote a link mass of -13658 kg. Now the step
    of 1e6 s is refused as a clock fault (max_time_step); allowed, it still leaves the bank as it was."""
    sc = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(sc)
    q, v = sc.q0.copy(), sc.v0.copy()
    ctrl.step(0.0, q, v, "carrying")
    ctrl.step(1e-3, q, v, "carrying")
    before = _snapshot(ctrl)
    with pytest.raises(pa.ConfigError, match="max_time_step = 60 s"):
        ctrl.step(1e6, q + 1.0, v, "carrying")
    assert ctrl.bank is not None
    assert np.array_equal(ctrl.bank.estimates, before[0])  # type: ignore[arg-type]
    assert ctrl.bounds is not None
    ctrl.bounds = dataclasses.replace(ctrl.bounds, max_time_step=np.inf)
    ctrl.step(1e6, q + 1.0, v, "carrying")  # clipped torques and a gap of a million periods: no adaptation
    assert ctrl.saturated
    assert ctrl.bank is not None
    assert np.array_equal(ctrl.bank.estimates, before[0])  # type: ignore[arg-type]
    assert ctrl.bank.estimates[:, 0::10][:, :6].min() > 0.0  # every link mass stays positive


def test_a_long_gap_skips_that_samples_adaptation_and_counts_it() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(sc)
    ctrl.limit[:] = np.inf
    q, v = sc.q0.copy(), sc.v0.copy() + 0.01
    for k in range(5):
        ctrl.step(k * 1e-3, q + 1e-4 * k, v, "carrying")  # fresh samples (a repeated one would only control)
    assert ctrl.bank is not None
    before = ctrl.bank.estimates.copy()
    ctrl.step(4e-3 + 11e-3, q + 1e-3, v, "carrying")  # 11 periods: more than max_gap = 10
    assert ctrl.skipped == 1
    assert np.array_equal(ctrl.bank.estimates, before)
    ctrl.step(4e-3 + 20e-3, q + 2e-3, v, "carrying")  # 9 periods: adapts
    assert ctrl.skipped == 1
    assert not np.array_equal(ctrl.bank.estimates, before)


def _failing_step(kind: str) -> tuple[pa.RealtimeController, dict[str, object], type[Exception]]:
    sc = pa.load_scenario("ur5_payload_cycle")
    q, v = sc.q0.copy(), sc.v0.copy()
    if kind == "inconsistent":  # a measured q̈ of 1e200 rad/s²: even 2^-20 of a step of 1 ms leaves the set
        ctrl = pa.make_controller(sc)
        ctrl.limit[:] = np.inf
        call: dict[str, object] = {"t": 3e-3, "q": q + 1.0, "v": v, "mode": "carrying", "a_meas": np.full(6, 1e200)}
        return _warmed(ctrl, q, v), call, pa.EstimateConsistencyError
    if kind == "singular":  # the plain law with an estimate whose wrist has a negative mass
        plain = sc.replace(controller=dataclasses.replace(sc.controller, consistency="none", gamma=1.0))
        theta = sc.builder.initial_estimate(sc.modes[1])
        theta[50:60] *= -1.0
        bank = pa.ModeBank.per_mode({"empty": sc.builder.initial_estimate(sc.modes[0]), "carrying": theta},
                                    robot=sc.robot)
        ctrl = pa.make_controller(plain, bank=bank)
        warmed = _warmed(ctrl, q, v, mode="empty")
        return warmed, {"t": 0.01, "q": q, "v": v, "mode": "carrying"}, pa.EstimateInertiaError  # at joint 1
    ctrl = pa.make_controller(sc)  # non-finite: an acceleration that overflows the update
    return _warmed(ctrl, q, v), {"t": 0.01, "q": q, "v": v, "mode": "carrying",
                                 "a_meas": np.full(6, 1e308)}, pa.PiecewiseAdaptiveError


def _warmed(ctrl: pa.RealtimeController, q: np.ndarray, v: np.ndarray, mode: str = "carrying"
            ) -> pa.RealtimeController:
    for k in range(3):
        ctrl.step(k * 1e-3, q + 1e-4 * k, v, mode)  # fresh samples (a repeated one would only control)
    return ctrl


@pytest.mark.parametrize("kind", ["inconsistent", "singular", "non_finite"])
def test_a_failed_step_changes_nothing_and_the_loop_goes_on(kind: str) -> None:
    ctrl, call, error = _failing_step(kind)
    before = _snapshot(ctrl)
    with pytest.raises(error) as info:
        ctrl.step(**call)  # type: ignore[arg-type]
    if kind == "singular":  # the Cholesky factorisation fails at the first pivot: D̂[0, 0] < 0
        assert str(info.value).startswith("D̂ is not positive definite at joint 'shoulder_pan_joint': body "
                                          "'wrist_3_link' is not physically consistent (mass -2.55 kg")
    _same(before, _snapshot(ctrl))
    q, v = call["q"], call["v"]
    tau = ctrl.step(0.004, q, v, "empty")  # type: ignore[arg-type]
    assert np.all(np.isfinite(tau))


def test_the_planners_desired_state_replaces_the_reference() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    arm = sc.robot
    ctrl = pa.make_controller(robot=arm, modes={"empty": arm, "part": arm.with_payload(1.5, [0, 0, 0.05])},
                              settings=pa.ControllerSettings(kind="slotine_li_bank"))
    qd, vd, ad = sc.reference.evaluate(0.3)
    with pytest.raises(pa.ConfigError, match="no reference"):
        ctrl.step(0.0, qd, vd, "part")
    with pytest.raises(pa.ConfigError, match="all of q_des, v_des, a_des, or none"):
        ctrl.step(0.0, qd, vd, "part", q_des=qd)
    tau = ctrl.step(0.0, qd, vd, "part", q_des=qd, v_des=vd, a_des=ad)
    follows = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, kind="slotine_li_bank")))
    assert np.all(np.isfinite(tau))
    assert ctrl.mode == "part"
    assert follows.reference is not None


# ---------------------------------------------------------------- random call sequences (Hypothesis)
_SCENARIOS: dict[str, pa.Scenario] = {}


def _scenario(kind: str) -> pa.Scenario:
    if kind not in _SCENARIOS:
        sc = pa.load_scenario("ur5_payload_cycle")
        _SCENARIOS[kind] = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind))
    return _SCENARIOS[kind]


_FINITE = st.floats(-1.0, 1.0)
_BAD = ["short q", "long v", "nan v", "inf q", "text q", "unknown mode", "mode index", "negative index", "t back",
        "t same", "t nan", "t text", "t bool", "partial desired", "short a_meas", "nan a_meas", "nan q_des"]


@st.composite
def _calls(draw: st.DrawFn) -> list[tuple[str, dict[str, object]]]:
    """A sequence of step() calls: good ones (time going on by 0.5–50 ms, small states, either mode, with or
    without a_meas or a planner's desired state; some violent) mixed with bad ones."""
    out: list[tuple[str, dict[str, object]]] = []
    for _ in range(draw(st.integers(1, 12))):
        q = np.array([draw(_FINITE) for _ in range(6)])
        v = np.array([draw(_FINITE) for _ in range(6)]) * draw(st.sampled_from([1.0, 10.0, 1e4]))
        call: dict[str, object] = {"dt": draw(st.sampled_from([5e-4, 1e-3, 2e-3, 0.05])), "q": q, "v": v,
                                   "mode": draw(st.sampled_from(["empty", "carrying", 0, 1]))}
        if draw(st.booleans()):
            call["a_meas"] = np.array([draw(_FINITE) for _ in range(6)]) * draw(st.sampled_from([1.0, 1e6]))
        if draw(st.booleans()):
            call.update(q_des=q * 0.9, v_des=v * 0.9, a_des=np.zeros(6))
        out.append((draw(st.sampled_from(["good", "good", *_BAD])), call))
    return out


def _spoil(bad: str, call: dict[str, object], t_last: float | None) -> dict[str, object]:
    """The call made bad in one way."""
    c = dict(call)
    q, v = np.asarray(c["q"]), np.asarray(c["v"])
    change: dict[str, object] = {
        "short q": {"q": q[:5]}, "long v": {"v": np.append(v, 0.0)}, "nan v": {"v": np.where(np.arange(6) == 2,
        np.nan, v)}, "inf q": {"q": np.where(np.arange(6) == 0, np.inf, q)}, "text q": {"q": "0 0 0 0 0 0"},
        "unknown mode": {"mode": "tool"}, "mode index": {"mode": 2}, "negative index": {"mode": -1},
        "t back": {"t": (t_last or 0.0) - 1e-3}, "t same": {"t": t_last},
        "t nan": {"t": float("nan")}, "t text": {"t": "0.1"}, "t bool": {"t": True},
        "partial desired": {"q_des": q, "v_des": None, "a_des": None}, "short a_meas": {"a_meas": np.zeros(3)},
        "nan a_meas": {"a_meas": np.full(6, np.nan)},
        "nan q_des": {"q_des": np.full(6, np.nan), "v_des": np.zeros(6), "a_des": np.zeros(6)},
    }[bad]  # type: ignore[assignment]
    c.update(change)  # type: ignore[arg-type]
    return c


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@settings(max_examples=300)  # ~2 s each
@given(calls=_calls())
def test_random_call_sequences_leave_the_bank_alone_on_every_failure(
    kind: str, calls: list[tuple[str, dict[str, object]]],
) -> None:
    """Every call returns finite torques or raises our error; a call that raised changed nothing, bit for bit
    (bank, active estimate, previous velocity, clock, mode, periods); and after all of it the loop still runs."""
    sc = _scenario(kind)
    ctrl = pa.make_controller(sc)
    t_last: float | None = None
    for drawn, call in calls:
        t = (t_last or 0.0) + float(call["dt"])  # type: ignore[arg-type]
        args = {k: val for k, val in call.items() if k != "dt"}
        args["t"] = t
        what = "good" if drawn in ("t back", "t same") and t_last is None else drawn  # any first time is fine
        if what != "good":
            args = _spoil(what, args, t_last)
        before = _snapshot(ctrl)
        try:
            tau = ctrl.step(**args)  # type: ignore[arg-type]
        except pa.PiecewiseAdaptiveError as error:
            event(f"{'refused' if what != 'good' else 'failed inside'}: {type(error).__name__}")
            _same(before, _snapshot(ctrl))
            continue
        except Exception as error:  # noqa: BLE001 (what this test is about)
            pytest.fail(f"{type(error).__name__}: {error} from step({args})")
        assert what == "good", (what, args)  # every spoiled call is refused
        assert tau.shape == (6,)
        assert np.isfinite(tau).all()
        t_last = ctrl._t
    # still usable: a sample on its own desired state (zero error, so no update can fail)
    t = (t_last or 0.0) + 1e-3
    q = sc.q0.copy()
    tau = ctrl.step(t, q, np.zeros(6), "empty", q_des=q, v_des=np.zeros(6), a_des=np.zeros(6))
    assert np.isfinite(tau).all()
    assert ctrl.mode == "empty"


def test_errors_name_the_input_at_fault() -> None:
    ctrl, _ = _warm()
    good = np.zeros(6)
    for q, v, a, match in [(np.zeros(5), good, None, r"q \[rad\]"), (good, np.zeros(5), None, r"v \[rad/s\]"),
                           (good, good, np.zeros(2), r"a_meas \[rad/s²\]")]:
        with pytest.raises(pa.ShapeError, match=match):
            ctrl.step(0.01, q, v, "empty", a)
    with pytest.raises(pa.ConfigError, match=r"max_gap \[periods\]"):
        pa.RealtimeController(ctrl.law, ctrl.reference, ctrl.mode_names, max_gap=0.0)
    # a torque limit is checked as set_torque_limit checks it: one number or n, positive
    with pytest.raises(pa.ShapeError, match=r"torque_limit"):
        pa.RealtimeController(ctrl.law, ctrl.reference, ctrl.mode_names, torque_limit=[50.0, 50.0])
    with pytest.raises(pa.ConfigError, match=r"torque_limit.*positive"):
        pa.RealtimeController(ctrl.law, ctrl.reference, ctrl.mode_names, torque_limit=-1.0)


def test_limits_none_or_given_as_integers() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    law = sc.build_controller()
    free = pa.RealtimeController(law, sc.reference, sc.mode_names)
    assert not free.saturated  # before any step
    assert np.array_equal(free.limit, np.full(6, np.inf))
    q, v, _ = sc.reference.evaluate(0.0)
    tau = free.step(0.0, q + 1.0, v, "empty")  # a large error: no limit, no clipping
    assert not free.saturated
    assert np.abs(tau).max() > 150.0
    given = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names, torque_limit=[50] * 6)
    assert given.limit.dtype == np.float64
    error = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    unclipped = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names).step(0.0, q + error, v,
                                                                                             "empty")
    clipped = given.step(0.0, q + error, v, "empty")
    assert given.saturated
    assert unclipped.min() < -50.0 < 50.0 < unclipped.max()  # both limits are reached (measured -79 and 140 N·m)
    assert np.array_equal(clipped, np.clip(unclipped, -50.0, 50.0))


def test_without_a_measured_acceleration_the_law_reads_the_backward_difference() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind="mode_bank"))  # a law that reads q̈
    own, given = pa.make_controller(sc), pa.make_controller(sc)
    q0, v0, _ = sc.reference.evaluate(0.0)
    v_prev, t_prev = v0, 0.0
    own.step(0.0, q0, v0, "carrying")
    given.step(0.0, q0, v0, "carrying", np.zeros(6))
    for k in range(1, 6):
        t = 1e-3 * k
        q, v = q0 + 0.01 * k, v0 + 0.05 * np.sin(k + np.arange(6))
        own.step(t, q, v, "carrying")
        given.step(t, q, v, "carrying", (v - v_prev) / (t - t_prev))
        v_prev, t_prev = v, t
    assert own.bank is not None
    assert given.bank is not None
    assert np.array_equal(own.bank.estimates, given.bank.estimates)
    assert not np.array_equal(own.bank.estimates, pa.make_controller(sc).bank.estimates)  # type: ignore[union-attr]


def test_a_planners_bad_desired_state_is_named() -> None:
    ctrl, _ = _warm()
    q, z = np.zeros(6), np.zeros(6)
    for kwargs, match in [({"q_des": np.zeros(5), "v_des": z, "a_des": z}, r"q_des \[rad\]"),
                          ({"q_des": z, "v_des": np.zeros(5), "a_des": z}, r"v_des \[rad/s\]"),
                          ({"q_des": z, "v_des": z, "a_des": np.zeros(5)}, r"a_des \[rad/s²\]")]:
        with pytest.raises(pa.ShapeError, match=match):
            ctrl.step(0.01, q, z, "empty", **kwargs)
    with pytest.raises(pa.ConfigError, match=r"\['q_des', 'a_des'\]"):
        ctrl.step(0.01, q, z, "empty", q_des=z, a_des=z)


@pytest.mark.parametrize(("periods", "gap", "skipped"), [
    ([5e-3] * 5 + [1e-3] * 5, 20e-3, 1),  # the last nine periods: median 1 ms, so 20 ms is a gap
    ([1e-3] * 4 + [5e-3] * 5, 20e-3, 0),  # median 5 ms (the middle one of nine, not a lower quantile): not a gap
    ([2.0**-10] * 9, 10 * 2.0**-10, 0),  # exactly max_gap = 10 periods (binary fractions: no rounding): not a gap
    ([2.0**-10] * 9, 11 * 2.0**-10, 1),
])
def test_a_gap_is_judged_against_the_median_of_the_last_nine_periods(periods: list[float], gap: float,
                                                                      skipped: int) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(sc)
    ctrl.limit[:] = np.inf
    q, v, _ = sc.reference.evaluate(0.0)
    t = 0.0
    ctrl.step(t, q, v, "carrying")
    for i, h in enumerate([*periods, gap]):
        t += h
        ctrl.step(t, q, v + 0.01 * (i + 1), "carrying")  # fresh samples
    assert ctrl.skipped == skipped


def test_sigma_leaks_towards_the_estimate_of_the_modes_entry() -> None:
    """σ-modification in the loop: while the error is inside the dead zone only the leakage acts, pulling θ̂ back
    towards the estimate the mode was entered with (not towards the last step's)."""
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind="slotine_li_bank", sigma=5.0, dead_zone=0.05))
    ctrl = pa.make_controller(sc)
    ctrl.limit[:] = np.inf
    q, v, _ = sc.reference.evaluate(0.0)
    entry = ctrl.law.bank.estimate("carrying")  # type: ignore[attr-defined]
    t = 0.0
    for k in range(5):  # outside the dead zone: the gradient moves θ̂
        ctrl.step(t, q + 0.1 + 1e-6 * k, v + 0.1, "carrying")
        t += 1e-3
    moved = ctrl.estimate.copy()
    for k in range(5):  # inside it: only the leakage (fresh samples: a repeated one would only control)
        ctrl.step(t, q + 1e-6 * k, v, "carrying")
        t += 1e-3
    before, after = np.linalg.norm(moved - entry), np.linalg.norm(ctrl.estimate - entry)
    assert before > 0.0
    assert after < before * (1.0 - 0.5 * 4 * 5.0 * 1e-3)  # about (1 − σ h)⁴ of it, at least half that pull


def test_measurements_as_lists_of_integers_work_like_float_arrays() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    a, b, c = pa.make_controller(sc), pa.make_controller(sc), pa.make_controller(sc)
    q = [0, -1, 1, -2, -1, 0]
    for k, v in enumerate(([0, 0, 0, 0, 0, 1], [1, 0, 0, 0, 0, 1])):
        tau_lists = a.step(1e-3 * k, q, v, "empty", [0] * 6)
        tau_ints = c.step(1e-3 * k, np.array(q), np.array(v), "empty", np.zeros(6, dtype=int))
        tau_floats = b.step(1e-3 * k, np.array(q, dtype=float), np.array(v, dtype=float), "empty", np.zeros(6))
        assert np.array_equal(tau_lists, tau_floats)
        assert np.array_equal(tau_ints, tau_floats)
    assert np.array_equal(a.bank.estimates, b.bank.estimates)  # type: ignore[union-attr]
    assert np.array_equal(c.bank.estimates, b.bank.estimates)  # type: ignore[union-attr]


def test_kd_is_set_where_the_given_reference_starts() -> None:
    """Without q0, make_controller sets K_D = k·D̂(q0) at the reference's start (not at q = 0, a folded pose
    for many arms); without a reference, at q = 0; a q0 given wins."""
    arm = pa.load_scenario("ur5_payload_cycle").robot
    start = np.array([0.3, -1.2, 1.5, -0.8, 0.4, 0.2])
    ref = pa.Sinusoid(6, amplitude=0.1, frequency=0.5, offset=start)
    settings = pa.ControllerSettings(kind="slotine_li_bank")
    modes = {"empty": arm}

    def kd(**kwargs: object) -> np.ndarray:
        law = pa.make_controller(robot=arm, modes=modes, settings=settings, **kwargs).law  # type: ignore[arg-type]
        return law.gains[0].kd  # type: ignore[attr-defined, no-any-return]

    np.testing.assert_allclose(kd(reference=ref), 10.0 * 0.8 * arm.mass_matrix(start), rtol=1e-12)
    np.testing.assert_allclose(kd(), 10.0 * 0.8 * arm.mass_matrix(np.zeros(6)), rtol=1e-12)
    np.testing.assert_allclose(kd(reference=ref, q0=np.zeros(6)), kd(), rtol=1e-12)
    assert not np.allclose(kd(reference=ref), kd(), rtol=1e-3)


@pytest.mark.parametrize("bad", ["q", "v", "a_meas", "q_des", "v_des", "a_des"])
@pytest.mark.slow
@pytest.mark.mutation
def test_a_bad_vector_is_named_with_its_unit(bad: str) -> None:
    """Each input of step() is named in its error, with its unit, for a wrong length and for a NaN."""
    unit = {"q": "rad", "v": "rad/s", "a_meas": "rad/s²", "q_des": "rad", "v_des": "rad/s", "a_des": "rad/s²"}[bad]
    ctrl, _ = _warm()
    for value, error in [(np.zeros(5), pa.ShapeError), (np.full(6, np.nan), pa.ConfigError)]:
        kwargs: dict[str, object] = {"q": np.zeros(6), "v": np.zeros(6), "a_meas": np.zeros(6)}
        if bad.endswith("_des"):
            kwargs.update(q_des=np.zeros(6), v_des=np.zeros(6), a_des=np.zeros(6))
        kwargs[bad] = value
        with pytest.raises(error, match=rf"^{re.escape(bad)} \[{re.escape(unit)}\]: got "):
            ctrl.step(0.01, mode="empty", **kwargs)  # type: ignore[arg-type]


def test_a_partial_desired_state_names_what_was_given_and_a_bad_gap_rule_is_named() -> None:
    ctrl, _ = _warm()
    with pytest.raises(pa.ConfigError, match=r"got \['v_des'\], expected all of q_des, v_des, a_des, or none"):
        ctrl.step(0.01, np.zeros(6), np.zeros(6), "empty", v_des=np.zeros(6))
    sc = pa.load_scenario("ur5_payload_cycle")
    with pytest.raises(pa.ConfigError, match=r"^max_gap \[periods\]: got 0"):
        pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names, max_gap=0.0)


def test_what_numpy_cannot_make_numbers_of_is_refused_with_our_error() -> None:
    """A vector of None (NumPy makes NaN of it) or of words is our ConfigError naming the input, never NumPy's
    TypeError."""
    ctrl, _ = _warm()
    for bad in ([None] * 6, ["a"] * 6):
        with pytest.raises(pa.ConfigError, match=r"^q \[rad\]: got .*, expected (6|finite) numbers"):
            ctrl.step(0.01, bad, np.zeros(6), "empty")  # type: ignore[arg-type]
        with pytest.raises(pa.ConfigError, match=r"^a_meas \[rad/s²\]: got .*, expected (6|finite) numbers"):
            ctrl.step(0.01, np.zeros(6), np.zeros(6), "empty", a_meas=bad)  # type: ignore[arg-type]


def test_a_learning_law_is_handed_the_torque_held_or_measured() -> None:
    """With concurrent learning, each step hands the law the torque over the last period: without ``tau_meas`` the
    previous command held (the same array twice), with it the previous and the current measurement (linear in
    between; the first measured step after one without: held at it); a gradient law is handed nothing. Before the
    first step the loop reports no saturation."""
    sc = pa.load_scenario("ur5_payload_cycle")
    for learning, learns in (("concurrent", True), ("gradient", False)):
        ctrl = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, learning=learning)))
        assert ctrl.saturated is False
        seen: list[object] = []
        observe = ctrl.law.observe

        def spy(*args: object, _observe: object = observe, _seen: list[object] = seen) -> bool:
            applied, torque = args[4], args[5]  # (q, v, z, h, applied, torque, hint): read now, the loop reuses arrays
            _seen.append(None if applied is None else ((applied[0].copy(), applied[1].copy()),  # type: ignore[index]
                                                       torque.copy(), applied[0] is applied[1],  # type: ignore[union-attr]
                                                       torque is applied[0]))  # type: ignore[index]
            return _observe(*args)  # type: ignore[operator, no-any-return]

        ctrl.law.observe = spy  # type: ignore[method-assign]
        rng = np.random.default_rng(3)
        q, v = sc.q0.copy(), sc.v0.copy()
        tau = ctrl.step(0.0, q, v, "empty")
        measured = [None, None, rng.normal(size=6), rng.normal(size=6)]
        for k in range(1, 4):
            q_next, v_next = q + 1e-3 * v + rng.normal(0.0, 1e-4, 6), v + rng.normal(0.0, 1e-2, 6)
            tau_next = ctrl.step(k * 1e-3, q_next, v_next, "empty", tau_meas=measured[k])
            if learns:
                (start, end), torque, held, same = seen[-1]  # type: ignore[misc]
                if k == 1:  # the command held
                    np.testing.assert_array_equal(start, tau)
                    assert held
                    assert same
                elif k == 2:  # the first measurement: held at it
                    np.testing.assert_array_equal(start, measured[2])
                    np.testing.assert_array_equal(end, measured[2])
                else:  # from the last measurement to this one; detection reads their mean
                    np.testing.assert_array_equal(start, measured[2])
                    np.testing.assert_array_equal(end, measured[3])
                    np.testing.assert_array_equal(torque, 0.5 * (measured[2] + measured[3]))
            q, v, tau = q_next, v_next, tau_next
        assert (len(seen) == 3) is learns


def test_a_bad_measured_torque_is_refused_before_any_work() -> None:
    """tau_meas of the wrong shape, non-finite or not numbers: our error naming tau_meas [N·m], the controller as
    it was (the next good step gives what it would have given), on the Python and the compiled path alike."""
    sc = pa.load_scenario("ur5_payload_cycle")
    for learning in ("concurrent", "gradient"):  # gradient: the compiled path where the core is built
        ctrl = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, learning=learning)))
        twin = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, learning=learning)))
        q, v = sc.q0.copy(), sc.v0.copy()
        for c in (ctrl, twin):
            c.step(0.0, q, v, "empty", tau_meas=np.zeros(6))
        for bad, error in (([1.0] * 5, pa.ShapeError), ([np.nan] * 6, pa.ConfigError), (["a"] * 6, pa.ConfigError)):
            with pytest.raises(error, match=r"tau_meas \[N·m\]"):
                ctrl.step(1e-3, q + 1e-4, v, "empty", tau_meas=np.array(bad, dtype=object) if bad[0] == "a" else
                          np.array(bad, dtype=float))
        good = np.full(6, 0.5)
        np.testing.assert_array_equal(ctrl.step(1e-3, q + 1e-4, v, "empty", tau_meas=good),
                                      twin.step(1e-3, q + 1e-4, v, "empty", tau_meas=good))
        np.testing.assert_array_equal(ctrl.estimate, twin.estimate)


def test_a_torque_exactly_at_its_limit_is_not_clipped_and_adapts() -> None:
    """Saturation is |u| > limit: a controller whose limits are exactly its unclipped torques applies them and
    adapts as the unlimited one does (same estimate, bit for bit)."""
    sc = pa.load_scenario("ur5_payload_cycle")
    q, v, _ = sc.reference.evaluate(0.0)
    free = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names)
    free.step(0.0, q, v, "empty")
    tau = free.step(1e-3, q + 1e-3, v + 0.01, "empty")
    at = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names, torque_limit=[1e6] * 6)
    at.step(0.0, q, v, "empty")
    at.limit[:] = np.abs(tau)  # the limits of the next step: exactly its torques
    assert np.array_equal(at.step(1e-3, q + 1e-3, v + 0.01, "empty"), tau)
    assert not at.saturated
    assert np.array_equal(at.estimate, free.estimate)
    assert not np.array_equal(free.estimate, sc.build_controller().bank.estimates[0])  # type: ignore[attr-defined]


def test_a_law_without_estimates_steps_too() -> None:
    """The nominal laws have no bank and no detector: step() gives their torques (the loop must not assume either)."""
    sc = pa.load_scenario("ur5_payload_cycle")
    q, v, _ = sc.reference.evaluate(0.0)
    for kind in ("nominal", "passivity_nominal"):
        loop = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, kind=kind)))
        assert loop.bank is None
        assert loop.mode_names == ["empty", "carrying"]
        tau = loop.step(0.0, q + 0.01, v, "carrying")
        assert np.all(np.isfinite(tau))
        assert np.abs(tau).max() > 1.0
        assert loop.step(1e-3, q, v, "empty").shape == (6,)


def test_numpy_scalar_times_are_times() -> None:
    """From the independent check: t = np.float32(…) or np.int64(…) was refused as "not a finite number"."""
    ctrl, sc = _warm()
    q, v = sc.q0.copy(), sc.v0.copy()
    for t in (np.float64(0.01), np.float32(0.02), np.int64(1)):
        assert np.isfinite(ctrl.step(t, q, v, "carrying")).all()  # type: ignore[arg-type]
    assert ctrl._t == 1.0
    with pytest.raises(pa.ConfigError, match="a finite number"):
        ctrl.step(np.bool_(True), q, v, "carrying")  # type: ignore[arg-type]


class _InjectedError(RuntimeError):
    """A failure injected into a law's torque, after its observe has run."""


def test_a_step_that_fails_after_a_detected_switch_leaves_the_estimates_and_the_mode() -> None:
    """A detecting law switches slots inside its observe: it writes the slot it leaves into the bank and the new
    slot's estimate into z in place. A failure later in the same step (here the torque) must leave the loop's
    estimate, its mode and the bank as they were (the bank was left written: fixed), and the same step retried
    then gives the loop a twin that never failed has, bit for bit."""
    sc = pa.load_scenario("ur5_payload_cycle")
    detecting = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=Detection(
        enabled=True, hints={"open": ["empty"], "closed": ["carrying"]})))
    loop, twin = (pa.RealtimeController(detecting.build_controller(), sc.reference, sc.mode_names) for _ in "ab")
    q, v, _ = sc.reference.evaluate(0.0)
    for k in range(5):  # adapting in "empty", off the reference (fresh samples)
        for each in (loop, twin):
            each.step(k * 1e-3, q + 0.02 + 1e-5 * k, v - 0.1, hint="open")
    assert loop.bank is not None
    assert twin.bank is not None
    before, bank = loop.estimate, loop.bank.estimates.copy()
    assert loop.mode == "empty"
    assert not np.array_equal(before, bank[int(loop.bank.slot_of_mode[1])])

    def fail(*args: object) -> np.ndarray:
        raise _InjectedError

    loop.law.torque = fail  # type: ignore[method-assign]
    with pytest.raises(_InjectedError):
        loop.step(5e-3, q + 0.02, v - 0.1, hint="closed")
    assert loop.mode == "empty"
    np.testing.assert_array_equal(loop.estimate, before)
    np.testing.assert_array_equal(loop.bank.estimates, bank)
    del loop.law.torque
    for k in (5, 6):
        taus = [each.step(k * 1e-3, q + 0.02, v - 0.1, hint="closed") for each in (loop, twin)]
        np.testing.assert_array_equal(taus[0], taus[1])
    assert loop.mode == twin.mode == "carrying"
    np.testing.assert_array_equal(loop.estimate, twin.estimate)
    np.testing.assert_array_equal(loop.bank.estimates, twin.bank.estimates)


@pytest.mark.slow
@pytest.mark.mutation
def test_a_told_switch_restarts_the_learner_on_the_new_slot() -> None:
    """With concurrent learning, the rows a visit offers go to its own slot's stack: after a told switch the
    learner is restarted on the new slot, and the old slot's stack is left as it was."""
    sc = pa.load_scenario("ur5_payload_cycle")
    loop = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, learning="concurrent")))
    assert loop.bank is not None
    slots = [int(s) for s in loop.bank.slot_of_mode]
    t = 0.0
    for mode in ("empty", "carrying"):
        for _ in range(1500):  # 1.5 s at 1 kHz on the reference, 2 mrad off it: several rows offered
            q, v, _ = sc.reference.evaluate(t)
            loop.step(t, q + 2e-3, v, mode)
            t += 1e-3
        if mode == "empty":
            empty_rows = loop.bank.stacks[slots[0]].rows
            assert empty_rows > 0
            assert loop.bank.stacks[slots[1]].rows == 0
    assert loop.bank.stacks[slots[0]].rows == empty_rows
    assert loop.bank.stacks[slots[1]].rows > 0


@pytest.mark.parametrize("kind", ["bool", "complex", "masked", "datetime"])
def test_measurements_that_are_not_real_numbers_are_refused_and_the_bank_left(kind: str) -> None:
    """q as bools, complex numbers, dates or with masked entries is our ConfigError naming q and its unit, before
    any work: the loop and the bank are as they were."""
    ctrl, sc = _warm()
    q, v = sc.q0.copy(), sc.v0.copy()
    bad = {"bool": q > 0, "complex": q.astype(complex), "datetime": q.astype("datetime64[s]"),
           "masked": np.ma.masked_array(q, mask=[False, True, False, False, False, False])}[kind]
    assert ctrl.bank is not None
    bank, estimate = ctrl.bank.estimates.copy(), ctrl.estimate
    refused = re.compile(r"^q \[rad\]: got .*expected 6 numbers \((real ones|masked entries)", re.DOTALL)
    with pytest.raises(pa.ConfigError, match=refused):
        ctrl.step(0.01, bad, v, "carrying")
    np.testing.assert_array_equal(ctrl.bank.estimates, bank)
    np.testing.assert_array_equal(ctrl.estimate, estimate)
    assert np.isfinite(ctrl.step(0.01, q, v, "carrying")).all()


def test_more_inputs_that_are_not_numbers_and_units_on_an_arm_with_a_slide(tmp_path: Path) -> None:
    """From the independent check: an object array of bools was taken as numbers, 10**400 raised Python's
    OverflowError, [0.1, None, ...] was reported as [0.1, nan, ...], a 0-d array was refused as a time, and on an
    arm with a slide the messages said q [rad]. Each is now our error naming what was given (or a time taken)."""
    from helpers import arm_urdf  # noqa: PLC0415

    (tmp_path / "slide.urdf").write_text(arm_urdf(3, prismatic=(1,)))
    sc = pa.Scenario.from_dict({
        "robot": {"urdf": "slide.urdf"}, "modes": [{"name": "empty"}],
        "schedule": {"kind": "periodic", "sequence": ["empty"], "period": 1.0},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "fraction": 0.3},
        "simulation": {"duration": 1.0},
    }, tmp_path)
    ctrl = pa.make_controller(sc)
    q, v, _ = sc.reference.evaluate(0.0)
    for bad, shown in [(np.array([True, False, True], dtype=object), r"array\(\[True, False, True\], dtype=object\)"),
                       ([10**400, 0.0, 0.0], r"\[1000000000000000000000"),
                       ([0.1, None, 0.0], r"\[0.1, None, 0.0\]")]:
        with pytest.raises(pa.ConfigError, match=rf"^q \[rad or m\]: got {shown}"):
            ctrl.step(0.0, bad, v, "empty")  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match=r"^v \[rad/s or m/s\]: got \[0.0, nan, 0.0\], expected finite numbers"):
        ctrl.step(0.0, q, [0.0, float("nan"), 0.0], "empty")
    with pytest.raises(pa.ConfigError, match=r"^a_meas \[rad/s² or m/s²\]: got \[nan, 0.0, 0.0\]"):
        ctrl.step(0.0, q, v, "empty", a_meas=[float("nan"), 0.0, 0.0])
    assert np.isfinite(ctrl.step(np.array(0.0), q, v, "empty")).all()  # type: ignore[arg-type]
    assert np.isfinite(ctrl.step(np.array(1e-3), q, v, "empty")).all()  # type: ignore[arg-type]
    nominal = pa.make_controller(sc.replace(controller=dataclasses.replace(sc.controller, kind="nominal")))
    with pytest.raises(pa.ConfigError, match=r"^q_des \[rad or m\]: got \[0.0, nan, 0.0\]"):  # no bank: its robots
        nominal.step(0.0, q, v, "empty", q_des=[0.0, float("nan"), 0.0], v_des=v, a_des=v)


def test_a_held_measured_torque_is_the_torque_over_the_period_it_ends() -> None:
    """measured_torque = "held": each tau_meas is the torque over the period that ends at its step (a simulated
    plant's zero-order hold, or a drive reporting what it applied), so the law is handed it alone, held, where
    "sampled" (the default) takes it linear from the last one; anything else is refused naming the choices."""
    sc = pa.load_scenario("ur5_payload_cycle")
    ctrl = pa.make_controller(sc, measured_torque="held")
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    observe = ctrl.law.observe

    def spy(*args: object) -> bool:
        applied = args[4]
        seen.append((applied[0].copy(), applied[1].copy()))  # type: ignore[index]
        return observe(*args)  # type: ignore[arg-type]

    ctrl.law.observe = spy  # type: ignore[method-assign]
    q, v = sc.q0.copy(), sc.v0.copy()
    rng = np.random.default_rng(4)
    for k in range(4):
        measured = rng.normal(size=6)
        ctrl.step(k * 1e-3, q + 1e-4 * k, v, "empty", tau_meas=measured)
        if k:
            np.testing.assert_array_equal(seen[-1][0], measured)
            np.testing.assert_array_equal(seen[-1][1], measured)
    with pytest.raises(pa.UnknownNameError, match="measured_torque"):
        pa.make_controller(sc, measured_torque="late")  # type: ignore[arg-type]
