"""The floor of the own-arm issue: every bundled arm, and arms written here, run both bank laws for 8 s with
only the required keys (two modes: empty and a payload of 20 % of the arm's mass at the default frame, a
reference inside the joint limits), no freeze and no gain tuning, without stopping."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa

OWN = {
    "own3_prismatic": arm_urdf(3, prismatic=(1,)),
    "own7_light_wrist": arm_urdf(7, masses=(6.0, 4.0, 3.0, 0.4, 0.2, 0.1, 0.05)),
}


def _scenario(robot: dict[str, str], arm: pa.Robot, kind: str, base: Path) -> pa.Scenario:
    mass = float(sum(inertia.mass for inertia in arm.model.inertias))
    return pa.Scenario.from_dict({
        "robot": robot,
        "modes": [{"name": "empty"}, {"name": "payload", "payloads": [{"mass": 0.2 * mass, "com": [0, 0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "payload"], "period": 2.0},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind},
        "simulation": {"duration": 8.0},
    }, base)


def _check(result: pa.Result, name: str) -> None:
    assert result.t[-1] == pytest.approx(8.0)
    rms = result.visits().rms_by_mode()
    # measured on every arm: RMS 1e-3 to 0.4 rad per visit (so100 empty, first visit, the largest); at most
    # 0.6 rad (1.5× margin), so twice the worst arm's error fails, as does a run going unstable without stopping
    assert max(max(v) for v in rms.values()) < 0.6, (name, rms)
    assert np.all(np.isfinite(result.theta_hat))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.parametrize("name", pa.Robot.examples())
def test_every_bundled_arm_runs_with_the_defaults(name: str, kind: str, tmp_path: Path) -> None:
    arm = pa.Robot.from_example(name)
    _check(_scenario({"example": name}, arm, kind, tmp_path).run(), name)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.parametrize("name", sorted(OWN))
def test_arms_of_our_own_run_with_the_defaults(name: str, kind: str, tmp_path: Path) -> None:
    (tmp_path / f"{name}.urdf").write_text(OWN[name])
    arm = pa.Robot.from_urdf(tmp_path / f"{name}.urdf")
    _check(_scenario({"urdf": f"{name}.urdf"}, arm, kind, tmp_path).run(), name)


@pytest.mark.slow
def test_the_ur5_cycle_needs_no_freeze() -> None:
    """The first release stopped this run at 2.223 s once freeze = ["armature"] was deleted (armatures < 0)."""
    sc = pa.load_scenario("ur5_payload_cycle").replace(duration=16.0)
    free = sc.replace(controller=dataclasses.replace(sc.controller, freeze=()))
    result = free.run()
    assert result.t[-1] == pytest.approx(16.0)
    armature = result.theta_hat[:, :, free.robot.layout.armature]
    assert armature.min() >= 0.0  # kept >= 0 by the projection
    frozen = sc.run()
    # freezing changes little: an armature is learnt together with its link's inertia about the joint axis (one
    # base parameter: concurrent learning moves them together, measured up to 0.16 kg·m² of armature), and the visits
    # track as the frozen run does (measured 1.05× and 1.02× per visit; bound 1.2×)
    for free_visit, frozen_visit in zip(result.visits(), frozen.visits(), strict=True):
        assert free_visit.rms_error <= 1.2 * frozen_visit.rms_error
