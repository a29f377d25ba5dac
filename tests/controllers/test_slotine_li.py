"""Slotine–Li: the regressor Y for any arm, the Lyapunov property, no q̈, bad gains."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf, friction_arm, shortened
from scipy.integrate import simpson

import piecewise_adaptive as pa
from piecewise_adaptive.controllers import PassivityGains, SlotineLi


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "talos_arm"])
@pytest.mark.parametrize("friction", [False, True])
def test_slotine_li_regressor_identity(name: str, friction: bool, rng: np.random.Generator) -> None:
    robot = pa.Robot.from_example(name, friction=friction)
    theta = robot.parameters()
    for q, v, v_r, a_r in rng.uniform(-np.pi, np.pi, (100, 4, robot.nv)):
        y = robot.slotine_li_regressor(q, v, v_r, a_r)
        d = robot.mass_matrix(q)
        c = pin.computeCoriolisMatrix(robot.model, robot.data, q, v)
        g = pin.computeGeneralizedGravity(robot.model, robot.data, q)
        expected = d @ a_r + c @ v_r + g
        if friction:
            expected += robot.model.damping * v_r + robot.model.friction * np.sign(v_r)
        # identities, bounds at round-off: measured at most 4.3e-14 N·m on |τ| up to 94 N·m (all four arms), and
        # 2.1e-14 on |Y| up to 73; bounds 2e-12 (~100 ε·|τ|, ~120 ε·|Y|)
        assert np.allclose(y @ theta, expected, rtol=0.0, atol=2e-12)
        assert np.allclose(robot.slotine_li_regressor(q, v, v, a_r), robot.regressor(q, v, a_r), rtol=0.0, atol=2e-12)


def test_coriolis_of_the_regressor_is_skew_consistent(ur5: pa.Robot, rng: np.random.Generator) -> None:
    """Ḋ − 2C is skew: with C read off Y column by column, xᵀ(Ḋ − 2C)x = 0."""
    theta = ur5.parameters()
    q, v = rng.uniform(-np.pi, np.pi, (2, ur5.nv))
    zero = np.zeros(ur5.nv)
    g = ur5.slotine_li_regressor(q, v, zero, zero) @ theta
    c = np.column_stack([ur5.slotine_li_regressor(q, v, e, zero) @ theta - g for e in np.eye(ur5.nv)])
    h = 1e-6
    d_dot = (ur5.mass_matrix(q + h * v) - ur5.mass_matrix(q - h * v)) / (2 * h)
    skew = d_dot - 2 * c
    # measured 2.1e-10 here, at most 3.0e-9 over 30 other draws of (q, q̇): the central difference's round-off
    # (ε·|D|/h = 7e-10, |D| = 3.1); bound 5e-9 (1.7× the worst draw), while a wrong C is off by O(|C|) = 1.4
    assert np.allclose(skew, -skew.T, rtol=0.0, atol=5e-9)


def _balance(sc: pa.Scenario, result: pa.Result) -> list[float]:
    """(V(t0) − V(t1)) / ∫ sᵀ K_D s dt − 1 per segment: zero when V̇ = −sᵀK_D s."""
    gains = sc.builder.passivity_gains()
    out = []
    for i0, i1 in result.segments()[:-1]:
        g = gains[result.mode[i0]]
        e, de = result.error[i0:i1], result.velocity_error[i0:i1]
        s = de + e @ g.lam.T
        power = np.einsum("ti,ij,tj->t", s, g.kd, s)
        out.append((result.V[i0] - result.V[i1 - 1]) / float(simpson(power, x=result.t[i0:i1])) - 1.0)
    return out


# K_D / D sets the fastest pole: the UR5's light wrists take K_D = 10 at dt = 1 ms
THESIS = {"gamma": 0.001, "gamma_convention": "inverse", "lam": 1.0, "kd": 100.0}
UR5 = {"gamma": 0.2, "lam": 10.0, "kd": 10.0}
# (scenario, law, step [s], overrides, |balance| measured: each bound is 1.6× it, so twice the error fails)
CASES = [
    ("thesis_case1_adaptive", "slotine_li_bank", 5e-4, THESIS, 4.98e-5),
    ("thesis_case1_adaptive", "slotine_li", 5e-4, THESIS, 1.22e-6),
    ("ur5_payload_cycle", "slotine_li_bank", 1e-3, UR5 | {"learning": "gradient"}, 2.82e-9),  # the gradient law's V
    ("ur5_payload_cycle", "slotine_li", 1e-3, UR5 | {"learning": "gradient"}, 2.82e-9),
]


@pytest.mark.parametrize(("name", "kind", "dt", "extra", "measured"), CASES)
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_lyapunov_never_increases_inside_a_segment(
    name: str, kind: str, dt: float, extra: dict[str, object], measured: float,
) -> None:
    sc = shortened(name, period=1.0, duration=4.0, dt=dt, kind=kind, **extra)
    result = sc.run()
    for i0, i1 in result.segments()[:-1]:
        v = result.V[i0:i1]
        assert np.diff(v).max() <= 1e-10 * v.max()
    assert np.abs(_balance(sc, result)).max() < 1.6 * measured
    assert np.abs(result.theta_hat[-1] - result.theta_hat[0]).max() > 1e-3


@pytest.mark.slow
@pytest.mark.mutation
def test_bank_keeps_inactive_estimates_and_improves_on_returns() -> None:
    sc = shortened("ur5_payload_cycle", period=1.0, duration=6.0, kind="slotine_li_bank", **UR5)
    result = sc.run()
    for i0, i1 in result.segments()[:-1]:
        inactive = 1 - int(result.slot_of_mode[result.mode[i0]])
        block = result.theta_hat[i0:i1, inactive]
        assert np.array_equal(block, np.repeat(block[:1], len(block), axis=0))
    # improves on return, in both modes: measured third/first visit 0.169 (empty) and 0.192 (carrying); at most
    # 0.3 (1.6× margin), so a learner half as good (0.34, 0.38) fails
    rms = result.visits().rms_by_mode()
    for mode, values in rms.items():
        assert len(values) == 3
        assert values[2] <= 0.3 * values[0], (mode, values)
    # and it is the bank that does it: the single estimate re-learns at every switch (its returns measured at
    # 1.2–2.3× its first visits); the bank's returns were at most 0.195 of the single estimate's (empty, 2nd
    # visit): asserted at 0.35 (1.8× margin)
    single = shortened("ur5_payload_cycle", period=1.0, duration=6.0, kind="slotine_li", **UR5).run()
    for b, s in zip(result.visits(), single.visits(), strict=True):
        if b.number >= 2:
            assert b.rms_error <= 0.35 * s.rms_error, (b.mode, b.number, b.rms_error, s.rms_error)


def test_the_laws_never_read_the_acceleration(ur5: pa.Robot, rng: np.random.Generator) -> None:
    sc = shortened("ur5_payload_cycle", period=1.0, duration=1.0, kind="slotine_li_bank", **UR5)
    ctrl = sc.build_controller()
    assert isinstance(ctrl, SlotineLi)
    z = ctrl.begin_segment(1)
    q, v = rng.uniform(-1, 1, (2, ur5.nv))
    state = pa.LoopState(ur5.nv).set(0.2, q, v, *sc.reference.evaluate(0.2))
    tau = ctrl.torque(state, z)
    state.a = rng.normal(size=ur5.nv)
    dz_real = ctrl.state_derivative(state, z)
    state.a = np.full(ur5.nv, np.nan)
    dz_nan = ctrl.state_derivative(state, z)
    assert np.array_equal(dz_real, dz_nan)
    assert np.all(np.isfinite(tau))
    # and the cached regressor is the one of this state: recomputing from scratch gives the same update
    fresh = sc.build_controller()
    assert isinstance(fresh, SlotineLi)
    fresh.begin_segment(1)
    # measured equal (0.0, |θ̂̇| up to 45): the same computation; rtol 0 so that the bound is the round-off atol. θ̂̇
    # only: z's tail (the learning filter's torque) follows the torque the law computed last, which fresh has not
    p = ur5.n_parameters
    assert np.allclose(fresh.state_derivative(state, z.copy())[:p], dz_real[:p], rtol=0.0, atol=1e-14)
    # a new state (same arrays changed in place, as a loop does) is not served the cached Y
    q[:] += 0.1
    moved = ctrl.state_derivative(state.set(0.2, q, v, *sc.reference.evaluate(0.2)), z)
    assert not np.allclose(moved, dz_real)
    assert np.allclose(moved[:p], fresh.state_derivative(state, z.copy())[:p], rtol=0.0, atol=1e-14)  # equal


@pytest.mark.slow
@pytest.mark.mutation
def test_passivity_nominal_converges() -> None:
    sc = pa.load_scenario("thesis_case1_nominal")
    sc = sc.replace(controller=dataclasses.replace(sc.controller, kind="passivity_nominal", lam=2.0, kd=50.0))
    result = sc.replace(duration=20.0).run()
    last = result.t >= 15.0
    assert np.abs(result.error[last]).max() < 1e-10  # measured 5.8e-11 rad after 15 s (1.7× margin)
    v = result.V
    for i0, i1 in result.segments()[:-1]:
        assert np.diff(v[i0:i1]).max() <= 1e-10 * v[i0:i1].max() + 1e-15


@pytest.mark.parametrize(
    ("lam", "kd", "error", "match"),
    [
        (-1.0, 10.0, pa.ConfigError, "Lambda.*positive-definite"),
        (1.0, [[1.0, 2.0], [0.0, 1.0]], pa.ConfigError, "KD.*symmetric"),
        (1.0, [1.0, 2.0, 3.0], pa.ShapeError, "KD"),
        ([[1.0, 0.0], [0.0, -1.0]], 1.0, pa.ConfigError, "Lambda"),
    ],
)
def test_bad_gains(lam: object, kd: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        PassivityGains.make(lam, kd, 2)  # type: ignore[arg-type]
    sc = pa.load_scenario("thesis_case1_adaptive")
    with pytest.raises(error, match=match):
        sc.replace(controller=dataclasses.replace(sc.controller, kind="slotine_li_bank", lam=lam, kd=kd))


def test_unknown_kind_lists_the_laws() -> None:
    with pytest.raises(pa.UnknownNameError, match="'passivity_nominal', 'slotine_li', 'slotine_li_bank'"):
        pa.ControllerSettings(kind="slotine")


@pytest.mark.parametrize("mode", [0, 1])
def test_passivity_nominal_includes_the_models_friction(mode: int, rng: np.random.Generator) -> None:
    """u = Y(q, q̇, q̇_r, q̈_r) θ*_i − K_D s, friction columns included (F_v q̇_r + F_c sign q̇), with joint 3 at
    rest (sign 0: no Coulomb torque)."""
    arm, modes = friction_arm()
    law = pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="passivity_nominal")).law
    law.begin_segment(mode)
    q, v, qd, vd, ad = rng.uniform(-1.0, 1.0, (5, 6))
    v[2] = 0.0
    state = pa.LoopState(6).set(0.1, q, v, qd, vd, ad)
    gains = law.gains[mode]  # type: ignore[attr-defined]
    v_r, a_r, s = gains.reference(state)
    robot = list(modes.values())[mode]
    expected = robot.slotine_li_regressor(q, v, v_r, a_r) @ robot.parameters() - gains.kd @ s
    # measured: at most 7.1e-15 N·m apart on |u| up to 174 N·m; bound 4e-12 (~100 ε·|u|, round-off)
    assert np.allclose(law.torque(state, np.zeros(0)), expected, rtol=0.0, atol=4e-12)


def test_passivity_nominal_with_one_mode_gives_its_gains_rates_and_energy() -> None:
    """A single mode (no payload ever): the law steps, its fastest rate is its gains', and V = ½ sᵀ D s with the
    mode's own D."""
    arm = pa.Robot.from_example("ur5")
    law = pa.make_controller(robot=arm, modes={"only": arm},
                             settings=pa.ControllerSettings(kind="passivity_nominal", kd_bandwidth=20.0)).law
    law.begin_segment(0)
    q, v, _ = np.random.default_rng(4).uniform(-1.0, 1.0, (3, 6))
    state = pa.LoopState(6).set(0.0, q, v, q + 0.1, v, np.zeros(6))
    assert np.isfinite(law.torque(state, np.zeros(0))).all()
    inertia = arm.mass_matrix(q)
    assert law.fastest_rate(0, inertia) == law.gains[0].fastest_rate(inertia)  # type: ignore[attr-defined]
    s = law.gains[0].sliding(state)  # type: ignore[attr-defined]
    # measured equal (0.0); bound 2e-14 (~100 ε, round-off)
    assert law.lyapunov(state, np.zeros(0), arm.parameters()[None]) == pytest.approx(0.5 * s @ inertia @ s, rel=2e-14)


def test_the_fastest_rate_of_a_slotine_li_bank_is_that_of_its_gains_on_the_plants_inertia() -> None:
    """SlotineLi.fastest_rate(mode, D) is max(λ_max(Λ), λ_max(D⁻¹K_D)) on the inertia D handed to it (the plant's,
    which the step check reads), with K_D = 20 D̂_i(q0) here and Λ = 5: at q0 with the mode's estimated inertia
    D⁻¹K_D is 20·1 (the gain "KD #j", j the joint that moves most in its top eigenvector, here computed by a plain
    eigendecomposition of D⁻¹K_D); elsewhere, on plants a quarter, once and four times as heavy, both the gain's
    rate and Λ (where D⁻¹K_D is slower than 5) come out."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), name="three")
    modes = {"empty": robot, "part": robot.with_payload(1.5, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="slotine_li_bank", lam=5.0, kd_bandwidth=20.0)
    law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
    assert isinstance(law, SlotineLi)
    rng = np.random.default_rng(11)
    q0 = np.zeros(3)
    seen = set()
    for mode, plant in enumerate(modes.values()):
        kd = law.gains[mode].kd
        model = plant.with_parameters(law.bank.estimates[law.bank.slot_of_mode[mode]])  # D̂_i: the initial estimate
        # round-off bounds, ~100 ε: K_D measured equal (0.0); the rate 3.6e-16 from 20
        np.testing.assert_allclose(kd, 20.0 * model.mass_matrix(q0), rtol=2e-14)
        rate, gain = law.fastest_rate(mode, model.mass_matrix(q0))
        assert rate == pytest.approx(20.0, rel=2e-14)
        for inertia in [plant.mass_matrix(q) * s for q in rng.uniform(-1.0, 1.0, (3, 3)) for s in (0.25, 1.0, 4.0)]:
            values, vectors = np.linalg.eig(np.linalg.solve(inertia, kd))
            top = int(np.argmax(values.real))
            expected = max(5.0, float(values.real[top]))
            rate, gain = law.fastest_rate(mode, inertia)
            assert rate == pytest.approx(expected, rel=2e-14)  # measured at most 2.2e-16 (1 ε); bound ~100 ε
            if values.real[top] > 5.0 * (1.0 + 1e-9):
                assert gain == f"KD #{int(np.argmax(np.abs(vectors[:, top])))}"
            seen.add(gain)
    assert "Lambda" in seen
    assert len(seen) > 1  # both sides of the max are checked


@pytest.mark.parametrize("mode", [0, 1])
def test_slotine_li_bank_torque_includes_the_estimated_friction(mode: int, rng: np.random.Generator) -> None:
    """The adaptive law with friction columns: u = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s for an estimate θ̂ whose
    friction differs from the model's, with joint 3 at rest (sign 0: no Coulomb torque from it) and the others
    moving both ways (Y from the robot's own regressor)."""
    arm, modes = friction_arm()
    law = pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="slotine_li_bank")).law
    assert isinstance(law, SlotineLi)
    z = law.begin_segment(mode)
    lay = arm.layout
    assert lay.viscous is not None
    assert lay.coulomb is not None
    z[lay.viscous] = rng.uniform(0.2, 2.0, 6)
    z[lay.coulomb] = rng.uniform(0.5, 3.0, 6)
    q, v, qd, vd, ad = rng.uniform(-1.0, 1.0, (5, 6))
    v[2] = 0.0
    v[[0, 1]] = [-0.7, 0.6]
    state = pa.LoopState(6).set(0.1, q, v, qd, vd, ad)
    gains = law.gains[mode]
    v_r, a_r, s = gains.reference(state)
    expected = arm.slotine_li_regressor(q, v, v_r, a_r) @ z[: arm.n_parameters] - gains.kd @ s
    # the Coulomb part alone is F_c sign(q̇): at least 0.5 N·m on the moving joints, so a wrong term shows
    assert np.abs(z[lay.coulomb] * np.sign(v)).max() >= 0.5
    # measured |Δu| at most 7.1e-15 (Python) and 1.4e-14 (compiled) N·m on |u| up to 140 N·m: bound 1e-12 (70×)
    np.testing.assert_allclose(law.torque(state, z), expected, rtol=0.0, atol=1e-12)
