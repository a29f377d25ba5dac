"""Saved banks: exact round trip, refusal of another robot or mode set, atomic writes, warm starts."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.cli import main
from piecewise_adaptive.studies.robustness import warm_start


def _bank(robot: pa.Robot) -> pa.ModeBank:
    rng = np.random.default_rng(3)
    return pa.ModeBank.per_mode({"empty": rng.normal(size=robot.n_parameters),
                                 "carrying": rng.normal(size=robot.n_parameters)}, robot=robot)


def test_round_trip_is_exact(ur5: pa.Robot, tmp_path: Path) -> None:
    bank = _bank(ur5)
    bank.save(tmp_path / "b.bank")
    back = pa.ModeBank.load(tmp_path / "b.bank", ur5, ["empty", "carrying"])
    assert np.array_equal(back.estimates, bank.estimates)
    assert back.mode_names == bank.mode_names
    assert back.robot_name == "ur5"
    text = json.loads((tmp_path / "b.bank").read_text())
    assert text["format"] == "piecewise_adaptive.mode_bank"
    assert text["version"] == 6
    assert text["robot"]["nv"] == 6
    assert len(text["robot"]["kinematics"]) == 6 * 18  # each joint's placement (translation, rotation) and axis
    assert back.kinematics == bank.kinematics


def test_other_robot_or_modes_are_refused(ur5: pa.Robot, tmp_path: Path) -> None:
    _bank(ur5).save(tmp_path / "b.bank")
    with pytest.raises(pa.BankFileError, match=r"another arm \('ur5'\): joint 'shoulder_pan_joint' is placed at "
                                               r"\[0.0, 0.0, 0.089159\] m in its parent there, \[0.0, 0.0, 0.1519\] "
                                               r"m here \('ur3'; up to 0.0627 apart"):
        pa.ModeBank.load(tmp_path / "b.bank", pa.Robot.from_example("ur3"))  # (the same joint and link names)
    renamed = pa.Robot.from_urdf_text(ur5.urdf_xml, name="my_ur5")  # the same arm under another name: its bank
    assert pa.ModeBank.load(tmp_path / "b.bank", renamed).robot_name == "ur5"
    old = json.loads((tmp_path / "b.bank").read_text())
    (tmp_path / "v5.bank").write_text(json.dumps(old | {"version": 5}))  # no kinematics: known by its name only
    with pytest.raises(pa.BankFileError, match="robot 'ur5', not 'my_ur5'"):
        pa.ModeBank.load(tmp_path / "v5.bank", renamed)
    upgraded = pa.ModeBank.load(tmp_path / "v5.bank", ur5)  # found the robot's by its name: takes its kinematics
    assert upgraded.kinematics == old["robot"]["kinematics"]
    assert pa.ModeBank.load(tmp_path / "v5.bank").kinematics is None  # (no robot given: none taken)
    with pytest.raises(pa.BankFileError, match="modes"):
        pa.ModeBank.load(tmp_path / "b.bank", ur5, ["empty", "tool"])
    with pytest.raises(pa.BankFileError, match="layout"):
        pa.ModeBank.load(tmp_path / "b.bank", pa.Robot.from_example("ur5", friction=True).with_parameters(
            pa.Robot.from_example("ur5", friction=True).parameters()))


def test_a_bank_knows_its_arm_by_its_kinematics(tmp_path: Path) -> None:
    """Two arms of one file name and the same joint and link names: a joint turned in its parent (the same origin)
    is told apart, named; the arm itself, read again from its text, loads its bank."""
    text = arm_urdf(3)
    arm = pa.Robot.from_urdf_text(text, name="arm")
    bank = pa.ModeBank.per_mode({"empty": arm.parameters()}, robot=arm)
    bank.save(tmp_path / "arm.bank")
    assert pa.ModeBank.load(tmp_path / "arm.bank", pa.Robot.from_urdf_text(text, name="arm")).kinematics == \
        bank.kinematics
    i = text.index('<joint name="joint2"')
    j = text.index("<origin", i)
    turned = text[:j] + '<origin rpy="0 0 0.3"' + text[j + len("<origin"):]
    with pytest.raises(pa.BankFileError, match="joint 'joint2' is turned otherwise in its parent"):
        pa.ModeBank.load(tmp_path / "arm.bank", pa.Robot.from_urdf_text(turned, name="arm"))


def test_bad_files_are_refused(tmp_path: Path) -> None:
    (tmp_path / "garbage.bank").write_text("{not json")
    with pytest.raises(pa.BankFileError, match="not a readable bank file"):
        pa.ModeBank.load(tmp_path / "garbage.bank")
    (tmp_path / "other.bank").write_text(json.dumps({"format": "piecewise_adaptive.mode_bank", "version": 99}))
    with pytest.raises(pa.BankFileError, match="version 99"):
        pa.ModeBank.load(tmp_path / "other.bank")
    with pytest.raises(pa.BankFileError, match="no bank file"):
        pa.ModeBank.load(tmp_path / "missing.bank")


_WRITER = """
import sys, numpy as np, piecewise_adaptive as pa
path, n = sys.argv[1], int(sys.argv[2])
k = 0
while True:
    k += 1
    pa.ModeBank.per_mode({"a": np.full(n, float(k)), "b": np.full(n, -float(k))}).save(path)
    print(k, flush=True)
"""


@pytest.mark.slow
def test_a_killed_writer_never_leaves_a_broken_file(tmp_path: Path) -> None:
    """SIGKILL while a save is under way (its temporary file exists), at a random point of that write:
    the bank on disk is always one whole earlier version. The deterministic kill at a chosen byte is in
    tests/test_files.py; this one kills a real writer from outside."""
    path = tmp_path / "big.bank"
    rng = np.random.default_rng(0)
    mid_write, attempts = 0, 0
    while mid_write < 6 and attempts < 40:  # kills until six landed inside a write (a loaded machine misses some)
        attempts += 1
        proc = subprocess.Popen(  # noqa: S603 (our own library, a fixed script)
            [sys.executable, "-c", _WRITER, str(path), "200000"], stdout=subprocess.PIPE, text=True,
        )
        assert proc.stdout is not None
        proc.stdout.readline()  # at least one bank has been written
        deadline = time.monotonic() + 10.0
        while not list(tmp_path.glob(".big.bank.*.tmp")):  # the next save is writing its temporary file
            assert time.monotonic() < deadline, "no save went through a temporary file within 10 s"
            time.sleep(1e-3)
        time.sleep(float(rng.uniform(0.0, 2e-3)))  # at a random point of that write (it takes a few ms)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        left = list(tmp_path.glob(".big.bank.*.tmp"))
        mid_write += bool(left)  # the kill landed inside a write: its temporary file is left behind
        for p in left:
            p.unlink()
        bank = pa.ModeBank.load(path)  # never half a file: it loads, and it is one whole version
        value = bank.estimates[0, 0]
        assert np.all(bank.estimates[0] == value)
        assert np.all(bank.estimates[1] == -value)
    # measured: 8, 7 and 7 of 8 kills landed inside a write on a quiet machine, 4 of 8 once under a full test run;
    # six within 40 kills, or the test no longer kills writers mid-write
    assert mid_write >= 6, f"only {mid_write} of {attempts} kills landed inside a write"


@pytest.mark.slow
@pytest.mark.mutation
def test_warm_start_halves_the_first_visit_error() -> None:
    cold, warm = warm_start(duration=16.0)
    for c, w in zip(cold.visits(), warm.visits(), strict=True):
        # measured: warm/cold 0.373 (empty) and 0.362 (carrying) in the first visits; at most 0.5 (1.34×
        # margin), so a warm start worth half as much (0.73) fails
        assert w.rms_error <= 0.5 * c.rms_error, (c.mode, c.rms_error, w.rms_error)


@pytest.mark.slow
@pytest.mark.mutation
def test_cli_bank_out_then_in(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bank = tmp_path / "shift.bank"
    assert main(["run", "ur5_payload_cycle", "--duration", "0.5", "--bank-out", str(bank), "--quiet"]) == 0
    # the file holds what the run learnt: the same run in Python ends with exactly these estimates, which moved
    sc = pa.load_scenario("ur5_payload_cycle").replace(duration=0.5)
    law = sc.build_controller()
    sc.run(controller=law)
    saved = pa.ModeBank.load(bank, sc.robot, sc.mode_names)
    assert law.bank is not None  # type: ignore[attr-defined]
    assert np.array_equal(saved.estimates, law.bank.estimates)  # type: ignore[attr-defined]
    fresh = sc.build_controller().bank  # type: ignore[attr-defined]
    assert not np.array_equal(saved.estimates[saved.slot_of_mode[0]], fresh.estimates[fresh.slot_of_mode[0]])
    # and the next shift starts from it
    second = tmp_path / "second.npz"
    assert main(["run", "ur5_payload_cycle", "--duration", "0.5", "--bank-in", str(bank), "--out", str(second),
                 "--quiet"]) == 0
    assert np.array_equal(pa.Result.load(second).theta_hat[0], saved.estimates)
    assert main(["run", "thesis_case1_adaptive", "--duration", "0.5", "--bank-in", str(bank), "--quiet"]) == 2
    assert "learnt on 'ur5', an arm of 6 joints; this one ('two_link') has 2" in capsys.readouterr().err
    assert main(["run", "thesis_case1_nominal", "--duration", "0.1", "--bank-out", str(bank), "--quiet"]) == 2


def test_the_stacks_of_concurrent_learning_are_saved_with_the_bank(ur5: pa.Robot, tmp_path: Path) -> None:
    """Format 2 keeps each slot's history stack exactly; a version-1 file still loads (stacks empty); a stack that
    does not fit the bank is refused with our error."""
    from piecewise_adaptive.estimators import Stack  # noqa: PLC0415

    bank = _bank(ur5)
    rng = np.random.default_rng(5)
    bank.stacks[1] = Stack(rng.normal(size=(7, ur5.n_parameters)), rng.normal(size=7))
    bank.save(tmp_path / "b.bank")
    back = pa.ModeBank.load(tmp_path / "b.bank", ur5, ["empty", "carrying"])
    assert back.stacks[0].rows == 0
    assert np.array_equal(back.stacks[1].phi, bank.stacks[1].phi)
    assert np.array_equal(back.stacks[1].y, bank.stacks[1].y)
    text = json.loads((tmp_path / "b.bank").read_text())
    old = {key: value for key, value in text.items() if key != "stacks"} | {"version": 1}
    (tmp_path / "v1.bank").write_text(json.dumps(old))
    first = pa.ModeBank.load(tmp_path / "v1.bank", ur5, ["empty", "carrying"])
    assert np.array_equal(first.estimates, bank.estimates)
    assert [s.rows for s in first.stacks] == [0, 0]
    text["stacks"][1]["y"] = text["stacks"][1]["y"][:-1]  # one value fewer than rows
    (tmp_path / "bad.bank").write_text(json.dumps(text))
    with pytest.raises(pa.BankFileError, match="stack of slot 1"):
        pa.ModeBank.load(tmp_path / "bad.bank")
    text["stacks"][1]["phi"][0] = text["stacks"][1]["phi"][0][:-1]  # a row too short
    (tmp_path / "bad.bank").write_text(json.dumps(text))
    with pytest.raises(pa.BankFileError, match="stack"):
        pa.ModeBank.load(tmp_path / "bad.bank")


def test_the_slots_detection_created_are_marked_found_in_the_file(ur5: pa.Robot, tmp_path: Path) -> None:
    """Format 3 records which slots detection created (``found``; the others were told); a version-2 file loads
    with none found; a found name that is not a mode of the bank, or twice, is refused with our error."""
    bank = pa.ModeBank.per_mode({"empty": ur5.parameters(), "auto-1": ur5.parameters()}, robot=ur5)
    bank.found = ("auto-1",)
    bank.save(tmp_path / "b.bank")
    assert pa.ModeBank.load(tmp_path / "b.bank").found == ("auto-1",)
    text = json.loads((tmp_path / "b.bank").read_text())
    old = {key: value for key, value in text.items() if key != "found"} | {"version": 2}
    (tmp_path / "v2.bank").write_text(json.dumps(old))
    assert pa.ModeBank.load(tmp_path / "v2.bank").found == ()
    for bad in (["auto-2"], ["auto-1", "auto-1"], "auto-1"):
        (tmp_path / "bad.bank").write_text(json.dumps(text | {"found": bad}))
        with pytest.raises(pa.BankFileError, match="'found' must list distinct modes of the bank"):
            pa.ModeBank.load(tmp_path / "bad.bank")


def test_where_each_slot_came_from_is_kept_in_the_file(ur5: pa.Robot, tmp_path: Path) -> None:
    """Format 4 keeps each slot's provenance (an identification's record); a version-3 file loads with none; a record
    for a mode the bank does not have, or one that is not an object, is refused with our error."""
    bank = pa.ModeBank.per_mode({"empty": ur5.parameters(), "part": ur5.parameters()}, robot=ur5)
    bank.provenance = {"part": {"source": "part.bag", "method": "consistent", "holdout_error": 0.0123}}
    bank.save(tmp_path / "b.bank")
    back = pa.ModeBank.load(tmp_path / "b.bank")
    assert back.provenance == bank.provenance
    assert back.copy().provenance == bank.provenance
    text = json.loads((tmp_path / "b.bank").read_text())
    old = {key: value for key, value in text.items() if key != "provenance"} | {"version": 3}
    (tmp_path / "v3.bank").write_text(json.dumps(old))
    assert pa.ModeBank.load(tmp_path / "v3.bank").provenance == {}
    for bad in ({"tool": {}}, {"part": "part.bag"}, ["part"]):
        (tmp_path / "bad.bank").write_text(json.dumps(text | {"provenance": bad}))
        with pytest.raises(pa.BankFileError, match="'provenance' must map modes of the bank"):
            pa.ModeBank.load(tmp_path / "bad.bank")


def test_the_hints_found_slots_were_found_under_are_kept(ur5: pa.Robot, tmp_path: Path) -> None:
    """Format 4 keeps, for each found slot, the detection hint it was found under (or null); a hint for a mode that
    was not found, or one that is not a name, is refused with our error; a version-3 file loads with none."""
    bank = pa.ModeBank.per_mode({"empty": ur5.parameters(), "auto-1": ur5.parameters(), "auto-2": ur5.parameters()},
                                robot=ur5)
    bank.found, bank.hints = ("auto-1", "auto-2"), {"auto-1": "closed", "auto-2": None}
    bank.save(tmp_path / "b.bank")
    assert pa.ModeBank.load(tmp_path / "b.bank").hints == {"auto-1": "closed", "auto-2": None}
    text = json.loads((tmp_path / "b.bank").read_text())
    old = {key: value for key, value in text.items() if key not in ("hints", "provenance")} | {"version": 3}
    (tmp_path / "v3.bank").write_text(json.dumps(old))
    assert pa.ModeBank.load(tmp_path / "v3.bank").hints == {}
    for bad in ({"empty": "open"}, {"auto-1": 3}, ["auto-1"]):
        (tmp_path / "bad.bank").write_text(json.dumps(text | {"hints": bad}))
        with pytest.raises(pa.BankFileError, match="'hints' must map found modes"):
            pa.ModeBank.load(tmp_path / "bad.bank")
