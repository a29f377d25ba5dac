"""Robot: the regressor identity W θ = τ for every bundled arm, payloads, link overrides, bad input."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import Body, Tree, arm_urdf, friction_arm, physical_inertia, trees
from hypothesis import given
from hypothesis import strategies as st

import piecewise_adaptive as pa
from piecewise_adaptive.model import bundled as _examples
from piecewise_adaptive.model.payloads import Payload


def _samples(rng: np.random.Generator, n: int, count: int = 100) -> np.ndarray:
    return rng.uniform(-np.pi, np.pi, size=(count, 3, n))


@pytest.mark.parametrize("name", pa.Robot.examples())
@pytest.mark.parametrize("friction", [False, True])
def test_regressor_equals_inverse_dynamics(name: str, friction: bool, rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example(name, friction=friction)
    theta = robot.parameters()
    errors = [np.abs(robot.regressor(q, v, a) @ theta - robot.inverse_dynamics(q, v, a)).max()
              for q, v, a in _samples(rng, robot.nv)]
    assert np.max(errors) < 1e-9  # np.max, not max(): a NaN must fail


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


def test_the_layout_blocks_tile_theta() -> None:
    """inertial | armature [| viscous | coulomb]: contiguous from 0 to n_parameters (the laws index θ by them)."""
    bare = pa.Robot.from_example("ur5")
    with_friction = pa.Robot.from_example("ur5", friction=True)
    for robot, friction in ((bare, False), (with_friction, True)):
        lay = robot.layout
        assert robot.friction is friction
        assert (lay.viscous is None, lay.coulomb is None) == (not friction, not friction)
        blocks = [lay.inertial, lay.armature, *([lay.viscous, lay.coulomb] if friction else [])]
        assert [(b.start, b.stop) for b in blocks] == [(0, 60), (60, 66), (66, 72), (72, 78)][: len(blocks)]
        assert robot.n_parameters == lay.size == len(robot.parameter_names()) == len(robot.parameters())
    # a model handed to the constructor has no friction columns unless asked for
    assert pa.Robot(bare.model.copy(), name="bare").n_parameters == 66


def test_friction_in_every_dynamics_path(rng: np.random.Generator) -> None:
    """Viscous F_v q̇ and Coulomb F_c sign(q̇) in τ, q̈, W and Y; a joint at rest (q̇ = 0) feels no Coulomb torque."""
    arm, _ = friction_arm()
    lay = arm.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    theta = arm.parameters()
    f_v, f_c = theta[lay.viscous], theta[lay.coulomb]
    assert np.array_equal(f_v, arm.model.damping)
    assert np.array_equal(f_c, arm.model.friction)
    assert f_v.min() > 0.0
    assert f_c.min() > 0.0
    q, a, v_r, a_r = rng.uniform(-1.0, 1.0, (4, 6))
    v = np.array([0.0, 0.5, -0.5, 0.0, 1.0, -2.0])  # two joints at rest
    rigid = np.asarray(pin.rnea(arm.model, arm.model.createData(), q, v, a))
    tau = arm.inverse_dynamics(q, v, a)
    assert np.allclose(tau - rigid, f_v * v + f_c * np.sign(v), rtol=0.0, atol=1e-12)
    assert np.allclose(arm.forward_dynamics(q, v, tau), a, rtol=0.0, atol=1e-9)
    assert np.allclose(arm.regressor(q, v, a) @ theta, tau, rtol=0.0, atol=1e-9)
    # Y θ = D a_r + C(q, q̇) q̇_r + g + F_v q̇_r + F_c sign(q̇_r): the Coulomb sign is the reference velocity's
    data = arm.model.createData()
    d = arm.mass_matrix(q)
    c = pin.computeCoriolisMatrix(arm.model, data, q, v)
    g = pin.computeGeneralizedGravity(arm.model, data, q)
    expected = d @ a_r + c @ v_r + g + f_v * v_r + f_c * np.sign(v_r)
    assert np.allclose(arm.slotine_li_regressor(q, v, v_r, a_r) @ theta, expected, rtol=0.0, atol=1e-9)


def test_a_copy_is_independent_and_keeps_what_the_arm_was_loaded_with(tmp_path: Path) -> None:
    text = arm_urdf(3)
    loaded = pa.Robot.from_urdf_text(text, name="mine", friction=True, locked_joints={"joint3": 0.5},
                                     package_dirs=[tmp_path], tool_frame="link1")
    arm = loaded.with_payload(1.5, [0.0, 0.0, 0.1])  # a copy too
    assert loaded.urdf_xml is not None
    assert '<joint name="joint3" type="fixed">' in loaded.urdf_xml  # as loaded: the locked joint folded in
    for copy in (arm, arm.copy(), arm.with_parameters(arm.parameters())):
        assert (copy.name, copy.friction, copy.urdf_xml, copy.package_dirs, copy.locked_joints, copy.tool_frame) == (
            "mine", True, loaded.urdf_xml, (str(tmp_path),), {"joint3": 0.5}, "link1")
        assert copy.payloads == (Payload("link1", 1.5, (0.0, 0.0, 0.1), (0.0,) * 9),)
        assert copy.n_parameters == 2 * 10 + 3 * 2
        assert np.array_equal(copy.parameters(), arm.parameters())
    assert arm.copy().model is not arm.model
    theta = arm.parameters()
    other = arm.copy().assign_parameters(2.0 * theta)
    assert np.allclose(other.parameters(), 2.0 * theta, rtol=1e-12, atol=0.0)
    assert np.array_equal(arm.parameters(), theta)  # the original is untouched


def test_parameters_are_named_after_the_links_that_carry_them() -> None:
    arm = pa.Robot.from_urdf_text(arm_urdf(2), friction=True)
    body = ["m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz"]
    assert arm.parameter_names() == [*(f"link1.{p}" for p in body), *(f"link2.{p}" for p in body),
                                     "joint1.armature", "joint2.armature", "joint1.viscous", "joint2.viscous",
                                     "joint1.coulomb", "joint2.coulomb"]
    # a model built in code, without link frames: its joints lend their names
    model = pin.Model()
    hinge = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "hinge")
    model.appendBodyToJoint(hinge, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.5), pin.SE3.Identity())
    model.addJointFrame(hinge)
    coded = pa.Robot(model, name="coded")
    assert coded.parameter_names() == [*(f"hinge.{p}" for p in body), "hinge.armature"]
    assert repr(coded) == "Robot('coded', nv=1, n_parameters=11)"


def test_continuous_joints_load_as_angles() -> None:
    kinova = pa.Robot.from_example("kinova")
    assert kinova.model.nq == kinova.nv == 6


def test_a_bundled_arm_keeps_its_name_options_and_mesh_folders() -> None:
    arm = pa.Robot.from_example("ur5", friction=True)
    assert arm.name == "ur5"
    assert arm.friction
    assert arm.layout.coulomb is not None
    assert arm.package_dirs == _examples.lookup("ur5").package_dirs  # where its package:// meshes resolve
    assert arm.package_dirs
    assert arm.tool_frame == "tool0"


def test_loading_rotor_data_prints_nothing(capfd: pytest.CaptureFixture[str]) -> None:
    pa.Robot.from_example("talos_arm")
    assert capfd.readouterr().out == ""


@pytest.mark.parametrize("from_file", [False, True])
def test_loading_options_reach_the_robot(from_file: bool, tmp_path: Path) -> None:
    text = arm_urdf(3)
    options: dict[str, object] = {"name": "mine", "friction": True, "locked_joints": {"joint3": 0.5},
                                  "tool_frame": "link1", "package_dirs": [tmp_path]}
    path = tmp_path / "own_arm.urdf"
    path.write_text(text)
    robot = pa.Robot.from_urdf(path, **options) if from_file else pa.Robot.from_urdf_text(text, **options)  # type: ignore[arg-type]
    assert (robot.name, robot.nv, robot.locked_joints, robot.tool_frame) == ("mine", 2, {"joint3": 0.5}, "link1")
    assert robot.friction
    assert robot.n_parameters == 2 * 10 + 3 * 2
    assert robot.package_dirs == (str(tmp_path),)
    # without options: named after the file (or "robot"), no friction, no folders, the flange as tool
    plain = pa.Robot.from_urdf(path) if from_file else pa.Robot.from_urdf_text(text)
    assert (plain.name, plain.friction, plain.n_parameters) == ("own_arm" if from_file else "robot", False, 33)
    assert (plain.package_dirs, plain.locked_joints, plain.tool_frame) == ((), {}, "flange")


def test_the_load_checks_can_be_skipped_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "arm.urdf"
    path.write_text(arm_urdf(3, link_inertia={1: '<inertia ixx="0.1" iyy="0.1" izz="0.5" ixy="0" ixz="0" iyz="0"/>'}))
    with pytest.raises(pa.RobotLoadError, match="triangle inequality"):
        pa.Robot.from_urdf(path)
    assert pa.Robot.from_urdf(path, check=False).nv == 3


def test_gravity_is_set_in_the_base_frame() -> None:
    robot = pa.Robot.from_urdf_text(arm_urdf(2), gravity=[0.0, -9.81, 0.0])
    assert robot.gravity.tolist() == [0.0, -9.81, 0.0]


def test_joint_units_follow_the_joint_kind() -> None:
    robot = pa.Robot.from_urdf_text(arm_urdf(2, prismatic=(1,)))
    units = {"position": ["rad", "m"], "velocity": ["rad/s", "m/s"], "acceleration": ["rad/s²", "m/s²"],
             "effort": ["N·m", "N"]}
    assert {k: [robot.joint_unit(j, k) for j in range(2)] for k in units} == units


def test_a_link_wins_over_a_joint_of_the_same_name() -> None:
    # a fixed link named "joint2" 0.2 m beyond link2: the name now means a joint frame and a link frame
    extra = ('<link name="joint2"/><joint name="joint2_fixed" type="fixed"><parent link="link2"/>'
             '<child link="joint2"/><origin xyz="0 0 0.2"/></joint>')
    robot = pa.Robot.from_urdf_text(arm_urdf(3, extra=extra))
    index = robot.frame_index("joint2")
    assert robot.model.frames[index].type == pin.FrameType.BODY
    assert robot.frame_index("link2") != index
    on_link = robot.with_payload(1.0, [0.0, 0.0, 0.0], frame="joint2")
    assert np.allclose(on_link.parameters(), robot.with_payload(1.0, [0.0, 0.0, 0.2], frame="link2").parameters(),
                       rtol=0.0, atol=1e-12)


def test_a_payload_is_recorded_so_that_it_can_be_put_on_again(ur5: pa.Robot) -> None:
    inertia = np.array([[0.01, 0.001, 0.0], [0.001, 0.02, 0.0], [0.0, 0.0, 0.015]])
    carrying = ur5.with_payload(2.0, [0.0, 0.01, 0.1], inertia).with_payload(0.5, [0.0, 0.0, 0.05],
                                                                             frame="wrist_3_link")
    assert carrying.payloads == (Payload("tool0", 2.0, (0.0, 0.01, 0.1), tuple(inertia.ravel().tolist())),
                                 Payload("wrist_3_link", 0.5, (0.0, 0.0, 0.05), (0.0,) * 9))
    again = ur5
    for p in carrying.payloads:
        again = again.with_payload(p.mass, p.com, np.reshape(p.inertia, (3, 3)), frame=p.frame)
    assert np.array_equal(again.parameters(), carrying.parameters())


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


@pytest.mark.parametrize(
    ("call", "what"),
    [
        (lambda r: r.inverse_dynamics(np.zeros(5), np.zeros(6), np.zeros(6)), "q [rad]"),
        (lambda r: r.regressor(np.zeros(6), np.zeros(5), np.zeros(6)), "v [rad/s]"),
        (lambda r: r.inverse_dynamics(np.zeros(6), np.zeros(6), np.zeros(5)), "a [rad/s²]"),
        (lambda r: r.forward_dynamics(np.zeros(6), np.zeros(6), np.zeros(5)), "tau [N·m]"),
        (lambda r: r.mass_matrix(np.zeros(7)), "q"),
        (lambda r: r.slotine_li_regressor(np.zeros(5), np.zeros(6), np.zeros(6), np.zeros(6)), "q"),
        (lambda r: r.slotine_li_regressor(np.zeros(6), np.zeros(5), np.zeros(6), np.zeros(6)), "v"),
        (lambda r: r.slotine_li_regressor(np.zeros(6), np.zeros(6), np.zeros(5), np.zeros(6)), "v_r"),
        (lambda r: r.slotine_li_regressor(np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(5)), "a_r"),
        (lambda r: r.with_parameters(np.zeros(5)), "theta"),
        (lambda r: r.with_payload(-1.0, [0.0, 0.0, 0.0]), "payload mass [kg]"),
        (lambda r: r.with_payload(1.0, [0.0, 0.0]), "payload com [m]"),
        (lambda r: r.with_payload(1.0, [0.0, 0.0, 0.0], [[0.1, 0.1]]), "payload inertia [kg·m²]"),
        (lambda r: r.with_link_inertia("forearm_link", -1.0, [0, 0, 0], [0.1] * 3), "mass of link 'forearm_link' [kg]"),
        (lambda r: r.with_link_inertia("forearm_link", 1.0, [0, 0], [0.1] * 3), "com of link 'forearm_link' [m]"),
        (lambda r: r.with_link_inertia("forearm_link", 1.0, [0, 0, 0], [0.1] * 2),
         "inertia of link 'forearm_link' [kg·m²]"),
        (lambda r: pa.Robot.from_urdf_text(arm_urdf(2), gravity=[0.0, -9.81]), "gravity [m/s²]"),
    ],
)
def test_bad_input_is_refused_naming_the_argument(ur5: pa.Robot, call: Callable[[pa.Robot], object],
                                                  what: str) -> None:
    with pytest.raises(pa.ConfigError) as info:
        call(ur5)
    assert info.value.what == what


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
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_regressor_equals_rnea_on_random_arms(tree: Tree, data: st.DataObject) -> None:
    robot = pa.Robot.from_urdf_text(tree.urdf())
    assert robot.nv == len(tree.moving)
    q, v, _, a = _state(data.draw, robot)
    theta = robot.parameters()
    assert _close(robot.regressor(q, v, a) @ theta, robot.inverse_dynamics(q, v, a)), tree.urdf()
    assert _close(robot.inverse_dynamics(q, v, a), np.asarray(pin.rnea(robot.model, robot.data, q, v, a)))


@given(tree=trees(), data=st.data())
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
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


@pytest.mark.slow
@pytest.mark.mutation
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


@pytest.mark.slow
@pytest.mark.mutation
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


def test_a_robot_knows_the_file_its_model_came_from(tmp_path: Path) -> None:
    """``Robot.file``: the URDF path, carried by every variant (a payload, new parameters); None for URDF text."""
    (tmp_path / "arm.urdf").write_text(arm_urdf(2))
    arm = pa.Robot.from_urdf(tmp_path / "arm.urdf")
    assert arm.file == str(tmp_path / "arm.urdf")
    assert arm.with_payload(1.0, [0.0, 0.0, 0.05]).file == arm.file
    assert arm.with_parameters(arm.parameters()).file == arm.file
    assert pa.Robot.from_urdf_text(arm_urdf(2)).file is None
