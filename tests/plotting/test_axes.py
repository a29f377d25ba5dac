"""The shared pieces of the figures: robust y-limits and their notes, parameter groups, joint units."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from matplotlib.figure import Figure

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import axes as pax


def _axes() -> object:
    return Figure().subplots()


def test_a_start_spike_is_cut_off_and_written_down() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    data = np.sin(t)[:, None].copy()
    data[0, 0] = 500.0
    ax = _axes()
    pax.robust_ylim(ax, t, data, "N·m")
    low, high = ax.get_ylim()
    assert -1.2 < low < -1.0
    assert 1.0 < high < 1.2
    assert [x.get_text() for x in ax.texts] == ["↑ off scale: 500 N·m at t = 0 s"]


def test_a_small_start_keeps_the_full_range() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    data = np.sin(t)[:, None].copy()
    data[0, 0] = 2.5  # adds 75 % to the range, as a smooth decay from 1 rad would: nothing to cut
    ax = _axes()
    pax.robust_ylim(ax, t, data, "rad")
    assert ax.get_ylim()[1] > 2.5
    assert len(ax.texts) == 0


def test_a_short_run_skips_at_most_a_quarter_of_it() -> None:
    t = np.linspace(0.0, 0.4, 41)
    data = np.where(t < 0.15, 100.0, 1.0)[:, None]  # 0.2 s would leave only the plateau's end
    ax = _axes()
    pax.robust_ylim(ax, t, data, "rad")
    assert ax.get_ylim()[1] > 100.0


def test_limits_can_be_made_to_hold_zero() -> None:
    t = np.linspace(0.0, 10.0, 101)
    ax = _axes()
    pax.robust_ylim(ax, t, np.full((101, 1), 0.2), "", include=(0.0,))
    low, high = ax.get_ylim()
    assert low < 0.0
    assert high > 0.2


def test_parameter_groups_follow_the_names() -> None:
    names = pa.Robot.from_example("two_link", friction=True).parameter_names()
    groups = pax.parameter_groups(names)
    assert list(groups) == ["masses", "first moments", "inertias", "armature", "friction"]
    assert [len(v) for v in groups.values()] == [2, 6, 12, 2, 4]
    assert sorted(np.concatenate(list(groups.values())).tolist()) == list(range(len(names)))


def test_group_errors_leave_out_groups_without_scale(ur5: pa.Robot) -> None:
    result = pa.load_scenario("ur5_payload_cycle").replace(duration=0.05).run()
    errors = pax.group_errors(result)
    assert {g for _, g in errors} == {"masses", "first moments", "inertias"}  # the UR5's armature is zero
    for (mode, group), values in errors.items():
        m = result.mode_names.index(mode)
        idx = pax.parameter_groups(result.parameter_names)[group]
        est = result.theta_hat[-1, result.slot_of_mode[m], idx]
        true = result.theta_true[m, idx]
        assert values[-1] == pytest.approx(np.linalg.norm(est - true) / np.linalg.norm(true))


def test_units_without_a_recorded_urdf_are_those_of_turning_joints() -> None:
    result = pa.load_scenario("thesis_case1_nominal").replace(duration=0.02).run()
    bare = dataclasses.replace(result, info=dataclasses.replace(result.info, robot=pa.result.RobotRecord()))
    assert pax.prismatic(bare).tolist() == [False, False]
    assert pax.unit_label(bare, "effort") == "N·m"
    assert pax.joint_labels(bare, "position") == ["joint 1", "joint 2"]
