"""signals: the zero-phase filter (its passband gain, its stopband, no phase lag, no end transient), the cut-off from
q's spectrum, the logged velocity's lag, and ``filtered`` on a log put on its ticks.

Sampling at 1 kHz and filtering at f_c = 10 Hz throughout. The 4th-order Butterworth of ``scipy.signal.butter``
(bilinear, prewarped) has |H(f)|² = 1 / (1 + (tan(πf/f_s) / tan(πf_c/f_s))^8); run forwards and backwards its gain
is |H|² and its phase 0, so in steady state a sinusoid of amplitude A comes out as |H(f)|²·A at the same phase: at
f ≤ f_c/5 the loss is at most 5⁻⁸ ≈ 2.6e-6 of A; at 100 Hz the gain is 7.7e-9.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, signal

from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.signals import (
    HIGHEST_CUTOFF_FRACTION,
    LOWEST_CUTOFF,
    ORDER,
    Signals,
    cutoff_from_spectrum,
    filtered,
    velocity_lag,
    zero_phase,
)
from piecewise_adaptive.identification.ticks import TickLog, to_ticks

FS = 1000.0  # [Hz]
T = 1.0 / FS  # [s]
FC = 10.0  # [Hz]
EDGE = 300  # samples: the first and last 0.3 s
INTERIOR = slice(1000, -1000)  # a second away from either end: the end transients have decayed to rounding there


def gain(f: np.ndarray | float) -> np.ndarray:
    """|H(f)|² of the filter run forwards and backwards (the digital Butterworth's, prewarped)."""
    return np.asarray(1.0 / (1.0 + (np.tan(np.pi * np.asarray(f) / FS) / np.tan(np.pi * FC / FS)) ** (2 * ORDER)))


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


# ---------------------------------------------------------------------------------------------------- zero_phase
def test_low_sinusoids_pass_with_the_filters_gain() -> None:
    """Three sinusoids at 0.5, 1.3 and 2 Hz (≤ f_c/5): the output is Σ|H(f_k)|²·A_k sin(…) (the same phases), so
    its difference from the input is at most Σ(1 − |H(f_k)|²)·A_k = 8.07e-7, and the input minus that difference is
    what comes out, to rounding (1e-13 measured; 1e-11 asserted)."""
    t = np.arange(0.0, 4.0, T)
    f, amplitude, phase = np.array([0.5, 1.3, 2.0]), np.array([1.0, 0.5, 0.3]), np.array([0.3, 1.0, 2.0])
    waves = amplitude * np.sin(2 * np.pi * f * t[:, None] + phase)
    x = waves.sum(axis=1)
    y = zero_phase(x[:, None], FC, T)[:, 0]
    g = gain(f)
    assert np.all(1.0 - g <= 5.0**-8)
    expected = (g * waves).sum(axis=1)
    np.testing.assert_allclose(y[INTERIOR], expected[INTERIOR], rtol=0, atol=1e-11)
    loss = float(np.sum(amplitude * (1.0 - g)))
    assert np.abs(y - x)[INTERIOR].max() <= loss + 1e-11
    # and the loss is there (the filter is not the identity): the three waves nearly align somewhere in 2 s
    assert np.abs(y - x)[INTERIOR].max() >= 0.9 * loss


def test_a_component_far_above_the_cutoff_is_removed() -> None:
    """0.2 sin(2π·100 t) on top of a 1 Hz sine: in the interior what is left of it is at most 0.2·|H(100)|² = 1.5e-9
    (1.46e-9 measured); near the ends, a 100 Hz wave does not follow a cubic, so its remnant there decays from the
    end's samples (1.9e-5 measured at 0.3 s from the ends: 1e-4 asserted there, 1e-4 of its amplitude)."""
    t = np.arange(0.0, 4.0, T)
    low = np.sin(2 * np.pi * 1.0 * t)
    high = 0.2 * np.sin(2 * np.pi * 100.0 * t)
    y = zero_phase(np.column_stack([low + high, low]), FC, T)
    remnant = y[:, 0] - y[:, 1]  # the filter is linear: what the high wave left
    assert np.abs(remnant[INTERIOR]).max() <= 0.2 * float(gain(100.0)) + 1e-11
    assert np.abs(remnant[EDGE:-EDGE]).max() <= 1e-4 * 0.2 * 10


def test_no_phase_lag() -> None:
    """A 1 Hz sine's zero crossings (by linear interpolation between samples, whose error at a crossing, where the
    curvature vanishes, is O((ωT)³) T ≈ 2e-10 T) stay where they were: to 1e-8 s away from the ends and to 1e-5 s
    (1 % of a tick) everywhere. A causal Butterworth at 10 Hz would delay them by its group delay, about 40 ms."""
    t = np.arange(0.0, 4.0, T)
    phase = 0.2
    y = zero_phase(np.sin(2 * np.pi * t + phase)[:, None], FC, T)[:, 0]
    k = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    crossings = t[k] - y[k] * T / (y[k + 1] - y[k])
    true = 0.5 * np.arange(1, 9) - phase / (2 * np.pi)
    assert crossings.size == true.size
    np.testing.assert_allclose(crossings, true, rtol=0, atol=1e-5)
    inner = (true > 0.5) & (true < 3.5)
    np.testing.assert_allclose(crossings[inner], true[inner], rtol=0, atol=1e-8)
    # the same crossings under a causal filter: tens of milliseconds late
    causal = signal.sosfilt(signal.butter(ORDER, FC, fs=FS, output="sos"), np.sin(2 * np.pi * t + phase))
    k = np.flatnonzero(np.sign(causal[:-1]) != np.sign(causal[1:]))
    late = t[k][(t[k] > 1.0) & (t[k] < 3.0)]
    delay = late - true[np.searchsorted(true, late) - 1]
    assert np.all((delay > 0.02) & (delay < 0.1))


def smooth_non_periodic(t: np.ndarray) -> np.ndarray:
    """A cubic over the whole log plus a slow sine: nothing an odd reflection at the ends continues smoothly."""
    s = t / t[-1]
    return 0.5 + 1.2 * s - 2.0 * s**2 + 0.8 * s**3 + 0.2 * np.sin(2 * np.pi * 0.7 * t + 0.4)


def test_no_end_transient_on_a_smooth_signal() -> None:
    """Noise-free: the cubic padding's error in the first and last 0.3 s is its extrapolation's, 3.8e-6 at most
    (measured; 1e-5 asserted, of a signal of amplitude ~1); sosfiltfilt's own odd-reflection padding of a few samples
    leaves 1.8e-3 and 1.2e-2 there (100× the padded one's asserted at each end). On a pure cubic the padding is
    exact and the error at the ends is the filter's start-up transient, decayed over 6/f_c (5.5e-10 measured)."""
    t = np.arange(0.0, 4.0, T)
    x = smooth_non_periodic(t)
    sos = signal.butter(ORDER, FC, fs=FS, output="sos")
    ours = np.abs(zero_phase(x[:, None], FC, T)[:, 0] - x)
    theirs = np.abs(signal.sosfiltfilt(sos, x) - x)
    for end in (slice(0, EDGE), slice(-EDGE, None)):
        assert ours[end].max() <= 1e-5
        assert theirs[end].max() >= 100 * ours[end].max()
    cubic = x - 0.2 * np.sin(2 * np.pi * 0.7 * t + 0.4)
    assert np.abs(zero_phase(cubic[:, None], FC, T)[:, 0] - cubic).max() <= 1e-8


def test_noisy_ends_no_worse_than_the_interior() -> None:
    """The same signal with white noise (σ = 1e-4, 20 independent draws as 20 columns): in the interior the error
    is the noise the filter passes, σ·√(2∫|H|⁴df / f_s) = 0.134 σ (the integral by quadrature; ±10 % asserted, the
    RMS of ~1300 independent stretches varying by ~2 %). At either end, the RMS error is within 1.5× the interior's
    (1.05 and 1.13 measured: the cubic fitted to 0.1 s of noisy samples adds a little); with sosfiltfilt's default
    padding it is 38× and 154× (10× asserted)."""
    rng = np.random.default_rng(7)
    sigma, columns = 1e-4, 20
    t = np.arange(0.0, 4.0, T)
    clean = np.repeat(smooth_non_periodic(t)[:, None], columns, axis=1)
    noisy = clean + sigma * rng.standard_normal(clean.shape)
    ours = zero_phase(noisy, FC, T) - clean
    theirs = signal.sosfiltfilt(signal.butter(ORDER, FC, fs=FS, output="sos"), noisy, axis=0) - clean
    passed = math.sqrt(2.0 * integrate.quad(lambda f: float(gain(f)) ** 2, 0.0, FS / 2, limit=200)[0] / FS)
    interior = rms(ours[EDGE:-EDGE])
    assert interior == pytest.approx(passed * sigma, rel=0.1)
    assert rms(theirs[EDGE:-EDGE]) == pytest.approx(interior, rel=0.01)  # the same filter away from the ends
    for end in (slice(0, EDGE), slice(-EDGE, None)):
        assert rms(ours[end]) <= 1.5 * interior
        assert rms(theirs[end]) >= 10 * interior


def test_each_column_on_its_own() -> None:
    """Columns are filtered independently: a column filtered alone comes out the same as beside another."""
    t = np.arange(0.0, 2.0, T)
    a, b = np.sin(2 * np.pi * t), t**2
    both = zero_phase(np.column_stack([a, b]), FC, T)
    # to rounding (1.3e-13 on values up to 4 measured: the end cubics' least squares sum in another order)
    np.testing.assert_allclose(both[:, 0], zero_phase(a[:, None], FC, T)[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(both[:, 1], zero_phase(b[:, None], FC, T)[:, 0], rtol=0, atol=1e-12)
    assert both.shape == (t.size, 2)


# ---------------------------------------------------------------------------------------------------- cut-off
def motion(t: np.ndarray, joints: int = 3) -> np.ndarray:
    """Sinusoids at 0.4, 1.1, 2.3 and 3 Hz on each joint (their phases differ): the motion's content ends at 3 Hz."""
    f, amplitude = np.array([0.4, 1.1, 2.3, 3.0]), np.array([0.5, 0.3, 0.1, 0.05])
    return np.column_stack([(amplitude * np.sin(2 * np.pi * f * t[:, None] + j)).sum(axis=1) for j in range(joints)])


@pytest.mark.parametrize("sigma", [1e-5, 1e-4, 1e-3])
def test_cutoff_above_the_motion_and_far_below_nyquist(sigma: float) -> None:
    """With content up to f_m = 3 Hz and white noise from an encoder's 1e-5 rad to 1e-3 rad, the cut-off lies above
    f_m (3.4 to 5.1 Hz measured: the Hann window's leakage beyond the last line, 0.24 Hz a bin) and below 6.5 Hz
    (the rule's 40 dB matter: at 30 dB the quietest case gives 6.8 Hz, at 60 dB the noisiest 2.9 Hz), far below
    Nyquist."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 20.0, T)
    q = motion(t) + sigma * rng.standard_normal((t.size, 3))
    fc = cutoff_from_spectrum(q, T)
    assert LOWEST_CUTOFF <= fc <= HIGHEST_CUTOFF_FRACTION * FS
    assert 3.0 < fc < 6.5


def test_cutoff_clamped_to_its_range() -> None:
    rng = np.random.default_rng(4)
    # white noise alone: no line 40 dB above the floor, the lowest cut-off
    assert cutoff_from_spectrum(rng.standard_normal((8000, 2)), T) == LOWEST_CUTOFF
    # a wide-band motion (a 300 Hz line) with little noise: the highest, a fifth of the sampling rate
    t = np.arange(0.0, 8.0, T)
    q = np.column_stack([np.sin(2 * np.pi * 300.0 * t), np.sin(2 * np.pi * t)])
    q += 1e-6 * rng.standard_normal((t.size, 2))
    assert cutoff_from_spectrum(q, T) == pytest.approx(HIGHEST_CUTOFF_FRACTION * FS)
    # the joint with the widest band decides
    one = cutoff_from_spectrum(q[:, 1:], T)
    assert one < 0.1 * FS


# ---------------------------------------------------------------------------------------------------- lag
def velocities(t: np.ndarray, lag: int) -> np.ndarray:
    """The exact derivative of ``motion`` at t − lag·T: a velocity logged ``lag`` ticks late."""
    f, amplitude = np.array([0.4, 1.1, 2.3, 3.0]), np.array([0.5, 0.3, 0.1, 0.05])
    s = t[:, None] - lag * T
    return np.column_stack([(2 * np.pi * f * amplitude * np.cos(2 * np.pi * f * s + j)).sum(axis=1) for j in range(3)])


@pytest.mark.parametrize("lag", [5, 0, -3, 20])
def test_velocity_lag_recovers_the_lag(lag: int) -> None:
    t = np.arange(0.0, 20.0, T)
    assert velocity_lag(motion(t), velocities(t, lag), T) == pytest.approx(lag * T, abs=1e-15)


def test_velocity_lag_on_a_short_log_is_zero() -> None:
    """At most 4·max_lag samples: too few for the search, 0.0."""
    t = np.arange(200) * T
    assert velocity_lag(motion(t), velocities(t, 5), T) == 0.0
    assert velocity_lag(motion(t), velocities(t, 5), T, max_lag=10) == pytest.approx(5 * T, abs=1e-15)


def test_velocity_lag_of_a_slow_motion() -> None:
    """Two slow sines (0.5 and 0.8 Hz) over 4 s, v exact (no lag) or 5 ticks late: the answer is 0 and 5 ticks.
    The raw cross product Σ dq[k]·v[k+s] (the first version) gave -2 and 3: on a flat correlation peak, cos(ωsT) ≈ 1,
    the shifted window's own energy decides; the least misfit Σ(dq[k] − v[k+s])² does not have that bias."""
    t = np.arange(0.0, 4.0, T)
    w, amplitude = 2 * np.pi * np.array([0.5, 0.8]), np.array([0.8, 0.4])
    q = amplitude * np.sin(w * t[:, None] + 0.3)
    for lag in (0, 5):
        v = amplitude * w * np.cos(w * (t[:, None] - lag * T) + 0.3)
        assert velocity_lag(q, v, T) == pytest.approx(lag * T, abs=1e-15)


# ---------------------------------------------------------------------------------------------------- filtered
W = 2 * np.pi * np.array([0.5, 0.8])  # [rad/s]
AMPLITUDE = np.array([0.8, 0.4])  # [rad]
PHASE = 0.3


def trajectory(t: np.ndarray, lag: int = 0) -> tuple[np.ndarray, ...]:
    """q, q̇, q̈ of two sines, the velocity as logged ``lag`` ticks late, and a torque."""
    angle = W * t[:, None] + PHASE
    q = AMPLITUDE * np.sin(angle)
    v = AMPLITUDE * W * np.cos(angle)
    a = -AMPLITUDE * W**2 * np.sin(angle)
    logged = AMPLITUDE * W * np.cos(angle - W * lag * T)
    tau = np.array([2.0, 1.0]) * np.cos(W * t[:, None])
    return q, v, a, logged, tau


def ticks_of(seconds: float = 4.0, *, velocity: bool = True, lag: int = 0) -> TickLog:
    t = np.arange(0.0, seconds, T)
    q, _, _, logged, tau = trajectory(t, lag)
    return to_ticks(JointLog(0.37 + t, q, logged if velocity else None, tau, ("a", "b"), source="synthetic"), T)


def test_filtered_derivatives_match_the_analytic_ones() -> None:
    """q̇ = ∇q and q̈ = ∇∇q by central differences of the filtered q: away from the ends their error is the
    differences' own, T²/6·q⁽³⁾ and (2T)²/12·q⁽⁴⁾ = T²/3·q⁽⁴⁾ (the filter's loss at 0.8 Hz, 0.08⁸ = 2e-9 of it, is
    nothing by comparison), reached to 1 % at 0.5 s from the ends (a 1 % margin asserted, plus 1e-9 for the ends'
    decayed transient). In the first and last 0.3 s the cubic's extrapolation shows, more in each derivative: q
    within 1.5e-5 rad (3.5e-5 of its amplitude), q̇ within 0.3 % of its amplitude and q̈ within 2.4 % (measured at
    the last sample; 3e-5 rad, 0.5 % and 5 % asserted), and q̈ within 0.1 % from 0.1 s in (0.06 % measured)."""
    ticks = ticks_of()
    sig = filtered(ticks, FC)
    assert isinstance(sig, Signals)
    t = ticks.log.t - ticks.log.t[0]
    q, v, a, _, tau = trajectory(t)
    assert (sig.cutoff, sig.period, sig.velocity) == (FC, T, "derived")
    np.testing.assert_array_equal(sig.measured, np.ones(t.size, dtype=bool))
    np.testing.assert_array_equal(sig.t, ticks.log.t)
    inner = slice(500, -500)
    v_bound = T**2 / 6 * AMPLITUDE * W**3
    a_bound = T**2 / 3 * AMPLITUDE * W**4
    assert np.all(np.abs(sig.v - v)[inner].max(axis=0) <= 1.01 * v_bound + 1e-9)
    assert np.all(np.abs(sig.a - a)[inner].max(axis=0) <= 1.01 * a_bound + 1e-9)
    # the bound is the error, not a loose ceiling: a wrong stencil would be off by a factor
    assert np.all(np.abs(sig.v - v)[inner].max(axis=0) >= 0.99 * v_bound)
    assert np.all(np.abs(sig.a - a)[inner].max(axis=0) >= 0.99 * a_bound)
    np.testing.assert_allclose(sig.q[inner], q[inner], rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.tau[inner], tau[inner], rtol=0, atol=1e-8)
    assert np.all(np.abs(sig.q - q).max(axis=0) <= 3e-5)
    assert np.all(np.abs(sig.v - v).max(axis=0) <= 5e-3 * AMPLITUDE * W)
    assert np.all(np.abs(sig.a - a).max(axis=0) <= 5e-2 * AMPLITUDE * W**2)
    assert np.all(np.abs(sig.a - a)[100:-100].max(axis=0) <= 1e-3 * AMPLITUDE * W**2)


def test_filtered_logged_velocity_and_its_lag() -> None:
    """velocity = "logged": v is the log's own, filtered alike: 1 s from the ends, v less the filter's loss
    (1 − |H(0.8 Hz)|²)·2 rad/s = 3.4e-9 rad/s, within 1e-3 of its amplitude at the ends; q̈ its central difference,
    within twice T²/6·q⁽⁴⁾. The lag of a velocity logged 5 ticks late is found (a 20 s multi-sine)."""
    ticks = ticks_of()
    sig = filtered(ticks, FC, velocity="logged")
    t = ticks.log.t - ticks.log.t[0]
    _, v, a, _, _ = trajectory(t)
    assert sig.velocity == "logged"
    loss = (1.0 - gain(W / (2 * np.pi))) * AMPLITUDE * W
    assert np.all(np.abs(sig.v - v)[INTERIOR].max(axis=0) <= loss + 1e-11)
    assert np.all(np.abs(sig.v - v).max(axis=0) <= 1e-3 * AMPLITUDE * W)
    a_bound = T**2 / 6 * float(np.max(AMPLITUDE * W**4))
    np.testing.assert_allclose(sig.a[500:-500], a[500:-500], rtol=0, atol=2 * a_bound)
    tt = np.arange(0.0, 20.0, T)
    log = JointLog(tt, motion(tt), velocities(tt, 5), np.zeros((tt.size, 3)), ("a", "b", "c"))
    assert filtered(to_ticks(log, T), FC).lag == pytest.approx(5 * T, abs=1e-15)
    # without a logged velocity: no lag to tell
    assert filtered(ticks_of(velocity=False), FC).lag == 0.0


def test_filtered_cutoff_from_the_spectrum() -> None:
    """cutoff None: the one cutoff_from_spectrum gives for the log's q."""
    rng = np.random.default_rng(5)
    tt = np.arange(0.0, 10.0, T)
    q = motion(tt) + 1e-4 * rng.standard_normal((tt.size, 3))
    log = JointLog(tt, q, None, np.zeros((tt.size, 3)), ("a", "b", "c"))
    ticks = to_ticks(log, T)
    sig = filtered(ticks)
    assert sig.cutoff == cutoff_from_spectrum(ticks.log.q, T)
    np.testing.assert_array_equal(sig.q, zero_phase(ticks.log.q, sig.cutoff, T))


@pytest.mark.parametrize("cutoff", [0.0, -1.0, FS / 2, 600.0, True, "10", float("nan"), float("inf")])
def test_filtered_refuses_a_bad_cutoff(cutoff: object) -> None:
    with pytest.raises(LogError, match="cutoff") as caught:
        filtered(ticks_of(1.0), cutoff)  # type: ignore[arg-type]
    assert caught.value.source == "synthetic"


def test_filtered_refuses_a_bad_velocity_choice() -> None:
    with pytest.raises(LogError, match="velocity = 'measured'"):
        filtered(ticks_of(1.0), FC, velocity="measured")  # type: ignore[arg-type]
    with pytest.raises(LogError, match="no velocities"):
        filtered(ticks_of(1.0, velocity=False), FC, velocity="logged")


def test_filtered_refuses_a_log_shorter_than_two_periods_of_the_cutoff() -> None:
    """At 10 Hz, two periods are 200 ticks: 199 refused, 200 filtered."""
    short = ticks_of(0.199)
    assert short.log.n_samples == 199
    with pytest.raises(LogError, match=r"199 ticks.*at least 200"):
        filtered(short, FC)
    assert filtered(ticks_of(0.2), FC).q.shape == (200, 2)
