"""Figures carry the run: y-limits that keep the data after the first transient (the clipped peak written
on the axes), one line per joint, estimates as relative errors per group without offset labels,
legends outside the data, the mode strip on every time axis, [m] and [N] for sliding joints."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import (
    plot_control_input,
    plot_error_comparison,
    plot_joint_tracking,
    plot_parameter_errors,
    plot_parameters,
    plot_result,
    plot_tracking_error,
)
from piecewise_adaptive.plotting.axes import data_lines


@pytest.fixture(scope="module")
def runs() -> dict[str, pa.Result]:
    adaptive = pa.load_scenario("thesis_case1_adaptive").replace(duration=1.0).run()
    nominal = pa.load_scenario("thesis_case1_nominal").replace(duration=1.0).run()
    return {"adaptive": adaptive, "nominal": nominal}


def _drawn(fig: Figure) -> Figure:
    FigureCanvasAgg(fig).draw()
    return fig


def _texts(ax: Axes) -> str:
    return " | ".join(t.get_text() for t in ax.texts)


def _legend_outside(fig: Figure, ax: Axes) -> bool:
    legend = ax.get_legend()
    assert legend is not None
    box, frame = legend.get_window_extent(), ax.get_window_extent()
    return bool(box.x0 >= frame.x1 - 1.0)


def _mode_strips(ax: Axes, result: pa.Result) -> int:
    """Coloured spans along the time axis: background shading (patches) and the bottom strip (fills)."""
    return min(len(ax.patches), len(ax.collections)) if len(result.segments()) else 0


@pytest.mark.slow
def test_the_standard_figure_keeps_the_data_after_the_transient(runs: dict[str, pa.Result], tmp_path: Path) -> None:
    result = runs["adaptive"]
    fig = _drawn(plot_result(result, tmp_path / "a.png"))
    assert len(fig.axes) == 4  # errors, velocity errors, input, estimates
    assert (tmp_path / "a.png").stat().st_size > 10_000
    late = result.t >= 0.2
    for ax, data in zip(fig.axes[:3], (result.error, result.velocity_error, result.tau), strict=True):
        low, high = ax.get_ylim()
        assert low <= data[late].min()
        assert high >= data[late].max()
        assert len(data_lines(ax)) == result.q.shape[1]  # one line per joint
        assert _mode_strips(ax, result) >= len(result.segments())
    # the 125 kN·m spike at t = 0 (K = 1000 against a 1 rad error) is out of view and written down
    tau_ax = fig.axes[2]
    assert tau_ax.get_ylim()[1] < 0.1 * np.abs(result.tau).max()
    assert "off scale: 1.25e+05 N·m at t = 0 s" in _texts(tau_ax)
    assert "off scale: -6.28 rad/s" in _texts(fig.axes[1])  # the −6 rad/s start of the velocity error
    assert fig.axes[-1].get_xlabel() == "time t [s]"
    assert "[rad]" in fig.axes[0].get_ylabel()
    assert _legend_outside(fig, fig.axes[0])
    assert _legend_outside(fig, fig.axes[3])
    assert len(plot_result(runs["nominal"]).axes) == 3  # no estimate panel without an estimate


@pytest.mark.slow
def test_the_estimate_panel_shows_relative_errors_per_group_without_offset(runs: dict[str, pa.Result]) -> None:
    result = runs["adaptive"]  # the multiply reading of Γ: the estimates move by about 1e-8 in 1 s
    ax = _drawn(plot_result(result)).axes[3]
    labels = [line.get_label() for line in data_lines(ax)]
    groups = ("masses", "first moments", "inertias")  # the armature is zero in both modes: no scale
    assert sorted(labels) == sorted(f"{g} of {m}" for g in groups for m in result.mode_names)
    for line in data_lines(ax):
        assert line.get_ydata()[0] == pytest.approx(0.2, abs=1e-3)  # θ̂(0) = 80 % of θ*
    low, high = ax.get_ylim()
    assert low <= 0.0
    assert high > 0.2  # the scale starts at zero error and holds the start
    assert ax.yaxis.get_offset_text().get_text() == ""  # no '1e-7+2e-1' (issue 16)
    assert "change by at most" in _texts(ax)


def test_the_saturation_is_marked_on_the_input_panel(runs: dict[str, pa.Result]) -> None:
    result = dataclasses.replace(runs["adaptive"], saturations=runs["adaptive"].saturations.copy())
    result.saturations[5:10] = 1
    legend = plot_result(result).axes[2].get_legend()
    assert legend is not None
    assert "torque limit hit" in [t.get_text() for t in legend.get_texts()]


@pytest.mark.slow
def test_single_figures_have_their_lines_limits_and_outside_legends(runs: dict[str, pa.Result]) -> None:
    result = runs["adaptive"]
    fig = _drawn(plot_tracking_error(result, "velocity"))
    assert len(data_lines(fig.axes[0])) == 2
    assert fig.axes[0].get_ylim()[0] > -6.0  # the −6.28 rad/s start is noted, not drawn to
    assert _legend_outside(fig, fig.axes[0])
    fig = _drawn(plot_joint_tracking(result))
    assert len(data_lines(fig.axes[0])) == 4  # actual and desired per joint
    fig = _drawn(plot_control_input(result, ylim=(-400.0, 400.0)))
    assert fig.axes[0].get_ylim() == (-400.0, 400.0)
    assert "off scale" in _texts(fig.axes[0])
    fig = _drawn(plot_parameters(result))
    assert len(fig.axes) == 2  # values, then (θ̂ − θ*)/|θ*|
    assert fig.axes[1].get_ylim()[0] < -0.19  # holds the −20 % start
    assert all(_mode_strips(ax, result) >= 1 for ax in fig.axes)
    assert len(_drawn(plot_parameters(runs["nominal"])).axes) == 1
    fig = _drawn(plot_parameter_errors(result))
    assert len(data_lines(fig.axes[0])) == 6
    with pytest.raises(pa.ConfigError):
        plot_parameter_errors(runs["nominal"])
    with pytest.raises(pa.UnknownNameError):
        plot_tracking_error(result, "torque")


@pytest.mark.slow
def test_comparison_figure(runs: dict[str, pa.Result], tmp_path: Path) -> None:
    fig = _drawn(plot_error_comparison(runs, tmp_path / "c.png"))
    legend = fig.axes[0].get_legend()
    assert legend is not None
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels[:2] == ["adaptive", "nominal"]
    assert "mode heavy" in labels
    assert _legend_outside(fig, fig.axes[0])
    with pytest.raises(pa.ConfigError):
        plot_error_comparison({})
    with pytest.raises(pa.ConfigError, match="existing folder"):
        plot_result(runs["nominal"], tmp_path / "no" / "x.png")


def test_sliding_joints_are_in_metres_and_newtons(runs: dict[str, pa.Result], tmp_path: Path) -> None:
    text = (Path(pa.__file__).parent / "urdf" / "two_link_planar.urdf").read_text()
    start = text.index('<joint name="joint2"')
    head = text[start:text.index(">", start)]
    slider = text.replace(head, head.replace('type="revolute"', 'type="prismatic"').replace(
        'type="continuous"', 'type="prismatic"'))
    assert slider != text
    robot = pa.Robot.from_urdf_text(slider)
    assert robot.prismatic.tolist() == [False, True]
    base = runs["nominal"]
    record = dataclasses.replace(base.info.robot, urdf_xml=slider, locked_joints=())
    result = dataclasses.replace(base, info=dataclasses.replace(base.info, robot=record))
    fig = plot_result(result)
    assert fig.axes[0].get_ylabel().endswith("[rad or m]")
    assert fig.axes[2].get_ylabel().endswith("[N·m or N]")
    legend = fig.axes[0].get_legend()
    assert legend is not None
    assert [t.get_text() for t in legend.get_texts()][:2] == ["joint 1 [rad]", "joint 2 [m]"]


def test_a_figure_path_with_an_unknown_format_or_folder_is_refused_and_nothing_is_written(tmp_path: Path) -> None:
    from piecewise_adaptive.plotting import save  # noqa: PLC0415

    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0.0, 1.0])
    with pytest.raises(pa.ConfigError, match=r"fig\.xyz.*\.png") as err:
        save(fig, tmp_path / "fig.xyz")
    assert ".svg" in str(err.value)
    assert ".pdf" in str(err.value)
    with pytest.raises(pa.ConfigError, match="does not exist"):
        save(fig, tmp_path / "missing" / "fig.png")
    assert list(tmp_path.iterdir()) == []
    save(fig, tmp_path / "fig.SVG")  # the suffix's case does not matter
    assert (tmp_path / "fig.SVG").read_bytes().lstrip().startswith(b"<?xml")
