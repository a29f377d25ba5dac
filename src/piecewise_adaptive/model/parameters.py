"""The parameter vector θ: its layout (inertial block, armature, friction) and writing it into a model.

For each moving body, Pinocchio's ten standard parameters ``[m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy,
I_xz, I_yz, I_zz]`` at the joint frame [kg, kg·m, kg·m²]; then one armature per degree of freedom
[kg·m²]; then, with friction, one viscous coefficient [N·m·s/rad] and one Coulomb torque [N·m] each.
"""

from __future__ import annotations

from dataclasses import dataclass

import pinocchio as pin

from piecewise_adaptive._typing import FloatArray

BODY_PARAMETER_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")


@dataclass(frozen=True)
class ParameterLayout:
    """Where each group of parameters sits in θ."""

    inertial: slice
    armature: slice
    viscous: slice | None
    coulomb: slice | None
    size: int

    @classmethod
    def of(cls, bodies: int, nv: int, friction: bool) -> ParameterLayout:
        """10 per body, then nv armatures, then (with friction) nv viscous and nv Coulomb coefficients."""
        offset = 10 * bodies
        return cls(inertial=slice(0, offset), armature=slice(offset, offset + nv),
                   viscous=slice(offset + nv, offset + 2 * nv) if friction else None,
                   coulomb=slice(offset + 2 * nv, offset + 3 * nv) if friction else None,
                   size=offset + (3 if friction else 1) * nv)


def set_model_parameters(model: pin.Model, layout: ParameterLayout, theta: FloatArray) -> None:
    """Write θ into a Pinocchio model (inertias, armature and friction), in place."""
    bodies = theta[layout.inertial].reshape(-1, 10)
    inertias = model.inertias
    for j, pi in enumerate(bodies, start=1):  # one call per body: Pinocchio has no vector setter
        inertias[j] = pin.Inertia.FromDynamicParameters(pi)
    model.armature = theta[layout.armature]
    if layout.viscous is not None and layout.coulomb is not None:
        model.damping = theta[layout.viscous]
        model.friction = theta[layout.coulomb]
