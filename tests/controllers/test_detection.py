"""Detection on its own: fed the exact power balance of a switching arm, the detector finds each switch within
100 ms, never chatters, obeys a hint, and its settings are checked."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.controllers.detection import RESOLUTION, Detection, Detector, auto_names
from piecewise_adaptive.controllers.momentum import MomentumRegressor


def _rate(plant: pa.Robot, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    return np.concatenate([x[6:], plant.forward_dynamics_unchecked(x[:6], x[6:], u)])


def _switching_run(
    detector: Detector, estimates: np.ndarray, truth: list[pa.Robot], switches: list[float], duration: float,
    noise: float = 0.0, hint: list[str | None] | None = None, learnt: list[bool] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, true mode, detected mode): the arm (ABA of the true mode) under a torque held for 1 ms at a time,
    computed torque with mode 0's model on a sinusoid; ``noise`` [N·m] on the torque the detector is told."""
    arm = detector.robot
    reference = pa.Sinusoid(arm.nv, amplitude=0.4, frequency=0.6, offset=[0.0, -1.2, 1.5, -1.9, -1.5, 0.0])
    rng = np.random.default_rng(1)
    q, v, _ = reference.evaluate(0.0)
    learnt = [True] * len(truth) if learnt is None else learnt  # a bank learnt in an earlier shift
    detector.restart(q, v, 0, estimates, learnt=learnt)
    ts, true, used = [], [], []
    h, sub = 1e-3, 2
    for k in range(1, round(duration / h) + 1):
        t = k * h
        mode = int(np.searchsorted(switches, t - h / 2)) % 2
        qd, vd, _ = reference.evaluate(t - h)
        u = truth[0].inverse_dynamics(q, v, 100.0 * (qd - q) + 20.0 * (vd - v))  # computed torque, mode 0's model
        plant = truth[mode]
        for _ in range(sub):  # RK4 substeps of the plant under the held torque
            x = np.concatenate([q, v])
            k1 = _rate(plant, x, u)
            k2 = _rate(plant, x + h / sub / 2 * k1, u)
            k3 = _rate(plant, x + h / sub / 2 * k2, u)
            k4 = _rate(plant, x + h / sub * k3, u)
            x = x + h / sub / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            q, v = x[:6], x[6:]
        ts.append(t)
        true.append(mode)
        told = u + rng.normal(0.0, noise, arm.nv)
        used.append(detector.observe(q, v, h, told, estimates, None if hint is None else hint[mode]))
    return np.array(ts), np.array(true), np.array(used)


@pytest.fixture(scope="module")
def plants() -> list[pa.Robot]:
    arm = pa.Robot.from_example("ur5")
    return [arm, arm.with_payload(3.0, [0.0, 0.0, 0.12])]


@pytest.fixture(scope="module")
def modes(plants: list[pa.Robot]) -> np.ndarray:
    return np.array([p.parameters() for p in plants])


def _delays(t: np.ndarray, true: np.ndarray, used: np.ndarray, switches: list[float]) -> list[float]:
    out = []
    for s in switches:
        after = (t > s + 1e-9) & (used == true)
        out.append(float(t[np.flatnonzero(after)[0]] - s))
    return out


@pytest.mark.slow
@pytest.mark.mutation
def test_each_switch_is_found_within_100_ms_and_only_once(modes: np.ndarray, plants: list[pa.Robot]) -> None:
    arm = pa.Robot.from_example("ur5")
    detector = Detector(arm, Detection(enabled=True), ["empty", "carrying"])
    estimates = modes * np.array([[1.002], [0.998]])  # estimates a little off, as after a few visits
    switches = [1.0, 2.0, 3.0]
    t, true, used = _switching_run(detector, estimates, plants, switches, 3.5)
    delays = _delays(t, true, used, switches)
    # measured: 13, 5 and 14 ms (the filter's 5 ms time constant, then the hysteresis; 60, 26 and 47 ms with the
    # earlier 25 ms one); the floor is 100 ms, the bound 2× the slowest
    assert max(delays) <= 0.03
    assert np.count_nonzero(np.diff(used)) == len(switches)  # one decision per switch: no chatter


@pytest.mark.slow
@pytest.mark.parametrize("new_from", ["prior", "closest"])
def test_a_mode_whose_first_visit_was_shorter_than_learn_time_is_found_again(
        modes: np.ndarray, plants: list[pa.Robot], new_from: str) -> None:
    """The carrying mode's first visit lasts 1 s, half of ``learn_time`` (2 s): on its return it is tested by what
    it learnt, whatever ``new_from`` says of modes never used, and found as fast as a learnt one. (It was left out of
    every test once used but not learnt, so each later visit ran in the empty mode: the latency benchmark's 2 s
    visits, whose first one was found 0.1 s late, showed it on the UR5 and the Panda.)"""
    arm = pa.Robot.from_example("ur5")
    detector = Detector(arm, Detection(enabled=True, new_from=new_from), ["empty", "carrying"])  # type: ignore[arg-type]
    estimates = modes * np.array([[1.002], [0.998]])
    switches = [1.0, 2.0, 3.0]
    t, true, used = _switching_run(detector, estimates, plants, switches, 3.5, learnt=[True, False])
    assert 0.0 < detector.used_for[1] < 2.0 + 0.5  # (its first visit and the return's 0.5 s: never learnt before it)
    delays = _delays(t, true, used, switches)
    # measured: 2 (prior) or 100 ms (closest: the first visit found as a new payload, after novelty_dwell), 68 and
    # 2 ms (leaving a mode still being learnt waits for the other to explain the motion: 68 ms); the return was never
    # found before (the run stayed empty from 3 s). Bounds: 30 ms for the return, 2× the slowest for the others
    assert delays[2] <= 0.03
    assert max(delays) <= 0.2
    assert np.count_nonzero(np.diff(used)) == len(switches)


@pytest.mark.slow
@pytest.mark.mutation
def test_noise_causes_no_false_switch_where_a_naive_rule_chatters() -> None:
    """Two modes 0.2 kg apart and 5 N·m of noise per joint and sample on the torque the detector is told: with the
    hysteresis, the noise-floor margin and the dwell, no switch in 3 s; without them (the smallest index wins at
    every sample) the same run switched 50 times (measured), so the test can tell."""
    arm = pa.Robot.from_example("ur5")
    plants = [arm, arm.with_payload(0.2, [0.0, 0.0, 0.12])]
    modes = np.array([p.parameters() for p in plants])
    counts = []
    for settings in (Detection(enabled=True), Detection(enabled=True, hysteresis=0.0, margin=0.0, dwell=0.0)):
        _, true, used = _switching_run(Detector(arm, settings, ["empty", "part"]), modes, plants, [], 3.0, noise=5.0)
        assert np.all(true == 0)
        counts.append(int(np.count_nonzero(np.diff(used))))
    assert counts[0] == 0
    assert counts[1] > 10


@pytest.mark.slow
@pytest.mark.mutation
def test_a_hint_restricts_the_candidates(modes: np.ndarray, plants: list[pa.Robot]) -> None:
    arm = pa.Robot.from_example("ur5")
    settings = Detection(enabled=True, hints={"open": ["empty"], "closed": ["carrying"]})
    detector = Detector(arm, settings, ["empty", "carrying"])
    wrong = modes[::-1].copy()  # the estimates swapped: only the hint keeps the right slot
    _, true, used = _switching_run(detector, wrong, plants, [1.0], 2.0, hint=["open", "closed"])
    assert np.array_equal(used, true)
    with pytest.raises(pa.UnknownNameError, match="hint"):
        detector.observe(*_state(arm), 1e-3, np.zeros(6), wrong, "half-open")


def _state(arm: pa.Robot) -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(arm.nv), np.zeros(arm.nv)


def test_the_loops_refuse_detection_where_it_cannot_work(tmp_path: Path) -> None:
    import dataclasses  # noqa: PLC0415

    sc = pa.load_scenario("ur5_payload_cycle").replace(duration=0.2)
    detecting = dataclasses.replace(sc.controller, detection=Detection(enabled=True))
    with pytest.raises(pa.ConfigError, match="sampled"):  # continuous time: no held torque to detect from
        dataclasses.replace(sc, controller=detecting).run()
    for kind in ("computed_torque", "nominal", "passivity_nominal"):  # (a nominal law built, then its step said
        with pytest.raises(pa.ConfigError, match="one estimate per mode"):  # it was told its mode)
            dataclasses.replace(sc, controller=dataclasses.replace(detecting, kind=kind)).build_controller()
    told = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names)
    q, v, _ = sc.reference.evaluate(0.0)
    with pytest.raises(pa.ConfigError, match="detection"):
        told.step(0.0, q, v)  # no mode, and no detection
    loop = pa.RealtimeController(dataclasses.replace(sc, controller=detecting).build_controller(), sc.reference,
                                 sc.mode_names)
    loop.step(0.0, q, v)  # the first mode by default
    assert loop.mode == "empty"
    assert loop.indices is not None
    with pytest.raises(pa.UnknownNameError, match="hint"):
        loop.step(0.001, q, v, hint="closed")


@pytest.mark.slow
@pytest.mark.mutation
def test_a_run_keeps_the_mode_used_and_its_file_too(tmp_path: Path) -> None:
    import dataclasses  # noqa: PLC0415

    sc = pa.load_scenario("ur5_payload_cycle").replace(duration=8.5)
    sim = dataclasses.replace(sc.simulation, control="sampled", control_rate=1000.0)
    # detection compares models: with the gradient law's first-visit model (8 % off) the empty mode's residual
    # floor hides a 3 kg part; concurrent learning's (0.2 %) does not
    detecting = dataclasses.replace(sc.controller, learning="concurrent", detection=Detection(enabled=True))
    result = dataclasses.replace(sc, controller=detecting, simulation=sim).run()
    assert result.mode[-1] == 1
    assert result.mode_used[-1] == 1  # the payload found
    switch = int(np.flatnonzero(np.diff(result.mode))[0]) + 1
    assert result.mode_used[switch] == 0  # not at once: the residual needs a few filter time constants
    visits = result.visits()
    assert visits[1].detection_delay == pytest.approx(visits[1].wrong_time)
    assert 0.0 < visits[1].detection_delay < 0.2
    result.save(tmp_path / "run.npz")
    back = pa.Result.load(tmp_path / "run.npz")
    assert np.array_equal(back.mode_used, result.mode_used)
    table = str(visits)
    assert "delay" in table.splitlines()[0]
    assert f"{visits[1].detection_delay:.3f}" in table.splitlines()[3]
    # the plots show the mode used as a second strip above the true one: one band per stretch of mode_used
    from matplotlib.figure import Figure  # noqa: PLC0415

    from piecewise_adaptive.plotting.axes import shade_modes  # noqa: PLC0415

    told, detected = Figure().subplots(), Figure().subplots()
    shade_modes(told, dataclasses.replace(result, mode_used=result.mode.copy()))
    shade_modes(detected, result)
    stretches = np.count_nonzero(np.diff(result.mode_used)) + 1
    assert len(detected.collections) == len(told.collections) + stretches


def test_a_hint_acts_from_the_first_samples_and_needs_detection() -> None:
    """Found by the independent check: a hint that ruled the mode in use out waited for the filters to fill (75
    samples); it now switches at once. A hint to a controller that does not detect is refused as such."""
    import dataclasses  # noqa: PLC0415

    sc = pa.load_scenario("ur5_payload_cycle")
    settings = Detection(enabled=True, hints={"open": ["empty"], "closed": ["carrying"]})
    loop = pa.RealtimeController(dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, detection=settings)).build_controller(), sc.reference, sc.mode_names)
    q, v, _ = sc.reference.evaluate(0.0)
    loop.step(0.0, q, v)
    loop.step(0.001, q, v, hint="closed")
    assert loop.mode == "carrying"
    told = pa.RealtimeController(sc.build_controller(), sc.reference, sc.mode_names)
    with pytest.raises(pa.ConfigError, match="does not detect"):
        told.step(0.0, q, v, "empty", hint="closed")


def test_the_scenario_file_takes_every_detection_key(tmp_path: Path) -> None:
    """Found by the independent check: learn_time, novelty and novelty_dwell were documented but refused."""
    data = {"robot": {"example": "two_link"}, "modes": [{"name": "a"}, {"name": "b"}],
            "schedule": {"kind": "periodic", "sequence": ["a", "b"], "period": 1.0},
            "reference": {"kind": "sinusoid", "amplitude": [0.2, 0.2], "frequency": [0.5, 0.5]},
            "detection": {"enabled": True, "learn_time": 1.0, "novelty": 5.0, "novelty_dwell": 0.2,
                          "hints": {"closed": ["b"]}, "give_hint": True},
            "simulation": {"duration": 0.5, "control": "sampled"}}
    detection = pa.Scenario.from_dict(data, tmp_path).controller.detection
    assert (detection.learn_time, detection.novelty, detection.novelty_dwell) == (1.0, 5.0, 0.2)
    assert detection.hints == {"closed": ("b",)}
    data["detection"] = {"enabled": True, "learn_tme": 1.0}
    with pytest.raises(pa.ScenarioError, match="learn_time"):  # the valid keys are listed
        pa.Scenario.from_dict(data, tmp_path)


@pytest.mark.slow
def test_an_own_arm_with_three_payloads_finds_every_switch_without_chatter() -> None:
    """The independent check's 5-joint arm (benchmarks/detection_own_arm): the first version chattered 8 times in
    2.3 s, never used the third mode and corrupted a slot to 59 %. Measured now: 5 switches for 5, delays 100 and
    100 ms for the two payloads never seen (novelty_dwell), then 1, 47 and 8 ms (6–113 ms with the detection filter's
    earlier 40 1/s), every slot within 0.17 % validation error (told: 0.17 % at worst); bounds: no extra switch,
    150 ms for a new payload, 2× the slowest after, 0.5 %."""
    root = Path(__file__).resolve().parents[2] / "benchmarks" / "detection_own_arm"
    sc = pa.load_scenario(root / "arm5.toml")
    result = sc.run()
    assert np.count_nonzero(np.diff(result.mode_used)) == np.count_nonzero(np.diff(result.mode))
    visits = result.visits()
    assert max(v.detection_delay for v in visits[1:3]) <= 0.15
    assert max(v.detection_delay for v in visits[3:]) <= 0.1
    assert max(v.prediction_error for v in pa.validation_errors(result, sc.robot)) <= 0.005


@pytest.mark.slow
@pytest.mark.mutation
def test_with_no_better_mode_and_no_new_one_the_best_is_trusted_again(modes: np.ndarray) -> None:
    """A 1.5 kg payload that neither learnt mode (empty, 3 kg) explains, and no mode left unused: the detector uses
    the better of the two and, after ``novelty_dwell`` without a better one, takes its level as the floor and
    trusts it again (it adapts). Before, it stayed distrusted for good: measured trusts at 2.5 s, False."""
    arm = pa.Robot.from_example("ur5")
    detector = Detector(arm, Detection(enabled=True), ["empty", "carrying"])
    _, _, used = _switching_run(detector, modes, [arm, arm.with_payload(1.5, [0.0, 0.0, 0.12])], [1.0], 2.5)
    assert detector.trusts
    assert np.count_nonzero(np.diff(used)) <= 1  # no chatter between the two wrong models


@pytest.mark.slow
@pytest.mark.mutation
def test_exact_models_do_not_take_a_spare_mode_after_a_switch(modes: np.ndarray, plants: list[pa.Robot]) -> None:
    """Two exact models and a spare mode never used: after each switch the filters forget the old mode at 100 1/s,
    and against an exact model's floor that outlasted novelty_dwell, so the spare was taken up for a payload that
    was not there, and then used up for a real one (the unseen-payload study lost its payload that way once
    concurrent learning got its models to 0.02 %). An index still falling that fast no longer counts as
    unexplained: measured, the spare is never used (before: taken up after the first switch)."""
    arm = plants[0]
    spare = arm.with_payload(1.5, [0.04, 0.02, 0.06]).parameters()
    detector = Detector(arm, Detection(enabled=True), ["empty", "carrying", "spare"])
    restart = detector.restart

    def restart_learnt(*args: object, **kwargs: object) -> None:  # the floors a long shift gives exact models
        restart(*args, **kwargs)  # type: ignore[arg-type]
        for mode in (0, 1):
            detector._set_floor(mode, 1e-11)

    detector.restart = restart_learnt  # type: ignore[method-assign]
    switches = [1.0, 2.0, 3.0]
    t, true, used = _switching_run(detector, np.vstack([modes, spare]), plants, switches, 4.0,
                                   learnt=[True, True, False])
    assert not np.any(used == 2)
    assert max(_delays(t, true, used, switches)) <= 0.03


def test_no_floor_is_below_the_resolution() -> None:
    """However well a model has predicted, its floor stays at RESOLUTION or above, so that a steady residual a few
    times a near-exact model's (2e-7 on the UR5 cycle) is not taken for a new payload."""
    arm = pa.Robot.from_example("ur5")
    detector = Detector(arm, Detection(enabled=True), ["empty", "carrying"])
    detector._set_floor(0, 1e-11)
    detector._set_floor(1, 3e-5)
    assert detector.floors.tolist() == [RESOLUTION, 3e-5]


def test_one_modes_reference_is_the_arrays_entry(plants: list[pa.Robot]) -> None:
    """What a mode's index is judged against, by the per-sample shortcut and by the array rule: +inf while no mode
    has a floor, then a mode's own floor, or the noise floor (the smallest floor) for a mode without one."""
    detector = Detector(plants[0], Detection(enabled=True), ["empty", "carrying", "tool"])
    modes = np.arange(3)
    for floors, expected in [([np.nan, np.nan, np.nan], [np.inf] * 3), ([np.nan, 0.5, np.nan], [0.5, 0.5, 0.5]),
                             ([np.nan, 0.5, 2.0], [0.5, 0.5, 2.0]), ([2.0, 0.5, 3.0], [2.0, 0.5, 3.0])]:
        detector.floors = np.array(floors)
        assert [detector._reference_of(m) for m in modes] == expected
        assert detector._reference(modes, detector.noise).tolist() == expected


def test_the_hint_a_simulated_gripper_gives_is_the_first_that_allows_the_mode() -> None:
    settings = Detection(enabled=True, hints={"open": ["empty"], "closed": ["part", "tool"], "any": ["tool"]})
    assert [settings.hint_of(m) for m in ("empty", "part", "tool", "spare")] == ["open", "closed", "closed", None]


def test_a_created_slot_takes_its_sources_filters_and_leaves_snapshots_alone(plants: list[pa.Robot]) -> None:
    """Taking up a created slot for a new payload: its filters (momentum, β, their filtered values, the index and
    its memory) start from the source mode's, every other mode's are kept, the hint it was taken under is recorded,
    and a snapshot taken before still holds the old arrays (they are replaced, never changed in place)."""
    detector = Detector(plants[0], Detection(enabled=True, new_slots=2), ["empty", "carrying", "auto-1", "auto-2"])
    names = ("p_last", "beta_last", "w_p", "w_beta", "memory", "index")
    rng = np.random.default_rng(9)
    for name in names:
        setattr(detector, name, rng.normal(size=getattr(detector, name).shape))
    before = {name: getattr(detector, name).copy() for name in names}
    saved = detector.snapshot()
    detector._create(3, 1, "closed")
    for name in names:
        after = getattr(detector, name)
        np.testing.assert_array_equal(after[3], before[name][1])
        np.testing.assert_array_equal(after[:3], before[name][:3])
    assert detector.created_under == (None, None, None, "closed")
    detector.restore(saved)
    for name in names:
        np.testing.assert_array_equal(getattr(detector, name), before[name])
    assert detector.created_under == (None,) * 4


def _three_joint_detector() -> tuple[Detector, np.ndarray]:
    """A 3-joint arm of our own with three declared modes and two created slots, and each mode's exact estimate
    (the created slots carry the empty arm's until they are taken up); the hint "unseen" declares no mode."""
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    payloads = [arm, arm.with_payload(1.0, [0.0, 0.0, 0.05]), arm.with_payload(0.5, [0.03, 0.0, 0.08])]
    settings = Detection(enabled=True, new_slots=2,
                         hints={"open": ["empty"], "closed": ["part", "tool"], "unseen": []})
    detector = Detector(arm, settings, ["empty", "part", "tool", *auto_names(2)])
    estimates = np.array([p.parameters() for p in payloads] + [arm.parameters()] * 2)
    return detector, estimates


def _assert_clean(detector: Detector, used_for: list[float]) -> None:
    """Every filter empty, no floor, no switch yet, nothing unexplained, no slot created, no new payload."""
    for name in ("w_p", "w_beta", "w_u", "memory", "index"):
        assert not np.any(getattr(detector, name)), name
    assert np.all(np.isnan(detector.floors))
    assert (detector.power, detector.since, detector.age, detector.unexplained) == (0.0, math.inf, 0.0, 0.0)
    assert (detector.alone, detector.closest, detector.new_payload) == (False, -1, False)
    assert detector.created_under == (None,) * 5
    assert detector.used_for.tolist() == used_for


def test_a_new_detector_and_a_restarted_one_start_clean() -> None:
    """A detector not started yet uses the first mode; a restart forgets everything a run left (filters, floors,
    times, the created slots' hints, the closest mode) and starts at the given mode with the modes said learnt in
    use for learn_time, and each mode's momentum from its own estimate."""
    detector, estimates = _three_joint_detector()
    assert (detector.started, detector.mode) == (False, 0)
    _assert_clean(detector, [0.0] * 5)
    q, v = np.array([0.2, -0.5, 0.8]), np.array([0.3, -0.2, 0.1])
    detector.restart(q, v, 0, estimates)
    for step in range(30):  # a run under the "closed" hint: every filter fills
        detector.observe(q + 0.001 * step * v, v, 1e-3, np.array([5.0, -20.0, 3.0]), estimates, "closed")
    detector._create(3, 1, "closed")
    detector.used_for[3] = 0.2
    detector._set_floor(1, 1e-3)
    detector.unexplained, detector.closest, detector.new_payload, detector.alone = 0.05, 1, True, True
    assert detector.power > 0.0
    assert detector.age > 0.0
    assert np.isfinite(detector.since)
    changed = estimates.copy()
    changed[2] *= 1.05  # the tool's estimate moved: its model must carry the new one
    q1, v1 = np.array([-0.4, 0.6, -1.0]), np.array([-0.5, 0.4, 0.9])
    detector.restart(q1, v1, 2, changed, learnt=[True, False, True, False, False])
    assert (detector.started, detector.mode) == (True, 2)
    _assert_clean(detector, [2.0, 0.0, 2.0, 0.0, 0.0])  # learn_time 2 s for the learnt ones
    arm = detector.robot
    expected = np.array([arm.with_parameters(theta).mass_matrix(q1) @ v1 for theta in changed])
    # measured: 2.2e-16 N·m·s apart (the same CRBA, its upper triangle mirrored); 1e-12 leaves 4000×, and a model
    # that kept the old estimate would be 5 % (about 1e-2) off
    np.testing.assert_allclose(detector.p_last, expected, rtol=0.0, atol=1e-12)


def test_a_hint_allows_its_modes_and_the_created_slots_taken_up_under_it() -> None:
    """No hint: every mode. A hint: its declared modes, every created slot not taken up yet (a new payload may come
    under any hint) and the created slots taken up under it, not those taken up under another; as integer indices,
    even where nothing is left (they index the per-mode arrays)."""
    detector, estimates = _three_joint_detector()
    detector.restart(np.zeros(3), np.zeros(3), 0, estimates)

    def allowed(hint: str | None) -> list[int]:
        out = detector.modes_allowed(hint, 5)
        assert out.dtype == np.int64
        indices: list[int] = out.tolist()
        return indices

    hints = ("open", "closed", "unseen")
    assert allowed(None) == [0, 1, 2, 3, 4]
    assert [allowed(h) for h in hints] == [[0, 3, 4], [1, 2, 3, 4], [3, 4]]
    detector._create(3, 1, "closed")  # auto-1 taken up for a payload under "closed"
    detector.used_for[3] = 0.2
    assert [allowed(h) for h in hints] == [[0, 4], [1, 2, 3, 4], [4]]
    detector._create(4, 0, "open")  # auto-2 under "open": none is left for "unseen"
    detector.used_for[4] = 0.1
    assert [allowed(h) for h in hints] == [[0, 4], [1, 2, 3], []]
    assert allowed(None) == [0, 1, 2, 3, 4]


def test_every_mode_is_judged_from_one_regressor_evaluation_per_step(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every mode's p and β come from the regressors (Y_p, Y_ℓ) at the step's state, evaluated once per step however
    many modes there are, and not at all where the caller passes them (the learner's filter has them); an estimate
    that changed counts at once. A snapshot restored replays the same steps exactly."""
    calls: list[int] = []
    original = MomentumRegressor.at

    def counting(self: MomentumRegressor, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        calls.append(1)
        return original(self, q, v)

    monkeypatch.setattr(MomentumRegressor, "at", counting)
    detector, estimates = _three_joint_detector()
    q, v = np.array([0.1, -0.6, 0.9]), np.array([0.4, 0.2, -0.3])
    detector.restart(q, v, 0, estimates)
    calls.clear()

    def run(theta: np.ndarray, steps: int, given: bool = False) -> None:
        for step in range(steps):
            at = (q + 0.001 * step * v, v)
            pieces = original(detector.regressor, *at) if given else None
            detector.observe(*at, 1e-3, np.array([4.0, -18.0, 2.5]), theta, None, pieces)

    run(estimates, 5)
    assert len(calls) == 5  # five modes, one evaluation per step
    run(estimates, 5, given=True)
    assert len(calls) == 5
    changed = estimates.copy()
    changed[0] *= 1.01  # the mode in use adapted: its p is the new estimate's
    saved = detector.snapshot()
    run(changed, 5)
    momentum, _ = original(detector.regressor, q + 0.004 * v, v)
    np.testing.assert_allclose(detector.p_last[0], momentum @ changed[0], rtol=1e-14, atol=0.0)
    first = detector.snapshot()
    detector.restore(saved)
    run(changed, 5)
    replayed, kept = cast("tuple[Any, ...]", detector.snapshot()), cast("tuple[Any, ...]", first)
    for a, b in zip(replayed, kept, strict=True):  # every field, the created slots' hints too
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("joints", "modes"), [(3, 5), (4, 3), (5, 5)])
def test_two_modes_with_the_same_model_get_the_same_bits(joints: int, modes: int) -> None:
    """A declared twin (the first mode's payload again, as the last mode) gets the same p, β and index to the last bit
    as the mode it copies, so that a tie between them goes to the first in mode order whatever the BLAS kernel (a BLAS
    product rounded the first and last rows apart at 4 and 5 joints with 3 or 5 modes under Haswell's kernel)."""
    arm = pa.Robot.from_urdf_text(arm_urdf(joints), name=f"own{joints}")
    estimates = np.array([arm.with_payload(0.3 * i, [0.0, 0.0, 0.05]).parameters() for i in range(modes)])
    estimates[-1] = estimates[0]
    detector = Detector(arm, Detection(enabled=True), [f"m{i}" for i in range(modes)])
    rng = np.random.default_rng(8)
    q, v = rng.uniform(-1.0, 1.0, joints), rng.uniform(-1.0, 1.0, joints)
    detector.restart(q, v, 0, estimates, learnt=[True] * modes)
    for _ in range(20):
        q, v = q + 1e-3 * v, rng.uniform(-2.0, 2.0, joints)
        detector.observe(q, v, 1e-3, rng.uniform(-20.0, 20.0, joints), estimates)
        for name in ("p_last", "beta_last", "index"):
            values = getattr(detector, name)
            np.testing.assert_array_equal(values[-1], values[0])


def test_a_hint_takes_created_slots_only_as_new_payloads() -> None:
    """When a hint rules out the mode in use, a created slot not taken up is no candidate (its index is a copy, not a
    model): a declared mode the hint allows is taken. A hint that allows only such slots takes one up as a new
    payload (filters copied, the hint recorded, from the closest learnt mode); one that allows none keeps the mode.
    (It jumped into auto-1 under "closed" without taking it up, and neither "closed" nor "open" allowed it after.)"""
    detector, estimates = _three_joint_detector()
    arm = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints")
    q, v = np.array([0.2, -0.5, 0.8]), np.zeros(3)
    torque = arm.inverse_dynamics(q, v, np.zeros(3))  # the empty arm held still: the gripper closed, nothing lifted
    detector.restart(q, v, 0, estimates, learnt=[True, False, False, False, False])
    mode = detector.observe(q, v, 1e-3, torque, estimates, hint="closed")
    assert mode in (1, 2)  # part or tool
    assert not detector.new_payload
    assert detector.created_under == (None,) * 5
    assert detector.observe(q, v, 1e-3, torque, estimates, hint="open") == 0  # back to the learnt empty arm
    assert detector.observe(q, v, 1e-3, torque, estimates, hint="unseen") == 3  # only created slots: auto-1 taken up
    assert detector.new_payload
    assert (detector.closest, detector.created_under) == (0, (None, None, None, "unseen", None))
    assert detector.observe(q, v, 1e-3, torque, estimates, hint="unseen") == 3  # taken up: a candidate under "unseen"
    assert not detector.new_payload
    assert detector.modes_allowed("closed", 5).tolist() == [1, 2, 4]  # and not under another hint

    detector, estimates = _three_joint_detector()
    detector.restart(q, v, 0, estimates, learnt=[True, False, False, False, False])
    detector._create(3, 0, "open")
    detector._create(4, 0, "closed")
    detector.used_for[3:] = 0.1
    assert detector.observe(q, v, 1e-3, torque, estimates, hint="unseen") == 0  # no slot left for it: kept
    assert not detector.new_payload


def test_a_snapshot_restored_twice_gives_the_same_state_twice() -> None:
    """A failed step restores the snapshot taken before it; a loop may fail twice from the same one. The times in
    use, which observe adds to in place, came back advanced the second time ([0.5, 0] instead of [0, 0])."""
    detector, estimates = _three_joint_detector()
    q, v = np.array([0.2, -0.5, 0.8]), np.zeros(3)
    detector.restart(q, v, 0, estimates)
    saved = detector.snapshot()
    torque = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints").inverse_dynamics(q, v, np.zeros(3))
    for _ in range(2):
        detector.restore(saved)
        assert detector.used_for.tolist() == [0.0] * 5
        for _ in range(4):
            detector.observe(q, v, 0.125, torque, estimates)
        assert detector.used_for.tolist() == [0.5, 0.0, 0.0, 0.0, 0.0]


def test_a_created_slot_of_no_known_hint_is_a_candidate_under_every_hint() -> None:
    """A bank file of format 3 keeps the created slots found, not the hints they were found under (format 4 keeps
    them: tests/controllers/test_bank_law.py); a slot loaded so (learnt, hint unknown), like one taken up without a
    hint, is allowed under every hint. (Found by an independent check:
    after a reload a hint that lists no declared mode allowed nothing, and the 3 kg it was for ran as empty.)"""
    detector, estimates = _three_joint_detector()
    q, v = np.array([0.2, -0.5, 0.8]), np.zeros(3)
    torque = pa.Robot.from_urdf_text(arm_urdf(3), name="three_joints").inverse_dynamics(q, v, np.zeros(3))
    detector.restart(q, v, 0, estimates, learnt=[True, False, False, True, False])  # auto-1 from a saved bank
    assert [detector.modes_allowed(h, 5).tolist() for h in ("open", "closed", "unseen")] == [[0, 3, 4], [1, 2, 3, 4],
                                                                                        [3, 4]]
    assert detector.observe(q, v, 1e-3, torque, estimates, hint="unseen") == 3  # the learnt slot, not a new one
    assert not detector.new_payload
    detector._create(4, 0, "closed")
    detector.used_for[4] = 0.1
    assert detector.modes_allowed("unseen", 5).tolist() == [3]  # one taken up under another hint is that hint's


def test_a_hint_to_a_detecting_controller_without_hints_says_so() -> None:
    import dataclasses  # noqa: PLC0415

    sc = pa.load_scenario("ur5_payload_cycle")
    loop = pa.RealtimeController(dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, detection=Detection(enabled=True))).build_controller(), sc.reference, sc.mode_names)
    q, v, _ = sc.reference.evaluate(0.0)
    loop.step(0.0, q, v)
    with pytest.raises(pa.UnknownNameError, match=r"^unknown detection hint 'closed'; valid choices: none$"):
        loop.step(0.001, q, v, hint="closed")  # (the list of choices ended empty: "valid choices: ")
