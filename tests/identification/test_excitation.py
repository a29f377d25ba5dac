"""Exciting trajectories: far better conditioned than their random start, inside every limit at every t, the same for
the same seed; bad inputs refused by name (a three-joint arm of our own, the UR5 and the Panda)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.identification import Excitation, exciting_trajectory
from piecewise_adaptive.reference import check_limits

#: base yaw, shoulder pitch, then a slide along the arm: rods with their centre of mass off the axes
ARM = """<robot name="yaw_pitch_slide">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="l1"><inertial><origin xyz="0.02 0 0.1"/><mass value="3"/>
    <inertia ixx="0.02" iyy="0.025" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0 0.01 0.2"/><mass value="2"/>
    <inertia ixx="0.03" iyy="0.03" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0 0 0.05"/><mass value="1"/>
    <inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="100" velocity="2"/></joint>
  <joint name="pitch" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="100" velocity="2"/></joint>
  <joint name="slide" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 0 1"/><limit lower="-0.15" upper="0.15" effort="200" velocity="0.5"/></joint>
</robot>"""


@pytest.fixture(scope="module")
def arm() -> pa.Robot:
    return pa.Robot.from_urdf_text(ARM, name="yaw_pitch_slide", friction=True)


def stacked_condition(robot: pa.Robot, found: Excitation) -> float:
    """cond of the stacked base regressor at the optimiser's samples, columns scaled to unit norm, from
    ``robot.regressor`` itself."""
    t = (np.arange(found.samples) + 0.5) * found.reference.period / found.samples
    q, v, a = found.reference.evaluate_many(t)
    w = np.vstack([robot.regressor(q[s], v[s], a[s]) for s in range(len(t))])
    base = w[:, list(found.base_columns)]
    return float(np.linalg.cond(base / np.linalg.norm(base, axis=0)))


def assert_inside(found: Excitation, robot: pa.Robot) -> None:
    """Every limit used holds on a dense grid of two periods (not the optimiser's samples), and it starts at rest."""
    t = np.linspace(0.0, 2.0 * found.reference.period, 40_001)
    q, v, a = found.reference.evaluate_many(t)
    assert np.all(q >= found.q_lower)
    assert np.all(q <= found.q_upper)
    assert np.all(np.abs(v) <= found.v_limit)
    assert np.all(np.abs(a) <= found.a_limit)
    check_limits(found.reference, robot, 2.0 * found.reference.period, step=1e-3)  # and the URDF's own
    _, v0, a0 = found.reference.evaluate(0.0)
    np.testing.assert_allclose(np.concatenate([v0, a0]), 0.0, atol=1e-12)


def test_own_arm_better_conditioned_and_inside_the_limits(arm: pa.Robot) -> None:
    found = exciting_trajectory(arm, period=4.0, harmonics=3, max_iterations=40)
    # measured: 75.1 → 13.8 (yaw, pitch, slide with friction: 19 base columns of 39)
    assert found.condition < 0.5 * found.initial_condition
    assert found.condition == pytest.approx(stacked_condition(arm, found), rel=1e-9)
    t = (np.arange(found.samples) + 0.5) * 4.0 / found.samples
    q, v, a = found.reference.evaluate_many(t)
    w = np.vstack([arm.regressor(q[s], v[s], a[s]) for s in range(len(t))])
    norms = np.linalg.norm(w, axis=0)
    nonzero = norms > 1e-9 * norms.max()  # the others are rounding noise (l2.mc_y: 1e-15)
    rank = np.linalg.matrix_rank(w[:, nonzero] / norms[nonzero])
    assert len(found.base_columns) == rank == np.linalg.matrix_rank(w[:, list(found.base_columns)])
    assert_inside(found, arm)
    # the default limits: the URDF's less 10 %, and the default acceleration limit
    np.testing.assert_allclose(found.q_upper, [2.25, 1.35, 0.135])
    np.testing.assert_allclose(found.v_limit, [1.8, 1.8, 0.45])
    np.testing.assert_allclose(found.a_limit, 5.0)


def test_the_same_seed_gives_the_same_trajectory(arm: pa.Robot) -> None:
    one = exciting_trajectory(arm, period=4.0, harmonics=3, max_iterations=10, seed=3)
    two = exciting_trajectory(arm, period=4.0, harmonics=3, max_iterations=10, seed=3)
    other = exciting_trajectory(arm, period=4.0, harmonics=3, max_iterations=10, seed=4)
    np.testing.assert_array_equal(one.reference.a, two.reference.a)
    np.testing.assert_array_equal(one.reference.b, two.reference.b)
    assert one.condition == two.condition
    assert one.initial_condition == two.initial_condition
    assert not np.array_equal(one.reference.a, other.reference.a)


def test_given_limits_and_offset_hold(arm: pa.Robot) -> None:
    lower, upper = np.array([-0.5, -0.2, -0.05]), np.array([1.0, 0.6, 0.1])
    found = exciting_trajectory(arm, period=5.0, harmonics=4, q_limits=(lower, upper), v_limits=[1.0, 0.8, 0.1],
                                a_limits=[2.0, 2.0, 0.5], offset=[0.2, 0.1, 0.0], at_rest=False, max_iterations=20)
    np.testing.assert_array_equal(found.q_lower, lower)
    np.testing.assert_array_equal(found.reference.offset, [0.2, 0.1, 0.0])
    t = np.linspace(0.0, 5.0, 40_001)
    q, v, a = found.reference.evaluate_many(t)
    assert np.all(q >= lower)
    assert np.all(q <= upper)
    assert np.all(np.abs(v) <= [1.0, 0.8, 0.1])
    assert np.all(np.abs(a) <= [2.0, 2.0, 0.5])
    assert found.condition < found.initial_condition


@pytest.mark.parametrize(("kwargs", "what"), [
    ({"period": -1.0}, "period"),
    ({"period": 0.0}, "period"),
    ({"harmonics": 0}, "harmonics"),
    ({"harmonics": 1}, "harmonics"),  # at rest takes two
    ({"harmonics": 2.5}, "harmonics"),
    ({"samples": 5}, "samples"),
    ({"q_limits": ([-1.0, -1.0], [1.0, 1.0])}, "lower position limits"),
    ({"q_limits": ([-1.0, -1.0, -0.1], [1.0, -2.0, 0.1])}, "q_limits"),
    ({"q_limits": [-1.0, 1.0, 0.0]}, "q_limits"),
    ({"v_limits": [1.0, 1.0]}, "speed limits"),
    ({"v_limits": [1.0, -1.0, 1.0]}, "speed limits"),
    ({"a_limits": [1.0, 1.0, 1.0, 1.0]}, "acceleration limits"),
    ({"a_limits": np.inf}, "acceleration limits"),
    ({"offset": [0.0, 0.0]}, "offset"),
    ({"offset": [0.0, 3.0, 0.0]}, "offset"),
    ({"margin": 1.0}, "margin"),
    ({"seed": "zero"}, "seed"),
    ({"max_iterations": 0}, "max_iterations"),
])
def test_bad_inputs_are_refused_by_name(arm: pa.Robot, kwargs: dict[str, object], what: str) -> None:
    with pytest.raises(pa.ConfigError, match=what):
        exciting_trajectory(arm, **kwargs)  # type: ignore[arg-type]


def test_ur5(ur5: pa.Robot) -> None:
    found = exciting_trajectory(ur5, max_iterations=30)  # about 1 s; the default 100 iterations: 3.6, in about 2 s
    # measured: 15.7 → 3.9 (40 base columns of 66)
    assert len(found.base_columns) == 40
    assert found.condition < 0.4 * found.initial_condition
    assert found.condition == pytest.approx(stacked_condition(ur5, found), rel=1e-9)
    assert_inside(found, ur5)


@pytest.mark.slow
def test_panda_with_friction() -> None:
    panda = pa.Robot.from_example("panda", friction=True)
    begin = time.perf_counter()
    found = exciting_trajectory(panda)
    seconds = time.perf_counter() - begin
    print(f"panda (friction): {len(found.base_columns)} base columns of {panda.layout.size}, cond "
          f"{found.initial_condition:.3g} -> {found.condition:.3g} in {seconds:.2f} s, {found.iterations} iterations")
    assert found.condition < 0.6 * found.initial_condition
    assert_inside(found, panda)
