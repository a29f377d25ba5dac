"""Mode detection on a new user's own 5-joint arm with three payloads (3 s visits), where the first version failed.

    .venv/bin/python benchmarks/detection_own_arm.py [mode_bank|slotine_li_bank]

Prints the switches of the mode the controller used against the true ones, the visits and each mode's validation
error. The first version (mode_bank): part found after 187 ms, tool never, eight switches between empty and part
in 2.3 s, the empty slot corrupted to 59 % validation error. Now: every switch found, the two payloads never seen
after 100 ms (novelty_dwell) and the later switches in 1–47 ms (6–113 ms with the detection filter's earlier
40 1/s), no false switch, validation errors 0.05–0.17 % (told: 0.04–0.17 %), RMS on the part's visits 0.105 and
0.046 rad (0.11 and 0.14 with the earlier filter; told: 0.011, 0.0055).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa

HERE = Path(__file__).resolve().parent / "detection_own_arm"


def main(law: str = "mode_bank") -> None:
    sc = pa.load_scenario(HERE / "arm5.toml")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind=law))
    result = sc.run()
    used, true = result.mode_used, result.mode
    print("true switches at", [round(float(result.t[i + 1]), 3) for i in np.flatnonzero(np.diff(true))])
    print("used switches at", [(round(float(result.t[i + 1]), 3), result.mode_names[int(used[i + 1])])
                               for i in np.flatnonzero(np.diff(used))])
    print(result.visits())
    print(pa.validation_errors(result, sc.robot))


if __name__ == "__main__":
    main(*sys.argv[1:2])
