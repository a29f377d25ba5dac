"""MJCF files of our own (written here, as MuJoCo Menagerie writes its arms): loaded by name with their limits,
friction, armature, tool site and gripper, refused by name when we cannot represent them, and Pinocchio's model
agreeing with MuJoCo's reading of the same file."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.model import mjcf
from tests.helpers import refuse_import

mujoco = pytest.importorskip("mujoco", reason="the [mujoco] extra (make test installs it)")

EPS = float(np.finfo(float).eps)
#: Pinocchio's and MuJoCo's recursions over n joints round differently, each step by a few ε of the largest entry:
#: bound 64 n ε of it. Measured (largest over the states drawn): 2.2 n ε on ARM (5000 states as drawn here),
#: 13.6 n ε on Menagerie's FR3, UR5e, xArm7 and Panda (500 states each, |q̇| ≤ 2 rad/s): a margin of 4.7
ROUNDING = 64.0

#: an arm as Menagerie writes one: default classes, a tilted joint axis, a joint anchor off its body's origin, a
#: slide, full and rotated inertias, armature, damping and frictionloss, a joint's actuatorfrcrange, servos and
#: motors with gears, an attachment_site, and a hand whose two fingers an equality couples
ARM = """<mujoco model="own_arm">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" range="-2.9 2.9" armature="0.05" damping="0.5" frictionloss="0.2"/>
      <general biastype="affine" gainprm="100" biasprm="0 -100 -10" forcerange="-40 40"/>
      <default class="wrist">
        <joint armature="0.01" damping="0.1" frictionloss="0.05"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" range="0 0.04" armature="0" damping="0" frictionloss="0"/>
      </default>
    </default>
  </default>
  <worldbody>
    <body name="base" childclass="arm">
      <inertial pos="0 0 0.05" mass="3" diaginertia="0.02 0.02 0.02"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="joint1" actuatorfrcrange="-60 60"/>
        <inertial pos="0.01 0 0.15" quat="0.98 0.1 0.05 0.1" mass="4" diaginertia="0.05 0.045 0.01"/>
        <body name="link2" pos="0 0 0.3" quat="0.7071068 0.7071068 0 0">
          <joint name="joint2" range="-1.8 1.8"/>
          <inertial pos="0.17 0 0.01" mass="3" fullinertia="0.004 0.03 0.031 0.0005 -0.0003 0.0002"/>
          <body name="link3" pos="0.35 0 0" euler="0 0.3 0.2">
            <joint name="joint3" type="slide" axis="1 0 0" range="-0.1 0.1"/>
            <inertial pos="0.05 0 0" mass="1.5" diaginertia="0.003 0.006 0.006"/>
            <body name="link4" pos="0.1 0 0" quat="0.7071068 0 0.7071068 0">
              <joint name="joint4" class="wrist" pos="0 0 0.02" axis="0 0.6 0.8"/>
              <inertial pos="0 0.01 0.04" mass="0.8" diaginertia="0.001 0.0012 0.0008"/>
              <site name="attachment_site" pos="0 0 0.08" quat="0.9238795 0 0 0.3826834"/>
              <body name="hand" pos="0 0 0.08">
                <inertial pos="0 0 0.03" mass="0.6" diaginertia="0.0008 0.0006 0.0005"/>
                <body name="left_finger" pos="0 0.01 0.06">
                  <joint name="finger_joint1" class="finger"/>
                  <inertial pos="0 0.005 0.02" mass="0.05" diaginertia="1e-5 1e-5 5e-6"/>
                </body>
                <body name="right_finger" pos="0 -0.01 0.06">
                  <joint name="finger_joint2" class="finger" axis="0 -1 0"/>
                  <inertial pos="0 -0.005 0.02" mass="0.05" diaginertia="1e-5 1e-5 5e-6"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint name="fingers" joint1="finger_joint1" joint2="finger_joint2" polycoef="0 1 0 0 0"/>
  </equality>
  <actuator>
    <general name="a1" class="arm" joint="joint1"/>
    <position name="a2" joint="joint2" kp="200" forcerange="-30 30" ctrlrange="-1 1"/>
    <motor name="a3" joint="joint3" gear="50" ctrlrange="-2 2"/>
    <motor name="a4" joint="joint4" gear="2" ctrlrange="-5 5" forcerange="-4 4"/>
    <position name="grip" joint="finger_joint1" kp="100" ctrlrange="0 0.04"/>
  </actuator>
  <keyframe>
    <key name="home" qpos="0 0.3 0 0.2 0.02 0.02"/>
  </keyframe>
</mujoco>
"""
HAND = ARM[ARM.index('              <body name="hand"'):ARM.index('  ' * 6 + "</body>\n" + '  ' * 5 + "</body>\n")]
#: the arm without its hand (nothing to lock)
BARE = ARM.replace(HAND, "").replace(ARM[ARM.index("  <equality>"):ARM.index("  <actuator>")], "").replace(
    '    <position name="grip" joint="finger_joint1" kp="100" ctrlrange="0 0.04"/>\n', "").replace(
    'qpos="0 0.3 0 0.2 0.02 0.02"', 'qpos="0 0.3 0 0.2"')


#: the hand as Menagerie's Panda drives it: a tendon splitting one actuator's force between the coupled fingers
SPLIT = ('  <tendon>\n    <fixed name="split"><joint joint="finger_joint1" coef="0.5"/><joint joint="finger_joint2" '
         'coef="0.5"/></fixed>\n  </tendon>\n')
TENDON_HAND = ARM.replace("  <equality>", SPLIT + "  <equality>").replace(
    '<position name="grip" joint="finger_joint1" kp="100" ctrlrange="0 0.04"/>',
    '<general name="grip" tendon="split" forcerange="-100 100" ctrlrange="0 255" gainprm="0.0157" biastype="affine" '
    'biasprm="0 -100 -10"/>')


def write(tmp_path: Path, text: str, name: str = "arm.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def load(tmp_path: Path, text: str = ARM, **kwargs: object) -> pa.Robot:
    return pa.Robot.from_mjcf(write(tmp_path, text), **kwargs)  # type: ignore[arg-type]


def full_mass_matrix(model: object, data: object) -> np.ndarray:
    return mjcf.full_mass_matrix(mujoco, model, data)


def test_our_arm_loads_with_its_limits_friction_armature_tool_site_and_its_gripper_locked(tmp_path: Path) -> None:
    robot = load(tmp_path, friction=True)
    assert robot.joint_names == ["joint1", "joint2", "joint3", "joint4"]
    assert robot.locked_joints == {"finger_joint1": 0.0, "finger_joint2": 0.0}  # at their ref, inside [0, 0.04] m
    # joint1: the servo's forcerange 40 below the joint's actuatorfrcrange 60; joint2: a <position> servo's
    # forcerange 30 (its ctrlrange ±1 is a position); joint3: a motor's ctrlrange 2 × gear 50; joint4: gear 2 ×
    # forcerange 4 (below ctrlrange 5)
    assert robot.effort_limit.tolist() == [40.0, 30.0, 100.0, 8.0]
    assert robot.prismatic.tolist() == [False, False, True, False]
    assert robot.model.armature.tolist() == [0.05, 0.05, 0.05, 0.01]
    assert robot.model.damping.tolist() == [0.5, 0.5, 0.5, 0.1]
    assert robot.model.friction.tolist() == [0.2, 0.2, 0.2, 0.05]
    theta = dict(zip(robot.parameter_names(), robot.parameters(), strict=True))
    assert (theta["joint4.viscous"], theta["joint4.coulomb"], theta["joint1.armature"]) == (0.1, 0.05, 0.05)
    assert robot.tool_frame == "attachment_site"
    site = robot.model.frames[robot.frame_index("attachment_site")]
    assert site.parentJoint == 4
    # the site is 0.08 m along link4's z, and its joint's anchor is 0.02 m up that axis: Pinocchio's joint frame
    # sits at the anchor, so the site is 0.06 m from it
    assert np.allclose(site.placement.translation, [0.0, 0.0, 0.06], atol=1e-12)
    assert robot.mjcf_path == str((tmp_path / "arm.xml").resolve())
    assert robot.urdf_xml is None
    # the hand and the fingers ride on joint4: 0.8 + 0.6 + 2 × 0.05 kg
    assert robot.model.inertias[4].mass == pytest.approx(1.5, abs=1e-12)


def test_a_copy_and_every_mode_keep_the_file(tmp_path: Path) -> None:
    robot = load(tmp_path)
    assert robot.copy().mjcf_path == robot.mjcf_path
    assert robot.with_payload(1.0, [0.0, 0.0, 0.05]).mjcf_path == robot.mjcf_path
    assert robot.with_link_inertia("link2", 2.0, [0.1, 0, 0], np.eye(3) * 0.01).mjcf_path == robot.mjcf_path


@pytest.mark.parametrize("text", [ARM, BARE], ids=["gripper locked", "bare arm"])
def test_pinocchios_dynamics_are_mujocos_armature_included(tmp_path: Path, text: str, rng: np.random.Generator) -> None:
    """D(q) and c(q, q̇) + g(q) of the loaded robot against MuJoCo's qM and qfrc_bias of the same file (the locked
    fingers where the robot holds them, still), to ROUNDING n ε of the largest entry."""
    robot = load(tmp_path, text)
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "arm.xml"))
    data = mujoco.MjData(mj)
    arm = [mj.joint(name).qposadr[0] for name in robot.joint_names]
    assert mj.dof_armature[arm].min() > 0.0  # the armature is there, on both sides, far above the tolerance
    n = robot.nv
    for _ in range(10):
        q, v = rng.uniform(-1.0, 1.0, (2, n)) * np.where(robot.prismatic, 0.1, 1.5)
        data.qpos[:] = 0.0
        data.qpos[arm], data.qvel[arm] = q, v
        mujoco.mj_forward(mj, data)
        d_mj, bias_mj = full_mass_matrix(mj, data)[np.ix_(arm, arm)], np.array(data.qfrc_bias)[arm]
        d, bias = robot.mass_matrix(q), robot.inverse_dynamics(q, v, np.zeros(n))
        assert np.abs(d - d_mj).max() <= ROUNDING * n * EPS * np.abs(d_mj).max()
        assert np.abs(bias - bias_mj).max() <= ROUNDING * n * EPS * np.abs(bias_mj).max()


def test_the_tolerance_sees_a_change_in_a_link(tmp_path: Path) -> None:
    """The agreement above fails when one inertia differs by 1e-6 of its value (the digits a file carries)."""
    robot = load(tmp_path, BARE).with_link_inertia("link4", 0.8 * (1 + 1e-6), [0, 0.01, 0.04],
                                                    np.diag([0.001, 0.0012, 0.0008]))
    mj = mujoco.MjModel.from_xml_path(str(tmp_path / "arm.xml"))
    data = mujoco.MjData(mj)
    q = np.array([0.3, -0.5, 0.05, 0.7])
    data.qpos[:] = q
    mujoco.mj_forward(mj, data)
    bias = robot.inverse_dynamics(q, np.zeros(4), np.zeros(4))
    assert np.abs(bias - data.qfrc_bias).max() > ROUNDING * 4 * EPS * np.abs(data.qfrc_bias).max()


def test_the_file_s_gravity_is_the_model_s_unless_given(tmp_path: Path) -> None:
    tilted = ARM.replace('<option integrator="implicitfast"/>', '<option integrator="implicitfast" gravity="0 1 -9"/>')
    assert load(tmp_path, tilted).gravity.tolist() == [0.0, 1.0, -9.0]
    assert load(tmp_path, tilted, gravity=[0, 0, -3]).gravity.tolist() == [0.0, 0.0, -3.0]
    assert load(tmp_path).gravity.tolist() == [0.0, 0.0, -9.81]
    with pytest.raises(pa.ShapeError, match=r"gravity \[m/s²\]"):
        load(tmp_path, gravity=[0, -9.81])


def test_degrees_includes_and_scenery_are_read_as_mujoco_reads_them(tmp_path: Path) -> None:
    degrees = BARE.replace('angle="radian"', 'angle="degree"').replace('range="-1.8 1.8"', 'range="-90 45"').replace(
        'euler="0 0.3 0.2"', 'euler="0 17.1887 11.4592"')
    robot = load(tmp_path, degrees)
    assert robot.model.lowerPositionLimit[1] == pytest.approx(-np.pi / 2)
    assert robot.model.upperPositionLimit[1] == pytest.approx(np.pi / 4)
    body = BARE[BARE.index("  <worldbody>") + len("  <worldbody>\n"):BARE.index("  </worldbody>")]
    write(tmp_path, f"<mujoco>{body}</mujoco>", "body.xml")
    table = '<body name="table" pos="1 0 0"><geom type="box" size="0.3 0.3 0.02"/></body>\n'
    scene = BARE.replace(body, '<include file="body.xml"/>').replace("  <worldbody>\n", "  <worldbody>\n" + table)
    mine = load(tmp_path, scene)  # the static table before the arm, the arm from another file
    assert mine.joint_names == robot.joint_names
    assert np.allclose(mine.mass_matrix([0.1, 0.2, 0.03, 0.4]), load(tmp_path, BARE).mass_matrix([0.1, 0.2, 0.03, 0.4]))


# ---------------------------------------------------------------------------------------------------- the gripper
def test_the_fingers_can_be_held_elsewhere_and_must_be_held_together(tmp_path: Path) -> None:
    robot = load(tmp_path, locked_joints={"finger_joint1": 0.03, "finger_joint2": 0.03})
    assert robot.locked_joints == {"finger_joint1": 0.03, "finger_joint2": 0.03}
    closed = load(tmp_path)
    spread = robot.model.inertias[4].inertia[0, 0] - closed.model.inertias[4].inertia[0, 0]
    # the fingers (0.05 kg each) 0.03 m further out along y each: I_xx grows by 2 × 0.05 × ((0.015 + 0.03)² - 0.015²)
    assert spread == pytest.approx(2 * 0.05 * (0.045**2 - 0.015**2), rel=1e-9)
    with pytest.raises(pa.RobotLoadError, match=re.escape(
            "equality 'fingers' (joint) couples joints ['finger_joint1', 'finger_joint2'], of which ['finger_joint2'] "
            "would be controlled")):
        load(tmp_path, locked_joints={"finger_joint1": 0.03})
    with pytest.raises(pa.RobotLoadError, match="lock all of them"):
        load(tmp_path, locked_joints={})


def test_a_tendon_driven_hand_is_locked_as_a_gripper(tmp_path: Path) -> None:
    robot = load(tmp_path, TENDON_HAND)
    assert robot.locked_joints == {"finger_joint1": 0.0, "finger_joint2": 0.0}
    assert robot.effort_limit.tolist() == [40.0, 30.0, 100.0, 8.0]
    with pytest.raises(pa.RobotLoadError, match=re.escape("tendon 'split' couples joints ['finger_joint1', "
                                                          "'finger_joint2'], of which ['finger_joint2']")):
        load(tmp_path, TENDON_HAND, locked_joints={"finger_joint1": 0.0})


def test_a_wrong_joint_to_lock_is_refused_with_the_choices(tmp_path: Path) -> None:
    with pytest.raises(pa.UnknownNameError, match=r"unknown joint to lock in .*arm.xml 'finger'; valid choices: "
                                                  r"'finger_joint1', 'finger_joint2', 'joint1'"):
        load(tmp_path, locked_joints={"finger": 0.0})
    with pytest.raises(pa.ConfigError, match=re.escape("position of locked joint 'finger_joint1': got 0.05, expected "
                                                       "a value in [0, 0.04]")):
        load(tmp_path, locked_joints={"finger_joint1": 0.05, "finger_joint2": 0.0})


def test_an_arm_joint_can_be_locked_too(tmp_path: Path) -> None:
    robot = load(tmp_path, locked_joints={"joint3": 0.05, "finger_joint1": 0.0, "finger_joint2": 0.0})
    assert robot.joint_names == ["joint1", "joint2", "joint4"]
    assert robot.effort_limit.tolist() == [40.0, 30.0, 8.0]


# ---------------------------------------------------------------------------------------------------- the tool
def test_the_tool_frame_is_a_hinted_site_else_the_last_body_before_the_gripper(tmp_path: Path) -> None:
    assert load(tmp_path, ARM.replace("attachment_site", "flange_site")).tool_frame == "flange_site"
    assert load(tmp_path, ARM.replace('name="attachment_site"', 'name="marker"')).tool_frame == "hand"
    assert load(tmp_path, BARE.replace('name="attachment_site"', 'name="marker"')).tool_frame == "marker"
    assert load(tmp_path, tool_frame="link4").tool_frame == "link4"
    with pytest.raises(pa.UnknownNameError, match=r"unknown tool frame in .*'tcp'; valid choices: 'attachment_site', "
                                                  "'base', 'hand'"):
        load(tmp_path, tool_frame="tcp")


def test_the_payload_lands_on_the_site(tmp_path: Path) -> None:
    robot = load(tmp_path)
    carrying = robot.with_payload(2.0, [0.0, 0.0, 0.0])
    pin.forwardKinematics(robot.model, robot.data, np.array([0.2, 0.4, 0.05, 0.6]))
    pin.updateFramePlacements(robot.model, robot.data)
    site = robot.data.oMf[robot.frame_index("attachment_site")].translation
    added = carrying.model.inertias[4].toDynamicParameters() - robot.model.inertias[4].toDynamicParameters()
    placed = robot.data.oMi[4].act(pin.Inertia.FromDynamicParameters(added))
    assert added[0] == pytest.approx(2.0)
    assert np.allclose(placed.lever, site, atol=1e-12)


# ---------------------------------------------------------------------------------------------------- refusals
FREE = BARE.replace('<inertial pos="0 0 0.05" mass="3"', '<freejoint name="float"/><inertial pos="0 0 0.05" mass="3"')
BALL = FREE.replace('<freejoint name="float"/>', '<joint name="float" type="ball" range="0 1"/>')
TWO = BARE.replace('<joint name="joint2" range="-1.8 1.8"/>', '<joint name="joint2" range="-1.8 1.8"/>'
                                                              '<joint name="joint2b" axis="1 0 0"/>')
COUPLED = BARE.replace("  <actuator>", '  <tendon><fixed name="belt" limited="true" range="-1 1"><joint joint="joint2" '
                                       'coef="1"/><joint joint="joint4" coef="-1"/></fixed></tendon>\n  <actuator>')
SECOND = BARE.replace("  </worldbody>", '<body name="cart"><joint name="rail" type="slide"/><inertial pos="0 0 0" '
                                        'mass="1" diaginertia="0.1 0.1 0.1"/></body>\n  </worldbody>')


@pytest.mark.parametrize(("text", "kwargs", "message"), [
    ("<mujoco><worldbody>", {}, "not valid XML: no element found: line 1"),
    ('<robot name="arm"><link name="a"/></robot>', {}, "not an MJCF file: its root element is <robot>, not <mujoco> "
                                                      "(a URDF: Robot.from_urdf reads those)"),
    (FREE, {}, "joint 'float' (body 'base') is a free joint: only fixed-base arms with hinge and slide joints"),
    (BALL, {}, "joint 'float' (body 'base') is a ball joint"),
    (TWO, {}, "body 'link2' has 2 joints ['joint2', 'joint2b']: one joint per body is supported"),
    (BARE.replace('<joint name="joint2" range="-1.8 1.8"/>', '<joint range="-1.8 1.8"/>').replace(
        'joint="joint2" kp', 'joint="joint3" kp'), {}, "joint #1 (body 'link2') has no name"),
    (COUPLED, {}, "joints ['joint2', 'joint4'] on the way to the tool ('attachment_site', body 'link4') are coupled "
                  "(tendon 'belt'): coupled arm joints are not supported"),
    (COUPLED, {"locked_joints": {"joint2": 0.0}}, "joints ['joint4'] on the way to the tool"),
    (COUPLED, {"locked_joints": {"joint2": 0.0}, "tool_frame": "link3"}, "tendon 'belt' couples joints ['joint2', "
                                                                         "'joint4'], of which ['joint4'] would be"),
    (SECOND, {}, "<worldbody> has 2 moving trees (bodies ['base', 'cart']): one arm per file"),
    (BARE.replace('<body name="link4"', '<frame pos="0 0 0"><body name="link4"').replace(
        "</body>\n          </body>\n        </body>", "</body></frame>\n          </body>\n        </body>", 1), {},
     "<frame> is not supported (Pinocchio's MJCF reader cannot read it); supported: bodies with at most one hinge"),
    (BARE.replace('<body name="link1"', '<include file="missing.xml"/><body name="link1"'), {},
     "<include file='missing.xml'>: no such file"),
    (BARE.replace('<joint name="joint2" range', '<joint name="joint2" stiffness="5" range'), {},
     "joint 'joint2' has stiffness 5 (a spring): the library's models have none"),
    (BARE.replace('<body name="link3" pos', '<body name="link3" gravcomp="1" pos'), {},
     "body 'link3' has gravcomp 1: gravity compensation is not supported"),
    (BARE.replace('forcerange="-4 4"', 'forcerange="0 4"'), {},
     "actuator 'a4' forcerange is [0, 4]: it pushes one way only"),
    (BARE.replace('range="-1.8 1.8"', 'range="one two"'), {}, "MuJoCo cannot compile it: XML Error: bad format in "
                                                             "attribute 'range'"),
    # the physical checks of a URDF's <inertial> and <axis>, made by MuJoCo's compiler, naming the body or joint
    (BARE.replace('mass="1.5"', 'mass="-1.5"'), {}, "MuJoCo cannot compile it: Error: mass and inertia of moving "
                                                   "bodies must be larger than mjMINVAL Element name 'link3'"),
    (BARE.replace('diaginertia="0.003 0.006 0.006"', 'diaginertia="0.003 0.006 0.02"'), {},
     "inertia must satisfy A + B >= C; use 'balanceinertia' to fix Element name 'link3'"),
    (BARE.replace('axis="0 0.6 0.8"', 'axis="0 0 0"'), {}, "axis too small in joint Element name 'joint4'"),
    (BARE.replace('<compiler angle="radian"', '<compiler angle="radian" inertiafromgeom="true"').replace(
        '<inertial pos="0.05 0 0" mass="1.5"', '<geom type="box" size="0.05 0.02 0.02" mass="1.5"/><inertial '
        'pos="0.05 0 0" mass="1.5"'), {},
     "Pinocchio's D\\(q\\) differs from MuJoCo's by .* a compiler option Pinocchio does not apply \\(inertiafromgeom"),
    ('<mujoco><worldbody><body name="a"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>'
     "</mujoco>", {}, "it has no joint: nothing to control"),
])
def test_what_we_cannot_represent_is_refused_by_name(tmp_path: Path, text: str, kwargs: dict[str, object],
                                                     message: str, capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(pa.RobotLoadError, match=message if "\\(" in message else re.escape(message)) as caught:
        load(tmp_path, text, **kwargs)
    assert str(tmp_path / "arm.xml") in str(caught.value)
    assert capfd.readouterr().err == ""  # neither parser's own words on stderr


def test_a_missing_file_and_a_folder_are_refused(tmp_path: Path) -> None:
    with pytest.raises(pa.RobotLoadError, match=r"nowhere\.xml: no such file"):
        pa.Robot.from_mjcf(tmp_path / "nowhere.xml")
    with pytest.raises(pa.RobotLoadError, match="no such file"):
        pa.Robot.from_mjcf(tmp_path)


def test_the_pinocchio_mujoco_check_can_be_skipped_explicitly(tmp_path: Path) -> None:
    text = BARE.replace('<compiler angle="radian"', '<compiler angle="radian" inertiafromgeom="true"')
    text = text.replace('<inertial pos="0.05 0 0" mass="1.5"', '<geom type="box" size="0.05 0.02 0.02" mass="1.5"/>'
                                                               '<inertial pos="0.05 0 0" mass="1.5"')
    assert load(tmp_path, text, check=False).nv == 4


def test_a_singular_mass_matrix_is_refused_by_joint(tmp_path: Path) -> None:
    """Two joints about the same axis, the body between them weighing almost nothing: D's rows for them are almost
    the same (MuJoCo compiles it; D(q)'s Cholesky pivots span 1e-6)."""
    text = ("<mujoco><worldbody><body name=\"a\"><joint name=\"j1\" range=\"-1 1\"/><inertial pos=\"0 0 0\" "
            "mass=\"1e-6\" diaginertia=\"1e-13 1e-13 1e-13\"/><body name=\"b\"><joint name=\"j2\" "
            "range=\"-1 1\"/><inertial pos=\"0.2 0 0\" mass=\"2\" diaginertia=\"0.01 0.02 0.02\"/><site "
            "name=\"tcp\"/></body></body></worldbody></mujoco>")
    with pytest.raises(pa.RobotLoadError, match=r"the mass matrix D\(q\) is singular .* \(near joint 'j"):
        load(tmp_path, text)
    assert load(tmp_path, text.replace('mass="1e-6" diaginertia="1e-13 1e-13 1e-13"',
                                       'mass="1" diaginertia="0.01 0.01 0.01"')).tool_frame == "tcp"


def test_without_mujoco_the_extra_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    refuse_import(monkeypatch, "mujoco")
    with pytest.raises(pa.ConfigError, match=r"pip install 'piecewise_adaptive\[mujoco\]'"):
        load(tmp_path)


@pytest.mark.parametrize(("change", "message"), [
    (('armature="0.01" damping="0.1"', 'armature="-0.03" damping="0.1"'), r"joint 'joint4' has armature -0.03 kg·m²"),
    (('armature="0.01" damping="0.1"', 'armature="0.01" damping="-0.1"'), r"joint 'joint4' has damping -0.1 N·m·s/rad"),
])
def test_a_file_is_held_to_the_values_a_model_built_in_code_is(tmp_path: Path, change: tuple[str, str],
                                                                message: str) -> None:
    """Armature, damping and friction below zero are refused by joint at load, as pa.Robot(model) refuses them."""
    assert change[0] in ARM
    path = tmp_path / "arm.xml"
    path.write_text(ARM.replace(change[0], change[1]))
    with pytest.raises(pa.RobotLoadError, match=message):
        pa.Robot.from_mjcf(path)
