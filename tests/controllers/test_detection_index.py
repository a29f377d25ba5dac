"""Detector.observe: the momentum residuals, their filters and the performance index, checked against independent
computations."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import RESOLUTION, Detection, Detector

#: a dyadic step [s]: its sums are exact, so that ages, times in use and dwells meet their thresholds exactly
H = 1.0 / 256.0
#: a step too short to move any filter: exp(−λ·TINY) rounds to 1, so every index stays the same to the last bit and
#: the decision is taken again at exactly the indices of the step before
TINY = 1e-20
#: where the arm is held at rest: joint 1 is vertical (no gravity torque), joints 2 and 3 carry the links
Q = np.array([0.3, 0.5, -0.4])
REST = np.zeros(3)
#: at rest the filters (keep = e^-1, forget = e^-0.5 at H) repeat to the last bit after 80 steps (measured); 120
STEADY = 120
COM = [0.0, 0.0, 0.05]


@pytest.fixture(scope="module")
def arm() -> pa.Robot:
    """Our own 3-joint arm with viscous and Coulomb friction in its model."""
    robot = pa.Robot.from_urdf_text(arm_urdf(3), name="own3", friction=True)
    theta = robot.parameters()
    assert robot.layout.viscous is not None
    assert robot.layout.coulomb is not None
    theta[robot.layout.viscous], theta[robot.layout.coulomb] = [0.4, 0.3, 0.2], [0.9, 0.6, 0.5]
    return robot.with_parameters(theta)


def _carrying(arm: pa.Robot, mass: float) -> pa.Robot:
    return arm.with_payload(mass, COM) if mass else arm


def _thetas(arm: pa.Robot, masses: list[float]) -> np.ndarray:
    return np.array([_carrying(arm, m).parameters() for m in masses])


def _holding(arm: pa.Robot, mass: float) -> np.ndarray:
    """The torque that holds the arm carrying ``mass`` [kg] at rest at Q (gravity only: no friction at rest)."""
    r = _carrying(arm, mass)
    out: np.ndarray = pin.computeGeneralizedGravity(r.model, r.data, Q).copy()
    return out


def _momentum(r: pa.Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """p = D(q) q̇, D from Pinocchio's CRBA (its upper triangle, mirrored)."""
    upper = pin.crba(r.model, r.data, q)
    out: np.ndarray = (np.triu(upper) + np.triu(upper, 1).T) @ v
    return out


def _beta(r: pa.Robot, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """β = g(q) + F_v q̇ − C(q, q̇)ᵀq̇, the docstring's momentum balance without its Coulomb term, from Pinocchio."""
    g = pin.computeGeneralizedGravity(r.model, r.data, q).copy()
    c = pin.computeCoriolisMatrix(r.model, r.data, q, v).copy()
    out: np.ndarray = g + r.model.damping * v - c.T @ v
    return out


def _mean_sign(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The mean of sign(q̇) over a step in which q̇ goes linearly from a to b, by where it crosses zero."""
    out = np.sign(a + b)  # no crossing (or one end at rest): the sign of the other end
    cross = a * b < 0.0
    t0 = a[cross] / (a[cross] - b[cross])  # the fraction of the step before the crossing
    out[cross] = np.sign(a[cross]) * t0 + np.sign(b[cross]) * (1.0 - t0)
    return out


def _at_rest(arm: pa.Robot, masses: list[float], held: float, *, mode: int = 0, learnt: list[bool] | None = None,
             steps: int = STEADY, **settings: object) -> tuple[Detector, np.ndarray]:
    """A detector whose modes carry the payloads ``masses`` [kg], after ``steps`` of H at rest under the torque that
    holds ``held`` kg, pinned to ``mode`` by a hint that allows it alone (its indices steady to the last bit)."""
    names = [f"m{i}" for i in range(len(masses))]
    det = Detector(arm, Detection(enabled=True, bandwidth=256.0, forgetting=128.0,
                                  hints={"pin": [names[mode]]}, **settings), names)  # type: ignore[arg-type]
    thetas = _thetas(arm, masses)
    det.restart(Q, REST, mode, thetas, learnt=[True] * len(masses) if learnt is None else learnt)
    u = _holding(arm, held)
    for _ in range(steps):
        assert det.observe(Q, REST, H, u, thetas, "pin") == mode
    return det, thetas


def _again(det: Detector, thetas: np.ndarray, held: np.ndarray, **changes: object) -> int:
    """The decision taken again at the same indices (a TINY step), under the settings changed by ``changes``."""
    det.settings = dataclasses.replace(det.settings, **changes)  # type: ignore[arg-type]
    before = det.index.copy()
    mode = det.observe(Q, REST, TINY, held, thetas)
    np.testing.assert_array_equal(det.index, before)  # the premise: the same indices to the last bit
    return mode


# ---------------------------------------------------------------------------------------------- the index itself
def test_the_index_is_the_filtered_momentum_balance_of_each_model(arm: pa.Robot) -> None:
    """Step by step on random states, every filter and the index equal the docstring's formulas computed here from
    Pinocchio: Δp/h, the trapezoid on β (viscous friction), F_c times the mean sign of a q̇ linear over the step, the
    torque, each averaged with exp(−bandwidth·h); the power and the memory averaged with exp(−forgetting·h);
    J = α e² + β m. The first step has no torque (the power is exactly 0, only the 1e-12 guard keeps e finite), one
    joint stops for a step, and the velocities are random: most steps reverse some joint."""
    settings = Detection(enabled=True, alpha=0.7, beta=1.3)
    thetas = _thetas(arm, [0.0, 1.0])
    models = [arm.with_parameters(t) for t in thetas]
    det = Detector(arm, settings, ["empty", "part"])
    rng = np.random.default_rng(3)
    h = 1e-3
    q, v = rng.uniform(-1.0, 1.0, 3), np.zeros(3)  # the loop starts at rest
    det.restart(q, v, 0, thetas, learnt=[True, True])
    p_last = np.array([_momentum(m, q, v) for m in models])
    b_last = np.array([_beta(m, q, v) for m in models])
    w_p, w_b, w_u, power, memory = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(3), 0.0, np.zeros(2)
    v_last = v
    keep, forget = math.exp(-settings.bandwidth * h), math.exp(-settings.forgetting * h)
    worst = 0.0
    for k in range(12):
        v = rng.uniform(-2.0, 2.0, 3)
        if k == 5:
            v[1] = 0.0
        q = q + h * v
        u = np.zeros(3) if k == 0 else rng.uniform(-30.0, 30.0, 3)
        det.observe(q, v, h, u, thetas)
        p = np.array([_momentum(m, q, v) for m in models])
        b = np.array([_beta(m, q, v) for m in models])
        w_p = keep * w_p + (1.0 - keep) * (p - p_last) / h
        coulomb = np.array([m.model.friction for m in models]) * _mean_sign(v_last, v)
        w_b = keep * w_b + (1.0 - keep) * ((b + b_last) / 2.0 + coulomb)
        w_u = keep * w_u + (1.0 - keep) * u
        p_last, b_last, v_last = p, b, v
        residual = w_p + w_b - w_u
        power = forget * power + (1.0 - forget) * float(w_u @ w_u)
        e2 = np.sum(residual**2, axis=1) / (power + 1e-12)
        memory = forget * memory + (1.0 - forget) * e2
        index = settings.alpha * e2 + settings.beta * memory
        for got, expected in ((det.p_last, p), (det.beta_last, b), (det.w_p, w_p), (det.w_beta, w_b),
                              (det.w_u, w_u), (det.memory, memory), (det.index, index),
                              (np.array([det.power]), np.array([power]))):
            scale = max(float(np.max(np.abs(expected))), 1e-300)  # the torque's average is 0 after the first step
            worst = max(worst, float(np.max(np.abs(got - expected))) / scale)
    # measured: 4e-12 of each array's largest entry, the regressors' Ḋ q̇ by a central difference (about 1e-11 of
    # Y_ℓ, momentum.DELTA; 4e-16 with Pinocchio's Coriolis matrix per model); 1e-9 leaves 250x for another BLAS's
    # order, and a wrong term, sign or factor is off by 1e-3 or more
    assert worst < 1e-9


def test_the_true_models_residual_vanishes_on_a_simulated_arm(arm: pa.Robot) -> None:
    """An independent check of the balance itself: the arm (ABA, with friction) under a torque held over each
    1 ms step, integrated with RK4; the true model's index stays at the trapezoid rule's level, a 1 kg payload's
    is far above it. Viscous friction only: a Coulomb term that flips within a step (from rest, or at a reversal)
    is beyond the trapezoid rule (measured: an index of 2.7e-3 that takes 0.09 s to fall below 1e-6)."""
    theta = arm.parameters()
    assert arm.layout.coulomb is not None
    theta[arm.layout.coulomb] = 0.0
    plant = arm.with_parameters(theta)
    thetas = _thetas(plant, [0.0, 1.0])
    det = Detector(plant, Detection(enabled=True), ["empty", "part"])
    h, sub = 1e-3, 4
    q, v = Q.copy(), np.zeros(3)
    det.restart(q, v, 0, thetas, learnt=[True, True])
    worst_true, best_wrong = 0.0, math.inf

    def rate(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([x[3:], plant.forward_dynamics_unchecked(x[:3], x[3:], u)])

    for k in range(1, 151):
        t = (k - 1) * h
        qd = Q + 0.4 * np.sin(3.0 * t + np.arange(3))
        u = _holding(plant, 0.0) + 60.0 * (qd - q) - 8.0 * v  # PD plus the true gravity: the arm moves and turns
        x = np.concatenate([q, v])
        for _ in range(sub):
            k1 = rate(x, u)
            k2 = rate(x + h / sub / 2 * k1, u)
            k3 = rate(x + h / sub / 2 * k2, u)
            k4 = rate(x + h / sub * k3, u)
            x = x + h / sub / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, v = x[:3], x[3:]
        det.observe(q, v, h, u, thetas)
        if k > 20:  # the filters filled (5 time constants of the 200 1/s one)
            worst_true = max(worst_true, float(det.index[0]))
            best_wrong = min(best_wrong, float(det.index[1]))
    # measured: the true model's index at most 5.0e-11 (the trapezoid rule on β over 1 ms), the 1 kg payload's at
    # least 0.44; bounds at 2x and 1/2 of those
    assert worst_true < 1e-10
    assert best_wrong > 0.22


def test_at_rest_the_filters_are_exponential_averages_of_the_held_torque(arm: pa.Robot) -> None:
    """At rest under a constant torque: after k steps each average is (1 − e^(−bandwidth·h·k)) of its input (here
    bandwidth·h = 1), the momentum's stays exactly 0, and the power is the forgetting filter of ‖avg u‖²."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.0, steps=0)
    u = _holding(arm, 1.0)
    g = np.array([_holding(arm, 0.0), u])
    power, forget = 0.0, math.exp(-0.5)
    worst = 0.0
    for k in range(1, 9):
        det.observe(Q, REST, H, u, thetas, "pin")
        fill = 1.0 - math.exp(-k)
        power = forget * power + (1.0 - forget) * fill**2 * float(u @ u)
        assert not np.any(det.w_p)
        for got, expected in ((det.w_u, fill * u), (det.w_beta, fill * g), (np.array([det.power]), np.array([power]))):
            worst = max(worst, float(np.max(np.abs(got - expected))) / float(np.max(np.abs(expected))))
    # measured: 1.9e-16 (rounding); 1e-12 leaves 5000x, and a factor wrong anywhere is 1e-2 or more
    assert worst < 1e-12


# ---------------------------------------------------------------------------------- filling, floors, explaining
def test_the_filters_fill_for_exactly_one_bandwidth_and_one_forgetting_time(arm: pa.Robot) -> None:
    """Nothing is decided while the age is below 1/bandwidth + 1/forgetting (3 steps of H here): the mode being
    learnt keeps its slot although the held payload's mode predicts better. At the third step the age is the
    filling time exactly and the mode, in use for exactly ``learn_time``, is learnt: it gets its floor (its own
    index), no other mode does."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.0, steps=0, learnt=[False, False], learn_time=3 * H)
    u = _holding(arm, 1.0)
    for _ in range(2):
        assert det.observe(Q, REST, H, u, thetas) == 0  # unpinned: mode 1 explains, but the filters are filling
        assert np.all(np.isnan(det.floors))
    assert det.observe(Q, REST, H, u, thetas) == 0  # mode 1 is no candidate (not learnt) and mode 0 is learnt now
    assert det.age == det.used_for[0] == 3 * H
    assert det.floors[0] == max(float(det.index[0]), RESOLUTION)
    assert math.isnan(det.floors[1])
    # a bank learnt before: the same, with both modes candidates from the start (no margin: mode 0's first floor,
    # its own index, is the noise floor)
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.0, steps=0, margin=0.0)
    for _ in range(2):
        assert det.observe(Q, REST, H, u, thetas) == 0
        assert np.all(np.isnan(det.floors))
    assert det.observe(Q, REST, H, u, thetas) == 1  # decided at the third step: the held payload's mode
    assert det.since == 0.0


def test_a_floor_is_its_modes_index_averaged_over_a_second(arm: pa.Robot) -> None:
    """A learnt mode's floor follows its index with exp(−h) (about a second) while the index is within
    ``novelty`` floors (boundary included), and is left alone beyond."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 0.8, novelty=2.0)
    u = _holding(arm, 0.8)
    current = float(det.index[0])
    assert current > 4 * RESOLUTION  # measured 0.089: a quarter of it is still a floor above the resolution
    det.floors = np.array([current / 2.0, np.nan])  # the index is novelty floors exactly: still followed
    det.observe(Q, REST, H, u, thetas, "pin")
    assert float(det.index[0]) == current  # steady
    slow = math.exp(-H)
    assert det.floors[0] == pytest.approx(slow * current / 2.0 + (1.0 - slow) * current, rel=1e-12)
    assert math.isnan(det.floors[1])
    det.floors = np.array([current / 4.0, np.nan])  # beyond novelty floors: distrusted, the floor stays
    det.observe(Q, REST, H, u, thetas, "pin")
    assert det.floors[0] == current / 4.0


def test_an_index_at_novelty_floors_explains_the_motion(arm: pa.Robot) -> None:
    """``explained`` includes its boundary: a candidate whose index is exactly ``novelty`` times its floor explains
    the motion, and the time unexplained does not grow."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.6, novelty=2.0)
    u = _holding(arm, 1.6)
    det.floors = np.array([RESOLUTION, float(det.index[1]) / 2.0])
    det.unexplained = 0.0
    _again(det, thetas, u)
    assert det.unexplained == 0.0


def test_time_unexplained_counts_only_for_a_learnt_mode_whose_index_is_not_falling(arm: pa.Robot) -> None:
    """Neither model explains a held 1.6 kg (their floors are the resolution). A mode being learnt resets the time
    unexplained; at ``used_for == learn_time`` exactly it is learnt and the time counts; a steady index (a step that
    moves no filter) is not settling, so it counts too. And at that boundary a learnt mode is left for a better one
    that does not explain either."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.6, learnt=[False, True], learn_time=10.0)
    u = _holding(arm, 1.6)
    det.floors = np.array([RESOLUTION, RESOLUTION])
    det.unexplained = 0.0
    assert _again(det, thetas, u) == 0  # being learnt: left only for a mode that explains
    assert det.unexplained == 0.0
    det.used_for[0] = 10.0  # + TINY: still 10.0 exactly
    assert _again(det, thetas, u) == 1  # learnt: the better mode is taken although it does not explain
    assert det.unexplained == TINY  # the steady index counted as unexplained for the TINY step
    det.unexplained = 0.0
    assert _again(det, thetas, u) == 1
    assert det.unexplained == TINY


# ------------------------------------------------------------------------------------------------- the switch rule
def test_a_better_mode_must_win_by_the_hysteresis_and_the_margin(arm: pa.Robot) -> None:
    """Mode 0 in use, its noise not measured yet (so no sequential test), mode 1 predicting 16 times better (a held
    0.8 kg between 0 and 1 kg). It is taken when it beats the one in use by the factor 1 − hysteresis (strictly) and
    by more than ``margin`` noise floors (strictly), and at least ``dwell`` after the last switch (boundary
    included)."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 0.8)
    u = _holding(arm, 0.8)
    used, best = float(det.index[0]), float(det.index[1])
    # measured 0.0885 and 0.00553 (1/16 of it, the squared distances 0.8² and 0.2²): an index in use below 1, for
    # which the hysteresis divided by it (instead of times it) would let mode 1 win where it must not
    assert best * 10 < used < 1.0
    saved, base = det.snapshot(), det.settings

    def again(floors: list[float], since: float = math.inf, **changes: object) -> int:
        det.restore(saved)
        det.floors, det.since, det.settings = np.array(floors), since, base
        det.test.measured = np.zeros(2)  # the index rule: the sequential test waits for a measured noise
        return _again(det, thetas, u, **changes)

    nan = math.nan  # no floor: mode 0's becomes its index, the noise floor; no margin then
    assert again([nan, nan], hysteresis=0.95, margin=0.0) == 0  # 1/16 is not below 0.05
    assert again([nan, nan], hysteresis=0.9, margin=0.0) == 1
    assert det.since == 0.0
    # exactly 1 − hysteresis times the index in use is not enough: held 0.55 kg, mode 1's index is 2/3 of mode 0's,
    # and among the hystereses next to 1/3 one gives that product to the last bit
    close, thetas_c = _at_rest(arm, [0.0, 1.0], 0.55)
    used_c, best_c = float(close.index[0]), float(close.index[1])
    up = down = 1.0 - best_c / used_c
    near = [up]
    for _ in range(16):
        up, down = float(np.nextafter(up, 1.0)), float(np.nextafter(down, 0.0))
        near += [up, down]
    exact = [hy for hy in near if (1.0 - hy) * used_c == best_c]
    assert exact
    close.floors, close.test.measured = np.array([nan, nan]), np.zeros(2)
    assert _again(close, thetas_c, _holding(arm, 0.55), hysteresis=exact[0], margin=0.0) == 0
    assert _again(close, thetas_c, _holding(arm, 0.55), hysteresis=exact[0] - 1e-9, margin=0.0) == 1
    # the gain must exceed margin noise floors: 3 floors of a third of the index in use are more than the gain (15/16
    # of it), less than the sum of the two indices (17/16)
    assert again([used / 3.0, used / 3.0]) == 0
    gain = float(det.index[0] - det.index[1])
    assert again([used, gain], margin=1.0) == 0  # a gain of exactly one noise floor is not enough
    assert again([used, gain / 2.0], margin=1.0) == 1
    # the dwell: since the last switch exactly ``dwell`` is enough
    assert again([nan, nan], since=base.dwell, margin=0.0) == 1
    assert again([nan, nan], since=0.04, margin=0.0) == 0  # the default dwell 0.05


def test_a_learnt_mode_whose_noise_is_measured_is_left_by_the_sequential_test_in_two_steps(arm: pa.Robot) -> None:
    """Mode 0 learnt and exact at rest, its noise measured (at the resolution: its residual is zero): the held torque
    of mode 1 gives mode 1 half the threshold at the first step (each step's ratio is capped there) and the switch at
    the second, evidence cleared; the same torque for a single step (a glitch) is forgotten at the next."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 0.0)
    assert det.test.ready(0)
    assert not det.test.evidence.any()
    u0, u1 = _holding(arm, 0.0), _holding(arm, 1.0)
    assert det.observe(Q, REST, H, u1, thetas) == 0
    np.testing.assert_array_equal(det.test.evidence[1], [det.settings.threshold / 2.0] * 2)  # both channels
    assert det.observe(Q, REST, H, u1, thetas) == 1
    assert det.since == 0.0
    assert not det.test.evidence.any()
    glitch, _ = _at_rest(arm, [0.0, 1.0], 0.0)
    assert glitch.observe(Q, REST, H, u1, thetas) == 0
    for _ in range(STEADY):
        assert glitch.observe(Q, REST, H, u0, thetas) == 0
    assert not glitch.test.evidence.any()


@pytest.mark.parametrize("new_from", ["prior", "closest"])
def test_a_declared_mode_never_used_is_a_candidate_of_the_test_by_its_prior(arm: pa.Robot, new_from: str) -> None:
    """Mode 1 never used, its prior the held payload's model: with new_from "prior" the sequential test takes it in
    two steps as a new payload (from its own prior: closest is the mode left); with "closest" its prior is only a
    placeholder and the test does not look at it (the novelty rule takes it after novelty_dwell)."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 0.0, learnt=[True, False], new_from=new_from)
    u1 = _holding(arm, 1.0)
    assert det.observe(Q, REST, H, u1, thetas) == 0
    if new_from == "closest":
        assert not det.test.evidence.any()
        assert det.observe(Q, REST, H, u1, thetas) == 0
        return
    assert det.observe(Q, REST, H, u1, thetas) == 1
    assert det.new_payload
    assert det.closest == 0


def test_a_mode_being_learnt_is_left_only_for_one_that_explains(arm: pa.Robot) -> None:
    """Mode 0 in use for less than ``learn_time``: the better mode 1 is taken only if its index is within
    ``novelty`` of its floor (boundary included), and never when it is not better by the hysteresis."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 0.8, learnt=[False, True], learn_time=10.0, novelty=2.0)
    u = _holding(arm, 0.8)
    best = float(det.index[1])
    saved, base = det.snapshot(), det.settings

    def again(floors: list[float], **changes: object) -> int:
        det.restore(saved)
        det.floors, det.settings = np.array(floors), base
        return _again(det, thetas, u, **changes)

    nan = math.nan
    assert again([nan, nan]) == 1  # no floor yet: everything explains the motion
    assert det.since == 0.0
    assert again([nan, best / 2.0]) == 1  # exactly novelty floors: explains
    assert again([nan, best / 20.0]) == 0  # ten times worse than its floor allows
    assert again([nan, nan], hysteresis=0.95) == 0  # explains, but not better by the hysteresis


def test_with_no_candidate_better_and_none_new_the_mode_in_use_sets_its_floor(arm: pa.Robot) -> None:
    """Mode 1 in use and the best of the two, neither explaining a held 1.6 kg, no mode left unused: once the time
    unexplained reaches ``novelty_dwell``, the index in use becomes its floor (that mode's only) and the time
    unexplained starts again from 0."""
    det, thetas = _at_rest(arm, [0.0, 1.0], 1.6, mode=1)
    u = _holding(arm, 1.6)
    det.floors = np.array([RESOLUTION, RESOLUTION])
    det.unexplained = det.settings.novelty_dwell
    assert _again(det, thetas, u) == 1
    assert det.floors[1] == float(det.index[1])
    assert det.floors[0] == RESOLUTION
    assert det.unexplained == 0.0


# --------------------------------------------------------------------------------------------------------- hints
def test_a_hint_that_rules_the_mode_out_takes_the_best_learnt_mode_it_allows(arm: pa.Robot) -> None:
    """Holding 2 kg (mode 2's payload), the hint "closed" allows modes 1 and 2: the best of the learnt ones among
    them at once (mode 1 when mode 2 is not learnt, else mode 2), the time since the switch and the time unexplained
    from 0. ``alone`` says whether the hint leaves a single mode."""
    masses, names = [0.0, 1.0, 2.0], ["empty", "part", "heavy"]
    thetas = _thetas(arm, masses)
    u = _holding(arm, 2.0)
    settings = Detection(enabled=True, hints={"open": ["empty"], "closed": ["part", "heavy"]})
    for learnt, expected in (([True, True, False], 1), ([True, True, True], 2)):
        det = Detector(arm, settings, names)
        det.restart(Q, REST, 0, thetas, learnt=learnt)
        det.unexplained = 0.5
        assert det.observe(Q, REST, H, u, thetas, "closed") == expected
        assert det.since == 0.0
        assert det.unexplained == 0.0
        assert det.alone is False
    det.observe(Q, REST, H, u, thetas, None)
    assert det.alone is False
    assert det.observe(Q, REST, H, u, thetas, "open") == 0
    assert det.alone is True


# -------------------------------------------------------------------------------------------- new payloads, slots
def test_a_new_payload_takes_the_created_slot_from_the_closest_mode(arm: pa.Robot) -> None:
    """Two learnt modes (0 and 1 kg) and one created slot: under a held 2 kg neither explains (their floors are the
    resolution). The better one (1 kg) is taken first; once the time unexplained reaches ``novelty_dwell``
    (boundary included) the slot is taken up under the hint in force, from the 1 kg mode: its filters are that
    mode's, the others keep theirs. ``new_payload`` says so at that step only."""
    names = ["empty", "part", "auto-1"]
    settings = Detection(enabled=True, new_slots=1, novelty_dwell=32 * H, bandwidth=256.0, forgetting=128.0,
                         hints={"closed": ["empty", "part"]})
    det = Detector(arm, settings, names)
    thetas = _thetas(arm, [0.0, 1.0, 1.0])
    det.restart(Q, REST, 0, thetas, learnt=[True, True, False])
    det.floors = np.array([RESOLUTION, RESOLUTION, np.nan])
    u = _holding(arm, 2.0)
    modes, unexplained, news = [], [], []
    for _ in range(80):
        modes.append(det.observe(Q, REST, H, u, thetas, "closed"))
        unexplained.append(det.unexplained)
        news.append(det.new_payload)
        if modes[-1] == 2:
            break
    assert modes[-1] == 2
    assert 1 in modes
    taken = len(modes) - 1
    assert unexplained[taken - 1] == settings.novelty_dwell - H  # taken at novelty_dwell exactly
    assert news == [False] * taken + [True]
    assert (det.since, det.unexplained, det.closest) == (0.0, 0.0, 1)
    assert det.created_under == (None, None, "closed")
    for name in ("p_last", "beta_last", "w_p", "w_beta", "memory", "index"):
        values = getattr(det, name)
        np.testing.assert_array_equal(values[2], values[1])
    assert not np.array_equal(det.w_beta[0], det.w_beta[1])
    assert det.index[0] != det.index[1]


def test_only_the_slots_in_use_or_used_follow_the_motion(arm: pa.Robot) -> None:
    """Declared modes (used or not) and created slots in use or used (even for less than a second) get their model's
    momentum and β at each step, computed here from Pinocchio; a created slot never used keeps the values it had at
    the restart. The loop restarts in a created slot: in use from the first step."""
    names = ["empty", "part", "auto-1", "auto-2", "auto-3"]
    masses = [0.0, 1.0, 0.5, 2.0, 1.5]
    det = Detector(arm, Detection(enabled=True, new_slots=3, learn_time=0.5), names)
    thetas = _thetas(arm, masses)
    models = [arm.with_parameters(t) for t in thetas]
    rng = np.random.default_rng(5)
    q0, v0 = rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
    det.restart(q0, v0, 4, thetas, learnt=[True, False, True, False, False])
    q, v = q0, v0
    for _ in range(3):
        q, v = q + 1e-3 * v, rng.uniform(-1.0, 1.0, 3)
        det.observe(q, v, 1e-3, rng.uniform(-5.0, 5.0, 3), thetas)
        for i, model in enumerate(models):
            at = (q0, v0) if i == 3 else (q, v)
            np.testing.assert_allclose(det.p_last[i], _momentum(model, *at), rtol=1e-12, atol=1e-12)
            # β through the regressors' central difference for Ḋ q̇: about 1e-11 of Y_ℓ (momentum.DELTA)
            np.testing.assert_allclose(det.beta_last[i], _beta(model, *at), rtol=1e-9, atol=1e-9)
