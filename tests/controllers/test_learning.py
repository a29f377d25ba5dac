"""Composite and concurrent learning: the filtered torque equation is exact along a run, V keeps its balance with the
learning terms, only the active slot (and its stack) moves, a failed step undoes the learning state, the settings."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from helpers import arm_urdf, segments, shortened
from scipy.integrate import simpson

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.controllers.learning import RELOAD_STAGES, Learner, Learning, _largest_eigenvalue
from piecewise_adaptive.errors import EstimateConsistencyError
from piecewise_adaptive.estimators import Stack


def _watch(ctrl: BankLaw, theta_true: np.ndarray, record: Callable[[BankLaw, np.ndarray, float], None]) -> None:
    """Call ``record(law, θ̂, h)`` after every observe (the learner has just absorbed a step of h [s])."""
    observe = ctrl.observe

    def wrapped(q, v, z, h, *rest):  # type: ignore[no-untyped-def]
        out = observe(q, v, z, h, *rest)
        record(ctrl, z[: ctrl.robot.n_parameters], h)
        return out

    ctrl.observe = wrapped  # type: ignore[method-assign]


def _run(sc: pa.Scenario, ctrl: pa.Controller) -> pa.Result:
    run = pa.simulate_sampled if sc.simulation.control == "sampled" else pa.simulate
    return run(sc.modes, sc.schedule, sc.reference, ctrl, sc.q0, sc.v0, sc.simulation)


# (integrator or loop, measured max ‖Φθ* − y‖∞ / max ‖y‖∞ over the run): the bound is 10× it (the first-order hold
# of the regressors over a step is O(h²), rk45's steps split at 1 ms), far below what a real
# error gives (the wrist's mass 1 % off: 1e-4 at least, the test's last check)
IDENTITY = [("rk45", 2.5e-6), ("rk4", 2.9e-6), ("sampled", 4.1e-7)]


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize(("loop", "measured"), IDENTITY)
def test_the_filtered_torque_equation_holds_along_a_run(loop: str, measured: float) -> None:
    sc = shortened("ur5_payload_cycle", period=1.0, duration=2.0, kind="mode_bank", learning="composite",
                   integrator="rk4" if loop == "rk4" else "rk45")
    if loop == "sampled":
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, control="sampled"))
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    theta = np.array([m.robot.parameters() for m in sc.modes])
    residual, size, wrong = [], [], []
    heavier = theta.copy()
    heavier[:, 50] *= 1.01  # the wrist body's mass, 1 % off

    def record(law: BankLaw, _: np.ndarray, __: float) -> None:
        learner = law.learner
        assert learner is not None
        residual.append(np.abs(learner.phi @ theta[law.mode] - learner.y).max())
        wrong.append(np.abs(learner.phi @ heavier[law.mode] - learner.y).max())
        size.append(np.abs(learner.y).max())

    _watch(ctrl, theta, record)
    _run(sc, ctrl)
    scale = max(size)
    assert scale > 1.0  # [N·m]: the arm really moved
    assert max(residual) / scale < 10 * measured
    assert max(wrong) / scale > 1e-4


def _balance_terms(ctrl: BankLaw, theta: np.ndarray) -> list[list[tuple[float, float, float]]]:
    """Per segment, (h, learning dissipation at the step's end before the learner's update, after it)."""
    segments_: list[list[tuple[float, float, float]]] = []
    restart = ctrl.restart

    def restarted(q, v, z):  # type: ignore[no-untyped-def]
        restart(q, v, z)
        assert ctrl.learner is not None
        first = ctrl.learner.dissipation(z[: ctrl.robot.n_parameters], theta[ctrl.mode])
        segments_.append([(0.0, first, first)])

    observe = ctrl.observe

    def observed(q, v, z, h, *rest):  # type: ignore[no-untyped-def]
        learner, th = ctrl.learner, z[: ctrl.robot.n_parameters]
        assert learner is not None
        before = learner.dissipation(th, theta[ctrl.mode])
        out = observe(q, v, z, h, *rest)
        segments_[-1].append((h, before, learner.dissipation(th, theta[ctrl.mode])))
        return out

    ctrl.restart = restarted  # type: ignore[method-assign]
    ctrl.observe = observed  # type: ignore[method-assign]
    return segments_


# (law, learning, |balance| measured on a 2 s run, RK4 at 0.5 ms, log-det metric): bounds are 2× it; the
# composite term with its sign flipped is off by more than 1e-2 (the test below). The learning terms change only at
# a step's end, and their part of the balance is a trapezoid over steps: the residual is that rule's
BALANCE_CASES = [("mode_bank", "composite", 7.1e-5), ("mode_bank", "concurrent", 2.1e-4),
                 ("slotine_li_bank", "concurrent", 1.1e-4), ("computed_torque", "concurrent", 2.1e-4),
                 ("slotine_li", "composite", 2.5e-5)]  # the single-estimate laws too


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize(("kind", "learning", "measured"), BALANCE_CASES)
def test_lyapunov_balance_includes_the_prediction_terms(kind: str, learning: str, measured: float) -> None:
    """V(t0) − V(t1) = ∫(the law's dissipation + c (ρ ε² + κ_c θ̃ᵀA_wθ̃)) inside each segment, c = 2 for computed
    torque (V = eᵀPe + θ̃ᵀΓ⁻¹θ̃), 1 for Slotine–Li (½ sᵀDs + ½ θ̃ᵀΓ⁻¹θ̃)."""
    sc = shortened("ur5_payload_cycle", period=1.0, duration=2.0, dt=5e-4, integrator="rk4", kind=kind,
                   learning=learning)
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    theta = np.array([m.robot.parameters() for m in sc.modes])
    terms = _balance_terms(ctrl, theta)
    result = _run(sc, ctrl)
    e = np.hstack([result.error, result.velocity_error])
    if kind in ("mode_bank", "computed_torque"):
        power, c = np.einsum("ti,ti->t", e, e), 2.0  # eᵀQe with Q = I
    else:
        s = result.velocity_error + sc.controller.lam * result.error
        kd = [g.kd for g in ctrl.gains]  # type: ignore[attr-defined]
        power = np.array([s[k] @ kd[int(result.mode[k])] @ s[k] for k in range(len(s))])
        c = 1.0
    balances, learnt = [], []
    for (i0, i1), steps in zip(segments(result)[:-1], terms, strict=False):
        h, before, after = (np.array(x) for x in zip(*steps, strict=True))
        learning_part = float(np.sum(h[1:] * 0.5 * (after[:-1] + before[1:])))
        learnt.append(learning_part)
        drop = result.V[i0] - result.V[i1 - 1]
        balances.append(drop / (float(simpson(power[i0:i1], x=result.t[i0:i1])) + c * learning_part) - 1.0)
    assert max(learnt) > 0.0  # the learning terms did dissipate
    assert np.abs(balances).max() < 2 * measured


@pytest.mark.slow
@pytest.mark.mutation
def test_a_sign_error_in_the_prediction_term_breaks_the_balance() -> None:
    """The balance test above is not blind: the composite term with the wrong sign leaves it off by far more."""
    sc = shortened("ur5_payload_cycle", period=1.0, duration=1.0, dt=5e-4, integrator="rk4", kind="mode_bank",
                   learning="composite")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    assert ctrl.learner is not None
    learner = ctrl.learner
    original = learner.add_gradient

    def flipped(theta: np.ndarray, gradient: np.ndarray) -> None:
        saved = gradient.copy()
        original(theta, gradient)
        gradient[:] = 2.0 * saved - gradient  # −ρ ε φ instead of +ρ ε φ

    learner.add_gradient = flipped  # type: ignore[method-assign]
    theta = np.array([m.robot.parameters() for m in sc.modes])
    terms = _balance_terms(ctrl, theta)
    result = _run(sc, ctrl)
    e = np.hstack([result.error, result.velocity_error])
    power = np.einsum("ti,ti->t", e, e)
    h, before, after = (np.array(x) for x in zip(*terms[0], strict=True))
    learning_part = float(np.sum(h[1:] * 0.5 * (after[:-1] + before[1:])))
    drop = result.V[0] - result.V[-1]
    assert abs(drop / (float(simpson(power, x=result.t)) + 2.0 * learning_part) - 1.0) > 1e-2


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_only_the_active_slot_and_its_stack_move() -> None:
    sc = shortened("ur5_payload_cycle", period=0.75, duration=3.0, kind="mode_bank", learning="concurrent")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    stacks_at_entry: list[tuple[int, list[object]]] = []
    restart = ctrl.restart

    def restarted(q, v, z):  # type: ignore[no-untyped-def]
        stacks_at_entry.append((ctrl.mode, list(ctrl.bank.stacks)))
        restart(q, v, z)

    ctrl.restart = restarted  # type: ignore[method-assign]
    result = _run(sc, ctrl)
    for i0, i1 in segments(result)[:-1]:
        active = int(result.slot_of_mode[result.mode[i0]])
        other = 1 - active
        assert np.array_equal(result.theta_hat[i0:i1, other], np.broadcast_to(result.theta_hat[i0, other],
                                                                               result.theta_hat[i0:i1, other].shape))
        assert np.abs(result.theta_hat[i1 - 1, active] - result.theta_hat[i0, active]).max() > 1e-6
    # between two entries, only the stack of the mode that was active in between changed
    for (mode, before), (_, after) in itertools.pairwise(stacks_at_entry):
        assert after[1 - mode] is before[1 - mode]
    assert ctrl.bank.stacks[0].rows > 0
    assert ctrl.bank.stacks[1].rows > 0


def test_a_failed_step_leaves_the_learning_state_as_it_was() -> None:
    sc = shortened("ur5_payload_cycle", period=1.0, duration=1.0, kind="slotine_li_bank", learning="concurrent")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    assert ctrl.learner is not None
    loop = pa.RealtimeController(ctrl, sc.reference, [m.name for m in sc.modes])
    for k in range(400):  # a perfectly tracked motion: the learner absorbs 400 steps, the stack fills
        t = k * 1e-3
        q, v, _ = sc.reference.evaluate(t)
        loop.step(t, q + 1e-3 * np.sin(7.0 * t), v, "empty")
    learner = ctrl.learner
    assert learner.bank.stacks[0].rows > 0
    snapshot = learner.snapshot()
    estimates = ctrl.bank.estimates.copy()
    torque = ctrl.torque

    def failing(state, z):  # type: ignore[no-untyped-def]
        raise EstimateConsistencyError("injected")

    ctrl.torque = failing  # type: ignore[method-assign]
    q, v, _ = sc.reference.evaluate(0.4)
    with pytest.raises(EstimateConsistencyError):
        loop.step(0.4, q, v, "empty")
    with pytest.raises(EstimateConsistencyError):
        loop.step(0.4, q, v, "carrying")  # a switch: restart ran before the failure
    ctrl.torque = torque  # type: ignore[method-assign]
    _assert_same(snapshot, learner.snapshot())
    assert np.array_equal(ctrl.bank.estimates, estimates)
    loop.step(0.4, q, v, "empty")  # and the loop goes on


def _assert_same(a: object, b: object) -> None:
    """Two snapshots hold equal arrays and numbers, and the very same stacks."""
    if isinstance(a, np.ndarray):
        assert np.array_equal(a, b)  # type: ignore[arg-type]
    elif isinstance(a, tuple):
        assert isinstance(b, tuple)
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y)
    elif isinstance(a, list):
        assert isinstance(b, list)
        assert all(x is y for x, y in zip(a, b, strict=True))
    else:
        assert a == b


def test_learning_settings_are_checked() -> None:
    with pytest.raises(pa.UnknownNameError, match="learning"):
        pa.ControllerSettings(learning="fast")  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match="filter_bandwidth"):
        pa.ControllerSettings(learning="composite", filter_bandwidth=0.0)
    with pytest.raises(pa.ConfigError, match="stack_rate"):
        pa.ControllerSettings(learning="concurrent", stack_rate=-1.0)
    with pytest.raises(pa.ConfigError, match="nominal"):
        pa.ControllerSettings(kind="nominal", learning="composite")
    assert Learning().method == "concurrent"  # the default (README, "Learning the model")
    assert pa.ControllerSettings().learning_method == "concurrent"
    assert pa.ControllerSettings(kind="nominal").learning_method == "gradient"  # nothing to learn: no error


def test_the_scenario_file_takes_the_learning_keys(tmp_path: Path) -> None:
    data = {"robot": {"example": "two_link"}, "modes": [{"name": "a"}],
            "schedule": {"kind": "periodic", "sequence": ["a"], "period": 1.0},
            "reference": {"kind": "sinusoid", "amplitude": [0.2, 0.2], "frequency": [0.5, 0.5]},
            "controller": {"kind": "slotine_li_bank", "learning": "concurrent", "filter_bandwidth": 20.0,
                           "prediction_rate": 3.0, "stack_rate": 2.0},
            "simulation": {"duration": 0.5}}
    built = pa.Scenario.from_dict(data, tmp_path)
    ctrl = built.build_controller()
    assert isinstance(ctrl, BankLaw)
    assert ctrl.learner is not None
    assert ctrl.learning == Learning("concurrent", 20.0, 3.0, 2.0)
    assert ctrl.n_state == built.robot.n_parameters + 2 * built.robot.nv  # θ̂ and the filter's two torque sections
    result = built.run()
    assert result.theta_hat.shape[2] == built.robot.n_parameters



@pytest.mark.slow
@pytest.mark.mutation
def test_the_ur5_cycle_learns_within_one_short_visit() -> None:
    """The fast path of the floor test: 6 s (one visit each of 3 s), both laws' code paths, concurrent learning.
    Measured: 0.57/1.2 % (mode_bank, empty/carrying) against 9.8/15 % with the gradient law alone; bound 2 %, the
    issue's floor."""
    sc = shortened("ur5_payload_cycle", period=3.0, duration=6.0, learning="concurrent")
    errors = pa.validation_errors(sc.run(), sc.robot).by_mode()
    assert max(e[0] for e in errors.values()) <= 0.02, errors


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_single_estimate_restarts_its_stack_with_every_mode() -> None:
    """Rows of the last mode hold other parameters: kept, they made the single estimates diverge (the learning
    study measured 111 % validation error on computed_torque's second visit). Each segment starts empty."""
    sc = shortened("ur5_payload_cycle", period=1.0, duration=3.0, kind="computed_torque", learning="concurrent")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    rows: list[int] = []
    restart = ctrl.restart

    def restarted(q, v, z):  # type: ignore[no-untyped-def]
        rows.append(ctrl.bank.stacks[0].rows)  # what the last segment recorded
        restart(q, v, z)
        assert ctrl.bank.stacks[0].rows == 0

    ctrl.restart = restarted  # type: ignore[method-assign]
    _run(sc, ctrl)
    assert len(rows) == 3
    assert min(rows[1:]) > 0  # each segment did record rows


@pytest.mark.slow
@pytest.mark.mutation
def test_the_stack_ridge_follows_the_data_noise_and_eases_down() -> None:
    """Clean data: once the stack has twice its rank in rows, the ridge ε is its own noise (far below the fixed
    10⁻⁴ λ_max, which left a light wrist's directions unlearnt), reached by steps of at most 100× (freed at once,
    the directions' transient looked like a new payload to a detecting law). Measured on a 10 s UR5 visit (rk45,
    whose steps leave the filtered rows 2e-4 off: their "noise"): ε at 1e-4 λ_max for 2 reloads, then 6.1e-7 down
    to 7.9e-8 at the end; bound 1.6e-7 (2×)."""
    sc = shortened("ur5_payload_cycle", period=10.0, duration=10.0, learning="concurrent")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    learner = ctrl.learner
    assert learner is not None
    seen: list[tuple[float, float]] = []  # (ε, λ_max) after each reload
    advance = learner.advance

    def advanced(roots):  # type: ignore[no-untyped-def]
        _, stack, z, *_ = learner.pending  # type: ignore[misc]
        advance(roots)
        if learner.pending is None and stack.rows:  # installed
            half, _ = roots(z)
            top = float(np.linalg.eigvalsh(half.T @ (stack.phi.T @ stack.phi) @ half).max())
            seen.append((float(learner.ridges[learner.slot]), top))

    learner.advance = advanced  # type: ignore[method-assign]
    _run(sc, ctrl)
    ridges = np.array([r for r, _ in seen])
    assert ridges[0] / seen[0][1] == pytest.approx(1e-4)  # a stack too small to tell its noise: the fixed ridge
    assert np.all(ridges[1:] >= 0.01 * ridges[:-1] * (1.0 - 1e-12))  # eased down, 100× per reload at most
    assert ridges[-1] / seen[-1][1] < 1.6e-7  # the noise of clean data


def test_the_dissipation_of_a_slow_stack_term_is_its_quadratic_form() -> None:
    """With a stack loaded at a rate κ_c = 0.5 1/s (below 1), the learning dissipation at a segment's start (the
    filter empty: no composite part) is κ_c θ̃ᵀA_wθ̃ > 0, and it is θ̃ᵀ times the gradient the stack term adds,
    κ_c (A_w θ̂ − b), since a noise-free stack of the mode (y = Φ θ*) has b = A_w θ*."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3))
    modes = {"empty": robot, "part": robot.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent", stack_rate=0.5)
    law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
    assert isinstance(law, BankLaw)
    truth = modes["part"].parameters()
    p = robot.n_parameters
    rows = np.random.default_rng(5).normal(size=(2 * p, p))
    law.bank.stacks[1] = Stack(rows, rows @ truth)
    z = law.begin_segment(1)
    law.restart(np.zeros(3), np.zeros(3), z)
    learner = law.learner
    assert learner is not None
    assert learner.rho_c == 0.0  # the stack term waits for its reload's stages
    learner.finish_reload(law.metric_roots)
    assert (learner.rho, learner.rho_c) == (0.0, 0.5)
    theta = z[:p]
    err = theta - truth
    dissipation = learner.dissipation(theta, truth)
    added = np.zeros(p)
    learner.add_gradient(theta, added)
    assert dissipation > 0.1  # measured 0.375
    # measured: the definition to 0 (the same products), θ̃ᵀ(added gradient) to a relative 5e-11 (b = A_w θ* to 5e-10
    # of |b|); bounds 1e-13 and 1e-9
    assert dissipation == pytest.approx(0.5 * float(err @ learner.a_matrix @ err), rel=1e-13)
    assert dissipation == pytest.approx(float(err @ added), rel=1e-9)


def test_the_stack_summarises_every_row_offered() -> None:
    """Each offer adds the n rows of the current Φ, y to the slot's stack in square-root form: after 40 offers of
    rows of magnitudes 1e-2 to 1e1 (and one Φ = 0, which adds nothing), the stack has at most p + 1 rows, counts
    every row offered, and its ΦᵀΦ, Φᵀy and yᵀy are those of all the rows (relative to the Gram matrix's norm, a
    QR's backward error: a few ε per row absorbed, bound 1e-13)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2), name="two")
    modes = {"empty": robot, "part": robot.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent")
    law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
    assert isinstance(law, BankLaw)
    learner = law.learner
    assert learner is not None
    p, n = robot.n_parameters, robot.nv
    learner.slot = 0
    rng = np.random.default_rng(21)
    rows, values = [], []
    for i in range(40):
        phi = np.zeros((n, p)) if i == 3 else rng.normal(size=(n, p)) * 10.0 ** rng.uniform(-2.0, 1.0)
        y = rng.normal(size=n)
        learner.filter.phi, learner.filter.y = phi, y
        before = law.bank.stacks[0]
        learner.offer()
        after = law.bank.stacks[0]
        if i == 3:
            assert after is before  # nothing to add
            continue
        rows.append(phi)
        values.append(y)
        assert after.rows <= p + 1
    stack = law.bank.stacks[0]
    everything, targets = np.concatenate(rows), np.concatenate(values)
    assert stack.count == everything.shape[0] == 39 * n
    gram = everything.T @ everything
    scale = np.linalg.norm(gram)
    np.testing.assert_allclose(stack.phi.T @ stack.phi, gram, rtol=0.0, atol=1e-13 * scale)
    np.testing.assert_allclose(stack.phi.T @ stack.y, everything.T @ targets, rtol=0.0,
                               atol=1e-13 * np.linalg.norm(everything) * np.linalg.norm(targets))
    assert stack.y @ stack.y == pytest.approx(targets @ targets, rel=1e-13)


def _concurrent_bank(joints: int) -> tuple[pa.Robot, dict[str, pa.Robot], BankLaw, Learner]:
    """An own arm of ``joints`` joints, empty and with 1 kg, under a concurrent-learning mode bank."""
    robot = pa.Robot.from_urdf_text(arm_urdf(joints), name=f"own{joints}")
    modes = {"empty": robot, "part": robot.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent")
    law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
    assert isinstance(law, BankLaw)
    assert law.learner is not None
    return robot, modes, law, law.learner



def test_each_slot_keeps_its_own_ridge_when_another_slot_loads() -> None:
    """Two slots with stacks of their own: slot 0 three strong rows (too few to tell its noise: the fixed ridge
    10⁻⁴ λ_max), slot 1 a full clean stack of the part's model (its noise-based ridge, far below). Loading one
    slot's stack sets that slot's ridge only: the other slot's stays (0 before its first load), so slot 1's first
    ridge is its own and is not eased down from slot 0's; A_w is S⁺ᵀ U diag(λ/(λ+ε)) Uᵀ S⁺ with that ε (M = SᵀAS =
    U diag(λ) Uᵀ, S Sᵀ the metric)."""
    robot, modes, law, learner = _concurrent_bank(3)
    p = robot.n_parameters
    rng = np.random.default_rng(8)
    strong = 30.0 * rng.normal(size=(3, p))
    law.bank.stacks[0] = Stack(strong, strong @ robot.parameters())
    clean = rng.normal(size=(2 * p, p))
    law.bank.stacks[1] = Stack(clean, clean @ modes["part"].parameters())
    tops = []
    for slot in (0, 1):
        z = law.begin_segment(slot)
        law.restart(np.zeros(3), np.zeros(3), z)
        learner.finish_reload(law.metric_roots)
        assert learner.slot == slot
        stack = law.bank.stacks[slot]
        half, inverse = law.metric_roots(z[:p])
        lam, u = np.linalg.eigh(half.T @ (stack.phi.T @ stack.phi) @ half)
        tops.append(float(lam.max()))
        ridge = float(learner.ridges[slot])
        lam = np.maximum(lam, 0.0)
        back = inverse.T @ u
        expected = (back * (lam / (lam + ridge))) @ back.T
        # one Cholesky factorisation against the eigendecomposition: in ξ both round as ε_mach κ (κ = λ_max/ε, the
        # condition of M + εI), which S⁺ᵀ · S⁺ scales by |S⁺|² (here up to 1768²: gains of 3.2e-7). Measured: slot 0
        # (κ = 1e4, 30 directions unseen) 2.1e-7 of the largest entry 5.7, 0.43 ε_mach κ in ξ; slot 1 (κ = 1e12, every
        # direction far above ε) 3.7e-15 of it. Bound 1e-12 of the largest entry + 4 ε_mach κ |S⁺|²
        kappa = float(lam.max()) / ridge
        atol = 1e-12 * np.abs(expected).max() + 4.0 * np.finfo(float).eps * kappa * np.abs(inverse).max() ** 2
        np.testing.assert_allclose(learner.a_matrix, expected, rtol=0.0, atol=atol)
        if slot == 0:
            assert learner.ridges[0] == pytest.approx(1e-4 * tops[0], rel=1e-12)
            assert learner.ridges[1] == 0.0  # not loaded yet
    # measured λ_max 8.1e4 and 686 (slot 0, 1); slot 1's ridge 6.9e-10 = 1e-12 λ_max (clean rows: no noise), bound
    # 1e-11 λ_max (10×); eased down from slot 0's it would be at least 1e-2 · 8.08 = 0.081
    assert learner.ridges[0] == pytest.approx(1e-4 * tops[0], rel=1e-12)  # kept through slot 1's load
    assert 0.0 < learner.ridges[1] <= 1e-11 * tops[1]


def test_the_stack_is_reloaded_once_five_filter_time_constants_have_passed() -> None:
    """While the stack changes, a reload starts when the time since the last one reaches RELOAD / a = 0.5 s (a = 10
    1/s): with steps of 1/64 s (sums exact in binary) on steps 32, 64, ... after the restart, the first offer (step
    7, 0.109 s >= 1/a) having made the stack stale. Its RELOAD_STAGES stages run one per step from the next, and the
    new A_w is in place for the update of the fifth (37, 69, ...), equal to the one computed at once from the stack
    and θ̂ the reload started at."""
    robot, _, law, learner = _concurrent_bank(2)
    h = 1.0 / 64.0
    reference = pa.Sinusoid(2, amplitude=0.5, frequency=[0.7, 1.1])
    q, v, _ = reference.evaluate(0.0)
    z = law.begin_segment(0)
    law.restart(q, v, z)
    starts: list[int] = []
    installed: list[int] = []
    expected: list[np.ndarray] = []
    begin = learner.begin_reload

    def started(z_now):  # type: ignore[no-untyped-def]
        starts.append(step)
        saved = learner.snapshot()  # the same reload done at once, for comparison, then undone
        begin(z_now)
        learner.finish_reload(law.metric_roots)
        expected.append(learner.a_matrix)
        learner.restore(saved)
        begin(z_now)

    learner.begin_reload = started  # type: ignore[method-assign]
    assert RELOAD_STAGES == 5
    for step in range(1, 102):
        q, v, a = reference.evaluate(step * h)
        tau = robot.inverse_dynamics(q, v, a)
        pending = learner.pending is not None and learner.pending[0] == RELOAD_STAGES - 1
        law.observe(q, v, z, h, (tau, tau))
        if pending:
            installed.append(step)
            np.testing.assert_array_equal(learner.a_matrix, expected[len(installed) - 1])
        assert learner.loaded == h * (step - (starts[-1] if starts else 0))  # exact: multiples of 2^-6
    assert law.bank.stacks[0].rows >= 3  # offers were taken: the stack kept changing
    assert starts == [32, 64, 96]
    assert installed == [37, 69, 101]


def test_a_continuous_loop_carries_the_filtered_torque_and_the_filter_uses_it() -> None:
    """z's tail is the filter's two torque sections H¹τ, H²τ (2n entries), their rates a(τ − H¹τ), a(H¹τ − H²τ)
    exactly. Fed as a continuous loop's tail the exact sections of a constant torque τ (H¹τ = τ(1 − e^{−at}),
    H²τ = τ(1 − e^{−at}(1 + at))), the filter's y is H²τ itself (the regressor side is the filter's own)."""
    own = pa.Robot.from_urdf_text(arm_urdf(2), name="own2", friction=True)
    settings = pa.ControllerSettings(kind="mode_bank", learning="composite", consistency="none")
    law = pa.make_controller(robot=own, modes={"a": own}, settings=settings).law
    assert isinstance(law, BankLaw)
    learner = law.learner
    assert learner is not None
    p, n = own.n_parameters, own.nv
    a = learner.settings.bandwidth
    assert (learner.tail, law.n_state) == (2 * n, p + 2 * n)
    tail, tau = np.array([0.3, -0.2, 0.1, 0.4]), np.array([1.5, -2.0])
    rate = learner.tail_rate(tail, tau)
    np.testing.assert_array_equal(rate, a * (np.concatenate([tau, tail[:n]]) - tail))
    q0, v = np.array([0.2, -0.4]), np.array([0.7, -1.1])
    z = law.begin_segment(0)
    law.restart(q0, v, z)
    np.testing.assert_array_equal(learner.phi, np.zeros((n, p)))  # at rest: Φ = 0, y = 0
    np.testing.assert_array_equal(learner.y, np.zeros(n))
    h = 1.0 / 64.0
    for step in range(1, 9):
        t = step * h
        decay = np.exp(-a * t)
        z[p:] = np.concatenate([tau * (1.0 - decay), tau * (1.0 - decay * (1.0 + a * t))])
        law.observe(q0 + v * t, v, z, h)
        np.testing.assert_array_equal(learner.y, z[p + n :])


def test_the_ridge_is_a_hundred_times_the_stack_s_noise_over_the_prior() -> None:
    """The ridge of a stack that can tell its noise is ε = 100 σ̂²/s²: σ̂² the least-squares residual per degree of
    freedom of all its rows, s² a 20 % prior on the whitened estimate. The factor is measured to matter: at 10 the
    light-wrist arm's computed-torque bank under (c)'s noise (docs/learning.md) left the consistent set at 40 s of
    45, at 100 and 1000 it ran to the end (21–78 and 27–102 mrad); the noisy UR5 was insensitive (validation
    0.10–0.17 % at 10, 100, 1000). Here 400 noisy rows of an own 3-joint arm's model (σ = 0.01 N·m) summarised by
    the stack: ε against the formula recomputed from the rows themselves, to rounding."""
    robot, _, law, learner = _concurrent_bank(3)
    p = robot.n_parameters
    rng = np.random.default_rng(5)
    rows = rng.normal(size=(400, p))
    values = rows @ robot.parameters() + 0.01 * rng.normal(size=400)
    law.bank.stacks[0] = Stack.empty(p).absorb(rows, values)
    z = law.begin_segment(0)
    law.restart(np.zeros(3), np.zeros(3), z)
    learner.finish_reload(law.metric_roots)
    half, inverse = law.metric_roots(z[:p])
    lam = np.linalg.eigvalsh(half.T @ (rows.T @ rows) @ half)
    rank = int(np.sum(lam > 1e-12 * lam.max()))
    theta = np.linalg.lstsq(rows, values, rcond=None)[0]
    noise = float(np.sum((rows @ theta - values) ** 2)) / (400 - rank)
    xi = inverse @ z[:p]
    prior = 0.2**2 * float(xi @ xi) / p
    assert rank == p
    assert learner.ridges[0] == pytest.approx(100.0 * noise / prior, rel=1e-9)


def test_the_largest_eigenvalue_is_found_from_below_at_bounded_cost() -> None:
    """``_largest_eigenvalue`` (the ridge's λ_max, power iteration from the heaviest column): never above λ_max, and
    within 1e-9 of it for a well separated top; with the two largest 1 % apart (the slowest case, (0.99)^64 per 32
    iterations) still above the second; 0 for a zero matrix; exact for a rank-one one."""
    rng = np.random.default_rng(4)
    for gap in (0.5, 0.9, 0.99):
        basis = np.linalg.qr(rng.normal(size=(40, 40)))[0]
        spectrum = np.concatenate([[1.0, gap], rng.uniform(0.0, 0.5 * gap, 28), np.zeros(10)]) * 3e3
        gram = (basis * spectrum) @ basis.T
        top = _largest_eigenvalue(0.5 * (gram + gram.T))
        assert top <= 3e3 * (1.0 + 1e-12)
        if gap <= 0.5:
            assert top == pytest.approx(3e3, rel=1e-9)
        assert top >= 3e3 * gap * (1.0 - 1e-12)
    assert _largest_eigenvalue(np.zeros((5, 5))) == 0.0
    row = rng.normal(size=7)
    assert _largest_eigenvalue(np.outer(row, row)) == pytest.approx(row @ row, rel=1e-14)


def test_an_offer_leaves_out_the_rows_of_joints_not_sliding() -> None:
    """With Coulomb friction and stick_speed > 0, an offer adds the rows of ``TorqueFilter.sliding`` joints only (the
    others zeroed: the same stack as the masked rows' offer, to the QR's few ε); with the default stick_speed 0 every
    row goes in."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2), name="two", friction=True)
    modes = {"empty": robot}
    p, n = robot.n_parameters, robot.nv
    rng = np.random.default_rng(4)
    phi, y = rng.normal(size=(n, p)), rng.normal(size=n)
    stacks = []
    for stick in (0.01, 0.0):
        settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent", stick_speed=stick)
        law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
        assert isinstance(law, BankLaw)
        learner = law.learner
        assert learner is not None
        flt = learner.filter
        flt.restart(np.zeros(n), np.array([0.5, 0.0]))  # joint 2 at rest for 50 ms: H²[stuck] ≈ 0.09
        for _ in range(50):
            flt.step(np.zeros(n), np.array([0.5, 0.0]), 1e-3, np.zeros(n), np.zeros(n))
        assert flt.sliding.tolist() == ([True, False] if stick else [True, True])
        flt.phi, flt.y = phi, y
        learner.offer()
        stacks.append(law.bank.stacks[0])
    masked, plain = stacks
    first = Stack.empty(p).absorb(phi[:1], y[:1])
    scale = float(np.linalg.norm(phi.T @ phi))
    np.testing.assert_allclose(masked.phi.T @ masked.phi, first.phi.T @ first.phi, rtol=0.0, atol=1e-14 * scale)
    np.testing.assert_allclose(plain.phi.T @ plain.phi, phi.T @ phi, rtol=0.0, atol=1e-14 * scale)
