"""Your robot's own MJCF file, on MuJoCo
======================================

The controller's model and MuJoCo's plant come from one MJCF file (a MuJoCo Menagerie arm, say): its armature,
damping, frictionloss, torque limits and attachment site (the tool frame). MuJoCo runs it at 1 kHz with a part at the
tool every other 2 s; the friction and armature estimates (from 0.8 × the file's values) end printed beside the file's.

Needs ``pip install 'piecewise_adaptive[mujoco]'``; downloads nothing. Run ``python examples/menagerie_arm.py
[PATH/franka_fr3/fr3.xml] [--payload 0.6] [--duration 20] [--out DIR]``, PATH a checkout of
google-deepmind/mujoco_menagerie. Without a file it runs ``examples/small_arm.xml`` (three joints) for 4 s, two
visits, as the gallery does; ``--duration 20`` gives each mode five visits to learn in.
"""

import argparse
import contextlib
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.plotting import plot_result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("path", type=Path, nargs="?", default=Path(sys.argv[0]).with_name("small_arm.xml"),
                        help="the arm's MJCF file, e.g. mujoco_menagerie/franka_fr3/fr3.xml")
    parser.add_argument("--payload", type=float, default=0.6, help="the part's mass [kg]")
    parser.add_argument("--duration", type=float, default=4.0, help="run time [s]")
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plot")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    robot = pa.Robot.from_mjcf(args.path, friction=True)  # what to check: tool frame, limits, friction
    print(f"{robot.name}: tool frame {robot.tool_frame!r}, torque limits {robot.effort_limit.round(1).tolist()} N·m")
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit  # [rad]
    reference = pa.Sinusoid(robot.nv, amplitude=np.minimum(0.15 * (hi - lo), 1 / np.pi), frequency=0.5,
                            phase=np.arange(robot.nv), offset=(lo + hi) / 2)  # ≤ 1 rad/s: the files give no limits
    q0, v0, _ = reference.evaluate(0.0)
    scenario = pa.Scenario(
        robot, [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(args.payload, [0.0, 0.0, 0.05]))],
        pa.PeriodicSchedule(["empty", "part"], period=2.0), reference, pa.ControllerSettings(kind="slotine_li_bank"),
        pa.SimulationSettings(args.duration, log_every=5, control="sampled", plant="mujoco"), q0, v0, robot.name)
    result = scenario.run()  # the plant: MuJoCo on the same file, with its own friction
    print(result.visits())
    lay, end = robot.layout, result.theta_hat[-1, 0]  # the empty mode's estimate at the end
    for name, part, true in (("armature [kg·m²]", lay.armature, robot.model.armature),
                             ("viscous [N·m·s/rad]", lay.viscous, robot.model.damping),
                             ("Coulomb [N·m]", lay.coulomb, robot.model.friction)):
        print(f"{name:20} estimate {np.round(end[part], 3).tolist()}\n{'':20} file     {np.round(true, 3).tolist()}")
    fig = plot_result(result, args.out / "menagerie_arm.png")  # the run's standard figure
    with contextlib.suppress(ValueError):  # matplotlib >= 3.11: pyplot adopts the figure (the docs' gallery shows it)
        plt.figure(fig)


if __name__ == "__main__":
    main()
