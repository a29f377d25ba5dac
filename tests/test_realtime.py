"""The digital controller: checked inputs that leave the bank alone, discrete = continuous in the limit,
no growing memory, saturation counts, and the floors of the sampled UR5 cycle."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.realtime_study import LAWS, condition_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "realtime_loop.py"


def _warm(kind: str = "mode_bank") -> tuple[pa.RealtimeController, pa.Scenario]:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind))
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
        ((0.002, np.zeros(6), np.zeros(6), "empty"), pa.ConfigError, "cannot go back"),
        ((float("inf"), np.zeros(6), np.zeros(6), "empty"), pa.ConfigError, "finite"),
    ],
)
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


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_fast_sampling_reproduces_the_continuous_law(kind: str) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    sc = dataclasses.replace(sc, schedule=pa.PeriodicSchedule(["empty", "carrying"], 1.0))
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind), duration=3.0, dt=5e-4)
    continuous = sc.run()
    sampled = dataclasses.replace(sc, simulation=dataclasses.replace(
        sc.simulation, control="sampled", control_rate=2000.0, acceleration="exact", torque_limit="none")).run()
    for c, s in zip(continuous.visits(), sampled.visits(), strict=True):
        assert s.rms_error == pytest.approx(c.rms_error, rel=0.05)


def test_step_does_not_grow_memory() -> None:
    ctrl, sc = _warm("slotine_li_bank")

    def run(k0: int, k1: int) -> None:
        for k in range(k0, k1):
            t = k * 1e-3
            q, v, _ = sc.reference.evaluate(t)  # no plant here: measurements on the reference
            ctrl.step(t, q, v, mode="empty" if (k // 500) % 2 else "carrying")

    tracemalloc.start()
    try:
        run(5, 1005)
        first = tracemalloc.get_traced_memory()[0]
        run(1005, 3005)
        second = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert second - first < 20_000  # bytes: nothing accumulates with the number of steps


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


@pytest.fixture(scope="module")
def sampled_b() -> pa.Result:
    return condition_scenario("slotine_li_bank", "b").run()


def test_slotine_li_bank_learns_under_sampling(sampled_b: pa.Result) -> None:
    rms: dict[str, list[float]] = {}
    for v in sampled_b.visits():
        rms.setdefault(v.mode, []).append(v.rms_error)
    for mode, values in rms.items():
        assert values[4] <= 0.25 * values[0], (mode, values)


@pytest.mark.parametrize("law", LAWS)
def test_every_law_stays_bounded_with_noise_friction_and_sigma(law: str) -> None:
    result = condition_scenario(law, "c", duration=40.0).run()
    assert result.t[-1] == pytest.approx(40.0)
    assert np.abs(result.error).max() < 0.5


def test_example_runs(tmp_path: Path) -> None:
    assert len(EXAMPLE.read_text().splitlines()) < 60
    done = subprocess.run(  # noqa: S603 (our own example)
        [sys.executable, str(EXAMPLE), "--duration", "1", "--out", str(tmp_path)],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "RMS" in done.stdout
    assert pa.ModeBank.load(tmp_path / "shift1.bank").n_slots == 2
