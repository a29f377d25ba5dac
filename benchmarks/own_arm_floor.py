"""The own-arm floor: every bundled arm and the arms written in tests/test_any_arm.py, both bank laws, 8 s with
default settings; prints each payload visit's RMS [rad], first → second.

    .venv/bin/python benchmarks/own_arm_floor.py
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_any_arm import OWN, _scenario

import piecewise_adaptive as pa


def main() -> None:
    base = Path(tempfile.mkdtemp())
    for name in [*pa.Robot.examples(), *sorted(OWN)]:
        if name in OWN:
            (base / f"{name}.urdf").write_text(OWN[name])
            robot, arm = {"urdf": f"{name}.urdf"}, pa.Robot.from_urdf(base / f"{name}.urdf")
        else:
            robot, arm = {"example": name}, pa.Robot.from_example(name)
        for kind in ("mode_bank", "slotine_li_bank"):
            start = time.perf_counter()
            try:
                rms = _scenario(robot, arm, kind, base).run().visits().rms_by_mode()["payload"]
                status = "ok"
            except pa.PiecewiseAdaptiveError as error:
                rms, status = [], f"stopped: {error}"
            print(f"{name:16} {kind:16} {status:6} {time.perf_counter() - start:5.1f} s  payload RMS "
                  + " -> ".join(f"{x:.1e}" for x in rms), flush=True)


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
