"""The learning study: one run reduced to its figures, the biased case's remedies, the report's tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from piecewise_adaptive.studies import learning


@pytest.mark.slow
def test_one_run_gives_validation_errors_and_the_time_to_two_percent() -> None:
    run = learning.run_one("ur5", "mode_bank", "concurrent", duration=6.0)
    assert run.stopped is None
    assert list(run.validation) == ["empty"]
    # measured: 0.56 % after the 6 s of the first visit, below 2 % after 1.0 s; the gradient law is at 10 % then
    assert run.validation["empty"][0] < 0.012
    assert run.to_two_percent["empty"] is not None
    assert 0.0 < run.to_two_percent["empty"] < 3.0
    gradient = learning.run_one("ur5", "mode_bank", "gradient", duration=6.0)
    assert gradient.validation["empty"][0] > 5 * run.validation["empty"][0]
    assert gradient.to_two_percent["empty"] is None  # never within the visit


def test_the_model_with_friction_knows_the_plants_friction() -> None:
    sc = learning.scenario_for("c_model", "slotine_li_bank", "concurrent", duration=0.5)
    lay = sc.robot.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    for mode in sc.modes:  # θ* has the friction; the plant gets it from the modes, none plant-only
        assert np.all(mode.robot.parameters()[lay.viscous] == 0.5)
        assert np.all(mode.robot.parameters()[lay.coulomb] == 0.5)
    assert sc.simulation.viscous == 0.0
    assert sc.simulation.control == "sampled"
    biased = learning.scenario_for("c_biased", "mode_bank", "concurrent", "dead zone 2 mrad")
    assert biased.controller.dead_zone == 0.002
    assert biased.controller.sigma == 0.0
    assert biased.simulation.viscous == 0.5


@pytest.mark.slow
def test_the_report_tabulates_every_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    jobs = [("ur5", "slotine_li_bank", "composite", "none"), ("c_biased", "mode_bank", "concurrent", "σ = 0.05 1/s")]
    monkeypatch.setattr(learning, "study_runs", lambda: jobs)
    path = learning.learning_report(tmp_path / "learning.md", duration=1.0, workers=1)
    text = path.read_text()
    row = next(line for line in text.splitlines() if line.startswith("| slotine_li_bank | composite |"))
    direct = learning.run_one("ur5", "slotine_li_bank", "composite", duration=1.0)
    assert f"empty: {100 * direct.validation['empty'][0]:.2f}" in row
    biased = next(line for line in text.splitlines() if line.startswith("| mode_bank | σ = 0.05 1/s |"))
    assert float(biased.rstrip(" |").rsplit("|", 1)[1]) > 0.0  # the peak parameter error
    assert "## UR5 payload cycle" in text


def test_condition_c_is_set_against_b_and_the_error_located_joint_by_joint() -> None:
    def run(case: str, rms: list[float], law: str = "mode_bank") -> learning.LearningRun:
        return learning.LearningRun(case, law, "gradient", "none", {"empty": rms}, {"empty": [0.05, 0.03, 0.015]},
                                    {"empty": None}, 0.1, None, 1.0, (0.001, 0.06), (2.0, 0.02),
                                    (0.01, -0.09), (0.02, -0.08), (1.0 / 200.0, 1.0 / 2.0))
    runs = [run("b", [4e-3, 2e-3, 1e-3, 1e-3]), run("c_model", [8e-3, 4e-3, 2.5e-3, 3.5e-3])]
    text = "\n".join(learning._real_conditions(runs))
    row = next(line for line in text.splitlines() if line.startswith("| mode_bank | gradient |"))
    assert "empty: 3.50×" in row  # the worst visit from the 3rd on: 3.5/1, not 2.5/1
    assert "empty: 1.50" in row  # validation after the 3rd visit [%]
    assert "1.00 60.00" in row  # per-joint RMS [mrad]
    assert "+0.010 -0.090" in row
    assert "on each joint costs, in mrad:" in text
    assert "- mode_bank: 0.05 5.00" in text  # 0.01 N·m × sensitivity [rad/(N·m)] in mrad
    assert "light joint 2" in text
    assert learning._real_conditions([runs[1]]) == []  # no (b) run to set it against


@pytest.mark.slow
def test_case_one_learns_with_and_without_the_logdet_metric() -> None:
    """The thesis's consistency = "none" with concurrent learning: with the power balance it drove D̂ indefinite and
    stopped at 1.007 s; with the filtered torque equation it runs, and learns as the log-det metric does (measured
    0.03 % and 0.04 % validation error after 3 s; the gradient law with the thesis's Γ = 0.001 stays at the initial
    20 %); bound 2 %, the issue's first-visit floor."""
    assert learning.scenario_for("case1", "mode_bank", "concurrent").controller.consistency == "logdet"
    for case in ("case1_plain", "case1"):
        run = learning.run_one(case, "mode_bank", "concurrent", duration=3.0)
        assert run.stopped is None, case
        assert run.validation["heavy"][0] <= 0.02, case
