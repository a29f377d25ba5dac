"""The README's own-arm path runs as written, and the site's blocks that say what it prints: the Python block, the
same scenario as a TOML file through the command line, and the identification from logs."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
from helpers import record_figures

from piecewise_adaptive.cli import main

ROOT = Path(__file__).resolve().parents[1]
#: where the marked blocks live: the README, and the site's pages that took the README's long sections
SOURCES = [ROOT / "README.md", *sorted((ROOT / "docs" / "site").rglob("*.md"))]


def _block(name: str) -> str:
    """The block between ``<!-- readme:NAME:start -->`` and ``<!-- readme:NAME:end -->``, in exactly one source."""
    pattern = rf"<!-- readme:{name}:start -->\n```(?:\w+|{{code-block}} \w+)\n(.*?)```\n<!-- readme:{name}:end -->"
    found = [m.group(1) for path in SOURCES for m in re.finditer(pattern, path.read_text(encoding="utf-8"), re.S)]
    assert len(found) == 1, f"block {name}: found {len(found)} times"
    return found[0]


def _improves(table: str) -> None:
    rms: dict[str, list[float]] = {}
    for line in table.splitlines():
        parts = line.split()
        if len(parts) == 9 and parts[1].isdigit():
            rms.setdefault(parts[0], []).append(float(parts[5]))
    assert set(rms) == {"empty", "carrying"}
    for mode, values in rms.items():
        # measured: 0.0146 -> 0.0051 (empty, 0.35) and 0.0184 -> 0.0047 rad (carrying, 0.26); bounds 0.5 and 0.4
        # (1.4× and 1.6× margins), so a learner half as good (0.70, 0.51) fails in either mode
        assert values[1] <= {"empty": 0.5, "carrying": 0.4}[mode] * values[0], (mode, values)


@pytest.mark.slow
def test_the_python_block_runs_as_written(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    figures = record_figures(monkeypatch)
    here = Path.cwd()
    os.chdir(tmp_path)
    names: dict[str, object] = {}
    try:
        exec(compile(_block("own-arm-python"), "README.md", "exec"), names)  # noqa: S102 (our own README)
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "7 panda_hand_tcp"
    _improves(out)
    # the figure is the block's run: its first panel plots q − q_d of the seven joints against t
    result = names["result"]
    assert [p.name for _, p in figures] == ["panda_part.png"]
    lines = figures[0][0].axes[0].get_lines()  # type: ignore[attr-defined]
    assert len(lines) == 7
    for j, line in enumerate(lines):
        assert np.array_equal(line.get_ydata(), result.error[:, j])  # type: ignore[attr-defined]
    assert (tmp_path / "panda_part.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_the_toml_file_runs_through_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "panda_part.toml"
    path.write_text(_block("own-arm-toml"))
    assert main(["run", str(path), "--plot", str(tmp_path / "panda_part.png"), "--quiet"]) == 0
    _improves(capsys.readouterr().out)


@pytest.mark.slow
def test_the_identification_block_runs_as_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The README's "From your robot's logs" block on two logs the test records (12 s each, the recorder of the
    identification tests: noise, a late velocity, repeated samples): its summaries, figures and bank."""
    from piecewise_adaptive import ModeBank  # noqa: PLC0415
    from piecewise_adaptive.identification import write_log  # noqa: PLC0415
    from tests.helpers import arm_urdf  # noqa: PLC0415
    from tests.identification.test_pipeline import PAYLOADS, own_arm, recorded, true_robot  # noqa: PLC0415

    arm = own_arm()
    (tmp_path / "own4.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)).replace(
        "</joint>", '<dynamics damping="0.3" friction="0.4"/></joint>'))
    for seed, mode in enumerate(PAYLOADS):
        write_log(recorded(true_robot(arm, mode), 12.0, seed), tmp_path / f"{mode}.csv")
    here = Path.cwd()
    os.chdir(tmp_path)
    try:
        exec(compile(_block("identify-python"), "README.md", "exec"), {})  # noqa: S102 (our own README)
    finally:
        os.chdir(here)
    out = capsys.readouterr().out
    assert out.count("hold-out torque error") == 2
    for mode in PAYLOADS:
        assert (tmp_path / f"{mode}_torques.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bank = ModeBank.load(tmp_path / "identified.bank")
    assert bank.mode_names == list(PAYLOADS)
    assert bank.provenance["part"]["source"].endswith("part.csv")
