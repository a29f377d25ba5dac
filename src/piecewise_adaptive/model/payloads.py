"""What a mode changes on the arm's model: a rigid payload added to a frame, a link's inertia replaced."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from piecewise_adaptive.errors import ConfigError


@dataclass(frozen=True)
class Payload:
    """A rigid payload ``with_payload`` added: its frame, mass [kg], centre of mass [m] and inertia [kg·m²,
    about the centre of mass, row by row; zeros for a point mass], in the frame's axes."""

    frame: str
    mass: float
    com: tuple[float, ...]
    inertia: tuple[float, ...] = (0.0,) * 9


def add_payload(model: pin.Model, frame: int, inertia: pin.Inertia) -> pin.Model:
    """A copy of ``model`` with ``inertia`` (in the axes of ``frame``) rigidly added to the frame's body."""
    placed = model.frames[frame]
    if placed.parentJoint == 0:
        raise ConfigError("payload frame", placed.name, "a frame that moves with a joint")
    out = model.copy()
    out.inertias[placed.parentJoint] = out.inertias[placed.parentJoint] + placed.placement.act(inertia)
    return out


def replace_link_inertia(model: pin.Model, link: str, inertia: pin.Inertia) -> pin.Model:
    """A copy of ``model`` whose URDF link ``link`` has ``inertia`` (link axes) instead of its own."""
    out = model.copy()
    body = out.getFrameId(link, pin.FrameType.BODY)
    joint = out.frames[body].parentJoint
    if joint == 0:
        raise ConfigError("link", link, "a link that moves with a joint (this one is fixed to the base)")
    carrier = _inertia_carrier(out, body)
    if carrier is None:  # the link is the body of a moving joint: its inertia is the residual
        attached = [f for f in out.frames if f.parentJoint == joint]
        fixed = sum((f.placement.act(f.inertia).toDynamicParameters() for f in attached), np.zeros(10))
        total = fixed + out.frames[body].placement.act(inertia).toDynamicParameters()
    else:
        frame = out.frames[carrier]
        old = frame.placement.act(frame.inertia).toDynamicParameters()
        total = out.inertias[joint].toDynamicParameters() - old + frame.placement.act(inertia).toDynamicParameters()
        frame.inertia = inertia
        out.frames[carrier] = frame
    out.inertias[joint] = pin.Inertia.FromDynamicParameters(total)
    return out


def _inertia_carrier(model: pin.Model, body: int) -> int | None:
    """Frame that stores the URDF inertia of a link fixed to its joint, or None for a joint's own body."""
    if model.frames[body].inertia.mass != 0.0:
        return body
    parent = model.frames[body].parentFrame
    if model.frames[parent].type == pin.FrameType.FIXED_JOINT:
        return int(parent)
    return None
