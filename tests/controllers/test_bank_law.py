"""BankLaw and its modifications: σ-leakage, dead zone, bounds, the consistency guard."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.bank_law import estimate_fault
from piecewise_adaptive.studies.robustness import drift_scenario, sweep_scenario


@pytest.mark.slow
def test_sigma_modification_keeps_a_long_run_bounded() -> None:
    result = drift_scenario(0.1).run()
    assert result.t[-1] == pytest.approx(1000.0)
    norms = np.linalg.norm(result.theta_hat, axis=2)
    # measured over the 1000 s: ‖θ̂‖ at most 1.147 and 1.189 of its start (the two slots), max|e| 0.197 rad.
    # Bounds: 1.3 (a drift of twice the measured 0.19 fails) and 0.3 rad (1.5× margin; twice the error fails)
    assert np.all(norms.max(axis=0) <= 1.3 * norms[0])
    assert np.abs(result.error).max() < 0.3


def test_sigma_leaks_towards_the_entry_estimate() -> None:
    ctrl = _controller(sigma=0.5, dead_zone=10.0)  # dead zone: the gradient is off, only the leakage acts
    z0 = ctrl.begin_segment(0)
    z = z0 * 1.1
    dz = ctrl.update(z, np.ones_like(z), error_norm=0.0)
    assert np.allclose(dz, -0.5 * (z - z0))


def test_dead_zone_stops_adaptation() -> None:
    ctrl = _controller(dead_zone=0.01)
    z = ctrl.begin_segment(0)
    g = np.ones_like(z)
    assert np.array_equal(ctrl.update(z, g, error_norm=0.005), np.zeros_like(z))
    assert np.abs(ctrl.update(z, g, error_norm=0.02)).max() > 0


def test_inconsistent_step_is_reported_as_too_coarse() -> None:
    ctrl = _controller()
    z = ctrl.begin_segment(0)
    z[0] = -1.0  # a negative mass
    with pytest.raises(pa.errors.EstimateConsistencyError, match="too coarse"):
        ctrl.post_step(z)


def _controller(**changes: object) -> pa.BankLaw:
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    ctrl = sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]
    assert isinstance(ctrl, pa.BankLaw)
    return ctrl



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


def test_an_arm_of_twelve_bodies_has_its_energy_and_faults_per_body(tmp_path: object) -> None:
    """Per-body arrays are read with a stride of 10 parameters: on an arm of more than ten bodies (our own, 12
    joints) the log-det parameter energy, one sample at a time and batched over a trace, agree with the definition
    Σ_b 2 d(π*_b‖π̂_b)/γ_b + Σ θ̃ᵀΓ⁻¹θ̃ (non-inertial), and a fault in the twelfth body names its link."""
    from helpers import arm_urdf  # noqa: PLC0415

    arm = pa.Robot.from_urdf_text(arm_urdf(12, lengths=(0.3, 0.25, 0.2), masses=(4.0, 3.0, 2.0, 1.5, 1.0, 0.8)),
                                  name="twelve")
    modes = {"empty": arm, "part": arm.with_payload(0.8, [0.0, 0.0, 0.05])}
    law = pa.make_controller(robot=arm, modes=modes, settings=pa.ControllerSettings(kind="mode_bank")).law
    assert isinstance(law, pa.BankLaw)
    rng = np.random.default_rng(12)
    truth = np.array([r.parameters() for r in modes.values()])
    estimates = truth * rng.uniform(0.9, 1.1, truth.shape)  # consistent: every body's mass and inertia scaled
    estimates[:, law._inertial] = truth[:, law._inertial] * np.repeat(rng.uniform(0.8, 1.2, (2, 12)), 10, axis=1)
    law.bank.estimates[:] = estimates
    law.begin_segment(1)
    gains = law._body_gain[:, law._inertial][:, ::10]
    assert gains.shape == (2, 12)
    expected = 0.0
    for slot in range(2):
        div = pa.consistency.bregman(truth[slot, law._inertial], estimates[slot, law._inertial])
        expected += float(np.sum(2.0 * div / gains[slot]))
        live = law.gamma[slot] > 0.0
        live[law._inertial] = False
        expected += float(np.sum((estimates[slot] - truth[slot])[live] ** 2 / law.gamma[slot][live]))
    z = law.begin_segment(1)
    assert law.parameter_energy(z, truth) == pytest.approx(expected, rel=1e-12)
    trace = pa.controllers.base.Trace(np.zeros(1), *np.zeros((4, 1, 12)), np.array([1]), estimates[None])
    assert law.parameter_energy_many(trace, truth)[0] == pytest.approx(expected, rel=1e-12)
    bad = truth[0].copy()
    bad[110] = -1.0  # link12.m
    assert "body 'link12' is not physically consistent (mass -1 kg" in estimate_fault(arm, bad, "D̂")
