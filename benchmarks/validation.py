"""The validation error of each mode's estimate after each visit of the UR5 cycle (80 s), for both bank laws:
the figures quoted in the README's reference table.

    .venv/bin/python benchmarks/validation.py
"""

from __future__ import annotations

import argparse
import dataclasses

import piecewise_adaptive as pa


def main() -> None:
    scenario = pa.load_scenario("ur5_payload_cycle")
    for kind in ("mode_bank", "slotine_li_bank"):
        run = scenario.replace(controller=dataclasses.replace(scenario.controller, kind=kind))
        errors = pa.validation_errors(run.run(), run.robot).by_mode()
        print(kind, {mode: " -> ".join(f"{100 * e:.1f} %" for e in values) for mode, values in errors.items()})


if __name__ == "__main__":
    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    main()
