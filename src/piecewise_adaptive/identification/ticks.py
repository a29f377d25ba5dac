"""Onto the robot's ticks: a log stamped by a jittery recorder, put back on the controller's uniform time grid.

A robot's controller advances its state in exact ticks (the Panda's: 1 ms); the PC that logs it reads the latest
state at its own, jittery times and stamps it with its own clock. So a log holds the same state twice (read twice
within one tick), skips ticks (read too late), and its stamps scatter over a tick about the true times.
``to_ticks`` undoes this in four steps:

1. **Repeats.** A row whose q and v are bitwise identical to the previous row's (q alone where the log has no v) is
   the same robot state read again, and is dropped. The torque is not part of the test: a recorder can read it
   apart from q and v (in the public Panda log 107 rows repeat q and v exactly with a new torque, and 92 rows bring
   a new q and v with all seven torques of the row before). Where a kept row's torque is stale (bitwise the one of
   the kept row before it) and a repeat of it brings a new one, that new torque is the state's own, read one read
   late: the kept row takes it (``late_torques``).
2. **Ticks.** Each sample gets an integer tick k, with t ≈ t0 + T·k. Between consecutive samples, the motion says
   how many ticks passed: Δq ≈ T·k·v̄ (v̄ the mean of the two velocities: the trapezoid rule), solved for k by least
   squares over the joints, uncertain by the joints' scatter about that fit (at least their median scatter over
   the log; plus 2 % of k for the velocity's own lag). The stamp says where the sample lies on the fitted line
   t0 + T·k, uncertain by the fit's RMS residual. The two are weighted by their variances and rounded, each sample
   at least one tick after the one before: where the arm moves, the motion decides (far more reliable than stamps
   that scatter over a whole tick); where it rests, or the log has no v, the stamps decide. T and t0 come from a
   least-squares fit of the stamps on the ticks (drift-free: every sample counts, not the jittery steps), over a
   window that starts at 32 samples and doubles, then over all samples until the ticks no longer change.
   A sample whose q did not change at all while one tick at its speed moves q by ten times the joints' typical
   scatter is a torn read (its v read one tick later than its q, as 15 rows of the Panda log): it is dropped
   (``torn``); the next row holds that v with its own q.
3. **Gaps.** The skipped ticks are filled in by a cubic Hermite through q with v as slopes (PCHIP through q where
   the log has no v; v on a filled tick is the Hermite's slope), tau linearly, and marked ``measured = False``.
4. Gaps longer than ``max_gap`` ticks are refused: that is missing data, not jitter.

Failure modes. Without v, or at rest, the ticks rest on the stamps alone, and a stamp more than half a tick off its
line puts its sample on the wrong tick: on the Panda log, whose stamps scatter over a whole tick, a third of the
samples (so told without v) land a tick off. With v, a velocity lagging q (the Panda's: by about 5 ticks) biases
k by lag·q̈/q̇ on all joints alike, which their scatter does not show; where that bias nears half a tick (a long
gap while accelerating hard at low speed) the stamps may not outweigh it and the sample lands a tick off, which
shows in ``stamp_max``. The first period estimate (when ``period`` is not given) is the mean of the steps within
half a median step of the median step: more than half of the distinct samples must be one tick apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.log_files import check_log

#: relative uncertainty of k from the motion: the velocity's own filtering lag [-]
_VELOCITY_ERROR = 0.02
#: a sample whose q stood still is torn when the motion's k has a standard deviation below this [ticks]
_CONFIDENT = 0.1
_MAX_PASSES = 10


@dataclass(frozen=True)
class TickLog:
    """A log on its robot's uniform tick grid, ``log.t = t0 + period·k``, with what was done to get there.

    ``measured`` (N,) is True where the row is a sample of the original log, False where it was filled in; ``rows`` (N,)
    is the original log's row of each grid row (-1 where filled in); ``period`` [s] the tick, fitted or given.
    ``repeats``: rows dropped as the same state read again; ``torn``: rows dropped as torn reads; ``late_torques``: kept
    rows that took their repeat's torque; ``filled``: ticks filled in. ``stamp_rms`` and ``stamp_max`` [s]: the RMS and
    the largest absolute difference between each sample's stamp and its tick's time on the fitted line.
    """

    log: JointLog
    measured: NDArray[np.bool_]
    rows: IntArray
    period: float
    repeats: int
    torn: int
    late_torques: int
    filled: int
    stamp_rms: float
    stamp_max: float


def to_ticks(log: JointLog, period: float | None = None, *, max_gap: int = 50) -> TickLog:
    """``log`` on its robot's ticks: repeats dropped, each sample on its tick, skipped ticks filled in.

    ``period`` [s] is the robot's tick (estimated from the log when None); ``max_gap`` [ticks] is the longest run of
    skipped ticks filled in: a longer one is a LogError naming its rows. Raises LogError also for a bad ``period``
    or ``max_gap``, a malformed log, fewer than two distinct samples, or stamps whose period cannot be estimated.
    """
    if period is not None and (isinstance(period, bool) or not isinstance(period, int | float)
                               or not (math.isfinite(period) and period > 0)):
        raise LogError(log.source, f"period = {period!r}: expected a finite tick length > 0 [s], or None")
    if isinstance(max_gap, bool) or not isinstance(max_gap, int) or max_gap < 0:
        raise LogError(log.source, f"max_gap = {max_gap!r}: expected a whole number of ticks ≥ 0")
    check_log(log)
    distinct, tau, late = _drop_repeats(log)
    repeats = log.n_samples - distinct.size
    keep, torn = _drop_torn(log, distinct, period)
    if keep.size < 2:
        raise LogError(log.source, f"{keep.size} distinct sample{'s' * (keep.size != 1)} after dropping "
                                   f"{repeats} repeated ones: at least two are needed")
    t, q = log.t[keep], log.q[keep]
    v = None if log.v is None else log.v[keep]
    tau = tau[np.searchsorted(distinct, keep)]
    T = period if period is not None else _initial_period(t, log.source)
    ticks, T, t0, residual = _assign(t, q, v, T, fit_period=period is None)
    steps = np.diff(ticks)
    if (too_long := np.flatnonzero(steps - 1 > max_gap)).size:
        i = int(too_long[0])
        raise LogError(log.source, f"rows {keep[i]} and {keep[i + 1]} (t = {t[i]:.6g} s and {t[i + 1]:.6g} s) are "
                                   f"{steps[i]} ticks of {T:.6g} s apart: {steps[i] - 1} missing, more than max_gap = "
                                   f"{max_gap} (split the log there, or pass a larger max_gap)")
    grid = np.arange(ticks[0], ticks[-1] + 1)
    at = ticks - ticks[0]
    q_grid, v_grid, tau_grid = _fill(grid, ticks, q, v, tau, T)
    q_grid[at], tau_grid[at] = q, tau
    if v_grid is not None and v is not None:
        v_grid[at] = v
    measured = np.zeros(grid.size, dtype=bool)
    measured[at] = True
    rows = np.full(grid.size, -1, dtype=np.int64)
    rows[at] = keep
    filled = int(grid.size - keep.size)
    rms, largest = float(np.sqrt(np.mean(residual**2))), float(np.max(np.abs(residual)))
    note = (f"to_ticks: period {T:.9g} s; {repeats} repeated rows and {torn} torn rows dropped, {late} late torques "
            f"taken, {filled} ticks filled in; stamps {rms * 1e3:.3g} ms RMS (at most {largest * 1e3:.3g} ms) off "
            "their ticks")
    notes = (*log.notes, note)
    if v is None and rms > T / 4:  # uniform over a whole tick is T/√12 ≈ 0.29 T: the stamps no longer tell ticks
        notes = (*notes, f"to_ticks: the stamps scatter by {rms * 1e3:.3g} ms RMS, more than a quarter tick, and the "
                         "log has no v: samples may sit a tick or more off their true ticks")
    out = JointLog(t0 + T * grid, q_grid, v_grid, tau_grid, log.joint_names, log.source, log.mode, notes)
    return TickLog(out, measured, rows, T, repeats, torn, late, filled, rms, largest)


# ---------------------------------------------------------------------------------------------------- 1. repeats
def _kept_mask(log: JointLog) -> NDArray[np.bool_]:
    """True for the rows that are not a repeat of the row before (q and v bitwise identical)."""
    same = np.all(log.q[1:] == log.q[:-1], axis=1)
    if log.v is not None:
        same &= np.all(log.v[1:] == log.v[:-1], axis=1)
    return np.concatenate([[True], ~same])


def _drop_repeats(log: JointLog) -> tuple[IntArray, FloatArray, int]:
    """The rows kept, their torques (a late one taken from a repeat), and how many late torques were taken."""
    mask = _kept_mask(log)
    keep = np.flatnonzero(mask)
    tau = log.tau[keep].copy()
    owner = np.cumsum(mask) - 1  # each row's kept row (itself, or the one it repeats)
    late = 0
    taken = np.zeros(keep.size, dtype=bool)
    for row in np.flatnonzero(~mask):
        o = int(owner[row])
        if o == 0 or taken[o]:
            continue
        stale = np.array_equal(log.tau[keep[o]], log.tau[keep[o - 1]])
        if stale and not np.array_equal(log.tau[row], log.tau[keep[o]]):
            tau[o], taken[o] = log.tau[row], True
            late += 1
    return keep, tau, late


# ---------------------------------------------------------------------------------------------------- 2. ticks
def _pairs(q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Between consecutive samples: T·k [s] from Δq ≈ T·k·v̄ (least squares over the joints), Σv̄² [(rad/s)²], and
    the joints' scatter about that fit [rad²] (None for a one-joint log)."""
    dq = np.diff(q, axis=0)
    vbar = 0.5 * (v[1:] + v[:-1])
    vv = np.sum(vbar * vbar, axis=1)
    span = np.sum(dq * vbar, axis=1) / np.where(vv > 0, vv, 1.0)
    n = q.shape[1]
    scatter = np.sum((dq - span[:, None] * vbar) ** 2, axis=1) / (n - 1) if n > 1 else None
    return span, vv, scatter


def _noise(q: FloatArray, v: FloatArray) -> float:
    """The floor of a joint's displacement error [rad]: the joints' median scatter about Δq ≈ T·k·v̄ (with one
    joint: its smallest nonzero step); inf where q never changes (the motion then says nothing)."""
    steps = np.abs(np.diff(q, axis=0))
    if not np.any(steps > 0):
        return math.inf
    _, _, scatter = _pairs(q, v)
    if scatter is not None and (typical := float(np.median(scatter))) > 0:
        return math.sqrt(typical)
    return float(np.min(steps[steps > 0]))


def _motion(q: FloatArray, v: FloatArray, T: float, noise: float) -> tuple[FloatArray, FloatArray]:
    """k between consecutive samples from Δq ≈ T·k·v̄, and its standard deviation [ticks] (inf where v̄ = 0)."""
    span, vv, scatter = _pairs(q, v)
    error = noise**2 if scatter is None else np.maximum(scatter, noise**2)  # [rad²] per joint
    moving = vv > 0
    sd = np.sqrt(error / np.where(moving, vv, 1.0) + (_VELOCITY_ERROR * span) ** 2) / T
    return span / T, np.where(moving, sd, np.inf)


def _drop_torn(log: JointLog, keep: IntArray, period: float | None) -> tuple[IntArray, int]:
    """``keep`` without the torn reads: q unchanged while the motion says, confidently, that a tick passed."""
    if log.v is None or keep.size < 3:
        return keep, 0
    T = period if period is not None else _initial_period(log.t[keep], log.source)
    noise = _noise(log.q[keep], log.v[keep])
    dropped = 0
    while True:
        q = log.q[keep]
        _, sd = _motion(q, log.v[keep], T, noise)
        # q stood still although one tick at that speed moves it by ≥ 1/_CONFIDENT times its displacement error
        torn = np.flatnonzero(np.all(q[1:] == q[:-1], axis=1) & (sd < _CONFIDENT)) + 1
        if not torn.size:
            return keep, dropped
        keep = np.delete(keep, torn)
        dropped += torn.size


def _initial_period(t: FloatArray, source: object) -> float:
    """The mean of the steps of about one tick (within half the median step of it) between distinct samples [s]."""
    steps = np.diff(t)
    median = float(np.median(steps))
    if not median > 0:
        raise LogError(source, f"the stamps' median step is {median} s: the period cannot be estimated from them "
                               "(pass period=)")
    return float(np.mean(steps[np.abs(steps - median) <= 0.5 * median]))


def _assign(t: FloatArray, q: FloatArray, v: FloatArray | None, T: float, *,
            fit_period: bool) -> tuple[IntArray, float, float, FloatArray]:
    """Each sample's tick (the first at 0), the period and t0 [s] of the stamps' fit, and its residuals [s].

    Where the period is fitted, the first pass grows its window from 32 samples, doubling it and refitting, so that
    the initial period's error never drifts a stamp by a tick; then passes over all samples until nothing changes.
    """
    n = len(t)
    k_motion, sd_motion = np.zeros(n - 1), np.full(n - 1, np.inf)
    noise = math.inf if v is None else _noise(q, v)
    t0, sd_stamp = float(t[0]), 0.5
    ticks = np.zeros(n, dtype=np.int64)
    window = min(n, 32) if fit_period else n
    passes = 0
    while passes < _MAX_PASSES:
        if v is not None:
            k_motion, sd_motion = _motion(q, v, T, noise)
        new = _walk((t[:window] - t0) / T, k_motion[:window - 1], sd_motion[:window - 1], sd_stamp)
        new -= new[0]
        if fit_period:
            T, t0 = _fit(t[:window], new)
        else:
            t0 = float(np.mean(t - T * new))
        residual = t[:window] - t0 - T * new
        sd_stamp = max(float(np.sqrt(np.mean(residual**2))) / T, 1e-6)
        if window < n:
            window = min(n, 2 * window)
            continue
        passes += 1
        if np.array_equal(new, ticks):
            break
        ticks = new
    return ticks, T, t0, t - t0 - T * ticks


def _walk(stamp: FloatArray, k_motion: FloatArray, sd_motion: FloatArray, sd_stamp: float) -> IntArray:
    """Ticks sample by sample: the motion's step and the stamp's place, weighted by their variances, rounded."""
    ticks = np.empty(len(stamp), dtype=np.int64)
    ticks[0] = round(float(stamp[0]))
    var_stamp = sd_stamp**2
    for i, (k, sd, s) in enumerate(zip(k_motion.tolist(), sd_motion.tolist(), stamp[1:].tolist(), strict=True)):
        if math.isinf(sd):
            guess = s
        else:
            m, var = ticks[i] + k, sd * sd
            guess = m + var / (var + var_stamp) * (s - m)
        ticks[i + 1] = max(int(ticks[i]) + 1, round(guess))
    return ticks


def _fit(t: FloatArray, ticks: IntArray) -> tuple[float, float]:
    """Period and t0 [s] of the least-squares line t ≈ t0 + T·k, once refitted without stamps off by > 3 RMS."""
    k = ticks.astype(float)
    slope, intercept = np.polyfit(k, t, 1)
    residual = t - intercept - slope * k
    keep = np.abs(residual) <= 3 * np.sqrt(np.mean(residual**2))
    if np.count_nonzero(keep) >= 2:
        slope, intercept = np.polyfit(k[keep], t[keep], 1)
    return float(slope), float(intercept)


# ---------------------------------------------------------------------------------------------------- 3. gaps
def _fill(grid: IntArray, ticks: IntArray, q: FloatArray, v: FloatArray | None, tau: FloatArray,
          T: float) -> tuple[FloatArray, FloatArray | None, FloatArray]:
    """q, v and tau on every tick of ``grid``: Hermite (or PCHIP) for q and v, linear for tau."""
    x, at = ticks.astype(float), grid.astype(float)
    if v is None:
        q_grid, v_grid = PchipInterpolator(x, q, axis=0)(at), None
    else:
        spline = CubicHermiteSpline(x, q, v * T, axis=0)  # in ticks: dq/dk = T·v
        q_grid, v_grid = spline(at), spline(at, 1) / T
    tau_grid = np.column_stack([np.interp(at, x, column) for column in tau.T])
    return np.asarray(q_grid, dtype=float), None if v_grid is None else np.asarray(v_grid, dtype=float), tau_grid
