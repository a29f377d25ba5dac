"""identify() end to end on logs the tests record themselves, with what a real recorder does to them: position and
velocity noise, a velocity that lags, samples read twice, stamps that jitter; two payloads; and a bank from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.identification import JointLog, identify, write_log
from piecewise_adaptive.reference import Fourier
from piecewise_adaptive.validation import prediction_error, stacked_regressor, validation_motion
from tests.helpers import arm_urdf

PERIOD = 1e-3  # [s] the recorder's tick
NOISE_Q, NOISE_V, NOISE_TAU = 1e-4, 1e-3, 0.02  # [rad], [rad/s], [N·m]: the sensors, a torque sensor's
LAG = 5  # [ticks] the logged velocity trails the motion by 5 ms
PAYLOADS = {"empty": None, "part": (1.5, [0.02, 0.0, 0.05])}


def own_arm(friction: bool = True) -> pa.Robot:
    text = arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)).replace(
        "</joint>", '<dynamics damping="0.3" friction="0.4"/></joint>')
    return pa.Robot.from_urdf_text(text, name="own4", friction=friction)


def true_robot(arm: pa.Robot, mode: str) -> pa.Robot:
    payload = PAYLOADS[mode]
    return arm if payload is None else arm.with_payload(payload[0], payload[1])


def recorded(robot: pa.Robot, duration: float, seed: int, *, repeats: float = 0.05, ramp: bool = False) -> JointLog:
    """What a 1 kHz recorder writes of ``robot`` following an exciting motion exactly: τ its inverse dynamics
    (friction included), then noise on q, v, τ, v late by ``LAG`` ticks, ``repeats`` of the samples read twice (q,
    v repeated, t advancing), stamps jittering by up to half a tick."""
    rng = np.random.default_rng(seed)
    reference = Fourier.within_limits(robot, base_frequency=0.1, harmonics=5, fraction=0.7, seed=seed)
    n = round(duration / PERIOD) + 1
    t = np.arange(n) * PERIOD
    q, v, a = reference.evaluate_many(t)
    if ramp:  # the first joint turns one way only: q̇ 0.15 ± 0.03 rad/s, never reversing
        q[:, 0], v[:, 0], a[:, 0] = 0.15 * t + 0.05 * np.sin(0.6 * t), 0.15 + 0.03 * np.cos(0.6 * t), \
            -0.018 * np.sin(0.6 * t)
    tau = np.array([robot.regressor(q[k], v[k], a[k]) @ robot.parameters() for k in range(n)])
    v_late = np.concatenate([np.repeat(v[:1], LAG, axis=0), v[:-LAG]])
    q_log = q + NOISE_Q * rng.standard_normal(q.shape)
    v_log = v_late + NOISE_V * rng.standard_normal(v.shape)
    tau_log = tau + NOISE_TAU * rng.standard_normal(tau.shape)
    twice = np.flatnonzero(rng.random(n) < repeats)
    twice = twice[twice > 0]
    q_log[twice], v_log[twice] = q_log[twice - 1], v_log[twice - 1]  # the state read again: a new stamp
    stamps = t + rng.uniform(0.0, 0.5 * PERIOD, n)
    return JointLog(stamps, q_log, v_log, tau_log, tuple(robot.joint_names), source=f"simulated, seed {seed}")


def validation_error(identified: pa.Robot, truth: pa.Robot) -> float:
    w = stacked_regressor(truth, validation_motion(truth), 5.0, 500)
    return float(prediction_error(w, identified.parameters()[None], truth.parameters())[0])


@pytest.fixture(scope="module")
def arm() -> pa.Robot:
    return own_arm()


@pytest.fixture(scope="module")
def identified(arm: pa.Robot) -> dict[str, pa.identification.Identification]:
    return {mode: identify(arm, recorded(true_robot(arm, mode), 20.0, seed), mode=mode)
            for seed, mode in enumerate(PAYLOADS)}


@pytest.mark.slow
def test_each_mode_is_identified_to_a_percent_from_a_noisy_late_repeated_log(
        arm: pa.Robot, identified: dict[str, pa.identification.Identification]) -> None:
    """Floor of issue 31 (shortened: 20 s logs): each mode's identified θ predicts the torques of a motion it was not
    fitted on (the validation motion) within 1 % of the true model's; physically consistent; the hold-out of the log
    itself within a few times the torque noise over the signal; the tick grid and the late velocity found."""
    for mode, ident in identified.items():
        truth = true_robot(arm, mode)
        error = validation_error(ident.robot, truth)
        assert error <= 0.01, (mode, error)
        assert np.all(ident.smallest_eigenvalues() > 0.0)
        assert np.all(ident.theta[arm.layout.viscous] >= 0.0)
        assert np.all(ident.theta[arm.layout.coulomb] >= 0.0)
        assert ident.period == pytest.approx(PERIOD, rel=1e-4)
        assert ident.ticks.repeats > 0
        assert ident.velocity_lag == pytest.approx(LAG * PERIOD, abs=1.5 * PERIOD)  # measured 6 ms: one tick of
        # resolution, and the repeats hold v a tick longer
        assert ident.holdout.overall < 0.05, (mode, ident.holdout.overall)
        assert ident.prior_holdout.overall > 2.0 * ident.holdout.overall or mode == "empty"
        assert ident.mode == mode
        assert mode in ident.summary()
        assert "hold-out torque error" in ident.summary()


@pytest.mark.slow
def test_a_bank_from_the_logs_beats_a_cold_bank_on_every_first_visit(
        arm: pa.Robot, identified: dict[str, pa.identification.Identification], tmp_path: Path) -> None:
    """Floor of issue 31 (shortened): the bank warm-started from the identified modes tracks better than the default
    cold bank on the first visit of each mode, and the file keeps where each slot came from."""
    bank = pa.ModeBank.from_identification(identified)
    assert bank.mode_names == list(PAYLOADS)
    bank.save(tmp_path / "warm.bank")
    back = pa.ModeBank.load(tmp_path / "warm.bank", arm, list(PAYLOADS))
    assert back.provenance["part"]["source"] == "simulated, seed 1"
    assert back.provenance["part"]["holdout_error"] == identified["part"].holdout.overall
    modes = [pa.Mode("empty", arm), pa.Mode("part", true_robot(arm, "part"))]
    motion = validation_motion(arm)
    q0, v0, _ = motion.evaluate(0.0)
    sc = pa.Scenario(robot=arm, modes=modes, schedule=pa.PeriodicSchedule(["empty", "part"], 2.0),
                     reference=motion, q0=q0, v0=v0,
                     controller=pa.ControllerSettings(kind="mode_bank"),
                     simulation=pa.SimulationSettings(duration=4.0, control="sampled", control_rate=500.0))
    cold, warm = sc.run(), sc.run(bank=back)
    for c, w in zip(cold.visits(), warm.visits(), strict=True):
        assert w.rms_error < c.rms_error, (c.mode, c.rms_error, w.rms_error)


@pytest.mark.slow
def test_least_squares_and_the_options(arm: pa.Robot, tmp_path: Path) -> None:
    """Without the consistent fit, the base parameters by WLS (the undetermined part from the prior); without
    friction in the fit, a θ of the frictionless layout; a log given by its path; bad options refused by name."""
    truth = true_robot(arm, "empty")
    log = recorded(truth, 12.0, 7)
    ls = identify(arm, log, consistent=False, offsets=False)
    assert ls.method == "least squares"
    assert ls.offsets is None
    assert validation_error(ls.robot, truth) <= 0.02
    write_log(log, tmp_path / "log.npz")
    plain = identify(own_arm(friction=False), tmp_path / "log.npz", friction=False, holdout=0.25)
    assert plain.robot.layout.viscous is None
    assert plain.theta.size == own_arm(friction=False).n_parameters
    assert plain.source.endswith("log.npz")
    for bad in ({"holdout": 1.0}, {"holdout": True}, {"prior_weight": 0.0}, {"prior_weight": float("nan")}):
        with pytest.raises(pa.ConfigError):
            identify(arm, log, **bad)  # type: ignore[arg-type]
    with pytest.raises(pa.ConfigError, match="prior"):
        identify(arm, log, prior=np.zeros(3))
    with pytest.raises(pa.LogError, match="velocity"):
        identify(arm, log, velocity="guessed")  # type: ignore[arg-type]


@pytest.mark.slow
def test_a_joint_that_never_reverses_keeps_its_friction_and_offset_from_the_model(arm: pa.Robot) -> None:
    """Found by an independent check: a joint that turns one way only makes its Coulomb friction and its torque
    offset one column (sign q̇ = 1 throughout), which the data cannot split; they went to ±1.8e9 N·m, predicting
    the log as well and any other motion 1e10 % off. The scalars' prior (the model's value, as wide as the value
    that alone explains the joint's torque) holds the split: the identified model predicts the validation motion,
    which reverses, within a few percent, and the pair stays within the torques' scale."""
    truth = true_robot(arm, "empty")
    ident = identify(arm, recorded(truth, 12.0, 3, ramp=True))
    lay = arm.layout
    assert lay.coulomb is not None
    torque_scale = float(np.abs(ident.holdout.tau).max())
    assert abs(ident.theta[lay.coulomb][0]) < torque_scale
    assert ident.offsets is not None
    assert abs(ident.offsets[0]) < torque_scale
    error = validation_error(ident.robot, truth)
    assert error < 0.05, error
