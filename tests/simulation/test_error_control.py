"""Error-controlled integration: as accurate as RK4 at dt/8 on every bundled scenario, and it carries the runs
that fixed steps could not to the end (on an arm written here)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa


def _shortened(name: str, **simulation: object) -> pa.Scenario:
    """``name`` for 2 s with switches off the step grid and gradient learning: the ODE alone (concurrent learning
    offers its stack rows at instants set by the step sequence, so two integrators' runs differ by more than the
    integration error)."""
    sc = pa.load_scenario(name)
    if sc.controller.is_adaptive:
        sc = sc.replace(controller=dataclasses.replace(sc.controller, learning="gradient"))
    schedule = sc.schedule
    if isinstance(schedule, pa.PeriodicSchedule):
        schedule = pa.PeriodicSchedule(schedule.sequence, 0.7)  # switches off any step grid
    sim = dataclasses.replace(sc.simulation, duration=2.0, **simulation)
    return dataclasses.replace(sc, schedule=schedule, simulation=sim)


@pytest.mark.slow
@pytest.mark.parametrize("name", pa.bundled_scenarios())
def test_rk45_at_its_default_tolerances_matches_rk4_at_dt_over_8(name: str) -> None:
    dt = pa.load_scenario(name).simulation.dt
    fine = _shortened(name, integrator="rk4", dt=dt / 8, log_every=1).run()
    ours = _shortened(name, integrator="rk45", dt=dt, log_every=1).run()
    assert np.abs(ours.q[-1] - fine.q[-1]).max() <= 1e-6  # the floor; measured 1e-12 to 4e-9 rad
    if fine.theta_hat.shape[1]:
        error = np.linalg.norm(ours.theta_hat[-1] - fine.theta_hat[-1], axis=1)
        assert np.all(error <= 1e-6 * np.linalg.norm(fine.theta_hat[-1], axis=1))


LIGHT = arm_urdf(7, masses=(6.0, 4.0, 3.0, 0.4, 0.2, 0.1, 0.05))


def _light_wrist(tmp_path: Path, duration: float, **controller: object) -> pa.Scenario:
    (tmp_path / "arm.urdf").write_text(LIGHT)
    return pa.Scenario.from_dict({
        "robot": {"urdf": "arm.urdf"},
        "modes": [{"name": "light"}, {"name": "heavy", "payloads": [{"mass": 2.0, "com": [0, 0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["heavy", "light"], "period": 2.0},
        "reference": {"kind": "fourier", "base_frequency": 0.25, "harmonics": 3, "fraction": 0.5},
        "controller": controller,
        "simulation": {"duration": duration},
    }, tmp_path)


@pytest.mark.slow
def test_the_single_estimate_slotine_li_run_crosses_heavy_to_light_switches(tmp_path: Path) -> None:
    """Fixed 1 ms RK4 stopped this run at 6.28 s (a joint at 1.9e4 rad/s) right after a heavy -> light switch."""
    sc = _light_wrist(tmp_path, 8.0, kind="slotine_li")
    result = sc.run()
    assert result.t[-1] == pytest.approx(8.0)
    assert np.all(np.isfinite(result.theta_hat))


@pytest.mark.slow
@pytest.mark.mutation
def test_a_stiff_loop_runs_to_the_end_with_error_control(tmp_path: Path) -> None:
    """K_D = 10 N·m·s/rad on a 50 g wrist: a 8e4 1/s pole that stopped fixed-step runs at 4 ms."""
    sc = _light_wrist(tmp_path, 0.05, kind="slotine_li_bank", KD=10.0)
    with pytest.warns(UserWarning, match="rk45 will take steps of about"):
        result = sc.run()
    assert result.t[-1] == pytest.approx(0.05)
    assert np.abs(result.error).max() < 0.05  # it tracks (measured 1e-3 rad)
