"""Loading a URDF: locked joints, the tool frame, prismatic units, and bad models refused at load by name,
on arms written here (not only the bundled ones)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.model import bundled as _examples


def _load(text: str, **kwargs: object) -> pa.Robot:
    return pa.Robot.from_urdf_text(text, name="own", **kwargs)  # type: ignore[arg-type]


def test_own_arm_loads_with_its_flange_and_units() -> None:
    arm = _load(arm_urdf(4, prismatic=(2,)))
    assert arm.nv == 4
    assert arm.tool_frame == "flange"
    assert arm.prismatic.tolist() == [False, False, True, False]
    assert [arm.joint_unit(j) for j in range(4)] == ["rad", "rad", "m", "rad"]
    assert arm.joint_unit(2, "effort") == "N"
    theta = arm.parameters()
    q, v, a = np.random.default_rng(1).uniform(-0.2, 0.2, (3, 4))
    assert np.allclose(arm.regressor(q, v, a) @ theta, arm.inverse_dynamics(q, v, a), atol=1e-10)


def test_without_a_flange_the_tool_frame_is_the_last_link() -> None:
    assert _load(arm_urdf(3, tool=False)).tool_frame == "link3"


def _fixed(name: str, parent: str) -> str:
    """A massless link ``name`` fixed to ``parent`` 5 cm further along z."""
    return (f'<link name="{name}"/><joint name="{name}_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="0 0 0.05"/></joint>')


@pytest.mark.parametrize("hint", ["tool", "TCP", "flange", "eef", "EE", "end_effector"])
def test_the_tool_frame_is_the_deepest_frame_of_the_last_link_a_hinted_name_first(hint: str) -> None:
    """Two links fixed to the last one at the same depth: the one whose name holds a hint (any case) wins over
    the one declared first; two without a hint: the first declared; a frame one level deeper wins over both."""
    same_depth = _fixed("camera", "link3") + _fixed(f"my_{hint}_link", "link3")
    assert _load(arm_urdf(3, tool=False, extra=same_depth)).tool_frame == f"my_{hint}_link"
    unhinted = _fixed("camera", "link3") + _fixed("light", "link3")
    assert _load(arm_urdf(3, tool=False, extra=unhinted)).tool_frame == "camera"
    deeper = same_depth + _fixed("mount", "camera") + _fixed("gadget", "mount")
    assert _load(arm_urdf(3, tool=False, extra=deeper)).tool_frame == "gadget"


def test_a_continuous_joint_turns_two_turns_each_way_and_keeps_its_effort_and_speed() -> None:
    """A continuous joint becomes revolute with limits ±2π [rad] (one angle per joint), its <limit>'s effort and
    velocity kept, and without a <limit> both are 0 (open here), as urdfdom reads a continuous joint."""
    text = arm_urdf(3, joint_type={1: "continuous"})
    joint2 = next(line for line in text.splitlines() if 'name="joint2" type="continuous"' in line)
    bare = text.replace(joint2, joint2.replace('<limit lower="-3.0" upper="3.0" effort="150" velocity="3"/>', ""))
    assert "<limit" not in bare.split('name="joint2"')[1].split("</joint>")[0]
    for urdf, effort, velocity in [(text, 150.0, 3.0), (bare, 0.0, 0.0)]:
        model = _load(urdf).model
        assert model.lowerPositionLimit[1] == -2 * np.pi
        assert model.upperPositionLimit[1] == 2 * np.pi
        assert (model.effortLimit[1], model.velocityLimit[1]) == (effort, velocity)
        assert (model.lowerPositionLimit[0], model.upperPositionLimit[0]) == (-3.0, 3.0)  # a revolute one is kept


@pytest.mark.parametrize("position", [0.0, 0.7, -1.3])
def test_locking_equals_pinocchios_reduced_model(position: float) -> None:
    text = arm_urdf(4, prismatic=(3,))
    full = _load(text)
    locked = _load(text, locked_joints={"joint2": position, "joint4": 0.05})
    assert locked.nv == 2
    assert locked.locked_joints == {"joint2": position, "joint4": 0.05}
    q_full = np.zeros(4)
    q_full[1], q_full[3] = position, 0.05
    reduced = pin.buildReducedModel(full.model, [2, 4], q_full)
    data = reduced.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, a = rng.uniform(-1.0, 1.0, (3, 2))
        assert np.allclose(locked.inverse_dynamics(q, v, a), pin.rnea(reduced, data, q, v, a), atol=1e-10)


def test_bundled_grippers_are_locked_and_the_payload_never_goes_on_a_finger() -> None:
    panda = pa.Robot.from_example("panda")
    assert panda.nv == 7
    assert panda.locked_joints == {"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}
    assert panda.tool_frame == "panda_hand_tcp"
    for name in _examples.names():
        robot = pa.Robot.from_example(name)
        assert not any(word in robot.tool_frame for word in ("finger", "jaw")), (name, robot.tool_frame)
        assert robot.model.frames[robot.frame_index(robot.tool_frame)].parentJoint == robot.model.njoints - 1


def test_fingers_back_means_locking_the_mimic_one() -> None:
    with pytest.raises(pa.RobotLoadError, match="'panda_finger_joint2' mimics joint 'panda_finger_joint1'"):
        pa.Robot.from_example("panda", locked_joints={})
    nine = pa.Robot.from_example("panda", locked_joints={"panda_finger_joint2": 0.02})  # the advice, followed
    assert nine.nv == 8
    assert nine.prismatic.tolist()[-1]


MIMIC = ('<link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" '
         'iyz="0"/></inertial></link><joint name="finger_joint" type="prismatic"><parent link="link2"/>'
         '<child link="finger"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/>'
         '<mimic joint="joint2"/></joint>')


@pytest.mark.parametrize(
    ("text", "kwargs", "match"),
    [
        (arm_urdf(3, masses=(4.0, -1.0, 2.0)), {}, "link 'link2' has mass -1 kg: a mass must be >= 0"),
        (arm_urdf(3, link_inertia={0: '<inertia ixx="0.1" iyy="-0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>'}), {},
         "link 'link1': inertia has a negative principal moment"),
        (arm_urdf(3, link_inertia={1: '<inertia ixx="0.1" iyy="0.1" izz="0.5" ixy="0" ixz="0" iyz="0"/>'}), {},
         "link 'link2': principal moments .* violate the triangle inequality"),
        (arm_urdf(3, link_inertia={2: '<inertia ixx="0.1" iyy="0.1" izz="x" ixy="0" ixz="0" iyz="0"/>'}), {},
         "izz of link 'link3' is 'x', not a number"),
        (arm_urdf(3, joint_type={0: "floating"}), {}, "joint 'joint1' is of type 'floating'"),
        (arm_urdf(3, joint_type={1: "planar"}), {}, "joint 'joint2' is of type 'planar'"),
        (arm_urdf(3, extra=MIMIC), {}, "joint 'finger_joint' mimics joint 'joint2'.*lock it"),
        (arm_urdf(3, masses=(4.0, 3.0, 0.0), link_inertia={2: '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" '
                                                               'iyz="0"/>'}), {}, "joint 'joint3' moves no mass"),
        (arm_urdf(3), {"locked_joints": {"joint9": 0.0}}, "unknown joint to lock .* 'joint9'.*'joint1'"),
        (arm_urdf(3), {"locked_joints": {"joint1": 5.0}}, r"position of locked joint 'joint1': got 5.0, expected a "
                                                          r"value in \[-3, 3\]"),
        (arm_urdf(2), {"locked_joints": {"joint1": 0.0, "joint2": 0.0}}, "no moving joint is left"),
        ("<robot name='x'><link name='a'/>", {}, "not valid XML"),
        # urdfdom prints to stderr and raises "not a valid URDF model" for these, naming nothing
        (arm_urdf(3).replace('effort="150" ', "", 1), {}, "joint 'joint1': <limit> lacks effort"),
        (arm_urdf(3).replace(' velocity="3"', "", 2), {}, "joint 'joint1': <limit> lacks velocity"),
        (arm_urdf(3).replace('<limit lower="-3.0" upper="3.0" effort="150" velocity="3"/>', "", 1), {},
         r"joint 'joint1' \(revolute\) has no <limit>"),
        (arm_urdf(3, prismatic=(1,)).replace('lower="-0.2" ', "", 1), {}, "joint 'joint2': <limit> lacks lower"),
        (arm_urdf(3).replace('upper="3.0"', 'upper="x"', 1), {}, "joint 'joint1' limit upper is 'x', not a number"),
        (arm_urdf(3), {"tool_frame": "gripper"}, "unknown frame 'gripper'"),
    ],
)
def test_bad_models_are_refused_by_name(text: str, kwargs: dict[str, object], match: str) -> None:
    with pytest.raises((pa.RobotLoadError, pa.ConfigError, pa.UnknownNameError), match=match):
        _load(text, **kwargs)


def test_the_mimic_advice_is_right() -> None:
    assert _load(arm_urdf(3, extra=MIMIC), locked_joints={"finger_joint": 0.02}).nv == 3


def test_checks_can_be_skipped_explicitly() -> None:
    text = arm_urdf(3, link_inertia={1: '<inertia ixx="0.1" iyy="0.1" izz="0.5" ixy="0" ixz="0" iyz="0"/>'})
    assert _load(text, check=False).nv == 3


def test_negative_mass_never_reaches_a_run(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(3, masses=(4.0, 3.0, -2.0)))
    with pytest.raises(pa.RobotLoadError, match=f"cannot load robot from {path}: link 'link3' has mass -2"):
        pa.Robot.from_urdf(path)
    with pytest.raises(pa.RobotLoadError, match="no such file"):
        pa.Robot.from_urdf(tmp_path / "missing.urdf")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda r: r.with_payload(-1.0, [0, 0, 0]), "payload mass"),
        (lambda r: r.with_payload(1.0, [0, 0, 0], inertia=[0.1, 0.1, 0.5]), "triangle inequality"),
        (lambda r: r.with_payload(1.0, [0, 0], frame="flange"), r"payload com \[m\]: got an array of shape \(2,\)"),
        (lambda r: r.with_payload(1.0, [0, 0, 0], frame="base"), "a frame that moves with a joint"),
        (lambda r: r.with_link_inertia("link2", 1.0, [0, 0, 0], [0.1, -0.1, 0.1]), "negative principal moment"),
        (lambda r: r.with_link_inertia("link9", 1.0, [0, 0, 0], [0.1, 0.1, 0.1]), "unknown link 'link9'"),
    ],
)
def test_bad_payloads_and_link_inertias(call: object, match: str) -> None:
    arm = _load(arm_urdf(3))
    with pytest.raises(pa.PiecewiseAdaptiveError, match=match):
        call(arm)  # type: ignore[operator]


def _inertial(mass: float, com: str, ixx: float, iyy: float, izz: float, scale: float) -> str:
    return (f'<inertial><origin xyz="{com}"/><mass value="{mass * scale:.6g}"/><inertia ixx="{ixx * scale:.6g}" '
            f'iyy="{iyy * scale:.6g}" izz="{izz * scale:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _turn_and_reach(reach: tuple[float, float], scale: float = 1.0, arm_izz: float = 0.0) -> str:
    """A turntable (about z) carrying a slide (along x) whose links are rods along z (no inertia about z): the
    turntable moves mass only through the slide's reach, D[turn, turn] = m₂ d² + izz."""
    limit = 'effort="50" velocity="1"'
    return (f'<robot name="turn_and_reach"><link name="base"/>'
            f'<link name="arm">{_inertial(0.5, "0 0 0.1", 0.01, 0.01, arm_izz, scale)}</link>'
            f'<link name="slider">{_inertial(1.0, "0 0 0", 0.002, 0.002, 0.0, scale)}</link>'
            f'<joint name="turn" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>'
            f'<limit lower="-3" upper="3" {limit}/></joint>'
            f'<joint name="reach" type="prismatic"><parent link="arm"/><child link="slider"/><axis xyz="1 0 0"/>'
            f'<limit lower="{reach[0]}" upper="{reach[1]}" {limit}/></joint></robot>')


def _coaxial(scale: float = 1.0, spacer_izz: float | None = None) -> str:
    """A shoulder (about y), then a roll and a twist about the same z axis at the same point, with nothing (or only
    ``spacer_izz`` [kg·m²]) between them: the two move the hand in the same way, D(q) is singular at every q."""
    limit = '<limit lower="-2" upper="2" effort="10" velocity="2"/>'
    spacer = "" if spacer_izz is None else _inertial(1e-9, "0 0 0", spacer_izz, spacer_izz, spacer_izz, scale)
    return (f'<robot name="coaxial"><link name="base"/>'
            f'<link name="upper">{_inertial(3.0, "0 0 0.2", 0.04, 0.04, 0.003, scale)}</link>'
            f'<link name="spacer">{spacer}</link>'
            f'<link name="hand">{_inertial(1.0, "0.8 0 0", 0.002, 0.003, 0.004, scale)}</link>'
            f'<joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>'
            f'{limit}</joint>'
            f'<joint name="roll" type="revolute"><parent link="upper"/><child link="spacer"/>'
            f'<origin xyz="0 0 0.4"/><axis xyz="0 0 1"/>{limit}</joint>'
            f'<joint name="twist" type="revolute"><parent link="spacer"/><child link="hand"/><axis xyz="0 0 1"/>'
            f'{limit}</joint></robot>')


#: the checks compare D(q)'s entries and pivots with its own largest ones: their verdict must not depend on the
#: units' scale (a gram-sized arm and a heavy one are the same arm to them)
SCALES = (1e-9, 1e-3, 1.0, 1e3)


@pytest.mark.parametrize("scale", SCALES)
def test_the_mass_matrix_is_checked_where_the_arm_can_be(scale: float) -> None:
    """The slide's range [0.2, 0.5] m keeps its mass off the turntable's axis: D is regular everywhere the arm can
    be (D[turn, turn] ≥ 0.04 scale), although it is singular at q = 0 (it was refused for that, at the neutral
    configuration). A range that contains 0 is refused, naming the turntable, and so is a turntable whose own
    link has almost no inertia about z there (1e-13 of D's largest entry)."""
    assert _load(_turn_and_reach((0.2, 0.5), scale)).nv == 2
    for reach, izz in [((0.0, 0.5), 0.0), ((-0.5, 0.5), 0.0), ((0.0, 0.5), 1e-13)]:
        some = "no" if izz == 0.0 else "almost no"
        with pytest.raises(pa.RobotLoadError, match=rf"joint 'turn' moves {some} mass.*D\[turn, turn\] = .* kg·m², at "
                                                    r"most 1e-10 of D's largest diagonal entry"):
            _load(_turn_and_reach(reach, scale, arm_izz=izz))


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("spacer_izz", [None, 1e-13])
def test_two_joints_that_move_the_same_mass_are_refused_by_name(scale: float, spacer_izz: float | None) -> None:
    """Without a spacer, D's roll–twist block is exactly singular (Cholesky fails); with a spacer of 1e-13 kg·m²
    its smallest pivot is 3e-7 of the largest, below the 1e-5 allowed. Either way the message names one of the two
    coaxial joints (the smallest eigenvector's largest entry), never the shoulder, at the first configuration
    checked (the neutral one: a failed factorisation is a singular D, not a pass), and the arm with a spacer of
    real inertia loads."""
    with pytest.raises(pa.RobotLoadError,
                       match=r"D\(q\) is singular at q = \[0.0, 0.0, 0.0\] \(near joint '(roll|twist)'\)"):
        _load(_coaxial(scale, spacer_izz))
    assert _load(_coaxial(scale, 1e-3)).nv == 3


def _link(name: str, mass: float, com: str) -> str:
    return (f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
            f'<inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _joint(name: str, kind: str, parent: str, child: str, origin: str, inner: str = "") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin {origin}/>{inner}</joint>')


_EFFORT = 'effort="50" velocity="2"'
#: what a locked joint loses besides its limit and axis
_EXTRAS = ('<dynamics damping="0.1" friction="0.2"/><calibration rising="0.1"/>'
           '<safety_controller soft_lower_limit="-1" soft_upper_limit="1" k_velocity="10"/>')
#: a branched arm (j0 on a side branch) whose main chain has a revolute joint with a tilted origin and an
#: unnormalised axis (j2), a tilted slide along an unnormalised axis (j3) and a continuous joint with no <axis>
#: (the URDF default, x) and a written range it does not have (j4); Pinocchio orders the children by joint name
BRANCHED = "".join([
    '<robot name="branched">', _link("base", 5, "0 0 0"), _link("link1", 3, "0 0 0.15"),
    _link("link2", 2, "0.1 0 0.1"), _link("link3", 1.5, "0 0.05 0.1"), _link("link4", 1, "0 0 0.05"),
    _link("link5", 0.5, "0.02 0 0.04"), _link("side", 0.8, "0 0.1 0"), '<link name="tool"/>',
    _joint("j1", "revolute", "base", "link1", 'xyz="0 0 0.1"', f'<axis xyz="0 0 1"/><limit lower="-3" upper="3" '
                                                                  f'{_EFFORT}/>'),
    _joint("j0", "revolute", "link1", "side", 'xyz="0 0.1 0.2"', f'<axis xyz="1 0 0"/><limit lower="-2" upper="2" '
                                                                    f'{_EFFORT}/>'),
    _joint("j2", "revolute", "link1", "link2", 'xyz="0.05 0 0.3" rpy="0.3 -0.2 0.5"',
           f'<axis xyz="0 1 1"/><limit lower="-2" upper="2" {_EFFORT}/>{_EXTRAS}'),
    _joint("j3", "prismatic", "link2", "link3", 'xyz="0 0.1 0.4" rpy="-0.4 0.1 0.2"',
           f'<axis xyz="1 0 1"/><limit lower="-0.1" upper="0.3" {_EFFORT}/>{_EXTRAS}'),
    _joint("j4", "continuous", "link3", "link4", 'xyz="0 0 0.2" rpy="0.2 0.3 -0.1"',
           f'<limit lower="-1" upper="1" {_EFFORT}/>{_EXTRAS}'),
    _joint("j5", "revolute", "link4", "link5", 'xyz="0 0 0.1"', f'<axis xyz="0 1 0"/><limit lower="-2" upper="2" '
                                                                   f'{_EFFORT}/>'),
    _joint("tool_joint", "fixed", "link5", "tool", 'xyz="0 0 0.08" rpy="0 0.5 0"'),
    "</robot>"])


def _same_arm(ours: pin.Model, theirs: pin.Model, seed: int) -> float:
    """The largest difference of two models with the same joints: every frame's placement, D(q) and the inverse
    dynamics at random q, v, a [rad or m]."""
    assert list(ours.names) == list(theirs.names)
    assert [f.name for f in ours.frames] == [f.name for f in theirs.frames]
    d_ours, d_theirs = ours.createData(), theirs.createData()
    worst = 0.0
    for q, v, a in np.random.default_rng(seed).uniform(-1.0, 1.0, (5, 3, ours.nv)):
        pin.framesForwardKinematics(ours, d_ours, q)
        pin.framesForwardKinematics(theirs, d_theirs, q)
        for k in range(ours.nframes):
            worst = max(worst, float(np.abs(d_ours.oMf[k].homogeneous - d_theirs.oMf[k].homogeneous).max()))
        worst = max(worst, float(np.abs(pin.crba(ours, d_ours, q) - pin.crba(theirs, d_theirs, q)).max()),
                    float(np.abs(pin.rnea(ours, d_ours, q, v, a) - pin.rnea(theirs, d_theirs, q, v, a)).max()))
    return worst


def test_locking_tilted_joints_of_a_branched_arm_is_pinocchios_reduced_model() -> None:
    """Locking j2 at 0.7 rad, j3 at 0.05 m and the continuous j4 at 2 rad (outside the range written in its <limit>,
    which a continuous joint does not have) gives the model Pinocchio reduces from the full URDF: every frame, D(q)
    and the inverse dynamics agree (measured 7e-16; bound 1e-13). Each locked joint is written back as a fixed one
    with nothing but its parent, child and (moved) origin, and the tool is still the frame on the main chain."""
    locked = {"j2": 0.7, "j3": 0.05, "j4": 2.0}
    robot = _load(BRANCHED, locked_joints=locked)
    full = pin.buildModelFromXML(BRANCHED)
    q_full = pin.neutral(full)
    for name in ("j2", "j3"):
        q_full[full.joints[full.getJointId(name)].idx_q] = locked[name]
    i4 = full.joints[full.getJointId("j4")].idx_q
    q_full[i4:i4 + 2] = np.cos(2.0), np.sin(2.0)  # Pinocchio's continuous joint: (cos, sin)
    reduced = pin.buildReducedModel(full, [full.getJointId(name) for name in locked], q_full)
    assert list(robot.model.names) == ["universe", "j1", "j0", "j5"]
    assert _same_arm(robot.model, reduced, seed=4) < 1e-13
    assert robot.tool_frame == "tool"
    assert robot.urdf_xml is not None
    root = ET.fromstring(robot.urdf_xml)  # noqa: S314 (the text this library wrote)
    written = {j.get("name"): j for j in root.findall("joint")}
    for name in locked:
        assert written[name].get("type") == "fixed"
        assert [child.tag for child in written[name]] == ["parent", "child", "origin"], name


def test_an_axis_element_without_xyz_is_locked_about_x_as_no_axis_element() -> None:
    """URDF's default axis is x: a locked joint whose <axis/> has no xyz, or that has no <axis> at all, is held
    exactly as one with <axis xyz="1 0 0"/> (the same text is written back, so the same model: difference 0)."""
    text = arm_urdf(3)
    joint2 = next(line for line in text.splitlines() if 'name="joint2"' in line)
    explicit = _load(text.replace(joint2, joint2.replace('<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>')),
                     locked_joints={"joint2": 0.7})
    assert explicit.nv == 2
    for axis in ("<axis/>", ""):
        robot = _load(text.replace(joint2, joint2.replace('<axis xyz="0 1 0"/>', axis)), locked_joints={"joint2": 0.7})
        assert robot.urdf_xml == explicit.urdf_xml
        assert _same_arm(robot.model, explicit.model, seed=5) == 0.0


def test_only_moving_joints_can_be_locked_and_a_nameless_one_is_offered_as_such() -> None:
    """A fixed joint is no joint to lock: it is refused as unknown and not offered; a joint without a name is
    offered as '' (sorted first)."""
    with pytest.raises(pa.UnknownNameError) as error:
        _load(arm_urdf(3), locked_joints={"flange_joint": 0.0})
    assert str(error.value) == ("unknown joint to lock in URDF text of 'own' 'flange_joint'; valid choices: "
                                "'joint1', 'joint2', 'joint3'")
    nameless = ('<link name="extra"/><joint type="revolute"><parent link="link3"/><child link="extra"/>'
                '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    with pytest.raises(pa.UnknownNameError) as error:
        _load(arm_urdf(3, extra=nameless), locked_joints={"joint9": 0.0})
    assert error.value.choices == ["", "joint1", "joint2", "joint3"]


def test_the_urdf_text_is_kept_as_written_when_nothing_is_changed() -> None:
    """No continuous and no locked joint: the URDF the model was built from (and the viewer draws) is the user's
    text itself, comments and layout included; a continuous joint makes it a rewritten one."""
    text = arm_urdf(3).replace("<robot", "<?xml version='1.0'?>\n<!-- own arm -->\n<robot", 1)
    assert _load(text).urdf_xml == text
    rewritten = _load(text.replace('type="revolute"', 'type="continuous"', 1)).urdf_xml
    assert rewritten is not None
    assert "<!-- own arm -->" not in rewritten


_ZERO = '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
_JOINT2 = '<origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>'


@pytest.mark.parametrize(
    ("text", "locked", "match"),
    [
        (arm_urdf(3).replace('<mass value="3.0"/>', '<mass value="heavy"/>'), {},
         "cannot load robot from URDF text of 'own': mass of link 'link2' is 'heavy', not a number"),
        (arm_urdf(3, extra='<link><inertial><mass value="-1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
                           'izz="0"/></inertial></link>'), {},
         "link '?' has mass -1 kg: a mass must be >= 0"),
        (arm_urdf(3), {"joint2": "0.5"}, "position of locked joint 'joint2': got '0.5', expected a number"),
        (arm_urdf(3).replace(_JOINT2, '<origin xyz="0 0 q"/><axis xyz="0 1 0"/>'), {"joint2": 0.5},
         "cannot load robot from URDF text of 'own': origin of 'joint2' is 'q', not a number"),
        (arm_urdf(3).replace(_JOINT2, '<origin xyz="0 0 0.3" rpy="0 x 0"/><axis xyz="0 1 0"/>'), {"joint2": 0.5},
         "cannot load robot from URDF text of 'own': origin of 'joint2' is 'x', not a number"),
        (arm_urdf(3).replace(_JOINT2, '<origin xyz="0 0 0.3"/><axis xyz="0 z 0"/>'), {"joint2": 0.5},
         "cannot load robot from URDF text of 'own': axis of 'joint2' is 'z', not a number"),
        (arm_urdf(3, prismatic=(2,), masses=(4.0, 3.0, 0.0), link_inertia={2: _ZERO}), {},
         "joint 'joint3' moves no mass: the links after it have no mass and inertia about its axis "
         "(D[joint3, joint3] = 0 kg, at most 1e-10"),
    ],
    ids=["mass", "nameless-link", "locked-position", "locked-xyz", "locked-rpy", "locked-axis", "slide-unit"],
)
def test_refusals_name_the_value_where_it_is(text: str, locked: dict[str, object], match: str) -> None:
    with pytest.raises((pa.RobotLoadError, pa.ConfigError)) as error:
        _load(text, locked_joints=locked)
    assert match in str(error.value)


def test_the_tool_is_the_deepest_link_of_a_long_fixed_chain() -> None:
    """Links fixed in a chain after the last joint: the last of the chain is the tool, however long the chain is
    against the model's frames (4 fixed links after 1 joint: 8 of the 12 frames lie between the tool and the joint)."""
    for joints, links in [(1, 4), (1, 6), (2, 6), (3, 3)]:
        chain = "".join(_fixed(f"f{k}", f"link{joints}" if k == 1 else f"f{k - 1}") for k in range(1, links + 1))
        robot = _load(arm_urdf(joints, tool=False, extra=chain))
        assert robot.tool_frame == f"f{links}", (joints, links)
        if (joints, links) == (1, 4):
            assert robot.model.nframes == 12


def test_the_neutral_configuration_is_brought_inside_ranges_on_either_side_of_zero() -> None:
    """A slide whose range lies below 0 sits at its upper end, one above 0 at its lower end, a joint whose range
    holds 0 at 0; the turntable and slide with a range below 0 load (D is regular there), as with one above."""
    text = arm_urdf(3, prismatic=(1, 2)).replace('lower="-0.2" upper="0.2"', 'lower="-0.5" upper="-0.2"', 1)
    text = text.replace('lower="-0.2" upper="0.2"', 'lower="0.1" upper="0.4"', 1)
    model = pin.buildModelFromXML(text)
    assert pa.model.urdf.neutral_within_limits(model).tolist() == [0.0, -0.2, 0.1]
    assert _load(_turn_and_reach((-0.5, -0.2))).nv == 2


@pytest.mark.parametrize(("axis", "message"), [
    ("<axis/>", "joint 'joint2': <axis> has no xyz (read as a zero axis); write xyz=\"1 0 0\""),
    ('<axis xyz="0 0 0"/>', "joint 'joint2': axis xyz='0 0 0' is not a direction"),
    ('<axis xyz="0 1"/>', "joint 'joint2': axis xyz='0 1' is not a direction"),
    ('<axis xyz="0 nan 1"/>', "joint 'joint2': axis xyz='0 nan 1' is not a direction"),
    ('<axis xyz="0 y 1"/>', "axis of joint 'joint2' is 'y', not a number"),
])
def test_a_moving_joints_axis_that_is_no_direction_is_refused_by_name(axis: str, message: str) -> None:
    """urdfdom reads <axis/> without xyz as a zero axis: the arm was refused as "joint 'joint2' moves no mass" (an
    independent check), and with check=False it loaded a joint whose motion is no rotation. Named now, before
    Pinocchio reads it; a locked joint's <axis/> is URDF's default x (the test above)."""
    text = arm_urdf(3)
    start = text.index('<joint name="joint2"')
    end = text.index("</joint>", start)
    joint = text[start:end]
    edited = joint.replace(joint[joint.index("<axis"): joint.index("/>", joint.index("<axis")) + 2], axis)
    with pytest.raises(pa.RobotLoadError, match=re.escape(message)):
        pa.Robot.from_urdf_text(text[:start] + edited + text[end:], name="bad_axis")
    pa.Robot.from_urdf_text(text, name="good_axis")  # the arm as written loads


_UNSUPPORTED = "only fixed-base arms are supported, with joints of types revolute, continuous, prismatic, fixed"


@pytest.mark.parametrize(("joint", "message"), [
    ('<joint name="jx"><parent link="link3"/><child link="extra"/></joint>', "joint 'jx' is of type '?'"),
    ('<joint type="floating"><parent link="link3"/><child link="extra"/></joint>', "joint '?' is of type 'floating'"),
], ids=["no-type", "no-name"])
def test_a_joint_without_a_type_or_a_name_is_refused_showing_a_question_mark(joint: str, message: str) -> None:
    """A <joint> with no type attribute, or a floating one with no name, is refused before Pinocchio reads it, the
    missing attribute shown as '?'."""
    with pytest.raises(pa.RobotLoadError) as error:
        _load(arm_urdf(3, extra='<link name="extra"/>' + joint))
    assert str(error.value) == f"cannot load robot from URDF text of 'own': {message}: {_UNSUPPORTED}"


_LIMIT1 = '<limit lower="-3.0" upper="3.0" effort="150" velocity="3"/>'
_LACKS = " (URDF requires effort [N·m or N] and velocity [rad/s or m/s]; 0 leaves a limit open here)"


@pytest.mark.parametrize(("limit", "message"), [
    ('<limit upper="3.0" effort="150" velocity="3"/>', "joint 'joint1': <limit> lacks lower" + _LACKS),
    ('<limit lower="-3.0" effort="150" velocity="3"/>', "joint 'joint1': <limit> lacks upper" + _LACKS),
    ('<limit upper="3.0" velocity="3"/>', "joint 'joint1': <limit> lacks effort, lower" + _LACKS),
    ('<limit lower="low" upper="3.0" effort="150" velocity="3"/>', "joint 'joint1' limit lower is 'low', not a number"),
], ids=["no-lower", "no-upper", "no-effort-no-lower", "lower-not-a-number"])
def test_a_revolute_limit_with_one_end_missing_or_not_a_number_is_refused_by_name(limit: str, message: str) -> None:
    """A revolute joint's <limit> gives both ends of its range or neither; each end given is a number."""
    with pytest.raises(pa.RobotLoadError) as error:
        _load(arm_urdf(3).replace(_LIMIT1, limit, 1))
    assert str(error.value) == f"cannot load robot from URDF text of 'own': {message}"


def test_a_revolute_limit_without_a_range_loads_as_pinocchio_reads_it() -> None:
    """A revolute <limit> with effort and velocity but neither end loads: urdfdom reads the range as [0, 0]."""
    text = arm_urdf(3).replace(_LIMIT1, '<limit effort="150" velocity="3"/>', 1)
    robot = _load(text)
    assert robot.nv == 3
    assert robot.model.lowerPositionLimit.tolist() == [0.0, -3.0, -3.0]
    assert robot.model.upperPositionLimit.tolist() == [0.0, 3.0, 3.0]
    assert robot.model.effortLimit.tolist() == [150.0, 150.0, 150.0]
    assert robot.model.lowerPositionLimit.tolist() == pin.buildModelFromXML(text).lowerPositionLimit.tolist()


def _without(text: str, link: str, element: str) -> str:
    """``text`` with ``link``'s first ``element`` (e.g. "<inertia ", "<mass ") left out."""
    i = text.index(element, text.index(f'name="{link}"'))
    return text[:i] + text[text.index("/>", i) + 2:]


_REQUIRED = ('; URDF requires <mass value="..."/> and <inertia ixx= ixy= ixz= iyy= iyz= izz=/> (urdfdom drops the '
             "whole <inertial> otherwise: the link would be massless)")


@pytest.mark.parametrize(("text", "lacks"), [
    (arm_urdf(3, link_inertia={1: '<inertia ixx="0.1" iyy="0.1" izz="0.5"/>'}), "ixy, ixz, iyz"),
    (arm_urdf(3).replace('<mass value="3.0"/>', "<mass/>", 1), "<mass value>"),
    (_without(arm_urdf(3), "link2", "<mass "), "<mass value>"),
    (_without(arm_urdf(3), "link2", "<inertia "), "<inertia>"),
    (_without(_without(arm_urdf(3), "link2", "<inertia "), "link2", "<mass "), "<mass value>, <inertia>"),
], ids=["no-products-of-inertia", "mass-without-value", "no-mass", "no-inertia", "neither"])
def test_an_inertial_that_urdfdom_would_drop_is_refused_by_link_and_attribute(text: str, lacks: str) -> None:
    """urdfdom drops a link's whole <inertial> when its <inertia> lacks one of the six terms, its <mass> has no
    value, or either element is missing (it prints to stderr and builds the model): link2 went from 3 kg to 0 kg, or
    kept its mass with zero inertia, and loaded without a word (an independent check). Refused now, by name."""
    with pytest.raises(pa.RobotLoadError) as error:
        _load(text)
    assert str(error.value) == f"cannot load robot from URDF text of 'own': link 'link2': <inertial> lacks {lacks}" \
        + _REQUIRED


def test_a_locked_joints_zero_axis_is_refused_like_a_moving_ones() -> None:
    """One reading of <axis> for locked and moving joints: a locked joint's xyz="0 0 0" divided by a zero norm (a
    NaN origin, or a RuntimeWarning); it is refused by name as a moving joint's is."""
    text = arm_urdf(3).replace(_JOINT2, '<origin xyz="0 0 0.3"/><axis xyz="0 0 0"/>')
    with pytest.raises(pa.RobotLoadError, match=re.escape("joint 'joint2': axis xyz='0 0 0' is not a direction")):
        _load(text, locked_joints={"joint2": 0.5})


def test_a_limits_effort_or_velocity_that_is_not_a_number_is_refused_by_name() -> None:
    """Every number a <limit> gives is read before Pinocchio reads it (urdfdom's own error names neither the joint
    nor the attribute): effort and velocity as the range's ends."""
    for key, old, value in [("effort", "150", "strong"), ("velocity", "3", "fast")]:
        with pytest.raises(pa.RobotLoadError) as error:
            _load(arm_urdf(3).replace(f'{key}="{old}"', f'{key}="{value}"', 1))
        assert str(error.value) == (f"cannot load robot from URDF text of 'own': joint 'joint1' limit {key} is "
                                    f"{value!r}, not a number")


def test_a_joint_can_be_locked_at_either_end_of_its_range_within_a_nanometre_or_nanoradian() -> None:
    """A locked position may lie on the ends of the joint's range and up to 1e-9 beyond them (a value written
    rounded), not further: a revolute joint of [-3, 3] rad at ±3 rad and ±(3 + 5e-10) rad, a finger of [0, 0.04] m
    locked closed at 0 m; 1e-8 beyond either end is refused, naming the range."""
    for position in (-3.0, 3.0, -3.0 - 5e-10, 3.0 + 5e-10):
        assert _load(arm_urdf(3), locked_joints={"joint1": position}).nv == 2, position
    assert _load(arm_urdf(3, extra=MIMIC), locked_joints={"finger_joint": 0.0}).nv == 3
    for position in (-3.0 - 1e-8, 3.0 + 1e-8):
        with pytest.raises(pa.ConfigError, match=re.escape(r"expected a value in [-3, 3]")):
            _load(arm_urdf(3), locked_joints={"joint1": position})


def _slide_and_wrist(wrist_inertia: str) -> str:
    """A slide (along x) carrying 0.5 kg and a wrist (about x) whose 0.5 kg hand sits on its axis with inertia
    ``wrist_inertia`` [kg·m²] about it: D(q) = diag(1, wrist_inertia) at every q, exactly."""
    limit = 'effort="10" velocity="1"'
    return ('<robot name="slide_and_wrist"><link name="base"/>'
            f'<link name="carriage">{_inertial(0.5, "0 0 0", 0.01, 0.01, 0.01, 1.0)}</link>'
            f'<link name="hand"><inertial><origin xyz="0 0 0"/><mass value="0.5"/><inertia ixx="{wrist_inertia}" '
            f'iyy="{wrist_inertia}" izz="{wrist_inertia}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            '<joint name="slide" type="prismatic"><parent link="base"/><child link="carriage"/><axis xyz="1 0 0"/>'
            f'<limit lower="-0.2" upper="0.2" {limit}/></joint>'
            '<joint name="wrist" type="revolute"><parent link="carriage"/><child link="hand"/><axis xyz="1 0 0"/>'
            f'<limit lower="-1" upper="1" {limit}/></joint></robot>')


def test_a_joint_that_moves_exactly_the_bound_of_the_largest_entry_moves_almost_no_mass() -> None:
    """The bound is inclusive ("at most 1e-10 of D's largest diagonal entry"): a wrist whose D entry is exactly
    1e-10 of the slide's 1 kg is refused by name as moving almost no mass (not as a singular D(q), which its pivot
    1e-5 of the largest would also be), and one of twice that loads."""
    with pytest.raises(pa.RobotLoadError) as error:
        _load(_slide_and_wrist("1e-10"))
    assert str(error.value) == (
        "cannot load robot from URDF text of 'own': joint 'wrist' moves almost no mass: the links after it have almost "
        "no mass and inertia about its axis (D[wrist, wrist] = 1e-10 kg·m², at most 1e-10 of D's largest diagonal "
        "entry, 1); give them an <inertial> (in code: a body inertia) or lock the joint")
    assert _load(_slide_and_wrist("2e-10")).nv == 2


def test_a_singular_mass_matrix_is_refused_naming_the_file(tmp_path: Path) -> None:
    """The mass-matrix refusals name the URDF file they were read from, as the others do."""
    for text, reason in [(_turn_and_reach((0.0, 0.5)), "joint 'turn' moves no mass"),
                         (_coaxial(), "the mass matrix D(q) is singular at q = [0.0, 0.0, 0.0]")]:
        path = tmp_path / "arm.urdf"
        path.write_text(text)
        with pytest.raises(pa.RobotLoadError) as error:
            pa.Robot.from_urdf(path)
        assert str(error.value).startswith(f"cannot load robot from {path}: {reason}")
        assert error.value.path == str(path)


#: a turntable (range [-3, 3] rad), a linear track of [4, 5] m (a gantry: beyond ±π m), a joint whose <limit> gives
#: no range (urdfdom: [0, 0], so ±π here) and a continuous one (±2π)
_GANTRY = "".join([
    '<robot name="gantry">', _link("base", 5, "0 0 0"), _link("table", 3, "0 0 0.1"), _link("carriage", 2, "0 0 0"),
    _link("elbow", 1.5, "0.2 0 0"), _link("hand", 1, "0 0 0.1"),
    _joint("turn", "revolute", "base", "table", 'xyz="0 0 0.1"', f'<axis xyz="0 0 1"/><limit lower="-3" upper="3" '
                                                                  f'{_EFFORT}/>'),
    _joint("track", "prismatic", "table", "carriage", 'xyz="0 0 0.2"', f'<axis xyz="1 0 0"/><limit lower="4" upper="5" '
                                                                         f'{_EFFORT}/>'),
    _joint("bend", "revolute", "carriage", "elbow", 'xyz="0 0 0.1"', f'<axis xyz="0 1 0"/><limit {_EFFORT}/>'),
    _joint("roll", "continuous", "elbow", "hand", 'xyz="0.4 0 0"', '<axis xyz="1 0 0"/>'),
    "</robot>"])


def test_the_mass_matrix_is_checked_at_the_neutral_configuration_and_twelve_random_ones_within_the_limits(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """D(q) is computed at the neutral configuration brought inside the limits (the track at 4 m) and at
    CHECKED_CONFIGURATIONS = 12 random ones, all where the arm can be: inside each range (the track's [4, 5] m too,
    beyond ±π), ±π for the joint without one, ±2π for the continuous one; and the gantry loads."""
    model = pa.Robot.from_urdf_text(_GANTRY, name="gantry").model
    seen: list[np.ndarray] = []
    crba = pin.crba

    def spy(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
        seen.append(np.array(q, copy=True))
        out: np.ndarray = crba(model, data, q)
        return out

    monkeypatch.setattr(pin, "crba", spy)
    pa.model.urdf.check_mass_matrix(model, "gantry")
    assert pa.model.urdf.CHECKED_CONFIGURATIONS == 12
    assert len(seen) == 13
    assert seen[0].tolist() == pa.model.urdf.neutral_within_limits(model).tolist() == [0.0, 4.0, 0.0, 0.0]
    random = np.array(seen[1:])
    low, high = [-3.0, 4.0, -np.pi, -2 * np.pi], [3.0, 5.0, np.pi, 2 * np.pi]
    assert (random >= low).all()
    assert (random <= high).all()
    assert len({tuple(q) for q in random}) == 12


def test_a_range_of_one_position_holds_the_neutral_configuration_there() -> None:
    """A slide whose <limit> allows one position, lower = upper = 0.3 m, sits there in the neutral configuration
    (as a range [0.2, 0.5] m brings it to 0.2 m); a range [0, 0], urdfdom's reading of none, keeps 0. So D(q) is
    checked where the arm can be: a turntable whose slider's mass lies 0.3 m behind the slide moves no mass at its one
    position (it sat at 0 m, 0.3 m off the axis, and loaded)."""
    text = arm_urdf(3, prismatic=(1,)).replace('lower="-0.2" upper="0.2"', 'lower="0.3" upper="0.3"', 1)
    text = text.replace(_LIMIT1, '<limit effort="150" velocity="3"/>', 1)
    model = pin.buildModelFromXML(text)
    assert model.lowerPositionLimit.tolist() == [0.0, 0.3, -3.0]
    assert model.upperPositionLimit.tolist() == [0.0, 0.3, 3.0]
    assert pa.model.urdf.neutral_within_limits(model).tolist() == [0.0, 0.3, 0.0]
    behind = _turn_and_reach((0.3, 0.3)).replace('<origin xyz="0 0 0"/>', '<origin xyz="-0.3 0 0"/>')
    assert behind.count('<origin xyz="-0.3 0 0"/>') == 1
    with pytest.raises(pa.RobotLoadError, match=r"joint 'turn' moves (almost )?no mass"):
        _load(behind)


def test_prismatic_joints_are_pinocchios_sliding_models_and_not_its_planar_one() -> None:
    """is_prismatic reads Pinocchio's own joint models: the slides along x, y, z and an unaligned axis are
    prismatic; the planar joint (whose name also starts with P), the revolute ones and the others are not."""
    sliding = [pin.JointModelPX(), pin.JointModelPY(), pin.JointModelPZ(), pin.JointModelPrismaticUnaligned()]
    others = [pin.JointModelPlanar(), pin.JointModelRX(), pin.JointModelRZ(), pin.JointModelRevoluteUnaligned(),
              pin.JointModelRUBX(), pin.JointModelSpherical(), pin.JointModelTranslation(), pin.JointModelFreeFlyer()]
    assert [pa.model.urdf.is_prismatic(str(j.shortname())) for j in sliding] == [True] * 4
    assert [pa.model.urdf.is_prismatic(str(j.shortname())) for j in others] == [False] * 8


def test_a_prismatic_joint_without_a_limit_is_refused_by_name() -> None:
    """URDF requires a <limit> for a prismatic joint as for a revolute one; urdfdom's own refusal ("not a valid URDF
    model") names neither the joint nor the element, ours names both."""
    text = arm_urdf(3, prismatic=(1,)).replace('<limit lower="-0.2" upper="0.2" effort="200" velocity="1"/>', "", 1)
    with pytest.raises(pa.RobotLoadError) as error:
        _load(text)
    assert str(error.value) == ("cannot load robot from URDF text of 'own': joint 'joint2' (prismatic) has no <limit>: "
                                'URDF requires <limit lower="..." upper="..." effort="..." velocity="..."/> for it')


def test_an_inertia_term_that_is_not_a_number_is_refused_naming_the_urdf() -> None:
    """A product or moment of inertia that is not a number is refused naming the URDF it is in, the term, the link
    and the value, as a mass is."""
    text = arm_urdf(3, link_inertia={2: '<inertia ixx="0.1" iyy="0.1" izz="x" ixy="0" ixz="0" iyz="0"/>'})
    with pytest.raises(pa.RobotLoadError) as error:
        _load(text)
    assert str(error.value) == "cannot load robot from URDF text of 'own': izz of link 'link3' is 'x', not a number"
    assert error.value.path == "URDF text of 'own'"


def test_an_inverted_range_leaves_the_neutral_configuration_where_it_is() -> None:
    """A slide whose <limit> is inverted (lower 0.5 m > upper 0.2 m; urdfdom and Pinocchio read it as written) holds
    no position to bring the neutral one into: it stays at 0 m (np.clip would put it at the upper end, 0.2 m)."""
    text = arm_urdf(3, prismatic=(1,)).replace('lower="-0.2" upper="0.2"', 'lower="0.5" upper="0.2"', 1)
    model = pin.buildModelFromXML(text)
    assert model.lowerPositionLimit.tolist() == [-3.0, 0.5, -3.0]
    assert model.upperPositionLimit.tolist() == [3.0, 0.2, 3.0]
    assert pa.model.urdf.neutral_within_limits(model).tolist() == [0.0, 0.0, 0.0]


def test_a_revolute_joint_without_a_range_can_be_locked_anywhere() -> None:
    """A revolute <limit> without lower and upper gives no range (urdfdom reads [0, 0]): the joint is locked at
    0.7 rad without a range check, and the model is Pinocchio's own reduction of the full URDF there."""
    text = arm_urdf(3).replace(_LIMIT1, '<limit effort="150" velocity="3"/>', 1)
    locked = _load(text, locked_joints={"joint1": 0.7})
    full = pin.buildModelFromXML(text)
    assert (full.lowerPositionLimit[0], full.upperPositionLimit[0]) == (0.0, 0.0)
    reduced = pin.buildReducedModel(full, [1], np.array([0.7, 0.0, 0.0]))
    assert _same_arm(locked.model, reduced, seed=6) < 1e-13


def test_a_joint_whose_range_is_one_position_is_locked_there_only() -> None:
    """A range of one position given in the URDF (lower = upper = 0.3 m) is a range like any other: the slide locks
    at 0.3 m (Pinocchio's own reduction there), at 0.5 m it is refused naming the range, as the neutral
    configuration holds it at 0.3 m (it used to lock anywhere: lower = upper read as no range)."""
    text = arm_urdf(3, prismatic=(1,)).replace('lower="-0.2" upper="0.2"', 'lower="0.3" upper="0.3"', 1)
    with pytest.raises(pa.ConfigError, match=re.escape("expected a value in [0.3, 0.3]")):
        _load(text, locked_joints={"joint2": 0.5})
    locked = _load(text, locked_joints={"joint2": 0.3})
    full = pin.buildModelFromXML(text)
    reduced = pin.buildReducedModel(full, [2], np.array([0.0, 0.3, 0.0]))
    assert _same_arm(locked.model, reduced, seed=7) < 1e-13


def test_a_urdf_is_held_to_the_values_a_model_built_in_code_is() -> None:
    """A negative damping and a reversed range are refused by joint at load, as pa.Robot(model) refuses them."""
    damped = arm_urdf(3).replace("</joint>", '<dynamics damping="-0.4" friction="0.1"/></joint>', 1)
    with pytest.raises(pa.RobotLoadError, match=r"joint '\w+' has damping -0.4 N·m·s/rad: it must be finite"):
        pa.Robot.from_urdf_text(damped, friction=True)
    text = arm_urdf(3)
    assert '<limit lower="-3.0" upper="3.0"' in text
    reversed_range = text.replace('<limit lower="-3.0" upper="3.0"', '<limit lower="2.5" upper="-2.5"', 1)
    with pytest.raises(pa.RobotLoadError, match=r"has the range \[2.5, -2.5\]: the lower limit must be at most"):
        pa.Robot.from_urdf_text(reversed_range)
    assert pa.Robot.from_urdf_text(reversed_range, check=False).nv == 3  # check=False still skips the checks
