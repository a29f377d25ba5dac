"""The comparison of the four laws: matched gains really match the poles; the report is complete."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers import record_figures

import piecewise_adaptive as pa
from piecewise_adaptive.studies.comparison import LAWS, SYSTEMS, compare, comparison_scenario, matched_passivity


@pytest.mark.parametrize("system", list(SYSTEMS))
def test_matched_gains_give_the_computed_torque_poles(system: str) -> None:
    sc = comparison_scenario(system, "slotine_li_bank")
    centre = sc.reference.offset  # type: ignore[attr-defined]
    d = sc.robot.mass_matrix(centre)
    n = sc.robot.nv
    for gains, pg in zip(sc.builder.mode_gains(), sc.builder.passivity_gains(), strict=True):
        # linearised Slotine–Li error system: ė = −Λe + s, D ṡ = −K_D s
        a = np.block([[-pg.lam, np.eye(n)], [np.zeros((n, n)), -np.linalg.solve(d, pg.kd)]])
        ct = np.concatenate([np.roots([1.0, k1, k0]) for k0, k1 in zip(gains.k0, gains.k1, strict=True)])
        assert np.allclose(np.sort(np.linalg.eigvals(a).real), np.sort(ct.real), rtol=1e-6, atol=1e-6)


def test_matched_gamma_scales_by_p22() -> None:
    sc = comparison_scenario("ur5", "mode_bank")
    scaled = matched_passivity(sc, scale_gamma=True)
    n = sc.robot.nv
    for mode, gains in zip(sc.modes, sc.builder.mode_gains(), strict=True):
        p22 = np.mean(np.diagonal(gains.p)[n:])
        body_gain = sc.builder.adaptation([mode]).body_gain
        if body_gain is not None:  # log-det metric: the per-body gain is scaled
            assert scaled[mode.name].gamma == pytest.approx(body_gain[0, 0] * p22)
        else:
            live = sc.builder.gamma_matrix([mode])[0] > 0
            effective = sc.builder.gamma_matrix([mode])[0]
            assert np.allclose(np.asarray(scaled[mode.name].gamma)[live], effective[live] * p22)


@pytest.mark.slow
def test_compare_writes_a_complete_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    figures = record_figures(monkeypatch)
    path = compare(tmp_path, duration=0.5, progress=False)
    text = path.read_text()
    for _, _, label in LAWS.values():
        assert label in text
    assert "## Which law when" in text
    lines = text.splitlines()
    assert sum(line.startswith("| --- |") for line in lines) == len(SYSTEMS)
    assert sorted(p.name for _, p in figures) == sorted(f"compare_laws_{system}.png" for system in SYSTEMS)
    for system in SYSTEMS:
        # the table's first row and the figure's curves are the runs themselves: rerun two of the laws
        header = next(i for i, line in enumerate(lines) if line.startswith("| mode |") and
                      f"Scenario `{SYSTEMS[system][0]}`" in "\n".join(lines[max(0, i - 3):i]))
        labels = [c.strip() for c in lines[header].strip("|").split("|")]
        row = [c.strip() for c in lines[header + 2].strip("|").split("|")]
        fig = next(f for f, p in figures if p.name == f"compare_laws_{system}.png")
        curves = {line.get_label(): line for line in fig.axes[0].get_lines()}  # type: ignore[attr-defined]
        for law in ("computed_torque", "slotine_li_bank"):
            result = comparison_scenario(system, LAWS[law][0]).replace(duration=0.5).run()
            label = LAWS[law][2]
            assert row[labels.index(label)] == f"{result.visits()[0].rms_error:.2e}", (system, law)
            assert np.allclose(curves[label].get_ydata(), np.maximum(np.linalg.norm(result.error, axis=1), 1e-16),
                               rtol=1e-12, atol=0.0), (system, law)


def test_unknown_system_or_law() -> None:
    with pytest.raises(pa.ConfigError, match="ur5"):
        comparison_scenario("ur7", "mode_bank")
    with pytest.raises(pa.ConfigError, match="slotine_li_bank"):
        comparison_scenario("ur5", "pd")
