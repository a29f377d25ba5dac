"""Concurrent learning on an arm of our own: the 7-joint arm of the learning floors (tests/helpers.py,
three_payload_arm: three payloads, 3 s visits), run for five visits each (45 s).
Prints the per-visit RMS and validation errors.

    .venv/bin/python benchmarks/learning_own_arm.py [mode_bank|slotine_li_bank]

Measured (mode_bank): validation errors 0.04–0.13 %, well inside issue 13's floors, but a 5th-visit RMS of
13.0–14.6 mrad, not the 1.5 mrad the issue asks of the computed-torque bank. The error sits on joints 6 and 7
(D_jj of 1e-3 and 6e-4 kg·m²), where computed torque turns 0.005 N·m of torque error into about 80 mrad.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers import three_payload_arm  # the tests' own arm, so that this is the floors' arm


def main(law: str = "mode_bank") -> None:
    with tempfile.TemporaryDirectory() as tmp:
        sc = three_payload_arm(law, Path(tmp), duration=45.0)
        result = sc.run()
        print(result.visits())
        print(pa.validation_errors(result, sc.robot))
        e = result.q - result.q_des
        late = result.t >= 36.0
        print("RMS per joint over the 5th visits [mrad]:", np.round(1e3 * np.sqrt(np.mean(e[late] ** 2, axis=0)), 2))
        print("D_jj(q0) [kg·m²]:", np.round(np.diag(sc.builder.reference_inertia()), 4))


if __name__ == "__main__":
    main(*sys.argv[1:])
