"""Computed torque: a_q and BᵀPe as eqs. 5.20/5.35 write them, D̂⁻¹ by Cholesky, nominal = RNEA at a_q."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from helpers import friction_arm

import piecewise_adaptive as pa


def _state(n: int, rng: np.random.Generator) -> pa.LoopState:
    return pa.LoopState(n).set(0.3, *rng.uniform(-1.0, 1.0, (5, n)))


def test_command_and_projected_error_follow_the_equations(rng: np.random.Generator) -> None:
    gains = pa.ModeGains.make([100.0, 50.0], [20.0, 15.0], 1.0, 2)
    state = _state(2, rng)
    e, de = state.q - state.q_des, state.v - state.v_des
    assert np.allclose(gains.command(state), state.a_des - gains.k1 * de - gains.k0 * e, atol=1e-14)
    a, b = np.zeros((4, 4)), np.vstack([np.zeros((2, 2)), np.eye(2)])
    a[:2, 2:], a[2:, :2], a[2:, 2:] = np.eye(2), -np.diag(gains.k0), -np.diag(gains.k1)
    assert np.allclose(a.T @ gains.p + gains.p @ a, -np.eye(4), atol=1e-9)
    assert np.allclose(gains.projected_error(state), b.T @ gains.p @ np.concatenate([e, de]), atol=1e-12)


def test_solve_inertia_equals_a_dense_solve(ur5: pa.Robot, rng: np.random.Generator) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    law = sc.build_controller()
    assert isinstance(law, pa.AdaptiveComputedTorque)
    theta = 1.3 * ur5.parameters()
    q, r = rng.uniform(-1.0, 1.0, (2, ur5.nv))
    dense = np.linalg.solve(ur5.with_parameters(theta).mass_matrix(q), r)
    assert np.allclose(law.solve_inertia(q, theta, r), dense, rtol=1e-10, atol=1e-12)


def test_an_indefinite_estimate_is_refused_by_name(ur5: pa.Robot) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    law = sc.replace(controller=dataclasses.replace(sc.controller, consistency="none", gamma=1.0)).build_controller()
    assert isinstance(law, pa.AdaptiveComputedTorque)
    theta = ur5.parameters()
    wrist = slice(50, 60)  # wrist_3_link's ten parameters
    theta[wrist] = -theta[wrist]
    with pytest.raises(pa.EstimateInertiaError, match=r"D̂ is not positive definite at joint 'wrist_3_joint': body "
                                                      r"'wrist_3_link' is not physically consistent \(mass -0.188"):
        law.solve_inertia(np.zeros(ur5.nv), theta, np.ones(ur5.nv))


def test_nominal_is_rnea_at_the_commanded_acceleration(ur5: pa.Robot, rng: np.random.Generator) -> None:
    gains = pa.ModeGains.make(100.0, 20.0, 1.0, ur5.nv)
    law = pa.NominalComputedTorque([ur5], [gains])
    state = _state(ur5.nv, rng)
    expected = pin.rnea(ur5.model, ur5.data, state.q, state.v, gains.command(state))
    assert np.allclose(law.torque(state, np.zeros(0)), expected, atol=1e-10)


@pytest.mark.parametrize("mode", [0, 1])
def test_nominal_computed_torque_includes_the_models_friction(mode: int, rng: np.random.Generator) -> None:
    arm, modes = friction_arm()
    law = pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="nominal")).law
    law.begin_segment(mode)
    q, v, qd, vd, ad = rng.uniform(-1.0, 1.0, (5, 6))
    state = pa.LoopState(6).set(0.1, q, v, qd, vd, ad)
    expected = list(modes.values())[mode].inverse_dynamics(q, v, law.gains[mode].command(state))  # type: ignore[attr-defined]
    assert np.allclose(law.torque(state, np.zeros(0)), expected, rtol=1e-12, atol=1e-9)
