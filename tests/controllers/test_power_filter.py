"""The filtered power balance on its own: exact for any step sequence, restarted empty, snapshots restore."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.power_filter import PowerFilter
from piecewise_adaptive.energy import energy_regressor


def test_phi_theta_equals_y_for_uneven_steps_and_a_wrong_model_does_not() -> None:
    arm = pa.Robot.from_example("ur5")
    theta = arm.parameters()
    reference = pa.Sinusoid(6, amplitude=0.4, frequency=0.7, offset=[0.0, -1.2, 1.5, -1.9, -1.5, 0.0])
    f = PowerFilter(arm, 10.0)
    q, v, _ = reference.evaluate(0.0)
    f.restart(q, v)
    assert np.array_equal(f.phi, np.zeros(arm.n_parameters))
    t, rng = 0.0, np.random.default_rng(0)
    e = energy_regressor(arm, q, v)
    for _ in range(300):  # steps of 0.1–3 ms, the work the true model says (any motion satisfies the balance)
        h = float(rng.uniform(1e-4, 3e-3))
        t += h
        q, v, _ = reference.evaluate(t)
        e_new = energy_regressor(arm, q, v)
        f.step(q, v, h, float((e_new - e) @ theta), None)
        e = e_new
    assert abs(f.y) > 1.0  # [W]
    assert f.phi @ theta == pytest.approx(f.y, rel=1e-12, abs=1e-9)
    wrong = theta.copy()
    wrong[50] *= 1.05
    assert abs(f.phi @ wrong - f.y) > 1e-3 * abs(f.y)
    saved = f.snapshot()
    f.step(q, v, 1e-3, 5.0, None)
    assert f.y != saved[2]
    f.restore(saved)
    assert (f.e_last, f.phi, f.y) == saved
