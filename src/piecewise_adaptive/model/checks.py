"""The checks a Pinocchio model gets when it comes without a file (``Robot(model, name=...)``), by name, and the
normalisation every model gets (open limits as ±inf, a frame per joint).

A file is checked as it is read (``urdf``, ``mjcf``); a model built in code is checked here on what Pinocchio holds:
one-axis revolute or prismatic joints, physical masses and inertias, ordered ranges, armature, damping, friction and
effort limits finite and ≥ 0, finite gravity, D(q) positive definite (RobotLoadError naming joint, value and rule).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ConfigError, RobotLoadError
from piecewise_adaptive.model import urdf

#: Pinocchio's one-degree-of-freedom joints the laws handle (continuous ones, nq = 2, are refused before)
_KINDS = ("RX", "RY", "RZ", "RevoluteUnaligned", "PX", "PY", "PZ", "PrismaticUnaligned")


def admit(model: pin.Model, name: str, check: bool) -> None:
    """``normalise`` the model, then ``check_model`` it (``check``), then ConfigError unless nq = nv and every joint
    has one degree of freedom (the parameter layout's; ``check=False`` does not lift it)."""
    normalise(model)
    if check:
        check_model(model, f"Pinocchio model {name!r}")
    if model.nq != model.nv:
        raise ConfigError(f"robot {name!r}", f"nq = {model.nq}, nv = {model.nv}",
                          "a model with one coordinate per degree of freedom (revolute or prismatic joints)")
    for j in range(1, model.njoints):
        if model.joints[j].nv != 1:
            kind = str(model.joints[j].shortname()).removeprefix("JointModel")
            raise ConfigError(f"joint {str(model.names[j])!r} of robot {name!r}",
                              f"a {kind} joint of {model.joints[j].nv} degrees of freedom",
                              "joints of one degree of freedom each (revolute or prismatic; lock the others)")


def check_model(model: pin.Model, where: str) -> None:
    """RobotLoadError naming the first joint or body of ``model`` that breaks a rule (module docstring)."""
    names = [str(n) for n in list(model.names)[1:]]
    for j in range(1, model.njoints):
        kind = str(model.joints[j].shortname()).removeprefix("JointModel")
        if kind not in _KINDS:
            raise RobotLoadError(where, f"joint {names[j - 1]!r} is a {kind} joint: only revolute and prismatic "
                                        f"joints of one degree of freedom are supported ({', '.join(_KINDS)})")
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        mass, body = float(inertia.mass), f"the body of joint {names[j - 1]!r}"
        if not (np.isfinite(mass) and mass >= 0.0):
            raise RobotLoadError(where, f"{body} has mass {mass:g} kg: a mass must be finite and >= 0")
        if not np.all(np.isfinite(inertia.lever)):
            raise RobotLoadError(where, f"{body} has its centre of mass at {inertia.lever.tolist()}: not finite")
        problem = _checks.inertia_problem(np.array(inertia.inertia))
        if problem:
            raise RobotLoadError(where, f"{body}: {problem}")
    urdf.check_joint_values(model, where)
    urdf.check_mass_matrix(model, where)


def normalise(model: pin.Model) -> None:
    """In place: Pinocchio's "no limit" (±1.8e308) as ±inf, and a frame for every joint that has none."""
    _open_limits(model)
    _joint_frames(model)

def _open_limits(model: pin.Model) -> None:
    """Pinocchio's "no limit", ±1.8e308 (the largest float: what a model built in code has), as ±inf in place, so that
    every range and limit reads open the same way whether it came from a file or from code."""
    big = np.finfo(float).max
    for key in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit", "effortLimit"):
        values = np.array(getattr(model, key), dtype=float)
        if np.any(np.abs(values) >= big):
            setattr(model, key, np.where(np.abs(values) >= big, np.sign(values) * np.inf, values))


def _joint_frames(model: pin.Model) -> None:
    """A frame for every joint that has none (a model built in code), in place: frames name the tool and payloads."""
    framed = {str(f.name) for f in model.frames}
    for j in range(1, model.njoints):
        if str(model.names[j]) not in framed:
            model.addJointFrame(j)
