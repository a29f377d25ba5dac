"""Your robot's own model: a MuJoCo Menagerie arm (or any MJCF file) as the controller's model and MuJoCo's plant.

Needs the extra: ``pip install 'piecewise_adaptive[mujoco]'``; downloads nothing. Run ``python
examples/menagerie_arm.py PATH/franka_fr3/fr3.xml [--payload 0.6] [--duration 20] [--kind slotine_li_bank]``, PATH
a checkout of google-deepmind/mujoco_menagerie: the model (armature, damping, frictionloss, torque limits, the
attachment site as tool frame) comes from the file, the default gains take its friction into account, MuJoCo runs
the same file at 1 kHz with a part at the tool every other 2 s, and the estimates end beside the file's values.
"""

import argparse
from pathlib import Path

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.simulation.mujoco import simulate_on_mujoco


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("path", type=Path, help="the arm's MJCF file, e.g. mujoco_menagerie/franka_fr3/fr3.xml")
    parser.add_argument("--payload", type=float, default=0.6, help="the part's mass [kg]")
    parser.add_argument("--duration", type=float, default=20.0, help="run time [s]")
    parser.add_argument("--kind", default="slotine_li_bank", help="controller kind")
    args = parser.parse_args()

    robot = pa.Robot.from_mjcf(args.path, friction=True)  # what to check: tool frame, limits, friction
    print(f"{robot.name}: tool frame {robot.tool_frame!r}, torque limits {robot.effort_limit.round(1).tolist()} N·m")
    modes = [pa.Mode("empty", robot), pa.Mode("part", robot.with_payload(args.payload, [0.0, 0.0, 0.05]))]
    draft = Fourier.within_limits(robot, 0.5, 3, 0.3)  # 30 % of each joint's range, 2 s period
    scale = np.minimum(1.0, 1.0 / draft.bounds()[1])[:, None]  # at most 1 rad/s: the files give no speed limits
    reference = Fourier(0.5, draft.a * scale, draft.b * scale, draft.offset)
    ctrl = pa.make_controller(robot=robot, modes=modes, settings=pa.ControllerSettings(kind=args.kind),
                              reference=reference)
    switches = np.arange(0.0, args.duration - 1e-9, 2.0)
    q0, v0, _ = reference.evaluate(0.0)
    result = simulate_on_mujoco(robot, modes, [modes[k % 2].name for k in range(len(switches))], list(switches), ctrl,
                                q0, v0, args.duration)  # the plant: the same file, with its own friction
    print(result.visits())
    lay, end = robot.layout, result.theta_hat[-1, 0]  # the empty mode's estimate at the end
    for name, part, true in (("armature [kg·m²]", lay.armature, robot.model.armature),
                             ("viscous [N·m·s/rad]", lay.viscous, robot.model.damping),
                             ("Coulomb [N·m]", lay.coulomb, robot.model.friction)):
        print(f"{name:20} estimate {np.round(end[part], 3).tolist()}\n{'':20} file     {np.round(true, 3).tolist()}")


if __name__ == "__main__":
    main()
