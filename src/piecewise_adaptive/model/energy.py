"""The power balance q̇ᵀu = d/dt E(q, q̇) + P_f(q̇), linear in θ and free of q̈ (a public tool; the learning terms
of ``controllers.learning`` use the n-row torque equation of ``controllers.torque_filter`` instead).

E = T + U is the arm's energy (kinetic, rotor armature included, and potential) and P_f the friction
power; both are linear in θ, with the regressors

    e(q, q̇) = [Pinocchio's kinetic and potential energy regressors | ½ q̇_j² | 0 | 0]   (E = e θ)
    f(q̇)    = [0 | 0 | q̇_j² | |q̇_j|]                                                   (P_f = f θ)

in the layout of ``parameters`` (inertial block, armatures, viscous, Coulomb). Integrated over any
interval [t0, t1]: (e(t1) − e(t0) + ∫ f dt) θ = ∫ q̇ᵀu dt, the work of the joint torques — exactly, for
every motion; with a torque held over the interval (a digital loop) the work is uᵀ(q(t1) − q(t0)).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.model.robot import Robot


def energy_regressor_into(robot: Robot, out: FloatArray, q: FloatArray, v: FloatArray) -> FloatArray:
    """e(q, q̇) [J per unit of each parameter] into ``out`` (n_parameters), so that E = e θ [J]; no checks."""
    lay = robot.layout
    model, data = robot.model, robot.data
    kinetic = pin.computeKineticEnergyRegressor(model, data, q, v)
    np.add(kinetic, pin.computePotentialEnergyRegressor(model, data, q), out=out[lay.inertial])
    np.multiply(0.5 * v, v, out=out[lay.armature])
    if lay.viscous is not None and lay.coulomb is not None:
        out[lay.viscous] = 0.0
        out[lay.coulomb] = 0.0
    return out


def energy_regressor(robot: Robot, q: FloatArray, v: FloatArray) -> FloatArray:
    """e(q, q̇) [J per unit of each parameter] as a new array, so that E(q, q̇) = e θ [J] (the potential energy's zero
    is Pinocchio's, at the base); q [rad], q̇ [rad/s], nv finite entries each. Raises ShapeError or ConfigError."""
    q = _checks.vector(q, robot.nv, "q [rad]")
    v = _checks.vector(v, robot.nv, "v [rad/s]")
    return energy_regressor_into(robot, np.zeros(robot.n_parameters), q, v)


def friction_power_regressor(robot: Robot, v: FloatArray) -> FloatArray:
    """f(q̇) [W per unit of each parameter], so that the friction power P_f = f θ [W] (zero without friction columns);
    q̇ [rad/s], nv finite entries. Raises ShapeError or ConfigError."""
    v = _checks.vector(v, robot.nv, "v [rad/s]")
    out = np.zeros(robot.n_parameters)
    lay = robot.layout
    if lay.viscous is not None and lay.coulomb is not None:
        out[lay.viscous] = v * v
        out[lay.coulomb] = np.abs(v)
    return out
