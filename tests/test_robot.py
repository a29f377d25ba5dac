"""Robot: the regressor identity W θ = τ for every bundled arm, payloads, link overrides, bad input."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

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


def test_with_parameters_round_trips(ur5: pa.Robot, rng: np.random.Generator) -> None:
    theta = ur5.parameters() * rng.uniform(0.5, 1.5, ur5.n_parameters)
    assert np.allclose(ur5.with_parameters(theta).parameters(), theta, atol=1e-12)


def test_payload_gravity_torque_is_jacobian_transpose_of_its_weight(ur5: pa.Robot, rng: np.random.Generator) -> None:
    mass, com = 3.0, np.array([0.0, 0.0, 0.12])
    carrying = ur5.with_payload(mass, com, [0.005, 0.005, 0.005], frame="tool0")
    fid = ur5.model.getFrameId("tool0")
    zero = np.zeros(ur5.nv)
    for q in rng.uniform(-np.pi, np.pi, (10, ur5.nv)):
        delta = carrying.inverse_dynamics(q, zero, zero) - ur5.inverse_dynamics(q, zero, zero)
        pin.framesForwardKinematics(ur5.model, ur5.data, q)
        jac = pin.computeFrameJacobian(ur5.model, ur5.data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        r = ur5.data.oMf[fid].rotation @ com
        j_point = jac[:3] - pin.skew(r) @ jac[3:]
        assert np.allclose(delta, -j_point.T @ (mass * ur5.gravity), atol=1e-9)
    assert carrying.parameters()[50] == pytest.approx(ur5.parameters()[50] + mass)  # wrist_3_link.m


def test_payload_default_frame_is_last_joint_body(ur5: pa.Robot) -> None:
    a = ur5.with_payload(1.0, [0.0, 0.0, 0.1])
    b = ur5.with_payload(1.0, [0.0, 0.0, 0.1], frame="wrist_3_link")
    assert np.array_equal(a.parameters(), b.parameters())
    assert not np.array_equal(a.parameters(), ur5.parameters())


def _edited_urdf(robot: pa.Robot, link: str, mass: float, com: list[float], inertia: list[float], tmp: Path) -> Path:
    assert robot.urdf_xml is not None
    root = ET.fromstring(robot.urdf_xml)  # noqa: S314 (our own bundled files)
    element = next(e for e in root.iter("link") if e.get("name") == link)
    inertial = element.find("inertial")
    assert inertial is not None
    origin = inertial.find("origin")
    assert origin is not None
    origin.set("xyz", " ".join(map(str, com)))
    origin.set("rpy", "0 0 0")
    mass_el = inertial.find("mass")
    assert mass_el is not None
    mass_el.set("value", str(mass))
    ixx, iyy, izz = inertia
    inertia_el = inertial.find("inertia")
    assert inertia_el is not None
    for key, val in {"ixx": ixx, "iyy": iyy, "izz": izz, "ixy": 0, "ixz": 0, "iyz": 0}.items():
        inertia_el.set(key, str(val))
    path = tmp / f"{robot.name}_{link}.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


@pytest.mark.parametrize(
    ("name", "link"),
    [("two_link", "link2"), ("panda", "panda_link7"), ("panda", "panda_hand"), ("ur5", "upper_arm_link")],
)
def test_with_link_inertia_equals_an_edited_urdf(name: str, link: str, tmp_path: Path) -> None:
    robot = pa.Robot.from_example(name)
    mass, com, inertia = 2.5, [0.05, -0.02, 0.3], [0.02, 0.03, 0.04]
    expected = pa.Robot.from_urdf(_edited_urdf(robot, link, mass, com, inertia, tmp_path)).parameters()
    got = robot.with_link_inertia(link, mass, com, np.diag(inertia)).parameters()
    assert np.allclose(got, expected, atol=1e-12)
    # a second override of the same link still composes correctly
    again = robot.with_link_inertia(link, 1.0, [0, 0, 0], [0.1, 0.1, 0.1]).with_link_inertia(link, mass, com, inertia)
    assert np.allclose(again.parameters(), expected, atol=1e-12)


def test_continuous_joints_load_as_angles() -> None:
    kinova = pa.Robot.from_example("kinova")
    assert kinova.model.nq == kinova.nv == 6


def test_parameter_names_follow_layout(ur5: pa.Robot) -> None:
    names = ur5.parameter_names()
    assert len(names) == ur5.n_parameters
    assert names[0] == "shoulder_link.m"
    assert names[ur5.layout.armature.start] == "shoulder_pan_joint.armature"
    friction = pa.Robot.from_example("ur5", friction=True)
    assert friction.parameter_names()[-1] == "wrist_3_joint.coulomb"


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


def test_payload_frame_must_exist(ur5: pa.Robot) -> None:
    with pytest.raises(pa.UnknownNameError, match="tool0") as info:
        ur5.with_payload(1.0, [0, 0, 0], frame="gripper")
    assert "gripper" in str(info.value)


@pytest.mark.parametrize("mass", [-1.0, float("nan"), "heavy"])
def test_payload_mass_must_be_a_nonnegative_number(ur5: pa.Robot, mass: object) -> None:
    with pytest.raises(pa.ConfigError, match="payload mass"):
        ur5.with_payload(mass, [0, 0, 0])  # type: ignore[arg-type]


def test_link_override_checks(ur5: pa.Robot) -> None:
    with pytest.raises(pa.UnknownNameError, match="forearm_link"):
        ur5.with_link_inertia("forearm", 1.0, [0, 0, 0], [0.1, 0.1, 0.1])
    with pytest.raises(pa.ConfigError, match="mass"):
        ur5.with_link_inertia("forearm_link", -2.0, [0, 0, 0], [0.1, 0.1, 0.1])
    with pytest.raises(pa.ConfigError, match="semi-definite"):
        ur5.with_link_inertia("forearm_link", 2.0, [0, 0, 0], [-0.1, 0.1, 0.1])


def test_wrong_shapes_and_non_finite_states(ur5: pa.Robot) -> None:
    with pytest.raises(pa.ShapeError, match=r"\(6,\)"):
        ur5.regressor(np.zeros(5), np.zeros(6), np.zeros(6))
    with pytest.raises(pa.ConfigError, match="finite"):
        ur5.inverse_dynamics(np.full(6, np.nan), np.zeros(6), np.zeros(6))
    with pytest.raises(pa.ShapeError):
        ur5.with_payload(1.0, [0.0, 0.0])
    with pytest.raises(pa.ShapeError):
        pa.Robot.from_example("ur5", gravity=[0.0, -9.81])
