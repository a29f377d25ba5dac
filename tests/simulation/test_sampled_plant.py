"""The sampled loop's plant is the continuous loop's (a model's own joint friction acts in both), and its helpers:
the held-torque plant, the measurement noise per sample and the reference read on the sample grid."""

from __future__ import annotations

import types

import numpy as np
import pinocchio as pin
import pytest
from helpers import friction_arm

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.simulation import sampled
from piecewise_adaptive.simulation.sampled import _Grid, _HeldTorque, _Noise


@pytest.mark.slow
@pytest.mark.mutation
def test_the_sampled_plant_has_the_models_friction_like_the_continuous_one() -> None:
    """Found while building the learning study: the sampled plant ran ABA without the mode's own friction (only the
    plant-only friction of [simulation]), so a robot loaded with friction = true moved differently there. The
    nominal law compensates the friction it knows, so the two loops agree only if both plants have it: measured
    2.8e-4 rad apart after 1 s (the held torque of a 2 kHz loop); without the fix the sampled run ran away (686
    rad); bound 1e-3."""
    arm, modes = friction_arm()
    mode_list = [pa.Mode(name, robot) for name, robot in modes.items()]
    reference = pa.Sinusoid(6, amplitude=0.3, frequency=0.5, offset=[0.0, -1.2, 1.5, -1.9, -1.5, 0.0])
    schedule = pa.PeriodicSchedule(["empty"], 1.0)
    q0, v0, _ = reference.evaluate(0.0)
    runs = {}
    for control in ("continuous", "sampled"):
        settings = pa.SimulationSettings(duration=1.0, dt=5e-4, control=control, control_rate=2000.0,
                                         integrator="rk4")  # rk45 is refused with Coulomb friction in the plant
        ctrl = pa.build_controller(pa.ControllerSettings(kind="nominal"), arm, mode_list)
        run = pa.simulate if control == "continuous" else pa.simulate_sampled
        runs[control] = run(mode_list, schedule, reference, ctrl, q0, v0, settings)
    gap = np.abs(runs["continuous"].q[-1] - runs["sampled"].q[-1]).max()
    assert gap < 1e-3


def test_the_noise_of_each_sample_is_a_fresh_generators_draws_in_the_loops_order() -> None:
    """_Noise draws sample 0 alone (position and velocity: it reads no q̈), then blocks of 2048 samples of position,
    velocity and q̈, each row n values: what take and rows hand out is exactly that stream, scaled, and rows hands
    exactly as many rows per channel as it counts (also in a block that starts after sample 0)."""
    n, scales = 3, (1e-4, 1e-3, 0.5)
    noise = _Noise(np.random.default_rng(7), n, *scales)
    fresh = np.random.default_rng(7)
    z0 = fresh.standard_normal((1, 2, n))
    z1 = fresh.standard_normal((_Noise.BLOCK, 3, n))  # samples 1 .. 2048
    z2 = fresh.standard_normal((_Noise.BLOCK, 3, n))  # samples 2049 ..
    first = noise.take(0)
    assert first[2] is None  # sample 0 draws no q̈ noise
    for channel in (0, 1):
        np.testing.assert_array_equal(first[channel], scales[channel] * z0[0, channel])
    for k0, k1, block, row0, want in ((1, 11, z1, 0, 10), (5, 9, z1, 4, 4), (2040, 2100, z1, 2039, 9),
                                      (2049, 2100, z2, 0, 51)):
        count, rows = noise.rows(k0, k1)
        assert count == want
        for channel, d in enumerate(rows):
            assert d is not None
            np.testing.assert_array_equal(d, scales[channel] * block[row0 : row0 + count, channel])
    for k in (2050, 3000):  # one sample at a time, as the Python loop reads them
        for channel, d in enumerate(noise.take(k)):
            np.testing.assert_array_equal(d, scales[channel] * z2[k - 2049, channel])


class _Counted:
    """A reference that counts its vectorised evaluations (the reference itself otherwise)."""

    def __init__(self, reference: pa.Reference) -> None:
        self.reference, self.n, self.calls = reference, reference.n, 0

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.reference.evaluate(t)

    def evaluate_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.calls += 1
        return self.reference.evaluate_many(t)


def test_the_reference_grid_reads_each_sample_from_one_evaluation_of_its_block() -> None:
    """_Grid at sample k·period is the reference there, bit for bit, in any order of reading (back into a block
    that starts after sample 0, too), its rows are the reference at samples k0 .. up to k1 or the block's end, and
    each block of 2048 samples is evaluated once (one evaluate_many) however often its samples are read."""
    reference = pa.Sinusoid(2, amplitude=0.3, frequency=0.5, offset=[0.1, -0.2])
    period = 1e-3
    counted = _Counted(reference)
    grid = _Grid(counted, period)  # type: ignore[arg-type]

    def at(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, v, a = reference.evaluate_many(np.array([k * period]))
        return q[0], v[0], a[0]

    for k in (0, 0, 1, 2047, 0):  # one block: one evaluation
        for got, want in zip(grid.evaluate(k * period), at(k), strict=True):
            np.testing.assert_array_equal(got, want)
    assert counted.calls == 1
    for k in (2100, 2105, 5, 10, 2000):  # blocks from 2100 and from 5 (back); 10 and 2000 in the block from 5
        for got, want in zip(grid.evaluate(k * period), at(k), strict=True):
            np.testing.assert_array_equal(got, want)
    assert counted.calls == 3
    for k0, k1, count in ((3000, 3010, 10), (3005, 3007, 2), (5040, 9000, 8), (5048, 9000, 2048), (5000, 5000, 0),
                          (100, 110, 10)):  # blocks from 3000 (5040: to its end), 5048, 5000 and 100 (back)
        rows = grid.rows(k0, k1)
        times = (k0 + np.arange(count)) * period
        for got, want in zip(rows, reference.evaluate_many(times), strict=True):
            assert got.shape == (count, 2)
            np.testing.assert_array_equal(got, want)
    assert counted.calls == 7


@pytest.mark.skipif(not native.available(), reason="the compiled core is not installed")
def test_the_sampled_plants_acceleration_is_the_compiled_one_where_it_is_built(monkeypatch: pytest.MonkeyPatch
                                                                                ) -> None:
    """Where the compiled core is built, the held-torque plant's q̈ comes from it (no Python ABA), and it is the
    Python plant's: measured equal bit for bit (|q̈| about 60) on the UR5 with its own friction and plant-only
    friction; bound 1e-12 (the core's documented agreement with Python)."""
    _, modes = friction_arm()
    robots = list(modes.values())
    viscous, coulomb = np.full(6, 0.2), np.full(6, 0.1)
    q, v, tau = np.linspace(-1.0, 1.0, 6), np.linspace(0.5, -0.5, 6), np.linspace(3.0, -2.0, 6)
    with native.using("python"):
        python = _HeldTorque(robots, viscous, coulomb)
    want = [python.accel(mode, q, v, tau) for mode in (0, 1)]
    with native.using("auto"):
        held = _HeldTorque(robots, viscous, coulomb)
    assert held._kernel is not None
    calls = []
    monkeypatch.setattr(sampled, "pin", types.SimpleNamespace(aba=lambda *args: calls.append(1) or pin.aba(*args)))
    for mode in (0, 1):
        np.testing.assert_allclose(held.accel(mode, q, v, tau), want[mode], rtol=0.0, atol=1e-12)
    assert calls == []
