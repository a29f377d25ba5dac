"""Condition (d) of the realtime study for slotine_li_bank over 12 s: as in the study, and with each remedy the
README names (γ = 1, KD_bandwidth = 30, 1 kHz).

    .venv/bin/python benchmarks/realtime_d.py
"""

from __future__ import annotations

import argparse
import dataclasses

import piecewise_adaptive as pa
from piecewise_adaptive.studies.sampled_loop import condition_scenario


def main() -> None:
    base = condition_scenario("slotine_li_bank", "d", duration=12.0)
    tries = {
        "as in the study": base,
        "gamma = 1": dataclasses.replace(base, controller=dataclasses.replace(base.controller, gamma=1.0)),
        "KD_bandwidth = 30": dataclasses.replace(base, controller=dataclasses.replace(base.controller,
                                                                                        kd_bandwidth=30.0)),
        "1 kHz": dataclasses.replace(base, simulation=dataclasses.replace(base.simulation, control_rate=1000.0)),
    }
    for label, scenario in tries.items():
        try:
            print(f"{label:18} ran: {scenario.run().visits().rms_by_mode()}")
        except pa.PiecewiseAdaptiveError as error:
            print(f"{label:18} {type(error).__name__}: {error}")


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
