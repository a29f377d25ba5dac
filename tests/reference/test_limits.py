"""check_limits on a small URDF arm with a prismatic joint; Fourier excitation within the limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.reference import Fourier, Segments, Sinusoid, Waypoints, check_limits, joint_limits
from piecewise_adaptive.reference.base import Reference

URDF = """<?xml version="1.0"?>
<robot name="slider_arm">
  <link name="base"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="50" velocity="2.0"/>
  </joint>
  <link name="upper">
    <inertial><origin xyz="0.2 0 0"/><mass value="2.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.03"/></inertial>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="upper"/><child link="carriage"/><origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.3" effort="100" velocity="0.5"/>
  </joint>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="wrist" type="continuous">
    <parent link="carriage"/><child link="hand"/><origin xyz="0.05 0 0"/><axis xyz="1 0 0"/>
    <limit effort="10" velocity="0"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.02 0 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
</robot>
"""


@pytest.fixture(scope="module")
def arm(tmp_path_factory: pytest.TempPathFactory) -> pa.Robot:
    path = Path(tmp_path_factory.mktemp("urdf")) / "slider_arm.urdf"
    path.write_text(URDF)
    return pa.Robot.from_urdf(path)


def test_joint_limits_read_from_the_urdf(arm: pa.Robot) -> None:
    shoulder, slider, wrist = joint_limits(arm)
    assert (shoulder.name, shoulder.prismatic, shoulder.lower, shoulder.upper, shoulder.velocity) == (
        "shoulder", False, -1.5, 1.5, 2.0)
    assert (slider.name, slider.prismatic, slider.unit, slider.lower, slider.upper) == ("slider", True, "m", 0.0, 0.3)
    assert wrist.name == "wrist"
    assert not wrist.prismatic
    assert not wrist.has_velocity  # velocity="0" in the URDF means none


def inside() -> Sinusoid:
    # wrist: far beyond any speed, but it has no velocity limit
    return Sinusoid(3, [1.0, 0.1, 3.0], [0.2, 0.5, 2.0], 0.0, [0.0, 0.15, 0.0])


def test_reference_inside_passes(arm: pa.Robot) -> None:
    check_limits(inside(), arm, 10.0)


def test_position_violation_names_joint_time_value_and_limit(arm: pa.Robot) -> None:
    ref = Sinusoid(3, [1.6, 0.1, 0.0], [0.15, 0.5, 0.0], 0.0, [0.0, 0.15, 0.0])  # peak speed 1.51 rad/s
    # 1.6 sin(0.3π t) first exceeds 1.5 at t = asin(1.5/1.6) / (0.3π) = 1.294 s
    t_cross = np.arcsin(1.5 / 1.6) / (0.3 * np.pi)
    with pytest.raises(ConfigError) as info:
        check_limits(ref, arm, 10.0)
    message = str(info.value)
    assert "joint 'shoulder' position [rad]" in message
    assert "within [-1.5, 1.5] rad" in message
    t_reported = float(message.split("t = ")[1].split(" s", maxsplit=1)[0])
    assert t_cross <= t_reported <= t_cross + 1e-3  # the first sample past the limit (1 ms grid)
    assert float(message.split("got ")[1].split(",", maxsplit=1)[0]) > 1.5


def test_prismatic_violation_in_metres(arm: pa.Robot) -> None:
    below = Sinusoid(3, [0.0, 0.2, 0.0], [0.0, 0.1, 0.0], 0.0, [0.0, 0.15, 0.0])
    with pytest.raises(ConfigError, match=r"joint 'slider' position \[m\].*within \[0, 0.3\] m"):
        check_limits(below, arm, 10.0)
    fast = Sinusoid(3, [0.0, 0.1, 0.0], [0.0, 1.0, 0.0], 0.0, [0.0, 0.15, 0.0])  # 0.63 m/s peak
    with pytest.raises(ConfigError, match=r"t = 0 s: joint 'slider' velocity \[m/s\].*<= 0.5 m/s"):
        check_limits(fast, arm, 10.0)


def test_violation_between_knots_and_margin(arm: pa.Robot) -> None:
    # a short overshoot only at the knot t = 3 s, between grid points: found because knots are sampled too
    w = Waypoints([0.0, 3.0, 6.0], [[0.0, 0.1, 0.0], [1.5001, 0.1, 0.0], [0.0, 0.1, 0.0]])
    with pytest.raises(ConfigError, match=r"t = 3 s: joint 'shoulder' position \[rad\]: got 1.5001"):
        check_limits(w, arm, 6.0, step=0.7)
    ok = Segments([0.0, 0.1, 0.0], [([1.2, 0.2, 0.0], 2.0)])
    check_limits(ok, arm, 3.0)
    with pytest.raises(ConfigError, match=r"joint 'shoulder'.*less a margin of 0.5"):
        check_limits(ok, arm, 3.0, margin=0.5)  # the range becomes [-0.75, 0.75]


def test_check_limits_arguments(arm: pa.Robot) -> None:
    with pytest.raises(ConfigError, match=r"3 joints"):
        check_limits(Sinusoid(2), arm, 1.0)
    with pytest.raises(ConfigError, match=r"margin"):
        check_limits(inside(), arm, 1.0, margin=1.0)
    with pytest.raises(ConfigError, match=r"duration"):
        check_limits(inside(), arm, 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fourier_within_limits(arm: pa.Robot, seed: int) -> None:
    f = Fourier.within_limits(arm, base_frequency=0.2, harmonics=4, fraction=0.9, seed=seed)
    assert f.period == 5.0
    assert f.harmonics == 4
    q, v, _ = f.evaluate_many(np.linspace(0.0, f.period, 20001))
    np.testing.assert_allclose(f.offset[:2], [0.0, 0.15])  # the middle of each range
    assert np.abs(q[:, 0]).max() <= 0.9 * 1.5
    assert np.abs(v[:, 0]).max() <= 0.9 * 2.0
    assert np.abs(q[:, 1] - 0.15).max() <= 0.9 * 0.15
    assert np.abs(v[:, 1]).max() <= 0.9 * 0.5
    assert np.abs(q[:, 2]).max() <= 0.9 * np.pi * 2  # the continuous wrist is ±2π in pinocchio
    check_limits(f, arm, 2 * f.period, margin=0.1 - 1e-9)
    # it uses its room: the analytic bound is reached to within a factor of 2 on at least one limit
    dq, dv = f.bounds()
    tight = np.maximum(dq[:2] / np.array([1.35, 0.135]), dv[:2] / np.array([1.8, 0.45]))
    np.testing.assert_allclose(tight, 1.0, rtol=1e-12)
    assert (np.abs(v[:, :2]).max(0) > 0.5 * np.array([1.8, 0.45])).any()


def test_fourier_different_seeds_differ(arm: pa.Robot) -> None:
    a = Fourier.within_limits(arm, seed=0).evaluate(1.0)[0]
    b = Fourier.within_limits(arm, seed=1).evaluate(1.0)[0]
    assert np.abs(a - b).max() > 1e-3
    with pytest.raises(ConfigError, match=r"fraction"):
        Fourier.within_limits(arm, fraction=1.5)
    with pytest.raises(ConfigError, match=r"harmonics"):
        Fourier.within_limits(arm, harmonics=0)


def test_fourier_formula() -> None:
    a = np.array([[0.3, -0.2]])
    b = np.array([[0.1, 0.4]])
    f = Fourier(0.5, a, b, 0.2)
    w = np.pi
    t = 0.37
    q = 0.2 + sum(a[0, k] / (w * (k + 1)) * np.sin(w * (k + 1) * t)
                  - b[0, k] / (w * (k + 1)) * np.cos(w * (k + 1) * t) for k in range(2))
    v = sum(a[0, k] * np.cos(w * (k + 1) * t) + b[0, k] * np.sin(w * (k + 1) * t) for k in range(2))
    np.testing.assert_allclose(f.evaluate(t)[0], [q], rtol=1e-14)
    np.testing.assert_allclose(f.evaluate(t)[1], [v], rtol=1e-14)


class _Blips(Reference):
    """Still at q = (0, 0.1, 0) except within 10 µs of the given instants [s], where the shoulder is at 1.6 rad;
    the knots are the instants, or those given."""

    def __init__(self, blips: list[float], knots: list[float] | None = None) -> None:
        self.n, self.blips = 3, np.asarray(blips)
        self._knots = self.blips if knots is None else np.asarray(knots)

    def knots(self) -> FloatArray:
        return self._knots

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        q, v, a = self.evaluate_many(np.array([t]))
        return q[0], v[0], a[0]

    def evaluate_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        q = np.tile([0.0, 0.1, 0.0], (t.size, 1))
        q[(np.abs(t[:, None] - self.blips[None, :]) < 1e-5).any(axis=1), 0] = 1.6
        return q, np.zeros_like(q), np.zeros_like(q)


def test_a_long_check_finds_the_first_violation_past_its_first_chunk_and_refuses_an_endless_one(
    arm: pa.Robot,
) -> None:
    # 400 s at 1 ms is four chunks of samples: blips at 250.0004 s (off the grid, in the third chunk) and at
    # 390.0004 s; the earlier is named, so each chunk is checked with its own knots, in time order
    with pytest.raises(ConfigError, match=r"t = 250 s: joint 'shoulder' position \[rad\]: got 1.6"):
        check_limits(_Blips([390.0004, 250.0004]), arm, 400.0)
    with pytest.raises(ConfigError, match=r"t = 400 s"):  # the very end, exactly on the last sample
        check_limits(_Blips([400.0]), arm, 400.0)
    check_limits(_Blips([400.0001]), arm, 400.0)  # after the end: not checked
    # a grid sample at 150 s (second chunk) comes before the knot at 250.0004 s: the knots stay in their chunks
    with pytest.raises(ConfigError, match=r"t = 150 s"):
        check_limits(_Blips([150.0, 250.0004], knots=[250.0004]), arm, 400.0)
    with pytest.raises(ConfigError, match=r"limit check duration.*at most 100000 s sampled every 0.001 s"):
        check_limits(inside(), arm, 1e300)
