"""ControllerSettings: each option checked once, old kind names accepted with a warning; the friction floors of the
default gains by hand."""

from __future__ import annotations

import re

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers import settings as rule


def test_old_kind_name_is_accepted_with_a_warning() -> None:
    with pytest.warns(FutureWarning, match="'adaptive' is now called 'computed_torque'"):
        settings = pa.ControllerSettings(kind="adaptive")  # type: ignore[arg-type]
    assert settings.kind == "computed_torque"
    assert not settings.is_bank
    assert settings.is_adaptive
    assert pa.ControllerSettings(kind="slotine_li_bank").is_bank
    assert not pa.ControllerSettings(kind="nominal").is_adaptive


@pytest.mark.parametrize(
    "changes", [{"sigma": -0.1}, {"dead_zone": -1.0}, {"gamma_scale": 0.0}, {"estimate_scale": "x"}]
)
def test_bad_numbers_are_refused(changes: dict[str, object]) -> None:
    with pytest.raises(pa.ConfigError, match=next(iter(changes)).split("_")[0]):
        pa.ControllerSettings(**changes)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("changes", "message", "choices"),
    [
        ({"kind": "bank"}, "unknown controller kind 'bank'; ", "valid choices: 'computed_torque'"),
        ({"gamma_convention": "divide"}, "unknown gamma_convention 'divide'; ", "valid choices: 'inverse', 'multiply'"),
        ({"estimate_source": "urdf"}, "unknown initial_estimate source 'urdf'; ", "valid choices: 'robot', 'true'"),
        ({"consistency": "projection"}, "unknown consistency 'projection'; ", "valid choices: 'logdet', 'none'"),
        ({"sigma_target": "last"}, "unknown sigma_target 'last'; ", "valid choices: 'entry', 'prior'"),
    ],
)
def test_a_bad_option_is_refused_naming_its_key_its_value_and_the_valid_choices(
        changes: dict[str, object], message: str, choices: str) -> None:
    with pytest.raises(pa.UnknownNameError, match="^" + re.escape(message)) as error:
        pa.ControllerSettings(**changes)  # type: ignore[arg-type]
    assert choices in str(error.value)


# ---------------------------------------------------------------- the default gains of a model with friction
def test_damping_multiple_is_the_largest_that_a_held_torque_keeps_stable_at_every_period() -> None:
    """friction_kd's claim: a joint D q̈ = −b q̇ − K q̇(kT) keeps the velocity factor e^(−β)(1 + K/b) − K/b per
    period (β = bT/D), the exact solution over one period; inside (−1, 1) for every β up to 30 at
    K = DAMPING_MULTIPLE · b, outside at some β for K 1 % above b (a multiple above 1 would fail the first loop)."""
    b, d = 2.0, 1e-4

    def factor(k: float, beta: float) -> float:
        period = beta * d / b
        decay = np.exp(-b * period / d)
        return float(decay - (1.0 - decay) * k / b)  # q̇(T)/q̇(0): the free decay plus the held torque's response

    betas = np.geomspace(1e-3, 30.0, 400)
    assert max(abs(factor(rule.DAMPING_MULTIPLE * b, beta)) for beta in betas) < 1.0
    assert max(abs(factor(1.01 * b, beta)) for beta in betas) > 1.0


def _friction(top: float = 500.0, least: tuple[float, ...] = (0.3, 0.04, 1e-4)) -> rule.JointFriction:
    """Three joints: a shoulder, a wrist with large friction for its inertia, a wrist lighter than a 1 ms loop
    resolves against its damping (b/D = 2·10⁴ 1/s)."""
    return rule.JointFriction(np.array([2.0, 1.0, 2.0]), np.array([1.0, 0.3, 1.0]), top, np.array(least))


def test_the_slotine_li_floor_is_the_joints_damping_and_coulomb_stiffness_up_to_what_the_loop_resolves() -> None:
    """K_D,jj = max(b, f / (Λ · 0.01 rad)) by hand: max(2, 10), max(1, 3), max(2, 10) N·m·s/rad, the last capped at
    top · least = 500 · 10⁻⁴; a K_D from the bandwidth already above its floor is kept, with its off-diagonal."""
    inertia, lam = np.array([0.5, 0.05, 1e-4]), np.full(3, 10.0)
    np.testing.assert_allclose(rule.friction_kd(inertia, lam, _friction()), [10.0, 3.0, 0.05], rtol=1e-15)
    np.testing.assert_allclose(rule.friction_kd(inertia, 2.0 * lam, _friction()), [5.0, 1.5, 0.05], rtol=1e-15)
    kd = np.array([[12.0, 0.3, 0.0], [0.3, 0.5, 0.01], [0.0, 0.01, 0.001]])
    raised = rule.friction_passivity(np.diag(lam), kd, np.diag(inertia), _friction())
    np.testing.assert_allclose(raised, [[12.0, 0.3, 0.0], [0.3, 3.0, 0.01], [0.0, 0.01, 0.05]], rtol=1e-15)


def test_the_computed_torque_floors_are_the_same_torques_with_the_position_rate_kept() -> None:
    """D K1 ≥ b and D K0 ≥ f / 0.01 rad, K1 raised by √ of K0's factor (damping ratio 1 kept), K0 ≥ p (K1 − p) with p
    = 10/s the default's double pole, K1 ≤ top and K0 ≤ top²/4, by hand for D = 0.5, 0.05, 10⁻⁴ kg·m²."""
    k0, k1 = rule.friction_k0_k1(np.full(3, 100.0), np.full(3, 20.0), np.array([0.5, 0.05, 1e-4]), _friction())
    # joint 1: stiffness 1/(0.5·0.01) = 200 -> K1 = 20·√2; damping 2/0.5 = 4 below it
    # joint 2: stiffness 0.3/(0.05·0.01) = 600 -> K1 = 20·√6 = 49.0 > 1/0.05 = 20; p(K1 − p) = 390 < 600
    # joint 3: stiffness 10⁶ capped at 62 500, damping 2·10⁴ capped at 500; p(K1 − p) = 4900
    np.testing.assert_allclose(k0, [200.0, 600.0, 62500.0], rtol=1e-12)
    np.testing.assert_allclose(k1, [20.0 * np.sqrt(2.0), 20.0 * np.sqrt(6.0), 500.0], rtol=1e-12)
    heavy = rule.JointFriction(np.array([40.0]), np.zeros(1), 500.0, np.ones(1))
    k0, k1 = rule.friction_k0_k1(np.full(1, 100.0), np.full(1, 20.0), np.array([0.5]), heavy)
    np.testing.assert_allclose((k0, k1), ([10.0 * 70.0], [80.0]), rtol=1e-12)  # damping only: the slow pole stays at 10
    assert np.roots([1.0, k1[0], k0[0]]).real.max() == pytest.approx(-10.0, rel=1e-12)


def test_the_least_inertia_is_the_joints_own_with_the_others_free_at_its_worst_configuration() -> None:
    """A two-link arm of our own: 1/(D⁻¹)_jj over q0 and the drawn configurations, below its value at q0 (by 4 and
    5 %) and within 10 % of the least over 2000 other draws (measured: 0.03 % above it on both joints)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2, axes=("0 1 0", "0 1 0")))
    q0 = np.array([0.3, 0.2])
    least = rule.least_inertia(robot, q0)
    at_q0 = 1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q0)))
    draws = np.random.default_rng(1).uniform(-3.0, 3.0, (2000, 2))
    worst = np.min([1.0 / np.diag(np.linalg.inv(robot.mass_matrix(q))) for q in draws], axis=0)
    assert np.all(least < 0.97 * at_q0)
    assert np.all(least <= 1.1 * worst), (least, worst)


@pytest.mark.parametrize(("friction", "learning"), [(False, "concurrent"), (True, "gradient"), (True, "composite")])
def test_stick_speed_is_refused_where_it_does_nothing(friction: bool, learning: str) -> None:
    """``stick_speed`` > 0 keeps rows from concurrent learning's stack on a model with Coulomb friction: elsewhere it
    is refused before any work (ConfigError naming it), and accepted on such a model."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2), name="two", friction=friction)
    settings = pa.ControllerSettings(kind="slotine_li_bank", learning=learning, stick_speed=0.01)  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match=re.escape("stick_speed [rad/s]: got 0.01")):
        pa.make_controller(robot=robot, modes={"empty": robot}, settings=settings)
    sliding = pa.Robot.from_urdf_text(arm_urdf(2), name="two", friction=True)
    good = pa.ControllerSettings(kind="slotine_li_bank", learning="concurrent", stick_speed=0.01)
    pa.make_controller(robot=sliding, modes={"empty": sliding}, settings=good)
