"""The sinusoid: the thesis's q_d = sin(πt) is amplitude 1 at 0.5 Hz; per-joint values broadcast."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa


def test_thesis_reference() -> None:
    ref = pa.Sinusoid(2, amplitude=1.0, frequency=0.5)
    q, v, a = ref.evaluate(0.5)
    assert np.allclose(q, [1.0, 1.0], atol=1e-15)
    assert np.allclose(v, [0.0, 0.0], atol=1e-15)
    assert np.allclose(a, [-np.pi**2, -np.pi**2])


def test_per_joint_values_and_errors() -> None:
    ref = pa.Sinusoid(3, amplitude=[0.1, 0.2, 0.3], offset=[1.0, 0.0, -1.0], frequency=0.0)
    assert np.allclose(ref.evaluate(12.3)[0], [1.0, 0.0, -1.0])
    with pytest.raises(pa.ConfigError, match=">= 0"):
        pa.Sinusoid(2, frequency=-1.0)
    with pytest.raises(pa.ShapeError, match="amplitude"):
        pa.Sinusoid(2, amplitude=[1.0, 2.0, 3.0])
    for n in (-1, 0, 2.5, True, "2"):  # our error, not NumPy's ValueError or TypeError, and no empty reference
        with pytest.raises(pa.ConfigError, match="reference joints n"):
            pa.Sinusoid(n)  # type: ignore[arg-type]
    assert pa.Sinusoid(np.int64(2)).n == 2
