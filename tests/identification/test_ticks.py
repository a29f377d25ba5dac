"""to_ticks: a known smooth motion sampled on exact ticks, then read the way a jittery PC reads a robot.

The recorder below stamps each state it reads at a uniformly random phase within the tick after it (as in the
public Panda log, whose stamps scatter over a whole 1 ms tick about their fitted line), skips ticks once or up to
8 times in a row, and reads some states twice. Tick indices must come back exactly; the filled-in ticks within the
interpolants' error bounds for this motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.ticks import TickLog, to_ticks

T = 1e-3  # the robot's tick [s]
START = 0.37  # the recorder's clock at tick 0 [s]
AMPLITUDE = np.array([0.8, 0.5, 1.2])  # [rad]
OMEGA = 2 * np.pi * np.array([0.5, 0.8, 0.3])  # [rad/s]
PHASE = np.array([0.1, 1.0, 2.0])
DRIFT = 0.3  # [rad/s], so the arm never rests
TAU_AMPLITUDE = np.array([5.0, 3.0, 1.0])  # [N·m]
NAMES = ("shoulder", "elbow", "wrist")


def motion(ticks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q [rad], v [rad/s] and tau [N·m] at the ticks."""
    angle = OMEGA * (ticks[:, None] * T) + PHASE
    q = AMPLITUDE * np.sin(angle) + DRIFT * ticks[:, None] * T
    v = AMPLITUDE * OMEGA * np.cos(angle) + DRIFT
    tau = TAU_AMPLITUDE * np.cos(angle)
    return q, v, tau


# the derivatives' bounds of that motion, for the interpolants' error bounds
V1 = AMPLITUDE * OMEGA + DRIFT  # max |v| [rad/s]
Q2, Q4 = AMPLITUDE * OMEGA**2, AMPLITUDE * OMEGA**4  # max |q''| [rad/s²], max |q''''| [rad/s⁴]
TAU2 = TAU_AMPLITUDE * OMEGA**2  # max |τ''| [N·m/s²]


@dataclass
class Recording:
    log: JointLog
    ticks: np.ndarray  # the tick of each distinct state read (row order)
    distinct: np.ndarray  # the log's row of each distinct state
    repeats: int


def record(rng: np.random.Generator, n_ticks: int = 3000, *, skip: float = 0.06, runs: int = 6,
           repeat: float = 0.06, late: float = 0.0, velocity: bool = True, jitter: float = T) -> Recording:
    """The motion read by a jittery recorder: ticks skipped (singly, and in ``runs`` runs of 2 to 8), states read twice,
    stamps at a uniform phase in [0, jitter) after their tick, a fraction ``late`` of them 1 to 3 ms later still."""
    read = rng.uniform(size=n_ticks) > skip
    for start in rng.choice(np.arange(10, n_ticks - 20), size=runs, replace=False):
        read[start:start + rng.integers(2, 9)] = False
    read[[0, -1]] = True
    ticks = np.flatnonzero(read)
    stamps = START + ticks * T + rng.uniform(0, jitter, ticks.size)
    stamps += np.where(rng.uniform(size=ticks.size) < late, rng.uniform(1e-3, 3e-3, ticks.size), 0.0)
    stamps = np.maximum.accumulate(stamps)  # a late stamp holds the next ones back: never backwards
    q, v, tau = motion(ticks)
    twice = rng.uniform(size=ticks.size) < repeat
    twice[-1] = False
    rows = np.arange(ticks.size) + np.concatenate([[0], np.cumsum(twice)[:-1]])  # each state's row in the log
    n = ticks.size + int(twice.sum())
    order = np.zeros(n, dtype=np.int64)  # the state each row holds
    order[rows] = np.arange(ticks.size)
    again = rows[twice] + 1
    order[again] = np.flatnonzero(twice)
    t = stamps[order]
    t[again] = stamps[twice] + rng.uniform(0, 1, again.size) * (stamps[np.flatnonzero(twice) + 1] - stamps[twice])
    log = JointLog(t, q[order], v[order] if velocity else None, tau[order], NAMES, "synthetic")
    return Recording(log, ticks, rows, int(twice.sum()))


def gaps(out: TickLog) -> np.ndarray:
    """For each grid row, the length [s] of the interval between the measured ticks around it (in true ticks)."""
    measured = np.flatnonzero(out.measured)
    right = np.searchsorted(measured, np.arange(out.measured.size))
    right = np.clip(right, 1, measured.size - 1)
    return (measured[right] - measured[right - 1]) * T


def check_ticks(out: TickLog, rec: Recording) -> None:
    """The distinct states on their true ticks, the repeats dropped, every skipped tick filled in."""
    np.testing.assert_array_equal(np.flatnonzero(out.measured), rec.ticks - rec.ticks[0])
    np.testing.assert_array_equal(out.rows[out.measured], rec.distinct)
    assert np.all(out.rows[~out.measured] == -1)
    assert out.repeats == rec.repeats
    assert out.filled == rec.ticks[-1] - rec.ticks[0] + 1 - rec.ticks.size
    assert out.log.n_samples == out.measured.size


# ---------------------------------------------------------------------------------------------------- recovery
def test_every_state_lands_on_its_tick_and_the_gaps_are_filled_within_the_hermite_bound(rng):
    rec = record(rng, late=0.01)
    out = to_ticks(rec.log)
    check_ticks(out, rec)
    assert out.filled > 200  # the recorder did skip (6 % of 3000, and the runs)
    truth_q, truth_v, truth_tau = motion(rec.ticks[0] + np.arange(out.log.n_samples))
    h = gaps(out)[:, None]
    # cubic Hermite with exact slopes: |e| ≤ h⁴ max|q⁗| / 384, |e'| ≤ √3 h³ max|q⁗| / 216 (Birkhoff–Priver); the
    # slopes, in ticks, are v·T with the fitted T: each off by max|v|·|ΔT|, through basis functions ≤ 4h/27 (their
    # slopes ≤ 1), and v is the slope over the fitted T
    slope = V1 * abs(out.period - T)  # [rad/tick]
    assert out.log.v is not None
    assert np.all(np.abs(out.log.q - truth_q) <= h**4 * Q4 / 384 + 2 * (4 * h / T / 27) * slope + 1e-12)
    assert np.all(np.abs(out.log.v - truth_v) <= math.sqrt(3) * h**3 * Q4 / 216 + 3 * slope / T + 1e-9)
    assert np.all(np.abs(out.log.tau - truth_tau) <= h**2 * TAU2 / 8 + 1e-12)  # linear: h² max|τ''| / 8
    # and the bound is not idle: linear interpolation of q would break it on the longest gaps
    assert np.max(h) >= 3 * T


def test_the_period_and_the_grid_come_from_the_stamps_fit(rng):
    rec = record(rng)
    out = to_ticks(rec.log)
    # the stamps scatter uniformly over one tick: σ = T/√12; the slope's standard error σ / √Σ(k - k̄)²
    k = rec.ticks.astype(float)
    sigma = T / math.sqrt(12)
    slope_se = sigma / math.sqrt(np.sum((k - k.mean()) ** 2))
    assert abs(out.period - T) < 5 * slope_se
    # the RMS of N uniform draws: relative standard error √(Var u² / σ⁴) / (2√N), Var u² / σ⁴ = 144/80 - 1
    assert out.stamp_rms == pytest.approx(sigma, rel=5 * math.sqrt(144 / 80 - 1) / (2 * math.sqrt(k.size)))
    assert out.stamp_max <= T / 2 + 10 * slope_se * k.max()
    # the grid: uniform, on the fitted line t0 + T·k; the line's t0 is the mean phase (T/2) after the tick
    np.testing.assert_allclose(np.diff(out.log.t), out.period, rtol=1e-9)
    assert abs(out.log.t[0] - (START + rec.ticks[0] * T + T / 2)) < 5 * sigma * 2 / math.sqrt(k.size)
    assert out.log.source == "synthetic"
    assert f"{out.repeats} repeated rows" in out.log.notes[-1]


def test_a_given_period_is_used_as_is(rng):
    rec = record(rng, n_ticks=800)
    out = to_ticks(rec.log, period=T)
    assert out.period == T
    check_ticks(out, rec)


def test_stamps_scattered_over_more_than_a_tick_are_overruled_by_the_motion(rng):
    rec = record(rng, n_ticks=1500, jitter=1.8 * T)
    check_ticks(to_ticks(rec.log), rec)
    # the failure mode the docstring states: the same stamps without v put samples on the wrong ticks
    without = to_ticks(JointLog(rec.log.t, rec.log.q, None, rec.log.tau, NAMES))
    assert not np.array_equal(np.flatnonzero(without.measured), rec.ticks - rec.ticks[0])
    assert "more than a quarter tick, and the log has no v: samples may sit a tick or more off" in without.log.notes[-1]


def test_without_velocity_the_stamps_place_the_samples_and_pchip_fills_the_gaps(rng):
    # the stamps within half a tick of their line; 15 % of the ticks skipped, so that the first period estimate
    # (from the one-tick steps) would drift the stamps off their ticks without the growing fit window
    rec = record(rng, n_ticks=3000, skip=0.15, velocity=False, jitter=0.4 * T)
    out = to_ticks(rec.log)
    check_ticks(out, rec)
    assert out.log.v is None
    assert len(out.log.notes) == 1  # the stamps scatter by 0.12 tick RMS: no warning
    truth_q, _, _ = motion(rec.ticks[0] + np.arange(out.log.n_samples))
    h = gaps(out)[:, None]
    # PCHIP: the Hermite error with exact slopes, plus the slopes' error (≤ max|q''| times the longest neighbouring
    # step: each slope is the weighted harmonic mean of the two secants around its knot, or 0 at an extremum)
    # times the slope basis functions' bound 4h/27, for the two ends
    longest = np.max(np.diff(rec.ticks)) * T
    bound = h**4 * Q4 / 384 + 2 * (4 * h / 27) * Q2 * longest
    error = np.abs(out.log.q - truth_q)
    assert np.all(error <= bound + 1e-12)
    assert np.max(error[~out.measured]) > 0  # filled in, not copied


# ---------------------------------------------------------------------------------------------------- the rows dropped
def test_a_repeat_is_q_and_v_identical_whatever_its_torque(rng):
    rec = record(rng, n_ticks=400, repeat=0.0, skip=0.0, runs=0)
    log = rec.log
    # row 101 repeats row 100's q and v with another torque; row 201 repeats row 200's q only
    rows = np.r_[np.arange(101), 100, np.arange(101, 201), 200, np.arange(201, log.n_samples)]
    t = log.t[rows]
    t[101], t[202] = 0.5 * (t[100] + t[102]), 0.5 * (t[201] + t[203])  # between their neighbours
    q, v, tau = log.q[rows], log.v[rows], log.tau[rows].copy()  # type: ignore[index]
    tau[101] += 0.25
    v[202] = v[203]  # q unchanged, v the next tick's: a torn read
    out = to_ticks(JointLog(t, q, v, tau, NAMES))
    assert (out.repeats, out.torn) == (1, 1)
    np.testing.assert_array_equal(out.rows[out.measured], np.r_[np.arange(101), np.arange(102, 202),
                                                               np.arange(203, rows.size)])
    np.testing.assert_array_equal(np.flatnonzero(out.measured), rec.ticks)
    assert out.late_torques == 0  # row 100's torque was its own (not the one before it)
    np.testing.assert_array_equal(out.log.tau[100], log.tau[100])


def test_a_stale_torque_takes_the_late_one_its_repeat_brings(rng):
    rec = record(rng, n_ticks=300, repeat=0.0, skip=0.0, runs=0)
    log = rec.log
    rows = np.r_[np.arange(51), 50, np.arange(51, log.n_samples)]
    t = log.t[rows]
    t[51] = 0.5 * (t[50] + t[52])
    tau = log.tau[rows].copy()
    tau[50] = tau[49]  # row 50: a new q and v, the torque of the row before (read one read late)
    tau[51] = log.tau[50]  # its repeat: q and v again, and the late torque
    out = to_ticks(JointLog(t, log.q[rows], log.v[rows], tau, NAMES))  # type: ignore[index]
    assert (out.repeats, out.late_torques) == (1, 1)
    np.testing.assert_array_equal(out.log.tau[50], log.tau[50])
    np.testing.assert_array_equal(out.log.tau[49], log.tau[49])


def test_at_rest_an_unchanged_q_with_a_new_v_is_a_sample_not_a_torn_read(rng):
    n = 400
    ticks = np.arange(n)
    creep = 1e-4 * np.sin(2 * np.pi * ticks * T)[:, None] * [1.0, -2.0]  # [rad]: slower than the q resolution
    q = np.round((0.5 + creep) / 1e-6) * 1e-6  # logged to 1e-6 rad, as a 6-digit text log does
    v = 2e-4 * np.pi * np.cos(2 * np.pi * ticks * T)[:, None] * [1.0, -2.0] + rng.normal(0, 1e-4, (n, 2))
    out = to_ticks(JointLog(START + ticks * T + rng.uniform(0, 0.4 * T, n), q, v, np.zeros((n, 2)), ("a", "b")))
    assert np.sum(np.all(q[1:] == q[:-1], axis=1)) > 50  # many rows keep q while v changes
    assert (out.repeats, out.torn, out.filled) == (0, 0, 0)
    np.testing.assert_array_equal(out.rows, np.arange(n))


def test_equal_consecutive_stamps_are_two_ticks(rng):
    rec = record(rng, n_ticks=300, repeat=0.0, skip=0.0, runs=0)
    t = rec.log.t.copy()
    t[101] = t[100]
    out = to_ticks(JointLog(t, rec.log.q, rec.log.v, rec.log.tau, NAMES))
    np.testing.assert_array_equal(np.flatnonzero(out.measured), np.arange(300))


# ---------------------------------------------------------------------------------------------------- refusals
def log_with_gap(missing: int) -> JointLog:
    ticks = np.r_[np.arange(100), np.arange(100 + missing, 200 + missing)]
    q, v, tau = motion(ticks)
    return JointLog(START + ticks * T + 0.3 * T, q, v, tau, NAMES, "gappy")


def test_a_gap_longer_than_max_gap_is_refused_not_invented():
    out = to_ticks(log_with_gap(50))
    assert out.filled == 50  # max_gap = 50 ticks: filled
    with pytest.raises(LogError, match=r"log gappy: rows 99 and 100 \(t = 0.4693 s and 0.5213 s\) are 52 ticks "
                                       r"of 0.001 s apart: 51 missing, more than max_gap = 50"):
        to_ticks(log_with_gap(51))
    assert to_ticks(log_with_gap(51), max_gap=51).filled == 51
    with pytest.raises(LogError, match="more than max_gap = 0"):
        to_ticks(log_with_gap(1), max_gap=0)


@pytest.mark.parametrize(("kwargs", "expected"), [
    ({"period": 0.0}, r"period = 0.0: expected a finite tick length > 0 \[s\], or None"),
    ({"period": -1e-3}, r"period = -0.001"),
    ({"period": math.nan}, r"period = nan"),
    ({"period": "1ms"}, r"period = '1ms'"),
    ({"max_gap": -1}, r"max_gap = -1: expected a whole number of ticks ≥ 0"),
    ({"max_gap": 2.5}, r"max_gap = 2.5"),
    ({"max_gap": True}, r"max_gap = True"),
])
def test_bad_arguments_are_refused_naming_the_value(rng, kwargs, expected):
    with pytest.raises(LogError, match=expected):
        to_ticks(record(rng, n_ticks=50).log, **kwargs)


def test_broken_logs_are_refused(rng):
    log = record(rng, n_ticks=50).log
    t = log.t.copy()
    t[20] = t[19] - 1e-4
    with pytest.raises(LogError, match=r"t steps back at row 20"):
        to_ticks(JointLog(t, log.q, log.v, log.tau, NAMES))
    q = log.q.copy()
    q[7, 2] = np.inf
    with pytest.raises(LogError, match=r"q at row 7, joint 'wrist' is inf"):
        to_ticks(JointLog(log.t, q, log.v, log.tau, NAMES))
    same = np.repeat(log.q[:1], 5, axis=0)
    with pytest.raises(LogError, match="1 distinct sample after dropping 4 repeated ones: at least two"):
        to_ticks(JointLog(log.t[:5], same, np.repeat(log.v[:1], 5, axis=0), log.tau[:5], NAMES))  # type: ignore[index]
    with pytest.raises(LogError, match=r"the stamps' median step is 0.0 s: the period cannot be estimated"):
        to_ticks(JointLog(np.zeros(5), log.q[:5], None, log.tau[:5], NAMES))
