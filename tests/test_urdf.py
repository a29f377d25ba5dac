"""Loading a URDF: locked joints, the tool frame, prismatic units, and bad models refused at load by name,
on arms written here (not only the bundled ones)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive import _examples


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
