"""Modes on the arm's model: a payload is its weight through the Jacobian; a link override equals an edited URDF."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import piecewise_adaptive as pa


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


def test_payload_default_frame_is_the_tool_frame(ur5: pa.Robot) -> None:
    assert ur5.tool_frame == "tool0"
    a = ur5.with_payload(1.0, [0.0, 0.0, 0.1])
    b = ur5.with_payload(1.0, [0.0, 0.0, 0.1], frame="tool0")
    c = ur5.with_payload(1.0, [0.0, 0.0, 0.1], frame="wrist_3_link")
    assert np.array_equal(a.parameters(), b.parameters())
    assert not np.allclose(a.parameters(), c.parameters())  # tool0 sits 8 cm beyond wrist_3_link
    assert a.payloads[0].frame == "tool0"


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
    with pytest.raises(pa.ConfigError, match="positive semidefinite"):
        ur5.with_link_inertia("forearm_link", 2.0, [0, 0, 0], [-0.1, 0.1, 0.1])

