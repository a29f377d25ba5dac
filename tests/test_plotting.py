"""Figures: the standard set and the comparison are drawn and written for any run."""

from __future__ import annotations

from pathlib import Path

import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_error_comparison, plot_result


@pytest.fixture(scope="module")
def runs() -> dict[str, pa.Result]:
    adaptive = pa.load_scenario("thesis_case1_adaptive").replace(duration=0.4).run()
    nominal = pa.load_scenario("thesis_case1_nominal").replace(duration=0.4).run()
    return {"adaptive": adaptive, "nominal": nominal}


def test_standard_figure(runs: dict[str, pa.Result], tmp_path: Path) -> None:
    fig = plot_result(runs["adaptive"], tmp_path / "a.png")
    assert len(fig.axes) == 4  # errors, velocity errors, input, estimates
    assert fig.axes[-1].get_xlabel() == "time t [s]"
    assert "[rad]" in fig.axes[0].get_ylabel()
    assert (tmp_path / "a.png").stat().st_size > 10_000
    assert len(plot_result(runs["nominal"]).axes) == 3  # no estimate panel without an estimate


def test_saturation_is_marked_on_the_input_panel(runs: dict[str, pa.Result]) -> None:
    result = runs["adaptive"]
    result.saturations[5:10] = 1
    labels = [t.get_text() for t in plot_result(result).axes[2].get_legend().get_texts()]
    assert "torque limit hit" in labels


def test_comparison_figure(runs: dict[str, pa.Result], tmp_path: Path) -> None:
    fig = plot_error_comparison(runs, tmp_path / "c.png")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "adaptive" in labels
    assert "nominal" in labels
    with pytest.raises(pa.ConfigError):
        plot_error_comparison({})
    with pytest.raises(pa.ConfigError, match="existing folder"):
        plot_result(runs["nominal"], tmp_path / "no" / "x.png")
