"""Modes the controller is not told: a plant mode with ``declared = false`` is taken up in a slot the detecting
controller creates (``[detection] new_slots``); the run lists the plant's modes then the created slots, maps each
hidden mode to the slot found for it, and the bank file marks that slot found. Bad combinations are refused first."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import Detection

SEQUENCE = ["empty", "part", "empty", "hidden", "empty", "hidden"]


def own_scenario(base: Path, kind: str = "mode_bank", **detection: Any) -> dict[str, Any]:
    """A 4-joint arm of our own: an empty gripper, a declared part, and a payload the controller is not told."""
    (base / "own4.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)))
    return {
        "robot": {"urdf": "own4.urdf"},
        "modes": [{"name": "empty"},
                  {"name": "part", "payloads": [{"mass": 1.5, "com": [0.0, 0.0, 0.05]}]},
                  {"name": "hidden", "declared": False,
                   "payloads": [{"mass": 1.0, "com": [0.03, 0.02, 0.06], "inertia": [0.002, 0.003, 0.002]}]}],
        "schedule": {"kind": "periodic", "sequence": SEQUENCE, "period": 3.0},
        "reference": {"kind": "fourier", "base_frequency": 0.3, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, "learning": "concurrent"},
        "detection": {"enabled": True, "new_slots": 1} | detection,
        "simulation": {"duration": 3.0 * len(SEQUENCE), "control": "sampled", "control_rate": 1000.0},
    }


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_a_payload_the_controller_is_not_told_gets_a_slot_of_its_own(tmp_path: Path, kind: str) -> None:
    """The hidden payload (3rd visit of 6, 3 s each) is taken up in the created slot auto-1 after 101 ms (the
    issue's floor: 0.5 s; bound 150 ms); the told slots do not move while it is used, and stay learnt (measured at most
    0.11 % validation error; bound 0.25 %); its second visit tracks 3.1–3.7× better than its first (bound 2×); the
    bank marks auto-1 found. Before the settle hold, slotine_li_bank never found it here (6 false switches)."""
    sc = pa.Scenario.from_dict(own_scenario(tmp_path, kind), tmp_path)
    ctrl = sc.build_controller()
    result = sc.run(controller=ctrl)
    assert result.mode_names == ["empty", "part", "hidden", "auto-1"]
    assert result.found_as.tolist() == [0, 1, 3, 3]
    assert ctrl.bank.found == ("auto-1",)  # type: ignore[attr-defined]
    hidden = [v for v in result.visits() if v.mode == "hidden"]
    assert 0.0 < hidden[0].detection_delay <= 0.15
    assert hidden[1].rms_error <= hidden[0].rms_error / 2.0
    rows = np.flatnonzero(result.mode_used == 3)
    blocks = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)  # each stretch of auto-1 in use
    assert len(blocks) == 2
    for block in blocks:
        for slot in (result.slot_of_mode[0], result.slot_of_mode[1]):
            held = result.theta_hat[block, slot]
            assert np.array_equal(held, np.broadcast_to(held[0], held.shape))  # bit for bit while auto-1 is used
    errors = pa.validation_errors(result, sc.robot)
    assert max(v.prediction_error for v in errors if v.mode != "hidden") <= 0.0025
    back = pa.Result.load(result.save(tmp_path / "run.npz"))
    assert back.mode_names == result.mode_names
    assert np.array_equal(back.found_as, result.found_as)
    saved = pa.ModeBank.load(ctrl.bank.save(tmp_path / "b.bank"))  # type: ignore[attr-defined]
    assert saved.found == ("auto-1",)
    assert saved.mode_names == ["empty", "part", "auto-1"]


def test_the_created_slots_are_the_controllers_modes_after_the_declared_ones(tmp_path: Path) -> None:
    """make_controller with new_slots = 2: the loop's modes are the declared ones, then auto-1 and auto-2 (reserved:
    the state keeps its size); the hidden mode is not one of them."""
    sc = pa.Scenario.from_dict(own_scenario(tmp_path, new_slots=2), tmp_path)
    loop = pa.make_controller(sc)
    assert loop.mode_names == ["empty", "part", "auto-1", "auto-2"]
    assert loop.bank is not None
    assert loop.bank.n_slots == 4
    assert loop.bank.found == ()


@pytest.mark.parametrize(("change", "match"), [
    ({"detection": {}}, "mode 'hidden' declared"),
    ({"detection": {"enabled": True}}, "mode 'hidden' declared"),
    ({"schedule": {"kind": "periodic", "sequence": ["hidden", "empty"], "period": 3.0}}, "first mode"),
    ({"controller": {"kind": "slotine_li", "learning": "concurrent"}}, "one estimate per mode"),
])
def test_a_hidden_mode_without_a_slot_to_take_it_is_refused(tmp_path: Path, change: dict[str, Any],
                                                             match: str) -> None:
    data = own_scenario(tmp_path) | change
    with pytest.raises(pa.ConfigError, match=match):
        pa.Scenario.from_dict(data, tmp_path)


def test_a_mode_named_like_a_created_slot_is_refused(tmp_path: Path) -> None:
    data = own_scenario(tmp_path)
    data["modes"][1]["name"] = "auto-1"
    data["schedule"]["sequence"] = ["empty", "auto-1"]
    with pytest.raises(pa.ConfigError, match=r"'auto-1'.*a name other than auto-1"):
        pa.Scenario.from_dict(data, tmp_path)


@pytest.mark.parametrize("value", [True, -1, 17, 1.5, "2"])
def test_new_slots_is_a_small_whole_number(value: object) -> None:
    with pytest.raises(pa.ConfigError, match="detection new_slots"):
        Detection(enabled=True, new_slots=value)  # type: ignore[arg-type]


def test_new_slots_needs_detection_and_declared_a_boolean(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match="0 unless detection is enabled"):
        Detection(new_slots=1)
    data = own_scenario(tmp_path)
    data["modes"][2]["declared"] = "no"
    with pytest.raises(pa.ScenarioError, match=r"declared.*expected true or false"):
        pa.Scenario.from_dict(data, tmp_path)


@pytest.mark.slow
def test_two_modes_that_cannot_be_told_apart_are_merged(tmp_path: Path) -> None:
    """A declared "twin" with exactly the part's payload: once the part is learnt, it explains the twin's motion, so
    the twin is served by the part's slot (measured 99 % of its samples, on both of its visits; bound 95 %) and its
    own slot never moves from its prior; visits() says so with an infinite delay. Merged, not kept apart: harmless
    for control, but the twin's slot is never learnt."""
    data = own_scenario(tmp_path)
    data["modes"] = [*data["modes"][:2], {"name": "twin", "payloads": data["modes"][1]["payloads"]}]
    data["schedule"]["sequence"] = ["empty", "part", "empty", "twin"]
    data["simulation"]["duration"] = 12.0
    data["detection"] = {"enabled": True}
    sc = pa.Scenario.from_dict(data, tmp_path)
    ctrl = sc.build_controller()
    prior = ctrl.bank.estimates[2].copy()  # type: ignore[attr-defined]
    result = sc.run(controller=ctrl)
    twin = result.mode == 2
    assert np.mean(result.mode_used[twin] == 1) >= 0.95
    assert np.array_equal(ctrl.bank.estimates[2], prior)  # type: ignore[attr-defined]
    assert result.visits()[-1].detection_delay == float("inf")


OWN_TOML = """
robot = { urdf = "own4.urdf" }
[[modes]]
name = "empty"
[[modes]]
name = "part"
payloads = [{ mass = 1.5, com = [0.0, 0.0, 0.05] }]
[[modes]]
name = "hidden"
declared = false
payloads = [{ mass = 1.0, com = [0.03, 0.02, 0.06] }]
[schedule]
kind = "periodic"
sequence = ["empty", "part", "hidden"]
period = 0.2
[reference]
kind = "fourier"
base_frequency = 0.3
harmonics = 3
fraction = 0.5
[controller]
kind = "mode_bank"
learning = "concurrent"
[detection]
enabled = true
new_slots = 1
[simulation]
duration = 0.5
control = "sampled"
"""


def test_a_bank_saved_from_the_command_line_loads_back_into_its_scenario(tmp_path: Path) -> None:
    """--bank-out then --bank-in on a scenario with a hidden mode: the bank has the controller's modes (empty, part,
    auto-1), not the plant's; before, the second run was refused ("the bank's modes ... are not the scenario's")."""
    from piecewise_adaptive.cli import main  # noqa: PLC0415

    own_scenario(tmp_path)  # writes own4.urdf
    (tmp_path / "own.toml").write_text(OWN_TOML)
    scenario, bank = str(tmp_path / "own.toml"), str(tmp_path / "b.bank")
    assert main(["run", scenario, "--bank-out", bank, "--quiet"]) == 0
    assert pa.ModeBank.load(bank).mode_names == ["empty", "part", "auto-1"]
    assert pa.load_scenario(scenario).controller_modes == ["empty", "part", "auto-1"]
    assert main(["run", scenario, "--bank-in", bank, "--quiet"]) == 0


def test_a_realtime_controller_handed_to_a_simulation_is_refused_with_advice(tmp_path: Path) -> None:
    """Scenario.run takes a law; a RealtimeController (make_controller's) was an AttributeError before."""
    sc = pa.Scenario.from_dict(own_scenario(tmp_path), tmp_path).replace(duration=0.1)
    with pytest.raises(pa.ConfigError, match=r"^controller: got 'RealtimeController', .*pass its \.law"):
        sc.run(controller=pa.make_controller(sc))  # type: ignore[arg-type]
