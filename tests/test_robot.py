"""Robot: the regressor identity W θ = τ for every bundled arm, payloads, link overrides, bad input."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import Body, Tree, physical_inertia, trees
from hypothesis import given
from hypothesis import strategies as st

import piecewise_adaptive as pa


def _samples(rng: np.random.Generator, n: int, count: int = 100) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, size=(count, 3, n))


@pytest.mark.parametrize("name", pa.Robot.examples())
@pytest.mark.parametrize("friction", [False, True])
def test_regressor_equals_inverse_dynamics(name: str, friction: bool, rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example(name, friction=friction)
    theta = robot.parameters()
    worst = 0.0
    for q, v, a in _samples(rng, robot.nv):
        worst = max(worst, float(np.abs(robot.regressor(q, v, a) @ theta - robot.inverse_dynamics(q, v, a)).max()))
    assert worst < 1e-9


def test_talos_arm_armature_columns_matter(rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example("talos_arm")
    assert np.allclose(robot.model.armature[:6], 0.1)
    q, v, a = _samples(rng, robot.nv, 1)[0]
    bare = pin.computeJointTorqueRegressor(robot.model, robot.data, q, v, a)
    inertial = robot.parameters()[robot.layout.inertial]
    # Pinocchio's own regressor misses exactly armature ⊙ q̈; ours does not
    missing = robot.inverse_dynamics(q, v, a) - bare @ inertial
    assert np.allclose(missing, robot.model.armature * a, atol=1e-9)
    assert np.abs(missing).max() > 1e-3
    assert np.allclose(robot.regressor(q, v, a) @ robot.parameters(), robot.inverse_dynamics(q, v, a), atol=1e-9)


@pytest.mark.parametrize("name", ["ur5", "talos_arm", "z1"])
def test_forward_dynamics_inverts_inverse_dynamics(name: str, rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example(name, friction=True)
    for q, v, a in _samples(rng, robot.nv, 20):
        tau = robot.inverse_dynamics(q, v, a)
        assert np.allclose(robot.forward_dynamics(q, v, tau), a, atol=1e-9)


def test_mass_matrix_is_symmetric_and_matches_regressor(ur5: pa.Robot, rng: np.random.Generator) -> None:
    q, _, a = _samples(rng, ur5.nv, 1)[0]
    d = ur5.mass_matrix(q)
    assert np.array_equal(d, d.T)
    zero = np.zeros(ur5.nv)
    theta = ur5.parameters()
    # W(q, 0, a) θ − W(q, 0, 0) θ = D(q) a
    lhs = ur5.regressor(q, zero, a) @ theta - ur5.regressor(q, zero, zero) @ theta
    assert np.allclose(lhs, d @ a, atol=1e-9)












def test_continuous_joints_load_as_angles() -> None:
    kinova = pa.Robot.from_example("kinova")
    assert kinova.model.nq == kinova.nv == 6




# ---------------------------------------------------------------------- bad input
def test_unknown_example_lists_valid_names() -> None:
    with pytest.raises(pa.UnknownNameError, match="ur5") as info:
        pa.Robot.from_example("ur7")
    assert "ur7" in str(info.value)
    assert "talos_arm" in info.value.choices


def test_urdf_that_does_not_parse(tmp_path: Path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(pa.RobotLoadError, match=r"bad\.urdf"):
        pa.Robot.from_urdf(bad)
    with pytest.raises(pa.RobotLoadError, match="no such file"):
        pa.Robot.from_urdf(tmp_path / "missing.urdf")








def test_wrong_shapes_and_non_finite_states(ur5: pa.Robot) -> None:
    with pytest.raises(pa.ShapeError, match=r"\(6,\)"):
        ur5.regressor(np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(pa.ConfigError, match="finite"):
        ur5.inverse_dynamics(np.full(6, np.nan), np.zeros(6), np.zeros(6))
    with pytest.raises(pa.ShapeError):
        ur5.with_payload(1.0, [0.0, 0.0])
    with pytest.raises(pa.ShapeError):
        pa.Robot.from_example("ur5", gravity=[0.0, -9.81])


# ---------------------------------------------------------------- properties on random arms (Hypothesis)
def _state(draw: st.DrawFn, robot: pa.Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """q inside the limits (a continuous joint anywhere), and v, v_r, a_r."""
    low = np.where(np.isfinite(robot.model.lowerPositionLimit), robot.model.lowerPositionLimit, -np.pi)
    high = np.where(np.isfinite(robot.model.upperPositionLimit), robot.model.upperPositionLimit, np.pi)
    n = robot.nv
    unit = st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n)
    q = low + np.array(draw(unit)) * (high - low)
    speeds = [np.array(draw(st.lists(st.floats(-3.0, 3.0), min_size=n, max_size=n))) for _ in range(3)]
    return q, *speeds  # type: ignore[return-value]


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to 1e-9, relative to the size of the torques (1 N·m at least)."""
    return bool(np.abs(a - b).max() <= 1e-9 * max(1.0, float(np.abs(b).max())))


@given(tree=trees(), data=st.data())
def test_regressor_equals_rnea_on_random_arms(tree: Tree, data: st.DataObject) -> None:
    robot = pa.Robot.from_urdf_text(tree.urdf())
    assert robot.nv == len(tree.moving)
    q, v, _, a = _state(data.draw, robot)
    theta = robot.parameters()
    assert _close(robot.regressor(q, v, a) @ theta, robot.inverse_dynamics(q, v, a)), tree.urdf()
    assert _close(robot.inverse_dynamics(q, v, a), np.asarray(pin.rnea(robot.model, robot.data, q, v, a)))


@given(tree=trees(), data=st.data())
def test_slotine_li_regressor_on_random_arms(tree: Tree, data: st.DataObject) -> None:
    robot = pa.Robot.from_urdf_text(tree.urdf())
    q, v, v_r, a_r = _state(data.draw, robot)
    theta = robot.parameters()
    # Y(q, v, v, a) = W(q, v, a)
    assert np.abs(robot.slotine_li_regressor(q, v, v, a_r) - robot.regressor(q, v, a_r)).max() <= 1e-9 * max(
        1.0, float(np.abs(robot.regressor(q, v, a_r)).max())), tree.urdf()
    # Y θ = D a_r + C(q, v) v_r + g, with Pinocchio's own D, Christoffel C and g
    model, data_ = robot.model, robot.model.createData()
    d = np.triu(pin.crba(model, data_, q))
    d = d + np.triu(d, 1).T
    c = pin.computeCoriolisMatrix(model, data_, q, v)
    g = pin.computeGeneralizedGravity(model, data_, q)
    assert _close(robot.slotine_li_regressor(q, v, v_r, a_r) @ theta, d @ a_r + c @ v_r + g), tree.urdf()


@given(tree=trees(), data=st.data())
def test_a_payload_equals_the_same_body_written_in_the_urdf(tree: Tree, data: st.DataObject) -> None:
    robot = pa.Robot.from_urdf_text(tree.urdf())
    # any link that moves: a joint's own body or a link fixed to one
    moving = {b.name for b in tree.moving}
    for b in tree.bodies:
        if b.parent in moving:
            moving.add(b.name)
    frame = data.draw(st.sampled_from(sorted(moving)))
    mass = data.draw(st.floats(0.0, 4.0))
    com = tuple(data.draw(st.floats(-0.3, 0.3)) for _ in range(3))
    moments = tuple(data.draw(st.floats(0.0, 0.02)) for _ in range(3))
    inertia = physical_inertia(moments, tuple(data.draw(st.floats(-3.1, 3.1)) for _ in range(3)))  # type: ignore[arg-type]
    carrying = robot.with_payload(mass, com, inertia, frame=frame)
    six = [float(inertia[i, j]) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))]
    body = (f'<link name="payload"><inertial><origin xyz="0 0 0"/><mass value="{mass!r}"/><inertia ixx="{six[0]!r}" '
            f'ixy="{six[1]!r}" ixz="{six[2]!r}" iyy="{six[3]!r}" iyz="{six[4]!r}" izz="{six[5]!r}"/></inertial></link>'
            f'<joint name="payload_joint" type="fixed"><parent link="{frame}"/><child link="payload"/>'
            f'<origin xyz="{com[0]!r} {com[1]!r} {com[2]!r}"/></joint>')
    written = pa.Robot.from_urdf_text(tree.urdf(extra=body))
    scale = max(1.0, float(np.abs(written.parameters()).max()))
    assert np.abs(carrying.parameters() - written.parameters()).max() <= 1e-9 * scale, (frame, tree.urdf(body))
    q, v, _, a = _state(data.draw, robot)
    assert _close(carrying.inverse_dynamics(q, v, a), written.inverse_dynamics(q, v, a))


@given(tree=trees(), data=st.data())
def test_a_link_override_equals_the_edited_urdf(tree: Tree, data: st.DataObject) -> None:
    robot = pa.Robot.from_urdf_text(tree.urdf())
    moving = {b.name for b in tree.moving}
    for b in tree.bodies:
        if b.parent in moving:
            moving.add(b.name)
    name = data.draw(st.sampled_from(sorted(moving)))
    link = next(b for b in tree.bodies if b.name == name)
    mass = data.draw(st.floats(0.1, 4.0))
    com = tuple(data.draw(st.floats(-0.3, 0.3)) for _ in range(3))
    inertia = physical_inertia(tuple(data.draw(st.floats(1e-3, 0.02)) for _ in range(3)),  # type: ignore[arg-type]
                               tuple(data.draw(st.floats(-3.1, 3.1)) for _ in range(3)))  # type: ignore[arg-type]
    edited = dataclasses.replace(link, mass=mass, com=com, inertia=tuple(  # type: ignore[arg-type]
        float(inertia[i, j]) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
    ours = robot.with_link_inertia(link.name, mass, com, inertia)
    written = pa.Robot.from_urdf_text(tree.urdf(replace={link.name: edited}))
    scale = max(1.0, float(np.abs(written.parameters()).max()))
    assert np.abs(ours.parameters() - written.parameters()).max() <= 1e-9 * scale, (link.name, tree.urdf())


def test_a_payload_on_the_base_is_refused() -> None:
    robot = pa.Robot.from_urdf_text(Tree((Body("link0", "base", "revolute", (0.0, 0.0, 1.0), (0.0, 0.0, 0.1),
                                               (0.0, 0.0, 0.0), 1.0, (0.0, 0.0, 0.1),
                                               (0.01, 0.0, 0.0, 0.01, 0.0, 0.01)),)).urdf())
    with pytest.raises(pa.ConfigError, match="moves with a joint"):
        robot.with_payload(1.0, [0.0, 0.0, 0.0], frame="base")
