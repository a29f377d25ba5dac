"""Defaults on real joint friction: four MuJoCo Menagerie arms, both bank laws, the library's defaults, the model
built from the same file as MuJoCo's plant (friction = true), once with the file's damping and frictionloss, once
with them removed from the file (armature kept), and, without a floor, the file's model on the plant without them.

    .venv/bin/python benchmarks/menagerie.py PATH [--duration 20] [--arms fr3,xarm7,kuka_iiwa_14/iiwa14.xml:14]

PATH holds the arms as Menagerie lays them out (``franka_fr3/fr3.xml``, ``universal_robots_ur5e/ur5e.xml``,
``ufactory_xarm7/xarm7_nohand.xml``, ``franka_emika_panda/panda_nohand.xml``; meshes may be stripped). Two modes:
empty, and 20 % of the arm's rated payload at its tool frame; a Fourier reference within the joint ranges (30 %),
its peak speed 1 rad/s per joint (the files give no speed limits), one period (2 s) per visit, so that every visit
sees the same motion; 1 kHz. Per run: the per-visit RMS ‖q − q_d‖ from the 3rd visit, the clipped samples, and at
the end the armature and friction estimates of the empty mode's slot beside the plant's values. Floors (issue 33):
every run completes, no sample clipped, each visit's RMS with the file's friction within 2× of the same visit of
the arm without it. Another arm: ``FILE:RATED`` in ``--arms``, FILE under PATH, RATED its rated payload [kg].
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.simulation.mujoco import simulate_on_mujoco

#: name -> (file under PATH, rated payload [kg]); the payload of the second mode is 20 % of it
ARMS = {
    "fr3": ("franka_fr3/fr3.xml", 3.0),
    "ur5e": ("universal_robots_ur5e/ur5e.xml", 5.0),
    "xarm7": ("ufactory_xarm7/xarm7_nohand.xml", 3.5),
    "panda": ("franka_emika_panda/panda_nohand.xml", 3.0),
}
BankLaw = Literal["mode_bank", "slotine_li_bank"]
LAWS: tuple[BankLaw, ...] = ("mode_bank", "slotine_li_bank")
PERIOD = 2.0  # [s] of the reference, and of each visit
SPEED = 1.0  # [rad/s] peak joint speed of the reference
FROM_VISIT = 3  # the RMS is compared from this visit of each mode on
RATIO_FLOOR = 2.0


def reference(robot: pa.Robot) -> Fourier:
    """A Fourier reference within 30 % of every joint's range, its peak speed at most SPEED on each joint."""
    draft = Fourier.within_limits(robot, 1.0 / PERIOD, 3, 0.3)
    scale = np.minimum(1.0, SPEED / draft.bounds()[1])[:, None]
    return Fourier(draft.base_frequency, draft.a * scale, draft.b * scale, draft.offset)


def without_friction(path: Path, folder: Path) -> Path:
    """A copy of the MJCF file with every joint's damping and frictionloss 0 (armature kept), its asset folders
    and included files pointing back to the original's."""
    tree = ET.parse(path)  # noqa: S314 (the user's own model file)
    for joint in tree.getroot().iter("joint"):
        joint.set("damping", "0")
        joint.set("frictionloss", "0")
    for compiler in tree.getroot().iter("compiler"):
        for key in ("meshdir", "texturedir", "assetdir"):
            if key in compiler.attrib:
                compiler.set(key, str((path.parent / compiler.get(key, "")).resolve()))
    for include in tree.getroot().iter("include"):
        include.set("file", str((path.parent / include.get("file", "")).resolve()))
    out = folder / f"bare_{path.name}"
    tree.write(out)
    return out


@dataclass(frozen=True)
class Run:
    """One run: its visits, clipped samples, and the empty slot's (armature, viscous, Coulomb) estimates at the end
    beside the plant file's values."""

    visits: pa.Visits
    clipped: int
    estimates: tuple[np.ndarray, np.ndarray, np.ndarray]
    plant: tuple[np.ndarray, np.ndarray, np.ndarray]


def run(path: Path, plant: Path, kind: BankLaw, payload: float, duration: float) -> Run:
    """One run of the library's defaults on MuJoCo's ``plant`` with the model from ``path``."""
    robot = pa.Robot.from_mjcf(path, friction=True)
    side = 0.06  # [m] the part: a cube of this side, its centre 5 cm out along the tool's z
    modes = [pa.Mode("empty", robot),
             pa.Mode("part", robot.with_payload(payload, [0.0, 0.0, 0.05], np.full(3, payload * side**2 / 6.0)))]
    ref = reference(robot)
    ctrl = pa.make_controller(robot=robot, modes=modes, settings=pa.ControllerSettings(kind=kind), reference=ref)
    q0, v0, _ = ref.evaluate(0.0)
    switches = [PERIOD * k for k in range(math.ceil(duration / PERIOD - 1e-9))]
    result = simulate_on_mujoco(robot, modes, [modes[k % 2].name for k in range(len(switches))], switches, ctrl,
                                q0, v0, duration, mjcf=plant)
    lay, end, model = robot.layout, result.theta_hat[-1, result.slot_of_mode[0]], pa.Robot.from_mjcf(plant).model
    n, arm = robot.nv, lay.armature.start  # friction = true: armature, viscous, Coulomb follow one another
    return Run(result.visits(), int(result.saturations.sum()), (end[arm:arm + n], end[arm + n:arm + 2 * n],
                                                                   end[arm + 2 * n:arm + 3 * n]),
               (model.armature.copy(), model.damping.copy(), model.friction.copy()))


def compared(visits: pa.Visits) -> list[tuple[str, int, float]]:
    """(mode, number, RMS [rad]) of every visit from FROM_VISIT on."""
    return [(v.mode, v.number, v.rms_error) for v in visits if v.number >= FROM_VISIT]


def _other(spec: str) -> tuple[str, float]:
    """(file, rated payload [kg]) of a ``FILE:RATED`` entry of ``--arms``."""
    file, _, rated = spec.rpartition(":")
    if not file:
        raise SystemExit(f"--arms: {spec!r} is neither one of {', '.join(ARMS)} nor FILE:RATED (e.g. "
                         "kuka_iiwa_14/iiwa14.xml:14)")
    try:
        return file, float(rated)
    except ValueError:
        raise SystemExit(f"--arms: the rated payload of {spec!r} is not a number [kg]") from None


def _row(values: np.ndarray) -> str:
    return " ".join(f"{x:6.3g}" for x in values)


#: the runs of each arm and law: label -> (model and plant without the file's damping and frictionloss)
CASES = {"with": (False, False), "without": (True, True), "mismatch": (False, True)}
LABELS = ("armature [kg·m²]", "viscous [N·m·s/rad]", "Coulomb [N·m]")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", type=Path, help="folder holding the Menagerie arms")
    parser.add_argument("--duration", type=float, default=20.0, help="run time [s] (5 visits per mode at 20)")
    parser.add_argument("--arms", default=",".join(ARMS),
                        help="comma-separated: " + ", ".join(ARMS) + ", or FILE:RATED (FILE under PATH, RATED [kg])")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    print("with: model and plant from the file; without: both from the file without damping and frictionloss "
          "(armature kept); mismatch: the file's model on the plant without them (no floor)")
    table, failed, clipped = [], [], 0
    for name in args.arms.split(","):
        file, rated = ARMS[name] if name in ARMS else _other(name)
        path = (args.path / file).resolve()
        files = {False: path, True: without_friction(path, folder)}
        for kind in LAWS:
            runs: dict[str, Run] = {}
            for case, (bare_model, bare_plant) in CASES.items():
                start = time.perf_counter()
                try:
                    runs[case] = out = run(files[bare_model], files[bare_plant], kind, 0.2 * rated, args.duration)
                except pa.PiecewiseAdaptiveError as error:
                    print(f"{name:6} {kind:16} {case:8} stopped: {type(error).__name__}: {error}", flush=True)
                    if case != "mismatch":
                        failed.append(f"{name} {kind} {case}")
                    continue
                clipped += out.clipped if case != "mismatch" else 0
                print(f"{name:6} {kind:16} {case:8} {time.perf_counter() - start:5.1f} s  clipped {out.clipped:5d}  "
                      f"RMS from visit {FROM_VISIT} [mrad] " + " ".join(f"{1e3 * r:7.2f}" for *_, r in
                                                                        compared(out.visits)), flush=True)
                for label, estimate, value in zip(LABELS, out.estimates, out.plant, strict=True):
                    print(f"{'':24}{label:20} estimate {_row(estimate)}\n{'':44}plant    {_row(value)}")
            if "with" in runs and "without" in runs:
                pairs = zip(compared(runs["with"].visits), compared(runs["without"].visits), strict=True)
                ratio = max(a[2] / b[2] for a, b in pairs)
                table.append((name, kind, *(max(r for *_, r in compared(runs[c].visits)) if c in runs else math.nan
                                            for c in CASES), ratio))
                print(f"{'':24}largest ratio with/without over the visits: {ratio:.2f} (floor {RATIO_FLOOR:g})")
    print(f"\n{'arm':6} {'law':16} {'with':>9} {'without':>9} {'mismatch':>9}  ratio   (largest RMS from visit "
          f"{FROM_VISIT} [mrad]; ratio: the largest with/without of a visit)")
    for name, kind, *rms, ratio in table:
        print(f"{name:6} {kind:16} " + " ".join(f"{1e3 * r:9.2f}" for r in rms) + f"  {ratio:5.2f}")
    worst = max((row[-1] for row in table), default=math.nan)
    print(f"floors: every run completes: {'yes' if not failed else 'no: ' + ', '.join(failed)}; clipped samples: "
          f"{clipped} (floor 0); largest ratio {worst:.2f} (floor {RATIO_FLOOR:g})")


if __name__ == "__main__":
    main()
