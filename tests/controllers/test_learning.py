"""Composite and concurrent learning: the filtered power balance is exact, V keeps its balance with the learning
terms, only the active slot (and its stack) moves, a failed step undoes the learning state, the settings."""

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
from piecewise_adaptive.controllers.learning import Learner, Learning
from piecewise_adaptive.energy import energy_regressor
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


# (integrator or loop, measured max |φθ* − y| / max |y| over the run): the bound is 10× it (float round-off
# accumulates with the number of steps; rk45's integrals carry its error tolerance), far below what a real
# error gives (the wrist's mass 1 % off: 4.3e-3)
IDENTITY = [("rk45", 2.4e-9), ("rk4", 2.8e-11), ("sampled", 6.4e-14)]


@pytest.mark.slow
@pytest.mark.mutation
@pytest.mark.parametrize(("loop", "measured"), IDENTITY)
def test_the_filtered_power_balance_holds_exactly_along_a_run(loop: str, measured: float) -> None:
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
        residual.append(abs(learner.phi @ theta[law.mode] - learner.y))
        wrong.append(abs(learner.phi @ heavier[law.mode] - learner.y))
        size.append(abs(learner.y))

    _watch(ctrl, theta, record)
    _run(sc, ctrl)
    scale = max(size)
    assert scale > 1.0  # [W]: the arm really moved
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
# composite term with its sign flipped is off by 1.78 (the test below)
BALANCE_CASES = [("mode_bank", "composite", 9.1e-6), ("mode_bank", "concurrent", 7.9e-5),
                 ("slotine_li_bank", "concurrent", 9.7e-5), ("computed_torque", "concurrent", 7.9e-5),
                 ("slotine_li", "composite", 5.3e-6)]  # the single-estimate laws too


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
    with pytest.raises(pa.ConfigError, match="stack_size"):
        pa.ControllerSettings(learning="concurrent", stack_size=2.5)  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match="nominal"):
        pa.ControllerSettings(kind="nominal", learning="composite")
    assert Learning().method == "gradient"


def test_the_scenario_file_takes_the_learning_keys(tmp_path: Path) -> None:
    data = {"robot": {"example": "two_link"}, "modes": [{"name": "a"}],
            "schedule": {"kind": "periodic", "sequence": ["a"], "period": 1.0},
            "reference": {"kind": "sinusoid", "amplitude": [0.2, 0.2], "frequency": [0.5, 0.5]},
            "controller": {"kind": "slotine_li_bank", "learning": "concurrent", "filter_bandwidth": 20.0,
                           "prediction_rate": 3.0, "stack_size": 40, "stack_rate": 2.0},
            "simulation": {"duration": 0.5}}
    built = pa.Scenario.from_dict(data, tmp_path)
    ctrl = built.build_controller()
    assert isinstance(ctrl, BankLaw)
    assert ctrl.learner is not None
    assert ctrl.learning == Learning("concurrent", 20.0, 3.0, 40, 2.0)
    assert ctrl.n_state == built.robot.n_parameters + 1  # θ̂ and the work integral (no friction columns)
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
    the directions' transient looked like a new payload to a detecting law). Measured on a 10 s UR5 visit: ε at
    1e-4 λ_max for 11 reloads, then 8.6e-7, 8.2e-9, 8.1e-11, and 2.5e-11 to 7.6e-11 to the end; bound 1.5e-10 (2×)."""
    sc = shortened("ur5_payload_cycle", period=10.0, duration=10.0, learning="concurrent")
    ctrl = sc.build_controller()
    assert isinstance(ctrl, BankLaw)
    learner = ctrl.learner
    assert learner is not None
    seen: list[tuple[float, float]] = []  # (ε, λ_max) after each reload
    load = learner._load_stack

    def loaded(roots, z):  # type: ignore[no-untyped-def]
        load(roots, z)
        stack = learner.bank.stacks[learner.slot]
        if stack.rows:
            half, _ = roots(z)
            top = float(np.linalg.eigvalsh(half @ (stack.phi.T @ stack.phi) @ half).max())
            seen.append((float(learner.ridges[learner.slot]), top))

    learner._load_stack = loaded  # type: ignore[method-assign]
    _run(sc, ctrl)
    ridges = np.array([r for r, _ in seen])
    assert ridges[0] / seen[0][1] == pytest.approx(1e-4)  # a stack too small to tell its noise: the fixed ridge
    assert np.all(ridges[1:] >= 0.01 * ridges[:-1] * (1.0 - 1e-12))  # eased down, 100× per reload at most
    assert ridges[-1] / seen[-1][1] < 1.5e-10  # the noise of clean data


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


def _d_optimal(stack: Stack, phi: np.ndarray, y: float, scale: np.ndarray, size: int) -> Stack:
    """What the stack should become when (φ, y) is offered, by brute force: the candidate is normalised so that its
    row scaled by the parameters' magnitudes is a unit vector; on the scaled rows, log det(Σ r_kᵀr_k + 10⁻⁶ I) is
    computed for the stack as it is, with the candidate added (a stack not full) or swapped for each row in turn
    (a full one), and the best change is kept if it raises det by at least 5 %."""
    norm = float(np.linalg.norm(phi * scale))
    if norm == 0.0:
        return stack
    row, value = phi / norm, y / norm

    def logdet(rows: np.ndarray) -> float:
        scaled = rows * scale
        return float(np.linalg.slogdet(scaled.T @ scaled + 1e-6 * np.eye(scale.size))[1])

    before = logdet(stack.phi)
    if stack.rows < size:
        if logdet(np.vstack([stack.phi, row])) - before < np.log(1.05):
            return stack
        return Stack(np.vstack([stack.phi, row]), np.append(stack.y, value))
    changes = []
    for k in range(stack.rows):
        rows = stack.phi.copy()
        rows[k] = row
        changes.append(logdet(rows) - before)
    k = int(np.argmax(changes))
    if changes[k] < np.log(1.05):
        return stack
    rows, values = stack.phi.copy(), stack.y.copy()
    rows[k], values[k] = row, value
    return Stack(rows, values)


def test_the_stack_keeps_the_rows_that_keep_it_best_conditioned() -> None:
    """Each offer of a filtered pair to a slot's stack of 4 rows against the D-optimal rule computed by brute force
    (``_d_optimal``): 60 candidates with scaled norms from 0.02 to 50 (φ of the parameters' own magnitudes, many
    near an earlier one, and φ = 0, which is no row and no warning), the stack filled, then swapped into. The stack
    never holds more than 4 rows and every decision is the brute force's (rows equal to 1e-12: the normalised
    rows are O(1) in the scaled space)."""
    robot = pa.Robot.from_urdf_text(arm_urdf(2), name="two")
    modes = {"empty": robot, "part": robot.with_payload(1.0, [0.0, 0.0, 0.05])}
    settings = pa.ControllerSettings(kind="mode_bank", learning="concurrent", stack_size=4)
    law = pa.make_controller(robot=robot, modes=modes, settings=settings).law
    assert isinstance(law, BankLaw)
    learner = law.learner
    assert learner is not None
    p = robot.n_parameters
    scale = learner._scale
    assert scale.max() / scale.min() > 100.0  # magnitudes of kinds apart: the scaling matters
    learner.slot = 0
    rng = np.random.default_rng(21)
    outcomes = {"added": 0, "swapped": 0, "kept": 0}
    small = 0
    previous = rng.normal(size=p) / scale
    for i in range(60):
        if i == 3:
            phi = np.zeros(p)
        elif i % 3 == 2:
            phi = previous * (1.0 + 0.01 * rng.normal(size=p))  # much like the last one
        else:
            phi = rng.normal(size=p) / scale * 10.0 ** rng.uniform(-2.0, 1.0)
        previous = phi
        norm = float(np.linalg.norm(phi * scale))
        small += 0.0 < norm < 1.0
        learner.filter.phi, learner.filter.y = phi, float(rng.normal())
        stack = law.bank.stacks[0]
        expected = _d_optimal(stack, phi, learner.filter.y, scale, 4)
        learner._offer()
        got = law.bank.stacks[0]
        assert got.rows <= 4
        assert got.rows == expected.rows, i
        np.testing.assert_allclose(got.phi, expected.phi, rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(got.y, expected.y, rtol=1e-12, atol=0.0)
        if got is stack:
            outcomes["kept"] += 1
        else:
            outcomes["added" if got.rows > stack.rows else "swapped"] += 1
    # measured: 4 added, 5 swaps, 51 offers kept out, 15 candidates of scaled norm below 1: every branch is taken
    assert outcomes["added"] == 4
    assert outcomes["swapped"] >= 3
    assert outcomes["kept"] >= 3
    assert small >= 5  # candidates of scaled norm below 1 were offered too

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
    ridge is its own and is not eased down from slot 0's; A_w is G^-½ U diag(λ/(λ+ε)) Uᵀ G^-½ with that ε."""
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
        assert learner.slot == slot
        stack = law.bank.stacks[slot]
        half, inverse = law.metric_roots(z[:p])
        lam, u = np.linalg.eigh(half @ (stack.phi.T @ stack.phi) @ half)
        tops.append(float(lam.max()))
        ridge = float(learner.ridges[slot])
        lam = np.maximum(lam, 0.0)
        back = inverse @ u
        expected = (back * (lam / (lam + ridge))) @ back.T
        np.testing.assert_allclose(learner.a_matrix, expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
        if slot == 0:
            assert learner.ridges[0] == pytest.approx(1e-4 * tops[0], rel=1e-12)
            assert learner.ridges[1] == 0.0  # not loaded yet
    # measured λ_max 8.1e4 and 686 (slot 0, 1); slot 1's ridge 6.9e-10 = 1e-12 λ_max (clean rows: no noise), bound
    # 1e-11 λ_max (10×); eased down from slot 0's it would be at least 1e-2 · 8.08 = 0.081
    assert learner.ridges[0] == pytest.approx(1e-4 * tops[0], rel=1e-12)  # kept through slot 1's load
    assert 0.0 < learner.ridges[1] <= 1e-11 * tops[1]


def test_the_stack_is_reloaded_once_five_filter_time_constants_have_passed() -> None:
    """While the stack changes, A_w is recomputed when the time since the last load reaches _RELOAD / a = 0.5 s
    (a = 10 1/s): with steps of 1/64 s (sums exact in binary) the reloads fall on steps 32, 64, ... after the
    restart, the first offer (step 7, 0.109 s >= 1/a) having made the stack stale."""
    robot, _, law, learner = _concurrent_bank(2)
    h = 1.0 / 64.0
    reference = pa.Sinusoid(2, amplitude=0.5, frequency=[0.7, 1.1])
    q, v, _ = reference.evaluate(0.0)
    z = law.begin_segment(0)
    law.restart(q, v, z)
    reloads: list[int] = []
    load = learner._load_stack

    def loaded(roots, z):  # type: ignore[no-untyped-def]
        reloads.append(step)
        load(roots, z)

    learner._load_stack = loaded  # type: ignore[method-assign]
    for step in range(1, 101):
        q, v, a = reference.evaluate(step * h)
        tau = robot.inverse_dynamics(q, v, a)
        law.observe(q, v, z, h, (float(v @ tau) * h, None))
        assert learner.loaded == h * (step - (reloads[-1] if reloads else 0))  # exact: multiples of 2^-6
    assert law.bank.stacks[0].rows >= 3  # offers were taken: the stack kept changing
    assert reloads == [32, 64, 96]


def test_a_continuous_loop_carries_the_friction_integrals_and_the_filter_uses_them() -> None:
    """An arm with friction columns: z's tail is the work [J] and ∫q̇², ∫|q̇| per joint (1 + 2n entries), their rates
    q̇ᵀu, q̇², |q̇| exactly. At a constant velocity the integrals are exact in closed form (work = ΔE + (b q̇² + c|q̇|)t),
    so fed as a continuous loop's tail they make φθ* = y to round-off; θ* without its friction misses by the friction
    power. Measured: 4.2e-15 of |y| = 3.4 W (bound ~100 eps, 2.5e-14) against 0.39 without friction (bound 0.2)."""
    own = pa.Robot.from_urdf_text(arm_urdf(2), name="own2", friction=True)
    theta = own.parameters()
    lay = own.layout
    theta[lay.viscous], theta[lay.coulomb] = [0.3, 0.5], [0.2, 0.4]
    arm = own.with_parameters(theta)
    settings = pa.ControllerSettings(kind="mode_bank", learning="composite", consistency="none")
    law = pa.make_controller(robot=arm, modes={"a": arm}, settings=settings).law
    assert isinstance(law, BankLaw)
    learner = law.learner
    assert learner is not None
    p, n = arm.n_parameters, arm.nv
    assert (learner.tail, law.n_state) == (1 + 2 * n, p + 1 + 2 * n)
    q0, v = np.array([0.2, -0.4]), np.array([0.7, -1.1])
    tau = np.array([1.5, -2.0])
    np.testing.assert_array_equal(learner.tail_rate(v, tau), np.concatenate([[v @ tau], v * v, np.abs(v)]))
    z = law.begin_segment(0)
    law.restart(q0, v, z)
    e0 = energy_regressor(arm, q0, v) @ theta
    loss = float(theta[lay.viscous] @ (v * v) + theta[lay.coulomb] @ np.abs(v))  # [W]
    frictionless = theta.copy()
    frictionless[lay.viscous], frictionless[lay.coulomb] = 0.0, 0.0
    h = 1.0 / 64.0
    for step in range(1, 33):
        t = step * h
        q = q0 + v * t
        z[p:] = np.concatenate([[energy_regressor(arm, q, v) @ theta - e0 + loss * t], v * v * t, np.abs(v) * t])
        law.observe(q, v, z, h)
    scale = abs(learner.y)
    assert scale > 1.0  # [W]
    assert abs(learner.phi @ theta - learner.y) <= 2.5e-14 * scale  # ~100 eps
    assert abs(learner.phi @ frictionless - learner.y) >= 0.2 * scale
