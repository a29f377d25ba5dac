"""BankLaw and its modifications: σ-leakage, dead zone, bounds, the consistency guard."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.bank_law import Adaptation
from piecewise_adaptive.controllers.computed_torque import estimate_fault
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.estimators import Stack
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


def test_sigma_leaks_towards_the_estimate_the_mode_was_entered_with_or_the_prior() -> None:
    """A second visit enters with the estimate the first left (1.2x the prior): "entry" leaks towards that estimate
    (no leakage at entry, -σ(θ̂ − θ̂_entry) after), "prior" towards the initial one; exact (one product each)."""
    for target in ("entry", "prior"):
        ctrl = _controller(sigma=0.5, dead_zone=10.0, sigma_target=target, consistency="none")
        prior = ctrl.begin_segment(0)
        ctrl.end_segment(0, 1.2 * prior)
        entry = ctrl.begin_segment(0)
        np.testing.assert_array_equal(entry, 1.2 * prior)
        ref = entry if target == "entry" else prior
        for z in (entry, 1.1 * entry):
            dz = ctrl.update(z, np.ones_like(z), error_norm=0.0)
            np.testing.assert_array_equal(dz, -0.5 * (z - ref))
        leak = ctrl.update(entry, np.ones_like(entry), error_norm=0.0)
        assert np.abs(leak).max() == pytest.approx(0.0 if target == "entry" else 0.1 * np.abs(prior).max(), rel=1e-12)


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
    """The mode bank with gradient learning (z is θ̂ alone) and ``changes``."""
    changes = {"learning": "gradient"} | changes
    sc = sweep_scenario("mode_bank", 1.0, 1.0)
    ctrl = sc.replace(controller=dataclasses.replace(sc.controller, **changes)).build_controller()  # type: ignore[arg-type]
    assert isinstance(ctrl, pa.BankLaw)
    return ctrl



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
        div = pa.model.consistency.bregman(truth[slot, law._inertial], estimates[slot, law._inertial])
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


def test_metric_roots_are_a_root_and_the_pseudo_inverse_of_the_metric() -> None:
    """A root S of the metric (S Sᵀ = Γ) and its pseudo-inverse at θ̂, against the metric written from its
    definition: Γ = diag(γ) for ``consistency = "none"``; with the log-det metric the inertial block is
    γ_b H_b(θ̂)⁻¹ per body, H from ``consistency.hessian``, and S its Cholesky factor (lower triangular per body).
    On an arm of twelve bodies (per-body arrays are read with a stride of 10), with gains of either side of 1,
    frozen armatures (γ = 0) and a frozen body (γ_b = 0): S Sᵀ = Γ, and ``inverse`` is the Moore–Penrose inverse
    of S (inverse @ S the projector onto the live parameters, 0 on the frozen ones; inverse @ S @ inverse =
    inverse)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(12, lengths=(0.3, 0.25, 0.2), masses=(4.0, 3.0, 2.0, 1.5, 1.0, 0.8)),
                                  name="twelve")
    p, nb, inertial = arm.n_parameters, 12, arm.layout.inertial
    rng = np.random.default_rng(3)
    theta = arm.parameters()
    theta[inertial] *= np.repeat(rng.uniform(0.7, 1.3, nb), 10)  # consistent: each body scaled
    gamma = rng.uniform(0.05, 3.0, p)  # both sides of 1
    frozen = arm.layout.armature.start + np.array([0, 4, 7])
    gamma[frozen] = 0.0
    body_gain = rng.uniform(0.2, 20.0, (1, nb))
    body_gain[0, 4] = 0.0  # link5 frozen
    bank = pa.ModeBank.per_mode({"empty": theta}, robot=arm)
    gains = [pa.ModeGains.make(100.0, 20.0, 1.0, arm.nv)]
    h = pa.model.consistency.hessian(theta[inertial])
    logdet_block = scipy.linalg.block_diag(*(g * np.linalg.inv(hb) for g, hb in zip(body_gain[0], h, strict=True)))
    for adaptation in (Adaptation(), Adaptation(consistency="logdet", body_gain=body_gain)):
        law = pa.AdaptiveComputedTorque(arm, bank, gains, gamma, adaptation=adaptation)
        law.begin_segment(0)
        half, inverse = law.metric_roots(theta)
        metric, live = np.diag(gamma), (gamma > 0.0).astype(float)
        if adaptation.consistency == "logdet":
            metric[inertial, inertial] = logdet_block
            live[inertial] = np.repeat(body_gain[0] > 0.0, 10)
            # the log-det block's live eigenvalues span 3.4e-7 .. 173 here (measured): either side of 1
            spectrum = np.linalg.eigvalsh(logdet_block)
            assert spectrum[spectrum > 0.0].min() < 1e-3
            assert spectrum.max() > 10.0
        scale = np.abs(metric).max()
        # measured (relative to the largest entry), log-det metric under Haswell and Sandybridge: S Sᵀ − Γ 2.6e-12
        # (the reference's own: ``hessian`` inverted against ``inverse_hessians``, 2.4e-12 apart; S Sᵀ is 3e-17 from
        # the blocks it factors), inverse·S − projector 7.1e-15, inverse·S·inverse − inverse 1.3e-16, inverse −
        # pinv(S) 2.7e-13. Bounds 20–100× those; a factor 2 anywhere in S or its inverse is off by O(1)
        if adaptation.consistency == "logdet":  # lower triangular per body
            body = np.arange(nb)
            assert np.all(np.triu(half[inertial, inertial].reshape(nb, 10, nb, 10)[body, :, body, :], 1) == 0.0)
        assert np.abs(half @ half.T - metric).max() <= 5e-11 * scale
        assert np.abs(inverse @ half - np.diag(live)).max() <= 1e-12
        assert np.abs(inverse @ half @ inverse - inverse).max() <= 1e-13 * np.abs(inverse).max()
        reference = np.linalg.pinv(half, rcond=1e-12)
        assert np.abs(inverse - reference).max() <= 1e-11 * np.abs(reference).max()
        assert np.all(inverse[live == 0.0] == 0.0)
        assert np.all(half[live == 0.0] == 0.0)


def test_a_metric_block_cholesky_refuses_gets_its_symmetric_root(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where a body's block γ_b H_b⁻¹ is not positive definite in floating point (Cholesky refuses it), the roots
    are the blocks' symmetric square roots: still S Sᵀ = Γ and S⁺ S the projector, with S = Sᵀ."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three")
    theta = arm.parameters()
    bank = pa.ModeBank.per_mode({"empty": theta}, robot=arm)
    law = pa.AdaptiveComputedTorque(arm, bank, [pa.ModeGains.make(100.0, 20.0, 1.0, arm.nv)],
                                    np.ones(arm.n_parameters),
                                    adaptation=Adaptation(consistency="logdet", body_gain=np.ones((1, 3))))
    law.begin_segment(0)
    factored, _ = law.metric_roots(theta)

    def refuse(blocks: np.ndarray) -> np.ndarray:
        raise np.linalg.LinAlgError("Matrix is not positive definite")

    monkeypatch.setattr(np.linalg, "cholesky", refuse)
    half, inverse = law.metric_roots(theta)
    inertial = arm.layout.inertial
    assert not np.array_equal(half[inertial, inertial], factored[inertial, inertial])  # the other root
    metric = factored @ factored.T
    # measured (Haswell, Sandybridge): S − Sᵀ 3e-17 of the largest entry, S Sᵀ against the Cholesky root's 3.3e-16
    # (two factorisations of the same blocks), S⁺ S − 1 1.5e-14; bounds 30–100×
    assert np.abs(half - half.T).max() <= 1e-15 * np.abs(half).max()
    assert np.abs(half @ half.T - metric).max() <= 3e-14 * np.abs(metric).max()
    assert np.abs(inverse @ half - np.eye(arm.n_parameters)).max() <= 1e-12

def _held_until_it_switches(law: pa.BankLaw, q: np.ndarray, v: np.ndarray, z: np.ndarray, h: float,
                            torque: np.ndarray, hint: str | None = None) -> int | None:
    """The arm held at (q, v) under ``torque`` from the empty mode, with the two declared modes learnt (floors of
    exact models learnt over a shift): the sample at which the law leaves mode 0, within 300 (None: it stays)."""
    detector = law.detector
    assert detector is not None
    detector.restart(q, v, 0, law._mode_estimates(z), learnt=[True, True, False])
    for mode in (0, 1):
        detector._set_floor(mode, 1e-9)
    for k in range(1, 301):
        law.observe(q, v, z, h, torque=torque, hint=hint)
        if law.mode != 0:
            return k
    return None



@pytest.mark.parametrize("new_from", ["closest", "prior", "transferred"])
def test_a_declared_spare_taken_for_a_new_payload_starts_where_new_from_says(new_from: str) -> None:
    """A 3-joint arm of our own held still under the torque of a model between the two learnt ones (empty, 1 kg;
    0.48 and 0.52 of their estimates): neither explains it and both about equally badly (no switch between them), so
    after novelty_dwell the detector takes up the declared spare mode (0.2 kg) as a new payload, and the law's z is
    then the estimate of the closest learnt mode (the 1 kg one, not the one in use) for new_from = "closest", the
    spare's own prior for "prior", and for "transferred" that plus what the empty mode learnt (its estimate moved
    from its prior by 3 %: the loop starts in it)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05]),
             "spare": arm.with_payload(0.2, [0.02, 0.0, 0.04])}
    settings = pa.ControllerSettings(kind="mode_bank",
                                     detection=Detection(enabled=True, new_from=new_from))  # type: ignore[arg-type]
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.BankLaw)
    detector = law.detector
    assert detector is not None
    q, v, h = np.array([0.3, -0.6, 0.9]), np.zeros(3), 1e-3
    prior = law.bank.estimates.copy()
    law.bank.estimates[0] *= 1.03  # learnt (a consistent change: every body scaled)
    z = law.begin_segment(0)
    before = law.bank.estimates.copy()
    torque = arm.with_parameters(0.48 * before[0] + 0.52 * before[1]).inverse_dynamics(q, v, np.zeros(3))
    assert np.abs(before[1] - before[2]).max() > 0.1  # the two candidate starts differ
    law.restart(q, v, z)  # (the loop's start: where "transferred" takes the mode it starts in)
    switched_at = _held_until_it_switches(law, q, v, z, h, torque)
    # measured: taken up at sample 114 (0.015 s of filling, then novelty_dwell = 0.1 s unexplained); bounds 100..170
    assert switched_at is not None
    assert 100 <= switched_at <= 170
    assert law.mode == 2
    assert detector.new_payload
    assert detector.closest == 1  # the 1 kg model's index a little lower (measured 0.0203 against 0.0239)
    if new_from == "transferred":  # (a sum of three: within 2 ε of the largest of them)
        expected = prior[2] + (before[0] - prior[0])
        gap = np.abs(z[: arm.n_parameters] - expected).max()
        assert gap <= 4.5e-16 * max(np.abs(prior).max(), np.abs(before).max())
    else:  # (copies)
        np.testing.assert_array_equal(z[: arm.n_parameters], before[1] if new_from == "closest" else before[2])
    assert law._slot == int(law.bank.slot_of_mode[2])
    np.testing.assert_array_equal(law.bank.estimates[0], before[0])  # the slot left keeps its (unadapted) estimate


def test_a_slot_created_for_a_new_payload_is_marked_found_in_the_bank() -> None:
    """The arm and torque of the declared-spare test above, but with a slot to create (new_slots = 1) instead of a
    declared spare: after novelty_dwell the detector takes up auto-1, which the bank then lists as found (what its
    file keeps), and whose z starts from the closest learnt mode's estimate."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", detection=Detection(enabled=True, new_slots=1))
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.BankLaw)
    detector = law.detector
    assert detector is not None
    assert law.bank.mode_names == ["empty", "part", "auto-1"]
    assert law.bank.found == ()
    q, v, h = np.array([0.3, -0.6, 0.9]), np.zeros(3), 1e-3
    z = law.begin_segment(0)
    before = law.bank.estimates.copy()
    torque = arm.with_parameters(0.48 * before[0] + 0.52 * before[1]).inverse_dynamics(q, v, np.zeros(3))
    switched_at = _held_until_it_switches(law, q, v, z, h, torque)
    # measured: taken up at sample 114, as the declared spare is; bounds 100..170
    assert switched_at is not None
    assert 100 <= switched_at <= 170
    assert law.mode == 2
    assert detector.new_payload
    assert law.bank.found == ("auto-1",)
    np.testing.assert_array_equal(z[: arm.n_parameters], before[detector.closest])


def test_a_created_slot_belongs_to_its_hint_after_a_reload(tmp_path: Path) -> None:
    """Issue 36: the bank keeps the hint a slot was found under. auto-1 taken up while the gripper said "closed" is
    saved with that hint; a law started from the reloaded bank allows it under "closed" and not under "open" (before
    format 4 it came back of unknown hint, allowed under every hint)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    detection = Detection(enabled=True, new_slots=1, hints={"open": ["empty"], "closed": ["empty", "part"]})
    settings = pa.ControllerSettings(kind="mode_bank", detection=detection)
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.BankLaw)
    q, v, h = np.array([0.3, -0.6, 0.9]), np.zeros(3), 1e-3
    z = law.begin_segment(0)
    torque = arm.with_parameters(0.48 * law.bank.estimates[0] + 0.52 * law.bank.estimates[1]).inverse_dynamics(
        q, v, np.zeros(3))
    assert _held_until_it_switches(law, q, v, z, h, torque, hint="closed") is not None
    assert law.bank.found == ("auto-1",)
    assert law.bank.hints == {"auto-1": "closed"}
    law.bank.save(tmp_path / "b.bank")
    loaded = pa.ModeBank.load(tmp_path / "b.bank")
    assert loaded.hints == {"auto-1": "closed"}
    again = pa.make_controller(robot=arm, modes=modes, settings=settings, bank=loaded).law
    assert isinstance(again, pa.BankLaw)
    again.restart(q, v, again.begin_segment(0))
    detector = again.detector
    assert detector is not None
    assert detector.created_under == (None, None, "closed")
    assert 2 in detector.modes_allowed("closed", 3).tolist()
    assert 2 not in detector.modes_allowed("open", 3).tolist()


def test_a_detected_switch_loads_the_new_slots_stack_whitened_in_its_metric() -> None:
    """Concurrent learning with detection on a 3-joint arm of our own held still under the torque of the "part"
    estimate: the detector switches from "empty" to "part", whose slot holds a noise-free stack of 2p rows (y = Φθ*).
    The learner then has that stack loaded, whitened in the law's metric at θ̂ (log-det: γ_b H(θ̂)⁻¹): the stack
    term's step Γ ρ_c (A_w θ̂ − b) is ρ_c (θ̂ − θ*) in every direction (full rank, tiny ridge), and b = A_w θ*."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent", stack_rate=0.5,
                                     detection=Detection(enabled=True))
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.BankLaw)
    detector, learner = law.detector, law.learner
    assert detector is not None
    assert learner is not None
    p = arm.n_parameters
    truth = modes["part"].parameters()
    rows = np.random.default_rng(5).normal(size=(2 * p, p))
    law.bank.stacks[1] = Stack(rows, rows @ truth)
    q, v, h = np.array([0.3, -0.6, 0.9]), np.zeros(3), 1e-3
    z = law.begin_segment(0)
    law.restart(q, v, z)
    before = law.bank.estimates.copy()
    torque = arm.with_parameters(before[1]).inverse_dynamics(q, v, np.zeros(3))
    detector.restart(q, v, 0, law._mode_estimates(z), learnt=[True, True])
    for mode in (0, 1):
        detector._set_floor(mode, 1e-9)
    switched_at = None
    for k in range(1, 101):
        law.observe(q, v, z, h, torque=torque)
        if law.mode != 0:
            switched_at = k
            break
    assert switched_at is not None  # measured: sample 15
    assert switched_at <= 30
    assert law.mode == 1
    theta = z[:p]
    np.testing.assert_array_equal(theta, before[1])
    learner.finish_reload(law.metric_roots)  # (a loop runs its stages over the next steps)
    assert (learner.slot, learner.rho_c) == (1, 0.5)
    err = theta - truth
    # measured: Γ A_w θ̃ equals θ̃ to 6.3e-9 of max|θ̃|, b = A_w θ* to 5.5e-10 of max|b| (the ridge 8e-10 and
    # round-off); bounds 8× and 3.6× those, while a metric off by a factor 2 anywhere is off by O(1)
    step = law.direction(theta, learner.a_matrix @ err)
    assert np.abs(step - err).max() <= 5e-8 * np.abs(err).max()
    assert np.abs(learner.a_matrix @ truth - learner.b_vector).max() <= 2e-9 * np.abs(learner.b_vector).max()


def test_a_gamma_given_as_a_number_or_a_vector_is_every_slots_gain() -> None:
    """BankLaw takes Γ as a number (every parameter of every slot), a vector (every slot) or one row per slot: the
    first two are spread to the (n_slots, p) matrix, and the active slot's direction is Γ ⊙ g, element by element."""
    law = _controller(consistency="none")
    n_slots, p = law.bank.n_slots, law.robot.n_parameters
    assert n_slots == 2
    gradient = np.linspace(-1.0, 2.0, p)
    vector = np.linspace(0.5, 3.0, p)
    for gamma, expected in ((2.5, np.full((n_slots, p), 2.5)), (vector, np.vstack([vector] * n_slots)),
                            (np.vstack([vector, 2.0 * vector]), np.vstack([vector, 2.0 * vector]))):
        made = pa.AdaptiveComputedTorque(law.robot, law.bank, law.gains, gamma, adaptation=law.adaptation)
        np.testing.assert_array_equal(made.gamma, expected)
        z = made.begin_segment(0)
        np.testing.assert_array_equal(made.direction(z, gradient), expected[made.slot_of_mode()[0]] * gradient)


def _switched_to_the_part(settle: float, held: float) -> tuple[pa.BankLaw, np.ndarray, np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """A 3-joint arm of our own held still in the learnt "empty" mode under its torque for ``held`` [s], then under
    the torque of its learnt "part" estimate (1 kg) until the detector switches to the part: (the law, q, z, the
    part's estimate, the empty mode's torque)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    modes = {"empty": arm, "part": arm.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", detection=Detection(enabled=True, settle=settle))
    law = pa.make_controller(robot=arm, modes=modes, settings=settings).law
    assert isinstance(law, pa.BankLaw)
    detector = law.detector
    assert detector is not None
    q, v, h = np.array([0.3, -0.6, 0.9]), np.zeros(3), 1e-3
    z = law.begin_segment(0)
    law.restart(q, v, z)
    estimates = law.bank.estimates.copy()
    detector.restart(q, v, 0, law._mode_estimates(z), learnt=[True, True])
    for mode in (0, 1):
        detector._set_floor(mode, 1e-9)
    empty, part = (arm.with_parameters(estimates[i]).inverse_dynamics(q, v, np.zeros(3)) for i in (0, 1))
    for _ in range(round(held / h)):
        law.observe(q, v, z, h, torque=empty)
    assert law.mode == 0
    for _ in range(100):
        law.observe(q, v, z, h, torque=part)
        if law.mode == 1:
            break
    assert law.mode == 1  # measured: at the 15th sample
    np.testing.assert_array_equal(z[: arm.n_parameters], estimates[1])
    return law, q, z, estimates[1], empty


def test_a_learnt_mode_switched_to_adapts_provisionally_until_it_settles() -> None:
    """Switched to out of a visit that had settled, a learnt mode does not adapt for ``dwell`` (its pick may still be
    corrected), then adapts until ``settle`` (the delay's tracking error needs it) but records nothing, while the
    detector judges it by the estimate switched to; once settled, z returns to that estimate exactly (what the
    adaptation learnt from the delay's error is dropped)."""
    law, q, z, switched_to, _ = _switched_to_the_part(settle=0.2, held=0.25)
    detector = law.detector
    assert detector is not None
    p, h = switched_to.size, 1e-3
    torque = pa.Robot.from_urdf_text(arm_urdf(3)).with_parameters(switched_to).inverse_dynamics(q, 0 * q, 0 * q)
    assert detector.settling
    assert not detector.trusts
    assert not law._adapting
    assert not law._recording
    while detector.since < detector.settings.dwell:
        law.observe(q, 0 * q, z, h, torque=torque)
        assert law.mode == 1
    assert law._adapting
    assert not law._recording
    rate = law.update(z, np.ones(p))[:p]
    assert np.count_nonzero(rate) > p // 2  # it adapts
    z[:p] += 1e-3 * rate  # (what a step's adaptation does)
    assert not np.array_equal(z[:p], switched_to)
    np.testing.assert_array_equal(law._mode_estimates(z)[1], switched_to)  # the detector's view of the mode
    steps = 0
    while detector.settling:
        assert not np.array_equal(z[:p], switched_to)
        law.observe(q, 0 * q, z, h, torque=torque)
        steps += 1
        assert steps <= 200  # settle = 0.2 s at 1 kHz
    assert law.mode == 1
    np.testing.assert_array_equal(z[:p], switched_to)
    assert law._provisional is None
    assert law._recording == detector.trusts


def test_a_learnt_mode_switched_to_out_of_a_short_visit_does_not_adapt_while_it_settles() -> None:
    """Out of a visit shorter than ``settle`` (the loop's first 15 ms here, its filters just full), a switch is a
    pick corrected or two models alternating, not a return: the mode switched to does not adapt until it settles."""
    law, q, z, switched_to, _ = _switched_to_the_part(settle=0.2, held=0.0)
    detector = law.detector
    assert detector is not None
    torque = law.robot.with_parameters(switched_to).inverse_dynamics(q, 0 * q, 0 * q)
    steps = 0
    while detector.settling:
        assert law._provisional is None
        assert not law._adapting
        law.observe(q, 0 * q, z, 1e-3, torque=torque)
        steps += 1
    assert steps >= 199  # (settle = 0.2 s at 1 kHz)
    assert law.mode == 1
    np.testing.assert_array_equal(z[: switched_to.size], switched_to)


def test_a_mode_left_while_it_settles_gives_back_the_estimate_it_was_switched_to() -> None:
    """Left before it settled (the arm under the empty mode's torque again), the part's slot gets back the estimate it
    was switched to, not what its provisional adaptation made of it."""
    law, q, z, switched_to, empty_torque = _switched_to_the_part(settle=0.5, held=0.55)
    detector = law.detector
    assert detector is not None
    p = switched_to.size
    z[:p] += 1e-3 * law.update(z, np.ones(p))[:p]
    for _ in range(400):
        law.observe(q, 0 * q, z, 1e-3, torque=empty_torque)
        if law.mode == 0:
            break
    assert law.mode == 0
    assert detector.since == 0.0  # (left before it settled)
    np.testing.assert_array_equal(law.bank.estimates[int(law.bank.slot_of_mode[1])], switched_to)
