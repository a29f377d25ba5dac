"""BankLaw and its modifications: σ-leakage, dead zone, bounds, the consistency guard."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import consistency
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


def test_bounds_are_enforced_after_each_step() -> None:
    ctrl = _controller(bounds={"wrist_3_link.m": [0.1, 3.5]})
    z = ctrl.begin_segment(1)
    index = ctrl.robot.parameter_names().index("wrist_3_link.m")
    z[index] = 12.0
    ctrl.post_step(z)
    assert z[index] == 3.5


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


def _bound_scenario(base: Path, kind: str, control: str, bound: list[float], gamma: float = 100.0) -> pa.Scenario:
    """An own 4-joint arm whose part mode makes the last link 2.0 kg; the estimate starts at 0.6 of the truth and a
    high gain overshoots it (2.55 kg unbounded), so that an upper bound on that mass binds."""
    from helpers import arm_urdf  # noqa: PLC0415

    (base / "arm.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)))
    return pa.Scenario.from_dict({
        "robot": {"urdf": "arm.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.5, "com": [0.02, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 1.5},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, "gamma": gamma, "bounds": {"link4.m": bound},
                       "initial_estimate": {"source": "true", "scale": 0.6}},
        "simulation": {"duration": 3.0, "control": control},
    }, base)


@pytest.mark.parametrize(("kind", "control"), [("mode_bank", "sampled"), ("slotine_li_bank", "sampled"),
                                               ("mode_bank", "continuous")])
def test_a_mass_bound_that_binds_scales_its_body_and_keeps_it_consistent(tmp_path: Path, kind: str,
                                                                         control: str) -> None:
    """From the independent check: with the log-det metric, a mass bound that bound stopped the run as "too
    coarse" (at 1.51 s here, every law and loop): the mass was held while its body's first moment and inertia
    moved on, out of the consistent set. The body is now scaled onto the bound: the run ends, the mass reaches
    the bound and no more, and every logged estimate is consistent."""
    result = _bound_scenario(tmp_path, kind, control, [0.1, 2.05]).run()
    assert result.t[-1] == pytest.approx(3.0)
    mass = result.theta_hat[:, :, result.parameter_names.index("link4.m")]
    assert mass.max() == 2.05
    inertial = slice(0, 40)
    assert all(consistency.is_consistent(result.theta_hat[k, s, inertial])
               for k in range(0, len(result.t), 20) for s in range(result.theta_hat.shape[1]))


def test_a_mass_bound_that_leaves_out_the_true_mass_is_named_with_advice_that_works(tmp_path: Path) -> None:
    """A bound far below the true 2.0 kg at a high gain: the body's other parameters take up what the mass cannot
    until they leave the consistent set. The stop names the body and the bound (not the step); widening the bound,
    as it says, runs."""
    with pytest.raises(pa.InconsistentEstimateError, match="^simulation stopped at t = .* in mode 'part': " + re.escape(
            "body 'link4' left the physically consistent set with its mass held at its bound (1.25 kg): its first "
            "moment and inertia took up what the mass could not, which is what a bound that leaves out the true mass "
            "does. Widen bounds['link4.m'] (now [0.1, 1.25])")):
        _bound_scenario(tmp_path, "mode_bank", "sampled", [0.1, 1.25]).run()
    assert _bound_scenario(tmp_path, "mode_bank", "sampled", [0.1, 2.2]).run().t[-1] == pytest.approx(3.0)


def test_with_the_logdet_metric_only_masses_armatures_and_friction_are_bounded() -> None:
    """A bound on one first moment or inertia entry cannot be kept without leaving the consistent set: refused by
    name with the log-det metric, taken (and clipped) with consistency = 'none'."""
    with pytest.raises(pa.ConfigError, match=r"bounds: got \['wrist_3_link.mc_z'\], expected bounds on masses, "
                                             r"armatures and friction only with consistency = 'logdet'"):
        _controller(bounds={"wrist_3_link.mc_z": [0.0, 0.1], "wrist_3_link.m": [0.1, 3.0]})
    plain = _controller(bounds={"wrist_3_link.mc_z": [-0.1, 0.1]}, consistency="none")
    z = plain.begin_segment(0)
    index = plain.robot.parameter_names().index("wrist_3_link.mc_z")
    z[index] = 5.0
    plain.post_step(z)
    assert z[index] == 0.1
