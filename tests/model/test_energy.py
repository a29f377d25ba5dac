"""The power balance: E = e θ exactly, and (Δe + ∫f) θ = ∫q̇ᵀu over an interval of a real motion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.model.energy import energy_regressor, friction_power_regressor


def _arms() -> list[pa.Robot]:
    ur5 = pa.Robot.from_example("ur5", friction=True)
    theta = ur5.parameters()
    theta[ur5.layout.armature] = np.linspace(0.05, 0.3, 6)  # rotor inertia the kinetic regressor must not miss
    theta[ur5.layout.viscous], theta[ur5.layout.coulomb] = np.linspace(0.5, 1.0, 6), np.linspace(1.5, 0.4, 6)
    own = pa.Robot.from_urdf_text(arm_urdf(4, prismatic=(2,)), name="own4", friction=True)
    t_own = own.parameters()
    t_own[own.layout.armature] = 0.02
    t_own[own.layout.viscous], t_own[own.layout.coulomb] = 0.3, 0.2
    return [ur5.with_parameters(theta), own.with_parameters(t_own)]


@pytest.mark.parametrize("arm", _arms(), ids=["ur5", "own4_prismatic"])
def test_energy_regressor_gives_kinetic_plus_potential_energy(arm: pa.Robot) -> None:
    rng = np.random.default_rng(0)
    theta = arm.parameters()
    for _ in range(5):
        q = pin.randomConfiguration(arm.model)
        v = rng.normal(0.0, 1.0, arm.nv)
        kinetic = 0.5 * v @ arm.mass_matrix(q) @ v  # armature included (CRBA)
        potential = pin.computePotentialEnergy(arm.model, arm.data, q)
        assert energy_regressor(arm, q, v) @ theta == pytest.approx(kinetic + potential, rel=1e-12, abs=1e-12)
        power = friction_power_regressor(arm, v) @ theta
        assert power == pytest.approx(float(arm.model.damping @ (v * v) + arm.model.friction @ np.abs(v)), rel=1e-12)


@pytest.mark.parametrize("arm", _arms(), ids=["ur5", "own4_prismatic"])
@pytest.mark.slow
def test_work_of_the_torques_is_the_energy_gained_plus_friction(arm: pa.Robot) -> None:
    """Along a motion of the plant (ABA with its own friction, a torque varying in time), integrated finely:
    the identity the filter relies on holds to integration accuracy (RK4, 0.1 ms: measured 1.8e-9 and 6.9e-10
    relative, where Coulomb friction switches sign; bound 1e-8, while a 10 % mass error moves it by > 1e-4)."""
    theta, n = arm.parameters(), arm.nv
    q = pin.neutral(arm.model) + 0.1
    v = np.linspace(0.5, -0.5, n)
    e0 = energy_regressor(arm, q, v)

    def torque(t: float) -> np.ndarray:
        return 5.0 * np.sin(3.0 * t + np.arange(n))

    def rate(t: float, x: np.ndarray) -> np.ndarray:
        qq, vv = x[:n], x[n : 2 * n]
        u = torque(t)
        a = arm.forward_dynamics(qq, vv, u)  # the model's friction acts in the plant
        return np.concatenate([vv, a, [vv @ u], vv * vv, np.abs(vv)])

    x, h = np.concatenate([q, v, np.zeros(1 + 2 * n)]), 1e-4
    for k in range(5000):
        t = k * h
        k1 = rate(t, x)
        k2 = rate(t + h / 2, x + h / 2 * k1)
        k3 = rate(t + h / 2, x + h / 2 * k2)
        k4 = rate(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    increment = energy_regressor(arm, x[:n], x[n : 2 * n]) - e0
    lay = arm.layout
    increment[lay.viscous] += x[2 * n + 1 : 3 * n + 1]
    increment[lay.coulomb] += x[3 * n + 1 :]
    work = x[2 * n]
    assert abs(work) > 1.0  # the torques did real work
    assert increment @ theta == pytest.approx(work, rel=1e-8)
    # and a wrong model (a body's mass off by 10 %) breaks it by far more than that
    wrong = theta.copy()
    wrong[10 * (n - 1)] *= 1.1
    assert abs(increment @ wrong - work) > 1e-4 * abs(work)


def test_bad_states_are_refused_by_name() -> None:
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="own3", friction=True)
    with pytest.raises(pa.ShapeError, match=r"q \[rad\]"):
        energy_regressor(arm, np.zeros(2), np.zeros(3))
    with pytest.raises(pa.ConfigError, match=r"v \[rad/s\]"):
        energy_regressor(arm, np.zeros(3), [0.0, np.nan, 0.0])
    with pytest.raises(pa.ShapeError, match=r"v \[rad/s\]"):
        friction_power_regressor(arm, np.zeros(4))
    power = friction_power_regressor(arm, [1.0, -2.0, 0.5])  # a list is a vector like any other
    assert power[arm.layout.viscous].tolist() == [1.0, 4.0, 0.25]
    assert power[arm.layout.coulomb].tolist() == [1.0, 2.0, 0.5]
