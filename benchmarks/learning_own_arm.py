"""Concurrent learning on an arm of our own: the 7-joint arm of the learning floors (tests/helpers.py,
three_payload_arm: three payloads, 3 s visits), run for five visits each (45 s).
Prints the per-visit RMS and validation errors.

    .venv/bin/python benchmarks/learning_own_arm.py [mode_bank|slotine_li_bank]

Measured (mode_bank): 5th-visit RMS 0.14–0.28 mrad, validation errors 0.010–0.039 % after the 3rd visit; the
5th visits' error per joint is 0.01–0.19 mrad, largest on joint 6 (D_jj 1e-3 kg·m²). With the stack's earlier
fixed ridge (10⁻⁴ λ_max) the light wrist's directions were never learnt: 13.0–14.6 mrad, 8.2 and 10.4 mrad of it
on joints 6 and 7, at validation errors of 0.04–0.13 %.
"""

from __future__ import annotations

import argparse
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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("law", nargs="?", default="mode_bank", choices=["mode_bank", "slotine_li_bank"])
    main(parser.parse_args().law)
