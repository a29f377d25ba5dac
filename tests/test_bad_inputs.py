"""Bad input, all of it in one list: models, payloads, scenario keys, command-line paths, result and bank
files. Each is refused with our own error type and a message that names the culprit, before any work."""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.cli import main

MIMIC = ('<link name="finger"/><joint name="finger_joint" type="prismatic"><parent link="link2"/>'
         '<child link="finger"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="10" velocity="1"/>'
         '<mimic joint="joint2"/></joint>')
ZERO = '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'


def _arm(**kwargs: Any) -> pa.Robot:
    return pa.Robot.from_urdf_text(arm_urdf(3, **kwargs), name="own")


MODELS: list[tuple[Callable[[], object], type[Exception], str]] = [
    (lambda: _arm(masses=(1.0, -2.0, 1.0)), pa.RobotLoadError, "link 'link2' has mass -2 kg"),
    (lambda: _arm(link_inertia={0: '<inertia ixx="1" iyy="-1" izz="1" ixy="0" ixz="0" iyz="0"/>'}),
     pa.RobotLoadError, "link 'link1': inertia has a negative principal moment"),
    (lambda: _arm(link_inertia={2: '<inertia ixx="0.1" iyy="0.1" izz="0.3" ixy="0" ixz="0" iyz="0"/>'}),
     pa.RobotLoadError, "link 'link3': principal moments .* triangle inequality"),
    (lambda: _arm(joint_type={0: "floating"}), pa.RobotLoadError, "joint 'joint1' is of type 'floating'"),
    (lambda: _arm(joint_type={2: "planar"}), pa.RobotLoadError, "joint 'joint3' is of type 'planar'"),
    (lambda: _arm(extra=MIMIC), pa.RobotLoadError, "joint 'finger_joint' mimics joint 'joint2'"),
    (lambda: _arm(masses=(1.0, 1.0, 0.0), link_inertia={2: ZERO}), pa.RobotLoadError, "joint 'joint3' moves no mass"),
    (lambda: pa.Robot.from_urdf_text(arm_urdf(3), locked_joints={"elbow": 0.0}), pa.UnknownNameError,
     "unknown joint to lock .* 'elbow'"),
    (lambda: pa.Robot.from_urdf_text(arm_urdf(3), locked_joints={"joint2": 4.0}), pa.ConfigError,
     r"position of locked joint 'joint2': got 4.0, expected a value in \[-3, 3\]"),
    (lambda: pa.Robot.from_urdf_text("<robot><link>"), pa.RobotLoadError, "not valid XML"),
    (lambda: pa.Robot.from_urdf("/nonexistent/arm.urdf"), pa.RobotLoadError, "/nonexistent/arm.urdf: no such file"),
    (lambda: pa.Robot.from_example("ur7"), pa.UnknownNameError, "unknown robot 'ur7'; valid choices: .*'ur5'"),
    (lambda: pa.Robot.from_urdf_text(arm_urdf(3), tool_frame="tcp"), pa.UnknownNameError, "unknown frame 'tcp'"),
]
PAYLOADS: list[tuple[Callable[[pa.Robot], object], type[Exception], str]] = [
    (lambda r: r.with_payload(-1.0, [0, 0, 0]), pa.ConfigError, r"payload mass \[kg\]: got -1.0"),
    (lambda r: r.with_payload(1.0, [0, 0, 0], [0.1, 0.1, 0.3]), pa.ConfigError, "payload inertia .* triangle"),
    (lambda r: r.with_payload(1.0, [0, 0]), pa.ShapeError, r"payload com \[m\]: got an array of shape \(2,\)"),
    (lambda r: r.with_payload(1.0, [0, 0, 0], frame="hand"), pa.UnknownNameError, "unknown frame 'hand'"),
    (lambda r: r.with_payload(1.0, [0, 0, 0], frame="base"), pa.ConfigError, "payload frame: got 'base'"),
    (lambda r: r.with_link_inertia("link7", 1.0, [0, 0, 0], [1, 1, 1]), pa.UnknownNameError, "unknown link 'link7'"),
    (lambda r: r.with_link_inertia("link1", float("nan"), [0, 0, 0], [1, 1, 1]), pa.ConfigError,
     "mass of link 'link1'"),
]


def _base(tmp: Path) -> dict[str, Any]:
    (tmp / "arm.urdf").write_text(arm_urdf(3))
    return {
        "robot": {"urdf": "arm.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.0, "com": [0, 0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 1.0},
        "reference": {"kind": "sinusoid", "amplitude": 0.3, "frequency": 0.2},
        "simulation": {"duration": 2.0},
    }


def _set(data: dict[str, Any], path: tuple[str, ...], value: object) -> dict[str, Any]:
    out = copy.deepcopy(data)
    node = out
    for key in path[:-1]:
        node = node.setdefault(key, {})
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


_DELETE = object()
SCENARIOS: list[tuple[tuple[str, ...], object, type[Exception], str]] = [
    (("robots",), {}, pa.ScenarioError, "unknown key 'robots'; valid keys: name, description, robot"),
    (("reference",), _DELETE, pa.ScenarioError, "missing key 'reference'"),
    (("reference", "kind"), "spline", pa.UnknownNameError, "unknown reference kind 'spline'"),
    (("controller", "kind"), "bank", pa.UnknownNameError, "unknown controller kind 'bank'"),
    (("controller", "KD"), 5.0, None, ""),  # valid alone; with KD_bandwidth below it is not
    (("controller", "sigma"), -0.1, pa.ConfigError, r"sigma \[1/s\]: got -0.1"),
    (("schedule", "sequence"), ["empty", "tool"], pa.UnknownNameError, "unknown mode in schedule 'tool'"),
    (("reference",), {"kind": "sinusoid", "offset": 2.9, "amplitude": 0.5, "frequency": 0.2}, pa.ConfigError,
     r"reference at t = .* s: joint 'joint1' position \[rad\]: got 3.000.*, expected within \[-3, 3\] rad"),
    (("reference", "frequency"), 2.0, pa.ConfigError, r"joint 'joint1' velocity \[rad/s\]: got .*, expected \|speed\|"),
    (("robot", "example"), "ur5", pa.ScenarioError, "exactly one of 'example'"),
    (("robot", "locked_joints"), ["joint1"], pa.ScenarioError, "locked_joints: expected a table"),
    (("simulation", "step"), 0.001, pa.ScenarioError, "unknown key 'step'; valid keys: duration, dt"),
    (("simulation", "integrator"), "euler", pa.UnknownNameError, "'rk4', 'rk45'"),
    (("simulation", "acceleration_noise"), 1.0, pa.ConfigError, "acceleration_noise: got 1.0, expected 0 with"),
    (("simulation", "dt"), 5.0, pa.ConfigError, r"dt \[s\]: got 5.0, expected at most the duration"),
    (("simulation", "duration"), "long", pa.ConfigError, r"duration \[s\]: got 'long', expected a number"),
    (("modes",), [{"name": "a"}, {"name": "a"}], pa.ConfigError, "mode names: got \\['a', 'a'\\]"),
    (("controller", "freeze"), ["armatures"], pa.UnknownNameError, "unknown freeze entry 'armatures'"),
]


@pytest.mark.parametrize(("make", "error", "match"), MODELS)
def test_bad_models(make: Callable[[], object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        make()


@pytest.mark.parametrize(("call", "error", "match"), PAYLOADS)
def test_bad_payloads(call: Callable[[pa.Robot], object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        call(_arm())


@pytest.mark.parametrize(("path", "value", "error", "match"), SCENARIOS)
def test_bad_scenario_keys(tmp_path: Path, path: tuple[str, ...], value: object, error: type[Exception] | None,
                           match: str) -> None:
    data = _set(_base(tmp_path), path, value)
    if error is None:
        pa.Scenario.from_dict(data, tmp_path)
        data = _set(data, ("controller", "KD_bandwidth"), 10.0)
        error, match = pa.ScenarioError, "give KD .* or KD_bandwidth .*, not both"
    with pytest.raises(error, match=match):
        pa.Scenario.from_dict(data, tmp_path)


def test_a_tied_schedule_and_a_schedule_table_conflict(tmp_path: Path) -> None:
    data = _set(_base(tmp_path), ("reference",), {"kind": "pick_and_place", "home": [0, 0, 0], "pick": [0.5, 0.3, 0],
                                                  "place": [-0.5, 0.3, 0], "carrying_mode": "part"})
    with pytest.raises(pa.ScenarioError, match="sets the mode switches itself"):
        pa.Scenario.from_dict(data, tmp_path)


def _cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, float]:
    start = time.perf_counter()
    code = main(args)
    return code, capsys.readouterr().err, time.perf_counter() - start


@pytest.mark.parametrize("flag", ["--out", "--plot", "--html", "--bank-out"])
def test_cli_paths_are_checked_before_any_computing(flag: str, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nowhere" / "file"
    code, err, seconds = _cli(["run", "ur5_payload_cycle", flag, str(missing), "--quiet"], capsys)
    assert code == 2
    assert err.count("\n") == 1  # one line
    assert f"{flag}: got '{missing}'" in err
    assert "does not exist" in err
    assert seconds < 5.0  # the 80 s cycle would take longer: nothing ran
    code, err, _ = _cli(["run", "ur5_payload_cycle", flag, str(tmp_path), "--quiet"], capsys)
    assert code == 2
    assert "not a folder" in err


def test_cli_folders_and_read_only_places(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "x"
    a_file.write_text("")
    code, err, _ = _cli(["demo", "--out", str(a_file)], capsys)
    assert code == 2
    assert "demo --out: got" in err
    assert "a file of that name exists" in err
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        code, err, _ = _cli(["run", "two_link_x", "--out", str(locked / "r.npz")], capsys)
        assert code == 2


def test_cli_unknown_scenario_and_garbage_bank(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, err, _ = _cli(["run", "ur6_cycle"], capsys)
    assert code == 2
    assert "unknown scenario file 'ur6_cycle'; valid choices: 'thesis_case1_adaptive'" in err
    garbage = tmp_path / "shift.bank"
    garbage.write_text('{"format": "piecewise_adaptive.mode_bank", "version": 1, "robot"')
    code, err, _ = _cli(["run", "ur5_payload_cycle", "--bank-in", str(garbage), "--quiet"], capsys)
    assert code == 2
    assert f"{garbage} is not a readable bank file" in err


def test_cli_a_run_that_stops_exits_1_with_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (Path(pa.scenario.SCENARIO_DIR) / "thesis_case1_nominal.toml").read_text()
    path = tmp_path / "fast.toml"
    path.write_text(text.replace("[simulation]", "[simulation]\nmax_speed = 1.0"))
    code, err, _ = _cli(["run", str(path), "--quiet"], capsys)
    assert code == 1
    assert err.startswith("stopped: simulation stopped at t = 0.001 s in mode 'light': joint ")
    assert err.count("\n") == 1


def _result() -> pa.Result:
    return pa.load_scenario("thesis_case1_nominal").replace(duration=0.05).run()


def test_bad_result_files(tmp_path: Path) -> None:
    good = _result().save(tmp_path / "run.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(os.urandom(4000))
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, t=np.zeros(3))
    for path, match in ((truncated, "not a readable result file"), (garbage, "not a readable result file"),
                        (foreign, "not a piecewise_adaptive.result file"), (tmp_path / "none.npz", "no result file")):
        with pytest.raises(pa.ResultFileError, match=match):
            pa.Result.load(path)


def test_bad_bank_files(tmp_path: Path, ur5: pa.Robot) -> None:
    bank = pa.ModeBank.per_mode({"empty": ur5.parameters(), "carrying": ur5.parameters()}, robot=ur5)
    good = bank.save(tmp_path / "good.bank")
    truncated = tmp_path / "truncated.bank"
    truncated.write_text(good.read_text()[:100])
    other = pa.ModeBank.per_mode({"empty": np.ones(10 * 2 + 2)}, robot=pa.Robot.from_example("two_link"))
    other.save(tmp_path / "other.bank")
    cases = ((truncated, pa.BankFileError, "not a readable bank file"),
             (tmp_path / "other.bank", pa.BankFileError, "learnt on 'two_link', an arm of 2 joints"))
    for path, error, match in cases:
        with pytest.raises(error, match=match):
            pa.ModeBank.load(path, ur5, ["empty", "carrying"])
