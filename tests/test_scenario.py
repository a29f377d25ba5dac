"""Scenarios: every bundled file loads and matches the thesis tables; bad input is refused up front."""

from __future__ import annotations

import dataclasses
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.scenario import SCENARIO_DIR
from piecewise_adaptive.simulation.sampled import torque_limits


@pytest.mark.parametrize("name", pa.bundled_scenarios())
def test_bundled_scenarios_load(name: str) -> None:
    sc = pa.load_scenario(name)
    assert sc.description
    assert sc.build_controller().kind == sc.controller.kind


def test_the_bundle_has_the_four_thesis_cases_and_the_ur5_cycle() -> None:
    assert {"thesis_case1_nominal", "thesis_case2_nominal", "thesis_case1_adaptive", "thesis_case2_adaptive",
            "thesis_case1_existing", "ur5_payload_cycle"} <= set(pa.bundled_scenarios())


def _m2_lc2_i2(mode: pa.Mode) -> tuple[float, float, float]:
    link2 = mode.robot.parameters()[10:20]  # [m, mc_x, mc_y, mc_z, Ixx, Ixy, Iyy, ...] at joint 2
    m, mcx, iyy = link2[0], link2[1], link2[6]
    lc2 = mcx / m
    return round(m, 9), round(lc2, 9), round(iyy - m * lc2**2, 9)


@pytest.mark.parametrize(
    ("name", "modes", "period", "duration", "gains"),
    [
        ("thesis_case1_nominal", [(2.8, 0.9, 0.37), (3.0, 1.0, 0.4)], 10.0, 50.0, [100, 1000]),
        ("thesis_case2_nominal", [(3, 1, 0.4), (6, 1, 0.8), (2.8, 0.9, 0.37), (3, 1, 0.4)], 20.0, 80.0,
         [100, 1000, 100, 1000]),
        ("thesis_case1_adaptive", [(6.0, 1.0, 0.8), (3.0, 1.0, 0.4)], 10.0, 100.0, [1000, 100]),
        ("thesis_case1_existing", [(6.0, 1.0, 0.8), (3.0, 1.0, 0.4)], 10.0, 100.0, [1000, 100]),
        ("thesis_case2_adaptive", [(3, 1, 0.4), (2.8, 0.9, 0.37), (6, 1, 0.8), (3, 1, 0.4)], 10.0, 40.0,
         [100, 1000, 100, 1000]),
    ],
)
def test_thesis_scenarios_follow_the_tables(
    name: str, modes: list[tuple[float, float, float]], period: float, duration: float, gains: list[float]
) -> None:
    sc = pa.load_scenario(name)
    assert [_m2_lc2_i2(m) for m in sc.modes] == [tuple(map(float, m)) for m in modes]
    segs = sc.schedule.segments(duration)
    assert all(s.end - s.start == period for s in segs)
    assert sc.simulation.duration == duration
    assert np.allclose(sc.q0, [1.0, 1.0])
    assert np.allclose(sc.v0, [-np.pi, -np.pi])
    assert np.allclose(sc.robot.gravity, [0.0, 0.0, -9.8])
    for gain, g in zip(gains, sc.builder.mode_gains(), strict=True):
        assert np.allclose(g.k0, gain)
        assert np.allclose(g.k1, gain)
    if "adaptive" in name or "existing" in name:
        assert sc.controller.gamma == 0.001
        assert sc.controller.q_weight == 0.01
        for mode in sc.modes:
            assert np.allclose(sc.builder.initial_estimate(mode), 0.8 * mode.robot.parameters())


def test_ur5_cycle_moves_all_six_joints_and_carries_3kg() -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    qd = sc.reference.evaluate_many(np.linspace(0.0, 8.0, 801))[0]
    assert np.all(qd.max(axis=0) - qd.min(axis=0) > 0.5)
    empty, carrying = sc.modes
    masses = carrying.robot.parameters()[sc.robot.layout.inertial][::10] - empty.robot.parameters()[0:60:10]
    assert masses.sum() == pytest.approx(3.0)
    assert sc.simulation.duration == 80.0
    assert sc.schedule.segments(80.0)[1].start == 8.0












def test_file_errors_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "broken.toml"
    bad.write_text("[robot\nexample = 1")
    with pytest.raises(pa.ScenarioError, match=r"broken\.toml.*TOML"):
        pa.load_scenario(bad)
    with pytest.raises(pa.UnknownNameError, match="thesis_case1_adaptive"):
        pa.load_scenario(tmp_path / "nothing.toml")
    wrong = tmp_path / "wrong.toml"
    wrong.write_text((SCENARIO_DIR / "thesis_case1_adaptive.toml").read_text().replace('"mode_bank"', '"bank"'))
    with pytest.raises(pa.UnknownNameError) as info:
        pa.load_scenario(wrong)
    assert any("wrong.toml" in note for note in info.value.__notes__)


def test_user_urdf_relative_to_the_scenario(tmp_path: Path) -> None:
    urdf = tmp_path / "arm.urdf"
    urdf.write_text((Path(pa.__file__).parent / "urdf" / "two_link_planar.urdf").read_text())
    text = (SCENARIO_DIR / "thesis_case1_nominal.toml").read_text().replace('example = "two_link"', 'urdf = "arm.urdf"')
    (tmp_path / "mine.toml").write_text(text)
    sc = pa.load_scenario(tmp_path / "mine.toml")
    assert sc.robot.name == "arm"
    result = sc.replace(duration=0.05).run()
    assert result.t[-1] == pytest.approx(0.05)


MJCF_SCENARIO = """
[robot]
mjcf = "models/arm.xml"
friction = true
tool_frame = "hand"
locked_joints = { finger_joint1 = 0.02, finger_joint2 = 0.02 }

[[modes]]
name = "empty"

[[modes]]
name = "part"
  [[modes.payloads]]
  mass = 0.5
  com = [0.0, 0.0, 0.02]

[schedule]
kind = "periodic"
sequence = ["empty", "part"]
period = 0.5

[reference]
kind = "fourier"
base_frequency = 0.5
harmonics = 2
fraction = 0.3

[simulation]
duration = 1.0
integrator = "rk4"               # the plant has the file's Coulomb friction: rk45 is refused
"""


def test_user_mjcf_relative_to_the_scenario(tmp_path: Path) -> None:
    pytest.importorskip("mujoco", reason="the [mujoco] extra reads MJCF files")
    from model.test_mjcf import ARM  # noqa: PLC0415

    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "arm.xml").write_text(ARM)
    (tmp_path / "mine.toml").write_text(MJCF_SCENARIO)
    sc = pa.load_scenario(tmp_path / "mine.toml")
    assert sc.robot.mjcf_path == str((tmp_path / "models" / "arm.xml").resolve())
    assert (sc.robot.name, sc.robot.tool_frame, sc.robot.friction) == ("arm", "hand", True)
    assert sc.robot.locked_joints == {"finger_joint1": 0.02, "finger_joint2": 0.02}
    assert sc.modes[1].robot.payloads[0].frame == "hand"
    result = sc.replace(duration=0.05).run()
    assert result.t[-1] == pytest.approx(0.05)


@pytest.mark.parametrize(("robot", "message"), [
    ({"mjcf": "models/arm.xml", "urdf": "arm.urdf"}, "give exactly one of 'example' (a bundled arm), 'urdf'"),
    ({"mjcf": "models/arm.xml", "package_dirs": ["."]}, "[robot] package_dirs: only for a URDF file"),
    ({"mjcf": "models/nowhere.xml"}, "nowhere.xml: no such file"),
    ({"mjcf": "models/arm.xml", "tool_frame": "tcp"}, "unknown tool frame in"),
    ({"mjcf": "models/arm.xml", "locked_joints": {"finger_joint1": 0.02}}, "equality 'fingers' (joint) couples"),
])
def test_a_bad_mjcf_robot_is_refused_before_any_work(tmp_path: Path, robot: dict[str, object], message: str) -> None:
    pytest.importorskip("mujoco", reason="the [mujoco] extra reads MJCF files")
    from model.test_mjcf import ARM  # noqa: PLC0415

    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "arm.xml").write_text(ARM)
    data = tomllib.loads(MJCF_SCENARIO) | {"robot": robot}
    with pytest.raises(pa.PiecewiseAdaptiveError, match=re.escape(message)):
        pa.Scenario.from_dict(data, tmp_path)


def test_python_construction_matches_toml() -> None:
    arm = pa.Robot.from_example("ur5")
    modes = [pa.Mode("empty", arm), pa.Mode("carrying", arm.with_payload(3.0, [0, 0, 0.12], frame="tool0"))]
    sc = pa.Scenario(
        robot=arm, modes=modes, schedule=pa.PeriodicSchedule(["empty", "carrying"], 0.2),
        reference=pa.Sinusoid(6, amplitude=0.2, frequency=0.5, offset=[0, -1.2, 1.5, -1.9, -1.57, 0]),
        controller=pa.ControllerSettings(kind="mode_bank", k0=100.0, k1=20.0, gamma=0.1, freeze=("armature",)),
        simulation=pa.SimulationSettings(dt=1e-3, duration=0.5), q0=np.array([0, -1.2, 1.5, -1.9, -1.57, 0]),
        v0=np.zeros(6),
    )
    result = sc.run()
    assert [v.mode for v in result.visits()] == ["empty", "carrying", "empty"]
    assert result.theta_hat.shape == (len(result.t), 2, arm.n_parameters)


@pytest.fixture(scope="module")
def pick_and_place() -> dict[str, pa.Visits]:
    sc = pa.load_scenario("ur5_pick_and_place")
    kinds = ("mode_bank", "computed_torque", "slotine_li_bank", "slotine_li")
    return {k: sc.replace(controller=dataclasses.replace(sc.controller, kind=k)).run().visits() for k in kinds}


@pytest.mark.slow
@pytest.mark.parametrize(("bank", "single"), [("mode_bank", "computed_torque"), ("slotine_li_bank", "slotine_li")])
def test_pick_and_place_bank_beats_the_single_estimate(pick_and_place: dict[str, pa.Visits], bank: str,
                                                       single: str) -> None:
    """The mode follows the gripper (pick: carrying, place: empty); at least five visits per mode; the bank is
    below the single estimate on every return and at most half of it from the 3rd visit on."""
    ours, theirs = pick_and_place[bank], pick_and_place[single]
    assert min(v.number for v in ours if v.mode == "carrying") == 1
    assert max(v.number for v in ours if v.mode == "carrying") >= 5
    for b, s in zip(ours, theirs, strict=True):
        assert (b.mode, b.number, b.start) == (s.mode, s.number, s.start)
        if b.number >= 2:
            assert b.rms_error < s.rms_error, (bank, b.mode, b.number)
        if b.number >= 3:
            # measured: at most 0.30 (computed torque, empty, 3rd visit) and 0.03 (Slotine–Li); bounds 0.5 and
            # 0.05 (1.7× margins), so a bank half as good fails for either law
            limit = 0.5 if bank == "mode_bank" else 0.05
            assert b.rms_error <= limit * s.rms_error, (bank, b.mode, b.number, b.rms_error / s.rms_error)


def test_make_controller_from_a_scenario_takes_an_explicit_torque_limit_and_refuses_a_second_source() -> None:
    """The argument used to be ignored silently with a scenario (its [simulation] torque_limit won)."""
    sc = pa.load_scenario("ur5_payload_cycle")
    assert np.array_equal(pa.make_controller(sc).limit, torque_limits(sc.robot, "urdf"))
    assert np.array_equal(pa.make_controller(sc, torque_limit=5.0).limit, np.full(6, 5.0))
    assert np.isinf(pa.make_controller(sc, torque_limit="none").limit).all()
    with pytest.raises(pa.ConfigError, match="a scenario and reference/q0"):
        pa.make_controller(sc, reference=sc.reference, q0=np.zeros(6))


def test_an_initial_state_outside_the_joint_limits_is_refused_by_joint_and_unit(tmp_path: Path) -> None:
    """From the independent check: [initial] q = -0.5 m on a slide limited to [-0.2, 0.2] m started the run there.
    It is refused like a reference that leaves the limits: the joint, the value, the limits in the joint's unit."""
    from helpers import arm_urdf  # noqa: PLC0415

    (tmp_path / "slide.urdf").write_text(arm_urdf(3, prismatic=(1,)))
    data = {
        "robot": {"urdf": "slide.urdf"}, "modes": [{"name": "empty"}],
        "schedule": {"kind": "periodic", "sequence": ["empty"], "period": 1.0},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "fraction": 0.3},
        "simulation": {"duration": 1.0},
    }
    with pytest.raises(pa.ConfigError, match=re.escape(
            "initial q of joint 'joint2' [m]: got -0.5, expected a value within its limits [-0.2, 0.2] m")):
        pa.Scenario.from_dict(data | {"initial": {"q": [0.0, -0.5, 0.0]}}, tmp_path)
    with pytest.raises(pa.ConfigError, match=re.escape("initial q of joint 'joint3' [rad]: got 3.5")):
        pa.Scenario.from_dict(data | {"initial": {"q": [0.0, 0.1, 3.5]}}, tmp_path)
    assert pa.Scenario.from_dict(data | {"initial": {"q": [0.0, 0.2, -3.0]}}, tmp_path).q0.tolist() == [0.0, 0.2, -3.0]


def test_the_law_is_built_for_the_sampled_loop_s_rate() -> None:
    """A sampled scenario's gains are set for its own control_rate (the friction floors stay below half of it); a
    continuous one for the 1 kHz of a real arm's loop."""
    sc = pa.load_scenario("ur5_payload_cycle")
    assert sc.builder.control_rate == 1000.0
    slow = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, control="sampled", control_rate=250.0))
    assert slow.builder.control_rate == 250.0


def test_make_controller_builds_a_detecting_loop_without_a_scenario() -> None:
    """``make_controller(robot=..., modes=..., detection=pa.Detection(enabled=True))``: the loop decides the mode
    (``step(..., mode=None)``); with a scenario, which brings its own ``[detection]``, it is refused."""
    from helpers import arm_urdf  # noqa: PLC0415

    arm = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    ctrl = pa.make_controller(robot=arm, modes=modes, detection=pa.Detection(enabled=True))
    assert ctrl.law.detector is not None  # type: ignore[attr-defined]
    zero = np.zeros(3)
    for k in range(3):
        ctrl.step(0.001 * k, zero, zero, None, q_des=zero, v_des=zero, a_des=zero)
    assert ctrl.mode in ("empty", "part")
    with pytest.raises(pa.ConfigError, match="detection"):
        pa.make_controller(robot=arm, modes=modes).step(0.0, zero, zero, None, q_des=zero, v_des=zero, a_des=zero)
    with pytest.raises(pa.ConfigError, match="a scenario and detection"):
        pa.make_controller("ur5_payload_cycle", detection=pa.Detection(enabled=True))
    with pytest.raises(pa.ConfigError, match=r"detection: got \{'enabled': True\}, expected a Detection"):
        pa.make_controller(robot=arm, modes=modes, detection={"enabled": True})  # type: ignore[arg-type]


def test_make_controller_refuses_a_mode_of_another_arm_naming_it() -> None:
    """A mode given an arm of another size (the two-link arm among a UR5's modes) is refused before any work, as
    ConfigError naming the mode and both sizes (it was a bare NumPy ValueError, or a ShapeError naming no mode)."""
    ur5, two = pa.Robot.from_example("ur5"), pa.Robot.from_example("two_link")
    for modes in ({"empty": ur5, "other": two}, {"other": two}):
        with pytest.raises(pa.ConfigError, match=r"mode 'other''s arm: got '2 joints, 22 parameters'.*6 joints"):
            pa.make_controller(robot=ur5, modes=modes)
    with pytest.raises(pa.ConfigError, match="mode 'x'"):
        pa.make_controller(robot=ur5, modes=[pa.Mode("x", None)])  # type: ignore[arg-type]


def test_make_controller_refuses_two_different_detections() -> None:
    """``detection=`` beside a different ``settings.detection`` is refused (the argument won silently); the same one
    in both, or the settings' default, is taken."""
    ur5 = pa.Robot.from_example("ur5")
    modes = {"empty": ur5, "part": ur5.with_payload(1.0, [0.0, 0.0, 0.05])}
    mine = pa.Detection(enabled=True, learn_time=1.0)
    settings = pa.ControllerSettings(detection=pa.Detection(enabled=True))
    with pytest.raises(pa.ConfigError, match=r"settings\.detection"):
        pa.make_controller(robot=ur5, modes=modes, settings=settings, detection=mine)
    for given in (pa.ControllerSettings(), pa.ControllerSettings(detection=mine)):
        ctrl = pa.make_controller(robot=ur5, modes=modes, settings=given, detection=mine)
        assert ctrl.law.detection == mine  # type: ignore[attr-defined]
