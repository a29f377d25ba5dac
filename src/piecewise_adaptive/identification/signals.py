"""The signals of identification: q, q̇, q̈ and τ on the robot's ticks, zero-phase filtered with one filter.

q and τ pass through the same Butterworth filter forwards and backwards (``scipy.signal.sosfiltfilt``: no phase
lag, so the torque stays aligned with the state it was measured at); q̇ and q̈ are the derivatives of the filtered
q (second-order central differences, one-sided at the ends), so a velocity the robot logged late, or noisily, does
not enter the regressor. The ends are padded by extrapolating a cubic fitted to the last 1/f_c of each signal: an
odd reflection keeps the value and the slope but flips the curvature, and the default padding (a few samples)
leaves the filter's transient in the first and last samples, which the fit then reads as dynamics. The cut-off f_c
comes from q's spectrum: the highest frequency at which any joint's power stands 40 dB (1e4×) above its noise floor
(the median of the upper half of the band), i.e. the motion's bandwidth, kept within [0.5 Hz, a fifth of the
sampling rate].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.ticks import TickLog

ORDER = 4  # Butterworth order: −80 dB/decade, applied twice (forwards and backwards)
SIGNAL_OVER_FLOOR = 1e4  # a frequency carries motion where q's power is this far (40 dB) above its noise floor
LOWEST_CUTOFF = 0.5  # [Hz]
HIGHEST_CUTOFF_FRACTION = 0.2  # of the sampling rate
PAD_PERIODS = 6.0  # the padding at each end [1/f_c]: the filter's transient has decayed well within it
FIT_PERIODS = 1.0  # the cubic of the padding is fitted to this much of the signal's end [1/f_c]

Velocity = Literal["derived", "logged"]
VELOCITIES: tuple[Velocity, ...] = ("derived", "logged")


@dataclass(frozen=True)
class Signals:
    """Filtered signals on the tick grid, one row per tick: q [rad or m], v [rad/s], a [rad/s²], tau [N·m or N].

    ``t`` [s] the ticks' times; v and a in [m/s] and [m/s²] for prismatic joints; ``velocity`` which q̇ the fit
    uses ("derived" or "logged"). ``measured`` marks the ticks that hold a sample of the log (the others were filled
    in); ``cutoff`` [Hz]; ``period`` [s]; ``lag`` [s]: how far the logged velocity trails dq/dt (0.0 where the log
    has none).
    """

    t: FloatArray
    q: FloatArray
    v: FloatArray
    a: FloatArray
    tau: FloatArray
    measured: NDArray[np.bool_]
    cutoff: float
    period: float
    lag: float
    velocity: Velocity


def cutoff_from_spectrum(q: FloatArray, period: float) -> float:
    """The motion's bandwidth [Hz] from the spectrum of q [rad or m, N × n] sampled every ``period`` [s], by the rule
    of the module docstring."""
    fs = 1.0 / period
    n = q.shape[0]
    segment = int(min(n, 4096))
    f, power = signal.welch(q, fs=fs, nperseg=segment, detrend="linear", axis=0)
    floor = np.median(power[f >= fs / 4], axis=0)
    floor = np.maximum(floor, np.finfo(float).tiny)
    above = power > SIGNAL_OVER_FLOOR * floor
    highest = float(max((f[np.flatnonzero(col)].max() if col.any() else 0.0) for col in above.T))
    return float(min(max(highest, LOWEST_CUTOFF), HIGHEST_CUTOFF_FRACTION * fs))


def zero_phase(x: FloatArray, cutoff: float, period: float) -> FloatArray:
    """``x`` (N × n, any unit) low-passed at ``cutoff`` [Hz] without phase lag, its ends padded by cubic
    extrapolation; ``period`` [s]: the sample spacing."""
    fs = 1.0 / period
    sos = signal.butter(ORDER, cutoff, fs=fs, output="sos")
    pad = math.ceil(PAD_PERIODS * fs / cutoff)
    fit = int(max(8, min(x.shape[0], math.ceil(FIT_PERIODS * fs / cutoff))))
    padded = np.concatenate([_extrapolated(x[:fit][::-1], pad)[::-1], x, _extrapolated(x[-fit:], pad)])
    out: FloatArray = signal.sosfiltfilt(sos, padded, axis=0, padlen=0)[pad:pad + x.shape[0]]
    return out


def _extrapolated(end: FloatArray, count: int) -> FloatArray:
    """``count`` samples after ``end`` (M × n, in time order) on the least-squares cubic through it."""
    m = end.shape[0]
    s = np.arange(m, dtype=float) / m  # scaled abscissa: a well-conditioned Vandermonde
    coefficients = np.polynomial.polynomial.polyfit(s, end, 3)
    ahead = (m + np.arange(count, dtype=float)) / m
    out: FloatArray = np.polynomial.polynomial.polyval(ahead, coefficients).T.reshape(count, -1)
    return out


def velocity_lag(q: FloatArray, v: FloatArray, period: float, max_lag: int = 50) -> float:
    """How far [s] the logged velocity ``v`` [rad/s or m/s] trails dq/dt (both filtered alike): the shift of least
    misfit, at most ``max_lag`` [ticks] of ``period`` [s] either way (0 for a log of at most 4 ``max_lag`` ticks)."""
    dq = np.gradient(q, period, axis=0, edge_order=2)
    n = q.shape[0]
    if n <= 4 * max_lag:
        return 0.0
    inner = slice(max_lag, n - max_lag)
    shifts = np.arange(-max_lag, max_lag + 1)
    misfit = [float(np.sum((dq[inner] - v[max_lag + s: n - max_lag + s]) ** 2)) for s in shifts]
    return float(shifts[int(np.argmin(misfit))] * period)


def filtered(ticks: TickLog, cutoff: float | None = None, velocity: Velocity = "derived") -> Signals:
    """The signals of ``ticks`` (a log on its robot's ticks), filtered at ``cutoff`` [Hz] (None: from q's spectrum).

    ``velocity``: ``"derived"`` (dq/dt of the filtered q, the default) or ``"logged"`` (the log's own, filtered
    alike, where a robot's velocity estimate is better than its positions). Raises LogError (another ``velocity``,
    "logged" for a log without velocities, a cutoff outside (0, Nyquist), a log shorter than two periods of it).
    """
    log, period = ticks.log, ticks.period
    if velocity not in VELOCITIES:
        raise LogError(log.source, f"velocity = {velocity!r}: expected one of {list(VELOCITIES)}")
    if velocity == "logged" and log.v is None:
        raise LogError(log.source, "velocity = 'logged', but the log has no velocities: use 'derived'")
    fs = 1.0 / period
    if cutoff is None:
        cutoff = cutoff_from_spectrum(log.q, period)
    elif isinstance(cutoff, bool) or not isinstance(cutoff, int | float) or not 0.0 < cutoff < fs / 2:
        raise LogError(log.source, f"cutoff = {cutoff!r}: expected a frequency in (0, {fs / 2:g}) Hz, below Nyquist")
    shortest = math.ceil(2.0 * fs / cutoff)
    if log.n_samples < shortest:
        raise LogError(log.source, f"{log.n_samples} ticks: a cut-off of {cutoff:g} Hz needs at least {shortest} "
                                   "(two periods of it)")
    q = zero_phase(log.q, cutoff, period)
    tau = zero_phase(log.tau, cutoff, period)
    lag = 0.0
    if log.v is not None:
        v_logged = zero_phase(log.v, cutoff, period)
        lag = velocity_lag(q, v_logged, period)
    v = np.gradient(q, period, axis=0, edge_order=2) if velocity == "derived" else v_logged
    a = np.gradient(v, period, axis=0, edge_order=2)
    return Signals(log.t, q, v, a, tau, ticks.measured, float(cutoff), period, lag, velocity)
