"""Samples: logged or planned trajectories from arrays or files, errors that name the culprit."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import sample_data

from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.reference import Samples


@pytest.mark.slow
def test_smoothing_reduces_noise_and_none_interpolates(rng: np.random.Generator) -> None:
    t = np.linspace(0.0, 4.0, 401)
    exact = np.stack([np.sin(t), np.cos(0.5 * t)], axis=1)
    noisy = exact + rng.normal(0.0, 5e-3, exact.shape)
    inner = slice(40, -40)
    auto = Samples(t, noisy)
    raw = Samples(t, noisy, smoothing="none")
    np.testing.assert_allclose(raw.evaluate_many(t)[0], noisy, atol=1e-12)
    err_auto = np.abs(auto.evaluate_many(t)[0] - exact)[inner].max()
    assert err_auto < 0.5 * np.abs(noisy - exact)[inner].max()
    acc_auto = np.abs(auto.evaluate_many(t)[2] + np.stack([np.sin(t), 0.25 * np.cos(0.5 * t)], 1))[inner].max()
    acc_raw = np.abs(raw.evaluate_many(t)[2] + np.stack([np.sin(t), 0.25 * np.cos(0.5 * t)], 1))[inner].max()
    assert acc_auto < 0.1 * acc_raw  # interpolating noise gives a useless q̈_d
    assert auto.smoothing_lambda is not None
    assert raw.smoothing_lambda is None
    clean = Samples(t, exact)
    assert clean.smoothing_lambda is not None
    assert (clean.smoothing_lambda < auto.smoothing_lambda).all()  # less noise, less smoothing
    np.testing.assert_allclose(clean.evaluate_many(t)[0], exact, atol=2e-5)  # natural ends: q̈ = 0 there
    heavy = Samples(t, noisy, smoothing=10.0)
    np.testing.assert_array_equal(heavy.smoothing_lambda, [10.0, 10.0])
    assert np.abs(heavy.evaluate_many(t)[2]).max() < np.abs(auto.evaluate_many(t)[2]).max()






def test_sample_argument_errors() -> None:
    t, q, v, a = sample_data(m=8)
    with pytest.raises(ConfigError, match=r"'auto' or 'none' when velocities are given"):
        Samples(t, q, v, smoothing=1.0)
    with pytest.raises(ConfigError, match=r"smoothing"):
        Samples(t, q, smoothing="strong")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"velocities v as well"):
        Samples(t, q, a=a)
    with pytest.raises(ShapeError, match=r"sample velocities v"):
        Samples(t, q, v[:, :1])
    bad = q.copy()
    bad[4, 1] = np.nan
    with pytest.raises(ConfigError, match=r"sample #5, column q2: got nan"):
        Samples(t, bad)
