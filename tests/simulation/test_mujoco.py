"""A plant we did not write: MuJoCo agrees with Pinocchio on every mode, and the UR5 cycle learns on it."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf, refuse_import

import piecewise_adaptive as pa
from piecewise_adaptive.model import mjcf

mujoco = pytest.importorskip("mujoco", reason="the [mujoco] extra (make test installs it)")
from piecewise_adaptive.simulation.mujoco import MujocoPlant, simulate_on_mujoco  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "mujoco_loop.py"
EPS = float(np.finfo(float).eps)


def _accelerations(plant: MujocoPlant, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    plant.reset(q, v)
    plant.data.qfrc_applied[:] = tau
    mujoco.mj_forward(plant.model, plant.data)
    return np.array(plant.data.qacc)


@pytest.mark.parametrize("arm", ["ur5", "own"])
def test_both_engines_agree_in_every_mode(arm: str, rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example("ur5") if arm == "ur5" else pa.Robot.from_urdf_text(
        arm_urdf(4, prismatic=(2,)), name="own")
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(2.5, [0.02, -0.01, 0.1], [0.01, 0.02, 0.015])),
             pa.Mode("link", robot.with_link_inertia(robot.body_name(2), 4.0, [0.0, 0.05, 0.1], [0.05, 0.04, 0.03]))]
    plant = MujocoPlant(robot, modes, 1e-3)
    for index, mode in enumerate(modes):
        plant.set_mode(index)
        for _ in range(5):
            q, v, tau = rng.uniform(-1.0, 1.0, (3, robot.nv)) * [[0.1], [1.0], [10.0]]
            expected = mode.robot.forward_dynamics(q, v, tau)
            assert np.allclose(_accelerations(plant, q, v, tau), expected, rtol=1e-8, atol=1e-8), mode.name


def test_missing_mujoco_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    refuse_import(monkeypatch, "mujoco")
    with pytest.raises(pa.ConfigError, match=r"pip install 'piecewise_adaptive\[mujoco\]'"):
        MujocoPlant(pa.Robot.from_example("two_link"), [], 1e-3)


@pytest.fixture(scope="module")
def cycle() -> dict[str, pa.Visits]:
    sc = pa.load_scenario("ur5_payload_cycle")
    segments = sc.schedule.segments(sc.simulation.duration)
    out = {}
    for kind in ("slotine_li_bank", "slotine_li", "mode_bank", "computed_torque"):
        # gradient learning: the README's "A plant we did not write" figures (the default's: test_factory, rough arms)
        law = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind, learning="gradient"))
        result = simulate_on_mujoco(law.robot, law.modes, [s.mode for s in segments], [s.start for s in segments],
                                    pa.make_controller(law), law.q0, law.v0, sc.simulation.duration)
        out[kind] = result.visits()
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("bank", "single"), [("slotine_li_bank", "slotine_li"), ("mode_bank", "computed_torque")])
def test_the_ur5_cycle_learns_on_mujoco(cycle: dict[str, pa.Visits], bank: str, single: str) -> None:
    for mode, rms in cycle[bank].rms_by_mode().items():
        assert len(rms) == 5
        # measured (docs/site/howto/mujoco-plant.md): fifth/first 0.23 and 0.21 (slotine_li_bank), 0.14 and
        # 0.12 (mode_bank); bounds 0.35 and 0.22 (1.5× margins), so a learner half as good fails
        assert rms[4] <= {"slotine_li_bank": 0.35, "mode_bank": 0.22}[bank] * rms[0], (bank, mode, rms)
    for b, s in zip(cycle[bank], cycle[single], strict=True):
        if b.number >= 2:
            assert b.rms_error < s.rms_error, (bank, b.mode, b.number)


@pytest.mark.slow
def test_the_example_runs(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(EXAMPLE), "--duration", "2", "--out", str(tmp_path)],  # noqa: S603
                          capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "empty      visit 1: RMS |q - q_d| = " in done.stdout
    assert (tmp_path / "mujoco_loop.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # its figure, not in the repo's out/


# ---------------------------------------------------------------------------------------------------- the user's MJCF
def _mjcf_arm(tmp_path: Path, **kwargs: object) -> pa.Robot:
    from model.test_mjcf import ARM  # noqa: PLC0415 (an arm as Menagerie writes one: armature, damping, frictionloss, a hand)

    (tmp_path / "arm.xml").write_text(ARM)
    return pa.Robot.from_mjcf(tmp_path / "arm.xml", **kwargs)  # type: ignore[arg-type]


OPEN = {"finger_joint1": 0.03, "finger_joint2": 0.03}


@pytest.mark.parametrize("locked", [OPEN, OPEN | {"joint4": 0.7}, OPEN | {"joint2": -0.4}],
                         ids=["fingers", "and the tilted wrist", "and the shoulder"])
def test_the_mjcf_plant_is_the_users_file_and_agrees_with_the_robot_in_every_mode(
        tmp_path: Path, rng: np.random.Generator, locked: dict[str, float]) -> None:
    """The fingers (and an arm joint) welded where they are held, what coupled them gone, the file's joint terms
    kept; D(q) and c + g of every mode (a payload at the attachment site, a heavier link3) are the mode robot's to
    ROUNDING n ε of the largest entry (the bound of tests/model/test_mjcf.py, measured there)."""
    from model.test_mjcf import ROUNDING  # noqa: PLC0415

    robot = _mjcf_arm(tmp_path, friction=True, locked_joints=locked)
    modes = [pa.Mode("empty", robot),
             pa.Mode("part", robot.with_payload(1.5, [0.02, -0.01, 0.05], [0.01, 0.02, 0.015])),
             pa.Mode("link", robot.with_link_inertia("link3", 4.0, [0.1, 0.02, 0.0], [0.01, 0.05, 0.05]))]
    plant = MujocoPlant(robot, modes, 1e-3)
    m = plant.model
    assert [m.joint(j).name for j in range(m.njnt)] == robot.joint_names
    assert (m.neq, m.nu, m.nkey) == (0, 6 - len(locked), 0)  # the fingers' equality and servo, the keyframe: gone
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST  # the file's own integrator
    assert m.dof_armature.tolist() == robot.model.armature.tolist()
    assert m.dof_damping.tolist() == robot.model.damping.tolist()
    assert m.dof_frictionloss.tolist() == robot.model.friction.tolist()
    n = robot.nv
    for index, mode in enumerate(modes):
        plant.set_mode(index)
        for _ in range(5):
            q, v = rng.uniform(-1.0, 1.0, (2, n)) * np.where(robot.prismatic, 0.1, 1.5)
            plant.reset(q, v)
            d_mj = mjcf.full_mass_matrix(mujoco, m, plant.data)
            bias = pin.rnea(mode.robot.model, mode.robot.data, q, v, np.zeros(n))
            assert np.abs(d_mj - mode.robot.mass_matrix(q)).max() <= ROUNDING * n * EPS * np.abs(d_mj).max(), mode.name
            assert np.abs(plant.data.qfrc_bias - bias).max() <= ROUNDING * n * EPS * np.abs(bias).max(), mode.name


def test_a_tendon_driven_hand_is_welded_with_its_tendon_and_actuator_gone(tmp_path: Path) -> None:
    from model.test_mjcf import TENDON_HAND  # noqa: PLC0415

    (tmp_path / "hand.xml").write_text(TENDON_HAND)
    robot = pa.Robot.from_mjcf(tmp_path / "hand.xml", locked_joints=OPEN)
    plant = MujocoPlant(robot, [pa.Mode("empty", robot)], 1e-3)
    assert (plant.model.ntendon, plant.model.neq, plant.model.nu) == (0, 0, 4)
    q = np.array([0.3, -0.2, 0.05, 0.4])
    plant.reset(q, np.zeros(4))
    assert np.allclose(mjcf.full_mass_matrix(mujoco, plant.model, plant.data), robot.mass_matrix(q), rtol=1e-12,
                       atol=1e-14)


def test_a_payload_lands_on_the_body_of_the_tool_frame(tmp_path: Path) -> None:
    robot = _mjcf_arm(tmp_path)
    plant = MujocoPlant(robot, [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(1.5, [0, 0, 0.05]))], 1e-3)
    before = np.array(plant.model.body_mass)
    plant.set_mode(1)
    added = np.array(plant.model.body_mass) - before
    link4 = plant.model.body("link4").id  # the attachment site's body
    assert added[link4] == pytest.approx(1.5, abs=1e-12)
    assert np.abs(np.delete(added, link4)).max() <= 1e-12
    plant.set_mode(0)
    assert np.allclose(plant.model.body_mass, before, rtol=1e-12, atol=1e-12)


def test_torques_reach_the_joints_through_the_files_actuators_within_their_ranges(tmp_path: Path) -> None:
    """Below the limits τ is the joints' actuator torque; beyond them MuJoCo clips it where the robot's limits
    (read from the same actuators) are."""
    robot = _mjcf_arm(tmp_path)
    plant = MujocoPlant(robot, [pa.Mode("empty", robot)], 1e-3)
    plant.reset(np.zeros(4), np.zeros(4))
    tau = np.array([10.0, -20.0, 50.0, -3.0])
    plant.step(tau)
    assert np.allclose(plant.data.qfrc_actuator, tau, rtol=1e-12, atol=0.0)
    plant.reset(np.zeros(4), np.zeros(4))
    plant.step(np.array([1e4, -1e4, 1e4, -1e4]))
    assert np.allclose(plant.data.qfrc_actuator, [40.0, -30.0, 100.0, -8.0], rtol=1e-12, atol=0.0)
    assert robot.effort_limit.tolist() == [40.0, 30.0, 100.0, 8.0]


def test_a_plant_of_another_file_and_a_mismatched_one(tmp_path: Path) -> None:
    """The controller's model is the user's to choose (here without the hand's joints in the file's damping), the
    plant is the file given; a file whose joints are not the robot's is refused by name."""
    from model.test_mjcf import ARM, BARE  # noqa: PLC0415

    robot = _mjcf_arm(tmp_path, locked_joints=OPEN)
    (tmp_path / "worn.xml").write_text(ARM.replace('damping="0.5"', 'damping="2.5"'))
    plant = MujocoPlant(robot, [pa.Mode("empty", robot)], 1e-3, mjcf=tmp_path / "worn.xml")
    assert plant.model.dof_damping.tolist() == [2.5, 2.5, 2.5, 0.1]
    (tmp_path / "bare.xml").write_text(BARE.replace('name="joint4"', 'name="wrist"').replace('joint="joint4"',
                                                                                             'joint="wrist"'))
    with pytest.raises(pa.ConfigError, match=r"MuJoCo plant joints: got \['joint1', 'joint2', 'joint3', 'wrist'\]"):
        MujocoPlant(robot, [pa.Mode("empty", robot)], 1e-3, mjcf=tmp_path / "bare.xml")
    (tmp_path / "broken.xml").write_text("<mujoco><worldbody>")
    with pytest.raises(pa.ConfigError, match="an MJCF file MuJoCo compiles"):
        MujocoPlant(robot, [pa.Mode("empty", robot)], 1e-3, mjcf=tmp_path / "broken.xml")


def test_a_robot_from_neither_file_is_refused() -> None:
    robot = pa.Robot.from_example("two_link")
    bare = pa.Robot(robot.model, name="bare")
    with pytest.raises(pa.ConfigError, match=r"a robot loaded from a URDF or an MJCF file \(or mjcf=...\)"):
        MujocoPlant(bare, [pa.Mode("empty", bare)], 1e-3)


@pytest.mark.parametrize("kind", ["slotine_li_bank", "mode_bank"])
@pytest.mark.slow
def test_the_loop_runs_on_the_users_mjcf_as_on_pinocchio(tmp_path: Path, kind: str) -> None:
    """Two modes (empty, 0.5 kg at the tool), 2 s at 1 kHz, friction in the controller's model: per visit, MuJoCo's
    plant (frictionloss as its dry-friction constraint) tracks within 2× of the same scenario on Pinocchio's plant
    (sign friction). Measured: within 1.15× (4 s, both laws); a plant without the payload, the locked fingers or
    the actuators' gears is further off."""
    from model.test_mjcf import ARM  # noqa: PLC0415
    from test_scenario import MJCF_SCENARIO  # noqa: PLC0415

    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "arm.xml").write_text(ARM)
    data = tomllib.loads(MJCF_SCENARIO) | {"controller": {"kind": kind}}
    data["robot"] = {"mjcf": "models/arm.xml", "friction": True}
    data["simulation"] = {"duration": 2.0, "control": "sampled", "control_rate": 1000.0}
    sc = pa.Scenario.from_dict(data, tmp_path)
    segments = sc.schedule.segments(sc.simulation.duration)
    on_mujoco = simulate_on_mujoco(sc.robot, sc.modes, [s.mode for s in segments], [s.start for s in segments],
                                   pa.make_controller(sc), sc.q0, sc.v0, sc.simulation.duration).visits()
    on_pinocchio = sc.run().visits()
    assert len(on_mujoco) == len(on_pinocchio) == 4
    for ours, theirs in zip(on_mujoco, on_pinocchio, strict=True):
        assert ours.rms_error <= 2.0 * theirs.rms_error, (kind, ours.mode, ours.number)
        assert theirs.rms_error <= 2.0 * ours.rms_error, (kind, ours.mode, ours.number)


@pytest.mark.slow
def test_a_scenario_runs_on_mujoco_and_its_record_names_both_files(tmp_path: Path) -> None:
    """``[simulation] plant = "mujoco"``: the scenario's own loop on MuJoCo's arm, built from ``plant_file``
    (relative to the scenario, here a worn copy of the model's file) or the robot's own; the run is the one
    ``simulate_on_mujoco`` gives with the scenario's controller (the same computation: equal to rounding), and its
    record, saved and loaded, says which file the controller's model and which the plant came from."""
    from model.test_mjcf import ARM  # noqa: PLC0415
    from test_scenario import MJCF_SCENARIO  # noqa: PLC0415

    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "arm.xml").write_text(ARM)
    (tmp_path / "models" / "worn.xml").write_text(ARM.replace('damping="0.5"', 'damping="2.5"'))
    data = tomllib.loads(MJCF_SCENARIO)
    data["robot"] = {"mjcf": "models/arm.xml", "friction": True}
    data["simulation"] = {"duration": 1.0, "control": "sampled", "plant": "mujoco", "plant_file": "models/worn.xml"}
    sc = pa.Scenario.from_dict(data, tmp_path)
    result = sc.run()
    segments = sc.schedule.segments(sc.simulation.duration)
    direct = simulate_on_mujoco(sc.robot, sc.modes, [s.mode for s in segments], [s.start for s in segments],
                                pa.make_controller(sc), sc.q0, sc.v0, 1.0, mjcf=tmp_path / "models" / "worn.xml",
                                log_every=1)
    np.testing.assert_allclose(result.q, direct.q, rtol=0.0, atol=1e-12)
    info = pa.Result.load(result.save(tmp_path / "run.npz")).info
    assert (info.plant, info.plant_file) == ("mujoco", str((tmp_path / "models" / "worn.xml").resolve()))
    assert info.robot.file == str((tmp_path / "models" / "arm.xml").resolve())
    del data["simulation"]["plant_file"]
    own = pa.Scenario.from_dict(data, tmp_path).run().info
    assert own.plant_file == own.robot.file == str((tmp_path / "models" / "arm.xml").resolve())
    assert pa.Scenario.from_dict(data | {"simulation": {"duration": 1.0, "control": "sampled"}},
                                 tmp_path).run().info.plant == "model"


@pytest.mark.parametrize(("extra", "key", "valid"), [
    ({"control": "continuous"}, "simulation control", "'sampled' with plant = 'mujoco'"),
    ({"coulomb": 0.5}, "simulation coulomb", "0 with plant = 'mujoco'"),
    ({"velocity_noise": 1e-3}, "simulation velocity_noise", "0 with plant = 'mujoco' (its q and q̇ are MuJoCo's"),
    ({"acceleration": "noisy"}, "simulation acceleration", "'exact'"),
])
def test_what_mujocos_loop_would_not_honour_is_refused_by_name(extra: dict[str, object], key: str, valid: str) -> None:
    settings = {"duration": 1.0, "control": "sampled", "plant": "mujoco"} | extra
    with pytest.raises(pa.ConfigError, match=key) as error:
        pa.SimulationSettings(**settings)  # type: ignore[arg-type]
    assert valid in str(error.value)


def test_a_plant_file_needs_the_mujoco_plant_and_a_plant_is_one_of_two() -> None:
    with pytest.raises(pa.ConfigError, match=r"simulation plant_file: got 'arm.xml', expected no plant_file with "
                                             r"plant = 'model' \(it names the MJCF of plant = 'mujoco'\)"):
        pa.SimulationSettings(duration=1.0, plant_file="arm.xml")
    with pytest.raises(pa.ConfigError, match=r"simulation plant_file: got 3, expected an MJCF file's path"):
        pa.SimulationSettings(duration=1.0, plant="mujoco", control="sampled", plant_file=3)  # type: ignore[arg-type]
    with pytest.raises(pa.UnknownNameError, match=r"bullet.*'model', 'mujoco'"):
        pa.SimulationSettings(duration=1.0, plant="bullet")  # type: ignore[arg-type]
