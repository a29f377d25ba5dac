"""The examples run as a user runs them (shortened), print the visit table and write their plot; the plot
carries the printed run's data."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import record_figures

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _tables(printed: str) -> dict[str, list[tuple[str, float, float, float]]]:
    """label -> visit rows (mode, start, end, rms|e|) of each visit table printed (label '' for one unlabelled)."""
    tables: dict[str, list[tuple[str, float, float, float]]] = {}
    label = ""
    for line in printed.splitlines():
        parts = line.split()
        if line.endswith(":") and len(parts) <= 3:
            label = line[:-1]
        elif len(parts) == 9 and parts[1].isdigit():
            tables.setdefault(label, []).append((parts[0], float(parts[2]), float(parts[3]), float(parts[5])))
    return tables


def _rms_of_visits(t: np.ndarray, norm: np.ndarray, rows: list[tuple[str, float, float, float]]) -> list[float]:
    out = []
    for k, (_, start, end, _) in enumerate(rows):
        inside = (t >= start - 1e-9) & ((t < end - 1e-9) if k < len(rows) - 1 else (t <= end + 1e-9))
        out.append(float(np.sqrt(np.mean(norm[inside] ** 2))))
    return out


@pytest.mark.parametrize(("script", "png"), [("two_link_mode_bank.py", "two_link_mode_bank.png"),
                                             ("ur5_payload_cycle.py", "ur5_payload_cycle.png")])
def test_example_runs(script: str, png: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                      monkeypatch: pytest.MonkeyPatch) -> None:
    path = EXAMPLES / script
    assert len(path.read_text().splitlines()) < 60
    figures = record_figures(monkeypatch)
    monkeypatch.setattr(sys, "argv", [str(path), "--duration", "0.5", "--out", str(tmp_path)])
    runpy.run_path(str(path), run_name="__main__")
    printed = capsys.readouterr().out
    tables = _tables(printed)
    assert [p for _, p in figures] == [tmp_path / png]
    assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ax = figures[0][0].axes[0]  # type: ignore[attr-defined]
    if script.startswith("two_link"):  # ‖q − q_d‖ of both laws on one axis, one line per printed table
        assert sorted(tables) == ["mode bank", "single estimate"]
        lines = {line.get_label(): line for line in ax.get_lines()}
        curves = {label: (np.asarray(lines[label].get_xdata()), np.asarray(lines[label].get_ydata()))
                  for label in tables}
    else:  # the standard figure: q − q_d of each of the six joints
        assert list(tables) == [""]
        lines = ax.get_lines()
        assert len(lines) == 6
        t = np.asarray(lines[0].get_xdata())
        curves = {"": (t, np.linalg.norm(np.array([line.get_ydata() for line in lines]), axis=0))}
    for label, rows in tables.items():
        t, norm = curves[label]
        assert t[0] == 0.0
        assert t[-1] == pytest.approx(0.5)
        assert {mode for mode, *_ in rows} <= {"heavy", "light", "empty", "carrying"}
        # the rms|e| printed (4 significant digits) is the rms of the plotted error over each visit's samples
        assert np.allclose(_rms_of_visits(t, norm, rows), [r[3] for r in rows], rtol=6e-4), (label, rows)
