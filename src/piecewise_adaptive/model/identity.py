"""What identifies the arm a bank's estimates belong to: each joint's placement in its parent and its axis.

The estimates are each body's inertial parameters in its joint's frame, so they belong to these placements: a bank
learnt on another arm of the same names (another link length, a joint turned or moving about another axis) is
refused, and the same arm under another name is recognised (``estimators.ModeBank.check_compatible``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import BankFileError, ConfigError

if TYPE_CHECKING:
    from piecewise_adaptive.model.robot import Robot

#: [m, -] two arms' joints agree to this (each entry of a joint's translation [m] and rotation in its parent, and of
#: its motion axis): read from the same file twice they are equal; other arms differ by millimetres
PLACEMENT_TOLERANCE = 1e-9
#: the numbers ``kinematics`` keeps per joint: its placement (3 + 9), its motion subspace (6: linear, angular)
PER_JOINT = 18


def kinematics(robot: Robot) -> list[float]:
    """Each moving joint's placement in its parent (translation [m], rotation) and its motion subspace in its own
    frame (linear [m/unit], angular [rad/unit]: a revolute or a prismatic joint's axis), PER_JOINT numbers per joint.
    The estimates are each body's parameters in its joint's frame, so they belong to these."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    out: list[float] = []
    for j in range(1, model.njoints):
        placement = model.jointPlacements[j]
        axis = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.joints[j].idx_v]
        out += [float(x) for x in (*placement.translation, *placement.rotation.flatten(), *axis)]
    return out


def check_kinematics(values: ArrayLike, nv: int | None) -> list[float]:
    """``kinematics`` as a bank holds them, checked: finite numbers, PER_JOINT per joint (nv of them where known);
    ConfigError otherwise."""
    array = _checks.array(values, "robot kinematics")
    joints = array.size // PER_JOINT
    if array.ndim != 1 or array.size % PER_JOINT or (nv is not None and joints != nv):
        expected = f"{PER_JOINT} numbers per joint" + (f" ({PER_JOINT * nv} for nv = {nv})" if nv is not None else "")
        raise ConfigError("robot kinematics", f"{array.size} numbers, shape {array.shape}", expected)
    out: list[float] = array.tolist()
    return out


def same_kinematics(known: Sequence[float], robot: Robot, name: str | None) -> None:
    """BankFileError naming the first joint placed, turned or moving otherwise than the bank's arm's."""
    here, there = np.asarray(kinematics(robot)), np.asarray(known, dtype=float)
    if there.shape != here.shape:
        raise BankFileError(f"the bank was learnt on {name!r}, an arm of {there.size // PER_JOINT} joints; this one "
                            f"({robot.name!r}) has {here.size // PER_JOINT}")
    far = np.flatnonzero(np.abs(there - here) > PLACEMENT_TOLERANCE)
    if far.size:
        j, k = divmod(int(far[0]), PER_JOINT)
        a, b = there[PER_JOINT * j : PER_JOINT * (j + 1)], here[PER_JOINT * j : PER_JOINT * (j + 1)]
        gap = float(np.abs(a - b).max())
        how = (f"placed at {a[:3].tolist()} m in its parent there, {b[:3].tolist()} m here" if k < 3 else
               "turned otherwise in its parent" if k < 12 else
               f"moving along or about {a[12:].round(6).tolist()} (linear, angular) there, {b[12:].round(6).tolist()} "
               "here")
        raise BankFileError(f"the bank was learnt on another arm ({name!r}): joint {robot.model.names[j + 1]!r} is "
                            f"{how} ({robot.name!r}; up to {gap:.3g} apart, beyond {PLACEMENT_TOLERANCE:g}); its "
                            "estimates are in each body's frame, so they are not this arm's")
