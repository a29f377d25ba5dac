"""A plant we did not write: MuJoCo agrees with Pinocchio on every mode, and the UR5 cycle learns on it."""

from __future__ import annotations

import dataclasses
import importlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa

mujoco = pytest.importorskip("mujoco", reason="the [mujoco] extra (make test installs it)")
from piecewise_adaptive.simulation.mujoco import MujocoPlant, simulate_on_mujoco  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "mujoco_loop.py"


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
    real = importlib.import_module

    def refuse(name: str, *args: object) -> object:
        if name == "mujoco":
            raise ImportError("no mujoco")
        return real(name, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(importlib, "import_module", refuse)
    with pytest.raises(pa.ConfigError, match=r"pip install 'piecewise_adaptive\[mujoco\]'"):
        MujocoPlant(pa.Robot.from_example("two_link"), [], 1e-3)


@pytest.fixture(scope="module")
def cycle() -> dict[str, pa.Visits]:
    sc = pa.load_scenario("ur5_payload_cycle")
    segments = sc.schedule.segments(sc.simulation.duration)
    out = {}
    for kind in ("slotine_li_bank", "slotine_li", "mode_bank", "computed_torque"):
        law = sc.replace(controller=dataclasses.replace(sc.controller, kind=kind))
        result = simulate_on_mujoco(law.robot, law.modes, [s.mode for s in segments], [s.start for s in segments],
                                    pa.make_controller(law), law.q0, law.v0, sc.simulation.duration)
        out[kind] = result.visits()
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("bank", "single"), [("slotine_li_bank", "slotine_li"), ("mode_bank", "computed_torque")])
def test_the_ur5_cycle_learns_on_mujoco(cycle: dict[str, pa.Visits], bank: str, single: str) -> None:
    for mode, rms in cycle[bank].rms_by_mode().items():
        assert len(rms) == 5
        # measured (README, "A plant we did not write"): fifth/first 0.23 and 0.21 (slotine_li_bank), 0.14 and
        # 0.12 (mode_bank); bounds 0.35 and 0.22 (1.5× margins), so a learner half as good fails
        assert rms[4] <= {"slotine_li_bank": 0.35, "mode_bank": 0.22}[bank] * rms[0], (bank, mode, rms)
    for b, s in zip(cycle[bank], cycle[single], strict=True):
        if b.number >= 2:
            assert b.rms_error < s.rms_error, (bank, b.mode, b.number)


@pytest.mark.slow
def test_the_example_runs() -> None:
    done = subprocess.run([sys.executable, str(EXAMPLE), "--duration", "2"], capture_output=True, text=True,  # noqa: S603
                          check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "empty      visit 1: RMS |q - q_d| = " in done.stdout
