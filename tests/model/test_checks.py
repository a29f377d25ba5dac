"""A Pinocchio model built in code is checked as a file's would be (``Robot(model, name=...)``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest

import piecewise_adaptive as pa


def _two_hinges(first: pin.JointModel | None = None) -> pin.Model:
    """Two hinges of our own, each turning a 1 kg box: a physical arm, limits left at Pinocchio's "none"."""
    model = pin.Model()
    shoulder = model.addJoint(0, first or pin.JointModelRZ(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(shoulder, pin.Inertia.FromBox(1.0, 0.3, 0.05, 0.05), pin.SE3.Identity())
    elbow = model.addJoint(shoulder, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])), "elbow")
    model.appendBodyToJoint(elbow, pin.Inertia.FromBox(1.0, 0.3, 0.05, 0.05), pin.SE3.Identity())
    return model


def test_a_physical_model_from_code_loads_with_its_open_limits_as_inf() -> None:
    robot = pa.Robot(_two_hinges(), name="coded")
    assert robot.nv == 2
    assert np.isinf(robot.model.lowerPositionLimit).all()
    assert np.isinf(robot.effort_limit).all()
    assert robot.file is None


def _set(key: str, value: object) -> Callable[[pin.Model], None]:
    def change(model: pin.Model) -> None:
        values = np.array(getattr(model, key), dtype=float)
        values[1] = value  # type: ignore[call-overload]
        setattr(model, key, values)
    return change


def _inertia(mass: float, lever: list[float], moments: list[float]) -> Callable[[pin.Model], None]:
    def change(model: pin.Model) -> None:
        model.inertias[2] = pin.Inertia(mass, np.array(lever), np.diag(moments))
    return change


@pytest.mark.parametrize(("change", "message"), [
    (_inertia(-1.0, [0, 0, 0], [0.01, 0.01, 0.01]), "the body of joint 'elbow' has mass -1 kg"),
    (_inertia(1.0, [0, 0, np.nan], [0.01, 0.01, 0.01]), "the body of joint 'elbow' has its centre of mass at"),
    (_inertia(1.0, [0, 0, 0], [0.01, 0.01, 0.05]), "the body of joint 'elbow': principal moments .* triangle"),
    (_set("damping", -0.5), "joint 'elbow' has damping -0.5 N·m·s/rad"),
    (_set("friction", np.inf), "joint 'elbow' has friction inf N·m"),
    (_set("armature", np.nan), "joint 'elbow' has armature nan kg·m²"),
    (_set("effortLimit", -2.0), "joint 'elbow' has effortLimit -2 N·m"),
    (_set("lowerPositionLimit", 1.0), "joint 'elbow' has the range \\[1, inf\\]"),
], ids=["mass", "com", "inertia", "damping", "friction", "armature", "effort", "range"])
def test_a_model_from_code_is_refused_by_joint_or_body(change: Callable[[pin.Model], None], message: str) -> None:
    model = _two_hinges()
    change(model)
    if "range" in message:
        model.upperPositionLimit = np.array([np.inf, 0.5])
        message = "joint 'elbow' has the range \\[1, 0.5\\]"
    with pytest.raises(pa.RobotLoadError, match=message):
        pa.Robot(model, name="coded")
    pa.Robot(model, name="coded", check=False)  # the user who knows


@pytest.mark.parametrize("joint", [pin.JointModelSphericalZYX(), pin.JointModelFreeFlyer(), pin.JointModelRUBZ()],
                         ids=["SphericalZYX", "FreeFlyer", "RUBZ"])
def test_joints_other_than_one_axis_are_refused_by_name(joint: pin.JointModel) -> None:
    kind = str(joint.shortname()).removeprefix("JointModel")
    with pytest.raises(pa.RobotLoadError, match=f"joint 'shoulder' is a {kind} joint: only revolute and prismatic "
                                                "joints of one degree of freedom"):
        pa.Robot(_two_hinges(joint), name="coded")


@pytest.mark.parametrize("joint", [pin.JointModelUniversal(np.array([1.0, 0, 0]), np.array([0, 1.0, 0])),
                                   pin.JointModelTranslation()], ids=["Universal", "Translation"])
def test_a_joint_of_several_degrees_of_freedom_is_refused_by_name_even_unchecked(joint: pin.JointModel) -> None:
    """``check=False`` skips the physical checks, not the layout's one degree of freedom per joint (it loaded, then
    failed in make_controller with a ShapeError that named no joint)."""
    kind = str(joint.shortname()).removeprefix("JointModel")
    with pytest.raises(pa.ConfigError, match=f"joint 'shoulder' of robot 'coded'.*a {kind} joint of "
                                             f"{joint.nv} degrees of freedom.*one degree of freedom each"):
        pa.Robot(_two_hinges(joint), name="coded", check=False)


def test_a_model_whose_mass_matrix_is_singular_is_refused() -> None:
    model = _two_hinges()
    model.inertias[2] = pin.Inertia(1.0, np.zeros(3), np.diag([0.0, 0.0, 0.0]))
    model.inertias[1] = pin.Inertia(0.0, np.zeros(3), np.zeros((3, 3)))
    model.jointPlacements[2] = pin.SE3.Identity()  # the elbow's box at the shoulder's axis: the shoulder moves no mass
    with pytest.raises(pa.RobotLoadError, match="joint 'shoulder' moves no mass"):
        pa.Robot(model, name="coded")
