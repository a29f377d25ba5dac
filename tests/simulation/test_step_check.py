"""Before a run, a step too coarse for the closed loop is refused, naming the gain and a step that works,
and that step does work (on an arm of our own with a 50 g wrist)."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa

LIGHT = arm_urdf(7, masses=(6.0, 4.0, 3.0, 0.4, 0.2, 0.1, 0.05))


def _scenario(tmp_path: Path, **controller: object) -> pa.Scenario:
    (tmp_path / "arm.urdf").write_text(LIGHT)
    return pa.Scenario.from_dict({
        "robot": {"urdf": "arm.urdf"},
        "modes": [{"name": "empty"}, {"name": "payload", "payloads": [{"mass": 2.0, "com": [0, 0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "payload"], "period": 0.05},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": "slotine_li_bank", **controller},
        "simulation": {"duration": 0.1, "integrator": "rk4"},
    }, tmp_path)


@pytest.mark.slow
def test_an_absolute_kd_on_a_light_wrist_is_refused_and_the_advice_works(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, KD=10.0)
    with pytest.raises(pa.ConfigError, match=r"simulation dt \[s\]: got 0.001, expected at most .* "
                                             r"\(set by KD \(K_D/D on joint 'joint7'\)\)") as info:
        sc.run()
    advised = float(re.search(r"at most ([0-9.e+-]+) s", str(info.value)).group(1))  # type: ignore[union-attr]
    result = sc.replace(dt=advised).run()  # the advice, followed
    assert result.t[-1] == pytest.approx(0.1)


def test_the_default_bandwidth_fits_the_default_step(tmp_path: Path) -> None:
    result = _scenario(tmp_path).run()  # K_D = 10 · D̂_i(q0): about 10 1/s on every joint, in every mode
    assert result.t[-1] == pytest.approx(0.1)


def test_the_sampled_loop_says_which_rate_works(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, KD_bandwidth=400.0)
    sampled = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, control="sampled",
                                                                     control_rate=200.0))
    with pytest.raises(pa.ConfigError, match=r"control_rate \[Hz\]: got 200.0, expected at least") as info:
        sampled.run()
    rate = float(re.search(r"at least ([0-9.e+-]+) Hz", str(info.value)).group(1))  # type: ignore[union-attr]
    # at least 320 1/s (K_D/D at q0: 400 · D̂/D with the slots starting at 0.8 θ*), faster where the arm folds:
    # measured 610 Hz (460 before K_D took each mode's payload into account); at most 800 (1.3× margin), so a
    # rate estimate twice too high fails
    assert 320.0 <= rate <= 800.0
    follow = dataclasses.replace(sampled, simulation=dataclasses.replace(sampled.simulation, control_rate=rate))
    assert follow.run().t[-1] == pytest.approx(0.1, abs=1.0 / rate)


@pytest.mark.slow
def test_with_error_control_a_stiff_loop_runs_with_a_warning(tmp_path: Path) -> None:
    sc = _scenario(tmp_path, KD=10.0)
    stiff = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, integrator="rk45", duration=0.02))
    with pytest.warns(UserWarning, match=r"rate of .* 1/s \(set by KD \(K_D/D on joint 'joint7'\)\): rk45 will take"):
        result = stiff.run()
    assert result.t[-1] == pytest.approx(0.02)


def test_the_rate_at_a_pose_names_the_joint_its_gain_acts_on(tmp_path: Path) -> None:
    """What a loop that learns its period as it runs checks (RealtimeController): K_D = 10 N·m·s/rad on a 50 g
    wrist is the fastest rate, on joint 7; computed torque's K0, K1 act on no joint of their own."""
    from piecewise_adaptive.simulation.step_check import rate_at  # noqa: PLC0415

    sc = _scenario(tmp_path, KD=10.0)
    rate, gain, joint = rate_at(sc.build_controller(), 0, sc.robot, sc.q0)
    assert (gain, joint) == ("KD (K_D/D on joint 'joint7')", "joint7")
    assert rate > 1e3
    nominal = sc.replace(controller=pa.ControllerSettings(kind="mode_bank", k0=400.0, k1=40.0))
    rate, gain, joint = rate_at(nominal.build_controller(), 0, sc.robot, sc.q0)
    assert (rate, gain, joint) == (pytest.approx(20.0), "K0 and K1", "")  # a double pole at 20 1/s
