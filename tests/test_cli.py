"""The piecewise-adaptive command: run, list, errors with exit status 2 and no traceback."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers import record_figures

import piecewise_adaptive as pa
from piecewise_adaptive.cli import main


@pytest.mark.slow
def test_run_writes_result_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
) -> None:
    out, plot = tmp_path / "run.npz", tmp_path / "run.png"
    figures = record_figures(monkeypatch)
    args = ["run", "thesis_case1_adaptive", "--duration", "0.3", "--out", str(out), "--plot", str(plot)]
    code = main([*args, "--quiet"])
    assert code == 0
    printed = capsys.readouterr().out
    result = pa.Result.load(out)
    assert result.t[-1] == pytest.approx(0.3)
    # the printed table is the saved run's visit table, number for number
    assert str(result.visits()) in printed
    assert [line.split()[:2] for line in str(result.visits()).splitlines()[2:]] == [["heavy", "1"]]
    # the figure is the run's: its first panel plots q − q_d of each joint against t
    assert [path for _, path in figures] == [plot]
    fig = figures[0][0]
    lines = fig.axes[0].get_lines()  # type: ignore[attr-defined]
    assert len(lines) == 2
    for j, line in enumerate(lines):
        assert np.array_equal(line.get_xdata(), result.t)
        assert np.array_equal(line.get_ydata(), result.error[:, j])
    assert np.array_equal(fig.axes[2].get_lines()[1].get_ydata(), result.tau[:, 1])  # type: ignore[attr-defined]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_run_accepts_a_path(tmp_path: Path) -> None:
    scenario = Path(pa.__file__).parent / "scenarios" / "thesis_case1_nominal.toml"
    assert main(["run", str(scenario), "--duration", "0.05", "--quiet"]) == 0


def test_list_names_robots_and_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    printed = capsys.readouterr().out
    assert "talos_arm" in printed
    assert "ur5_payload_cycle" in printed


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "no_such_scenario"], "unknown scenario file 'no_such_scenario'"),
        (["run", "thesis_case1_nominal", "--out", "/nonexistent/dir/run.npz"], "does not exist"),
        (["run", "thesis_case1_nominal", "--duration", "-1"], "duration"),
    ],
)
def test_user_errors_exit_2_with_a_message(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*args, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_console_script_is_installed(tmp_path: Path) -> None:
    exe = shutil.which("piecewise-adaptive")
    if exe is None:  # tests run from the project's venv, where `pip install -e .` put the script
        exe = str(Path(pa.__file__).parents[2] / ".venv" / "bin" / "piecewise-adaptive")
    out = tmp_path / "run.npz"
    done = subprocess.run(  # noqa: S603 (our own entry point)
        [exe, "run", "thesis_case1_nominal", "--duration", "0.05", "--out", str(out), "--quiet"],
        capture_output=True, text=True, check=False, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    result = pa.Result.load(out)
    assert result.t[-1] == pytest.approx(0.05)
    assert result.info.name == "thesis_case1_nominal"


def test_reproduce_hands_its_options_to_the_study(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The command's options reach ``reproduce`` (whose report tests/studies/test_reproduction.py checks); a report
    in a missing folder stops with 2 before any case runs. (It ran the quick study again: 12 s.)"""
    from piecewise_adaptive.studies import reproduction  # noqa: PLC0415

    calls: list[tuple[Path, Path | None, bool, bool]] = []

    def spy(out: Path, report: Path | None = None, *, quick: bool = False, progress: bool = True) -> Path:
        calls.append((out, report, quick, progress))
        return (report or out / "REPORT.md")

    monkeypatch.setattr(reproduction, "reproduce", spy)
    assert main(["reproduce", "--quick", "--out", str(tmp_path), "--quiet"]) == 0
    assert calls == [(tmp_path, None, True, False)]
    assert f"wrote {tmp_path / 'REPORT.md'} and its figures in {tmp_path}" in capsys.readouterr().out
    assert main(["reproduce", "--out", str(tmp_path), "--report", str(tmp_path / "R.md")]) == 0
    assert calls[-1] == (tmp_path, tmp_path / "R.md", False, True)
    assert main(["reproduce", "--quick", "--report", str(tmp_path / "no" / "R.md"), "--quiet"]) == 2
    assert len(calls) == 2  # refused before the study ran
    assert "--report" in capsys.readouterr().err


@pytest.mark.slow
def test_identify_writes_a_bank_and_figures_from_logs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`identify --robot URDF MODE=LOG ...`: a summary per mode, a figure per mode, a bank that keeps each log;
    a missing log, or a mode named twice, is one line and status 2."""
    from piecewise_adaptive.identification import write_log  # noqa: PLC0415
    from tests.helpers import arm_urdf  # noqa: PLC0415
    from tests.identification.test_pipeline import PAYLOADS, own_arm, recorded, true_robot  # noqa: PLC0415

    arm = own_arm()
    (tmp_path / "own4.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)).replace(
        "</joint>", '<dynamics damping="0.3" friction="0.4"/></joint>'))
    for seed, mode in enumerate(PAYLOADS):
        write_log(recorded(true_robot(arm, mode), 8.0, seed), tmp_path / f"{mode}.npz")
    bank = tmp_path / "b.bank"
    assert main(["identify", "--robot", str(tmp_path / "own4.urdf"), "--friction", str(tmp_path / "empty.npz"),
                 f"part={tmp_path / 'part.npz'}", "--bank-out", str(bank), "--plots", str(tmp_path / "plots")]) == 0
    out = capsys.readouterr().out
    assert out.count("hold-out torque error") == 2
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["empty.png", "part.png"]
    assert pa.ModeBank.load(bank).provenance["part"]["source"].endswith("part.npz")
    assert main(["identify", "--robot", str(tmp_path / "own4.urdf"), str(tmp_path / "none.npz")]) == 2
    assert "none.npz" in capsys.readouterr().err
    assert main(["identify", "--robot", "ur5", "a=x.npz", "a=y.npz"]) == 2
    assert "one log per mode" in capsys.readouterr().err
