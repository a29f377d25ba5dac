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
@pytest.mark.slow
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


#: an arm as Menagerie writes one (rotor armature, damping, frictionloss, actuator force ranges, an attachment site)
MJCF_ARM = """<mujoco model="own_arm">
  <compiler angle="radian" autolimits="true"/>
  <option integrator="implicitfast"/>
  <default><joint axis="0 1 0" range="-2.5 2.5" armature="0.05" damping="1.5" frictionloss="0.4"/></default>
  <worldbody>
    <body name="link1" pos="0 0 0.1">
      <joint name="joint1" axis="0 0 1" damping="4"/>
      <inertial pos="0 0 0.1" mass="3" diaginertia="0.02 0.02 0.01"/>
      <body name="link2" pos="0 0 0.2">
        <joint name="joint2"/>
        <inertial pos="0 0 0.15" mass="2" diaginertia="0.02 0.02 0.004"/>
        <body name="link3" pos="0 0 0.3">
          <joint name="joint3" axis="0 0 1" armature="0" damping="0.5" frictionloss="0.2"/>
          <inertial pos="0 0.01 0.04" mass="0.3" diaginertia="4e-4 4e-4 2e-4"/>
          <site name="attachment_site" pos="0 0 0.08"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="joint1" gear="50" ctrlrange="-1 1"/><motor joint="joint2" gear="50" ctrlrange="-1 1"/>
    <motor joint="joint3" gear="10" ctrlrange="-1 1"/></actuator>
</mujoco>
"""


@pytest.mark.slow
def test_the_menagerie_example_runs_on_an_mjcf_file_of_our_own(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    """examples/menagerie_arm.py on an arm written here: what it read from the file (the attachment site as tool
    frame, the motors' gear × ctrlrange as torque limits, and the file's armature, damping and frictionloss printed
    beside the estimates), a visit table of the 4 s (two visits of 2 s) without a clipped sample, and the 2nd visit
    within 1.5× of its measured 7.46 mrad (8.71 with the Fourier reference the example had before its sinusoid; the
    defaults before friction was taken into account: 18.7 mrad)."""
    pytest.importorskip("mujoco", reason="the [mujoco] extra")
    path = EXAMPLES / "menagerie_arm.py"
    assert len(path.read_text().splitlines()) < 60
    (tmp_path / "arm.xml").write_text(MJCF_ARM)
    monkeypatch.setattr(sys, "argv", [str(path), str(tmp_path / "arm.xml"), "--duration", "4", "--payload", "0.5",
                                      "--out", str(tmp_path)])
    runpy.run_path(str(path), run_name="__main__")
    printed = capsys.readouterr().out
    assert "arm: tool frame 'attachment_site', torque limits [50.0, 50.0, 10.0] N·m" in printed
    rows = _tables(printed)[""]
    assert [(mode, start, end) for mode, start, end, _ in rows] == [("empty", 0.0, 2.0), ("part", 2.0, 4.0)]
    assert rows[1][3] <= 1.5 * 7.46e-3, rows
    assert [line.split()[-1] for line in printed.splitlines() if len(line.split()) == 9] == ["0", "0"]  # sat
    files = [line.split("file")[1].strip() for line in printed.splitlines() if line.strip().startswith("file")]
    assert files == ["[0.05, 0.05, 0.0]", "[4.0, 1.5, 0.5]", "[0.4, 0.4, 0.2]"]  # armature, viscous, Coulomb
