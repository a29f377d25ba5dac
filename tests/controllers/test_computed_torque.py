"""Computed torque: a_q and BᵀPe as eqs. 5.20/5.35 write them, D̂⁻¹ by Cholesky, nominal = RNEA at a_q."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf, friction_arm

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.computed_torque import SINGULAR_PIVOT_RATIO, estimate_fault


def _state(n: int, rng: np.random.Generator) -> pa.LoopState:
    return pa.LoopState(n).set(0.3, *rng.uniform(-1.0, 1.0, (5, n)))


def test_command_and_projected_error_follow_the_equations(rng: np.random.Generator) -> None:
    gains = pa.ModeGains.make([100.0, 50.0], [20.0, 15.0], 1.0, 2)
    state = _state(2, rng)
    e, de = state.q - state.q_des, state.v - state.v_des
    # identities, bounds at round-off: measured equal (0.0) on |a_q| up to 78 rad/s²; bound 1e-12 (~60 ε·|a_q|)
    assert np.allclose(gains.command(state), state.a_des - gains.k1 * de - gains.k0 * e, rtol=0.0, atol=1e-12)
    a, b = np.zeros((4, 4)), np.vstack([np.zeros((2, 2)), np.eye(2)])
    a[:2, 2:], a[2:, :2], a[2:, 2:] = np.eye(2), -np.diag(gains.k0), -np.diag(gains.k1)
    # measured residual 6.0e-15 (|P| = 2.6, K0 up to 100: round-off scale ε·|A||P| = 5.8e-14); bound 1e-12
    assert np.allclose(a.T @ gains.p + gains.p @ a, -np.eye(4), rtol=0.0, atol=1e-12)
    # measured equal (0.0) on |BᵀPe| = 0.037; bound 1e-15 (~100 ε·|BᵀPe|)
    assert np.allclose(gains.projected_error(state), b.T @ gains.p @ np.concatenate([e, de]), rtol=0.0, atol=1e-15)


def test_solve_inertia_equals_a_dense_solve(ur5: pa.Robot, rng: np.random.Generator) -> None:
    sc = pa.load_scenario("ur5_payload_cycle")
    law = sc.build_controller()
    assert isinstance(law, pa.AdaptiveComputedTorque)
    theta = 1.3 * ur5.parameters()
    q, r = rng.uniform(-1.0, 1.0, (2, ur5.nv))
    dense = np.linalg.solve(ur5.with_parameters(theta).mass_matrix(q), r)
    # measured: 1.4e-14 from the dense solve on |D̂⁻¹r| up to 49; bound 1e-12 (~90 ε·|D̂⁻¹r|, round-off)
    assert np.allclose(law.solve_inertia(q, theta, r), dense, rtol=0.0, atol=1e-12)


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
    # measured equal (0.0) on |τ| up to 106 N·m; bound 2e-12 (~85 ε·|τ|, round-off)
    assert np.allclose(law.torque(state, np.zeros(0)), expected, rtol=0.0, atol=2e-12)


@pytest.mark.parametrize("mode", [0, 1])
def test_nominal_computed_torque_includes_the_models_friction(mode: int, rng: np.random.Generator) -> None:
    arm, modes = friction_arm()
    law = pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="nominal")).law
    law.begin_segment(mode)
    q, v, qd, vd, ad = rng.uniform(-1.0, 1.0, (5, 6))
    state = pa.LoopState(6).set(0.1, q, v, qd, vd, ad)
    robot: pa.Robot = list(modes.values())[mode]  # type: ignore[assignment]
    gains = law.gains[mode]
    # the friction terms are at q̇_r = q̇_d − λ (q − q_d), λ the slower root's real part of s² + K1 s + K0 (np.roots)
    slow = np.array([-max(np.roots([1.0, k1, k0]).real) for k0, k1 in zip(gains.k0, gains.k1, strict=True)])
    v_r = vd - slow * (q - qd)
    expected = (pin.rnea(robot.model, robot.data, q, v, gains.command(state)) + robot.model.damping * v_r
                + robot.model.friction * np.sign(v_r))
    # measured: at most 7.1e-15 N·m apart on |τ| up to 161 N·m; bound 3e-12 (~85 ε·|τ|, round-off)
    assert np.allclose(law.torque(state, np.zeros(0)), expected, rtol=0.0, atol=3e-12)


def _unchecked_law(robot: pa.Robot) -> pa.AdaptiveComputedTorque:
    """A mode bank without the log-det metric: solve_inertia factorises D̂ by Cholesky (the check)."""
    law = pa.make_controller(robot=robot, modes={"empty": robot},
                             settings=pa.ControllerSettings(kind="mode_bank", consistency="none")).law
    assert isinstance(law, pa.AdaptiveComputedTorque)
    return law


@pytest.mark.numerics
def test_singular_means_a_ratio_of_pivots_whatever_the_scale(rng: np.random.Generator) -> None:
    """D̂ counts as singular by the ratio of its Cholesky pivots only: an estimate of the same arm a hundred million
    times lighter or heavier is solved as exactly as the arm itself (D̂ scales with θ: pivots 1e-5 .. 1e4); D̂ with
    pivots exactly SINGULAR_PIVOT_RATIO apart is still solved (two orthogonal prismatic joints: D̂ = diag(1, 1e-14)
    exactly), a little below it refused; and the refusal names the joint of the smallest pivot, here a roll joint
    in the middle of the arm that turns only thin, light rods (I_zz 1e-18 kg·m², 1e-8 of their URDF masses: each
    body's smallest pseudo-inertia eigenvalue 1e3 above the consistency floor, D̂'s pivot 1.4e-9 against 0.35)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3, axes=("0 1 0", "0 0 1", "0 1 0")), name="roll")
    law = _unchecked_law(arm)
    theta = arm.parameters()
    for scale in (1e-8, 1.0, 1e8):
        q, r = rng.uniform(-1.0, 1.0, (2, 3))
        dense = np.linalg.solve(arm.with_parameters(scale * theta).mass_matrix(q), r)
        # measured: relative error 4e-16 .. 4.2e-15 against the dense solve; bound 2e-14 (~100 ε, round-off; a
        # factor 2 is off by 1)
        np.testing.assert_allclose(law.solve_inertia(q, scale * theta, r), dense, rtol=2e-14, atol=0.0)
    rods = theta.copy()
    rods[10:30] *= 1e-8  # link2, link3: light rods (each body's consistency is judged relative to its own size)
    rods[[19, 29]] = 1e-18  # link2.I_zz, link3.I_zz: thin rods about the roll axis, still consistent
    bodies = rods[arm.layout.inertial]
    size = np.einsum("bxx->b", pa.model.consistency.pseudo_inertias(bodies))
    # λ_min = I_zz / 2 = 5e-19 kg·m², 1e3 times the floor δ·tr J (3e-22 and 4e-22): consistent on every kernel
    floor = pa.model.consistency.CONSISTENCY_FLOOR
    assert np.all(pa.model.consistency.smallest_eigenvalues(bodies) > 100.0 * floor * size)
    with pytest.raises(pa.EstimateInertiaError, match=r"D̂ is not positive definite at joint 'joint2': every body is "
                                                      r"consistent but D̂ is numerically singular"):
        law.solve_inertia(np.zeros(3), rods, np.ones(3))

    slides = pa.Robot.from_urdf_text(arm_urdf(2, axes=("1 0 0", "0 1 0"), prismatic=(0, 1)), name="xy")
    law = _unchecked_law(slides)
    tiny = 2.0**-47  # kg: link2's mass; link1's is 1 − tiny, so D̂₁₁ = 1 exactly
    limit = SINGULAR_PIVOT_RATIO**2  # D̂₂₂ whose square root is the ratio exactly (√(x²) = x in IEEE arithmetic)
    theta = slides.parameters()
    theta[0:10] *= (1.0 - tiny) / theta[0]
    theta[10:20] *= tiny / theta[10]
    q = np.array([0.05, -0.1])
    for d22, accepted in ((limit, True), (limit * (1.0 - 1e-6), False)):
        theta[slides.layout.armature] = [0.0, d22 - tiny]  # exact (Sterbenz): D̂₂₂ = tiny + armature = d22
        assert np.array_equal(slides.with_parameters(theta).mass_matrix(q), np.diag([1.0, d22]))
        if accepted:
            np.testing.assert_allclose(law.solve_inertia(q, theta, np.array([1.0, d22])), [1.0, 1.0], rtol=1e-15)
        else:
            with pytest.raises(pa.EstimateInertiaError, match="at joint 'joint2'"):
                law.solve_inertia(q, theta, np.array([1.0, d22]))


@pytest.mark.numerics
def test_the_pivot_rule_is_decided_away_from_the_rounding_floor() -> None:
    """Two parallel slides: D̂ = [[m₁ + m₂, m₂], [m₂, m₂]], whose Schur complement m₁ is formed by cancellation.
    With m₁ at 1e-18 of m₂ it is rounding noise (±ε m₂; its sign, and whether Cholesky fails or returns a pivot
    ratio ≈ √ε ≈ 1.5e-8, depend on the kernel): refused at joint2 either way, since √ε < SINGULAR_PIVOT_RATIO. At
    1e-12 the ratio is 1e-6, ten times the threshold: solved on every kernel."""
    slides = pa.Robot.from_urdf_text(arm_urdf(2, axes=("1 0 0", "1 0 0"), prismatic=(0, 1)), name="parallel")
    assert np.sqrt(np.finfo(float).eps) < SINGULAR_PIVOT_RATIO
    law = _unchecked_law(slides)
    theta = slides.parameters()
    q = np.array([0.05, -0.1])
    for ratio, accepted in ((1e-18, False), (1e-12, True)):
        theta[0:10] = ratio * theta[10:20]
        if accepted:
            assert np.all(np.isfinite(law.solve_inertia(q, theta, np.ones(2))))
        else:
            with pytest.raises(pa.EstimateInertiaError, match="at joint 'joint2'"):
                law.solve_inertia(q, theta, np.ones(2))


def test_nominal_computed_torque_takes_its_friction_at_the_reference_velocity() -> None:
    """The friction terms are damping · q̇_r + friction · sign(q̇_r), q̇_r = q̇_d − λ (q − q_d): Coulomb 0 where
    q̇_r = 0 (joint 1: on its reference, which is at rest), against the joint's motion where the motion asked for
    has already turned (joint 2: q̇ = 0.5, q̇_d = −0.3 on q_d), with the motion otherwise (joint 3); the torque is
    RNEA + viscous + Coulomb written out, finite, on an arm of our own with damping 0.4 N·m·s/rad and friction
    0.3 N·m on every joint."""
    text = arm_urdf(3).replace("</joint>", '<dynamics damping="0.4" friction="0.3"/></joint>')
    arm = pa.Robot.from_urdf_text(text, friction=True)
    law = pa.NominalComputedTorque([arm], [pa.ModeGains.make(100.0, 20.0, 1.0, 3)])
    state = pa.LoopState(3).set(0.2, np.array([0.1, -0.4, 0.6]), np.array([0.3, 0.5, -0.2]),
                                np.array([0.1, -0.4, 0.5]), np.array([0.0, -0.3, -0.3]), np.array([1.0, -2.0, 0.5]))
    a_q = law.gains[0].command(state)
    rnea = pin.rnea(arm.model, arm.data, state.q, state.v, a_q)
    v_r = state.v_des - 10.0 * (state.q - state.q_des)  # λ = 10 1/s: s² + 20 s + 100 = (s + 10)²
    assert v_r[0] == 0.0
    assert v_r[1] == -0.3
    expected = rnea + 0.4 * v_r + 0.3 * np.array([0.0, -1.0, -1.0])
    tau = law.torque(state, np.zeros(0))
    assert np.all(np.isfinite(tau))
    # measured equal (0.0) on |τ| up to 3.7 N·m; bound 1e-13 (~120 ε·|τ|, round-off)
    np.testing.assert_allclose(tau, expected, rtol=0.0, atol=1e-13)


def test_adaptive_computed_torque_reads_the_acceleration_in_its_law(rng: np.random.Generator) -> None:
    """The law declares that it reads q̈ (``reads_acceleration``, the flag of the Controller contract), and it does:
    its θ̂̇ is −Γ Wᵀ(q, q̇, q̈) D̂⁻¹ BᵀPe (eq. 5.35), written out here with the regressor and a dense solve at two
    accelerations, on a 3-joint arm of our own (the rate changes with q̈ alone)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", consistency="none", gamma=2.0, learning="gradient")
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.AdaptiveComputedTorque)
    assert law.reads_acceleration is True
    z = law.begin_segment(1)
    state = _state(3, rng)
    r = law.gains[1].projected_error(state)
    y = np.linalg.solve(arm.with_parameters(z).mass_matrix(state.q), r)
    rates = []
    for a in rng.uniform(-2.0, 2.0, (2, 3)):
        state.a = a
        expected = -law.gamma[law.bank.slot_of_mode[1]] * (arm.regressor(state.q, state.v, a).T @ y)
        dz = law.state_derivative(state, z)
        # measured: equal to 4.7e-16 of max|θ̂̇| (round-off); bound 2e-14 (~100 ε), while a factor 2 in Γ, W or D̂⁻¹
        # is O(1)
        np.testing.assert_allclose(dz, expected, rtol=0.0, atol=2e-14 * np.abs(expected).max())
        rates.append(dz)
    # measured 0.178 of it (both cores); bound 0.12 (1.5× below), so a q̈ read half as strongly fails
    assert np.abs(rates[1] - rates[0]).max() > 0.12 * np.abs(rates[0]).max()


def test_the_fault_of_an_unusable_estimate_is_named(ur5: pa.Robot) -> None:
    """Which bodies are inconsistent (eigenvalue <= 0 included) and which armatures negative, by name and value."""
    theta = ur5.parameters().copy()
    theta[20] = -1.0  # forearm_link.m
    theta[ur5.layout.armature.start + 3] = -0.1  # wrist_1_joint.armature
    theta[50:60] = 0.0  # wrist_3_link: no mass, no inertia (pseudo-inertia eigenvalue exactly 0)
    advice = ("Use consistency = 'logdet' (the default), which keeps every body consistent and the armatures >= 0, "
              "or a lower gamma")
    assert estimate_fault(ur5, theta, "D̂ is not positive definite") == (
        "D̂ is not positive definite: body 'forearm_link' is not physically consistent (mass -1 kg, pseudo-inertia "
        "eigenvalue -1.23); body 'wrist_3_link' is not physically consistent (mass 0 kg, pseudo-inertia eigenvalue "
        f"0); the armature of joint 'wrist_1_joint' is -0.1 kg·m². {advice}")
    # the UR5's armatures are 0: not a fault
    assert estimate_fault(ur5, ur5.parameters(), "D̂ is singular") == (
        f"D̂ is singular: every body is consistent but D̂ is numerically singular. {advice}")
    assert "not finite" in estimate_fault(ur5, np.full(ur5.n_parameters, np.nan), "D̂")
