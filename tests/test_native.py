"""The compiled core against the pure-Python path: the same runs and steps to 1e-12, failures raised alike."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import piecewise_adaptive_core  # type: ignore[import-untyped]
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.errors import ConfigError, EstimateConsistencyError, PiecewiseAdaptiveError
from piecewise_adaptive.simulation import continuous as simulation_continuous
from piecewise_adaptive.simulation.integrators import DormandPrince
from tests.helpers import arm_urdf, bodies_with_spectra

pytestmark = pytest.mark.numerics  # every test here compares the compiled core with the Python path

KINDS = ["mode_bank", "computed_torque", "slotine_li_bank", "slotine_li"]


@pytest.fixture(autouse=True)
def _auto_core() -> Any:
    """These tests choose the core themselves (``native.using``): the environment's choice is not theirs (``make
    mutate`` runs the suite with PIECEWISE_ADAPTIVE_CORE=python, so that the Python path's mutants run)."""
    with native.using("auto"):
        yield


def test_the_compiled_core_is_built() -> None:
    """`make test` builds native/ into the venv: without it every comparison below would compare Python with itself."""
    assert native.available(), native.unavailable_reason()


def own(base: Path, kind: str, control: str, integrator: str = "rk4", friction: bool = False,
        simulation: dict[str, Any] | None = None, schedule: dict[str, Any] | None = None,
        **controller: Any) -> pa.Scenario:
    """A 4-joint arm of our own with two payloads; visits of 0.37 s (not whole steps nor samples), 1.2 s; gradient
    learning (what the compiled core runs) unless told otherwise."""
    (base / "own4.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)))
    return pa.Scenario.from_dict({
        "robot": {"urdf": "own4.urdf", "friction": friction},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.5, "com": [0.02, 0.0, 0.05]}]},
                  {"name": "tool", "payloads": [{"mass": 0.7, "com": [0.0, 0.04, 0.08],
                                                 "inertia": [0.002, 0.003, 0.001]}]}],
        "schedule": schedule or {"kind": "periodic", "sequence": ["empty", "part", "tool", "part"], "period": 0.37},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": kind, "learning": "gradient", "initial_estimate": {"source": "true", "scale": 0.7}}
        | controller,
        "simulation": {"duration": 1.2, "control": control, "control_rate": 500.0, "integrator": integrator,
                       "dt": 1e-3} | (simulation or {}),
    }, base)


def both(scenario: pa.Scenario) -> tuple[pa.Result, pa.Result]:
    with native.using("python"):
        python = scenario.run()
    with native.using("native"):
        compiled = scenario.run()
    return python, compiled


def assert_close(a: np.ndarray, b: np.ndarray, what: str, tol: float = 1e-12) -> None:
    """Equal to ``tol`` relative to the quantity's largest magnitude (measured: 1e-15–7e-13)."""
    scale = max(float(np.abs(a).max()), 1e-300)
    assert np.abs(a - b).max() <= tol * scale, f"{what}: {np.abs(a - b).max() / scale:.3g} relative"


def assert_same_run(python: pa.Result, compiled: pa.Result) -> None:
    assert python.t.shape == compiled.t.shape
    for what in ("q", "v", "tau", "theta_hat"):
        assert_close(getattr(python, what), getattr(compiled, what), what)
    assert_close(python.V, compiled.V, "V", 1e-10)  # its analysis is compiled too (Bregman, ½sᵀDs)
    assert np.array_equal(python.saturations, compiled.saturations)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("control", "integrator"), [("sampled", "rk4"), ("continuous", "rk4")])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_runs_agree_with_the_python_path(tmp_path: Path, kind: str, control: str, integrator: str) -> None:
    python, compiled = both(own(tmp_path, kind, control, integrator))
    assert_same_run(python, compiled)
    moved = np.abs(compiled.theta_hat[-1] - compiled.theta_hat[0]).max()
    assert moved > 1e-3  # the estimates did adapt: the comparison is of laws at work


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])  # (each law's family; the banks share it)
@pytest.mark.parametrize("learning", ["composite", "concurrent"])
@pytest.mark.slow
@pytest.mark.mutation
def test_continuous_runs_with_the_learner_agree_with_the_python_path(tmp_path: Path, kind: str, learning: str) -> None:
    """The continuous loop's right-hand side with the learner's terms and the filtered torque's rates compiled (the
    accepted steps' observe, the offers and the reloads in Python, on the core's exact pieces): the same run as
    Python's, whose pieces are a central difference (Φ 1.1e-11 apart, tests.loop.test_compiled_step.PHI), to 1e-11
    (measured 5e-14–1.0e-12: the run carries Φ's difference at a tenth; concurrent: 1e-9, a reload amplifies
    rounding as in the realtime step's tests; measured 2.5e-13–7.1e-12), with the estimate learning."""
    sc = own(tmp_path, kind, "continuous", learning=learning)
    with native.using("native"):
        assert native.learning_kernel_of(pa.make_controller(sc).law) is not None
    calls: list[bool] = []
    original = simulation_continuous.ClosedLoop.__call__

    class Counting:
        def __init__(self, kernel: Any) -> None:
            self.kernel = kernel

        def closed_loop_learning(self, *args: Any) -> bool:
            calls.append(self.kernel.closed_loop_learning(*args))
            return calls[-1]

    def spy(self: Any, t: float, x: np.ndarray) -> np.ndarray:
        if not isinstance(self._learning, Counting):
            assert self._learning is not None
            self._learning = Counting(self._learning)
        return original(self, t, x)

    python, _ = both(sc)
    simulation_continuous.ClosedLoop.__call__ = spy  # type: ignore[method-assign]
    try:
        with native.using("native"):
            compiled = sc.run()
    finally:
        simulation_continuous.ClosedLoop.__call__ = original  # type: ignore[method-assign]
    assert len(calls) > 1000
    assert all(calls)  # every right-hand side was compiled, with the learner
    tol = 1e-9 if learning == "concurrent" else 1e-11
    for what in ("q", "v", "tau", "theta_hat"):
        assert_close(getattr(python, what), getattr(compiled, what), what, tol)
    assert np.abs(compiled.theta_hat[-1] - compiled.theta_hat[0]).max() > 1e-3


NUDGES = (1e-15, -1e-15, 2e-15, -2e-15)  # relative moves of γ: one or two ulp of γ, either way


@pytest.mark.numerics
@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.slow
@pytest.mark.mutation
def test_rk45_runs_agree(tmp_path: Path, kind: str) -> None:
    """Error control amplifies rounding (a step accepted or rejected by a hair changes the step sequence), so the
    compiled run is compared with how far the Python path itself moves under rounding: the largest move over four
    nudges of γ by one or two ulp. One nudge is one draw of that spread and may be small (measured: 2.2e-12 for
    one, 1.5e-11 for another, Slotine–Li θ̂); the compiled run is another draw (measured 1.64× the largest of the
    four on the Zen/Haswell kernel, 0.03× on Sandybridge; computed torque 0.42× and 0.92×). Bound: 4× the largest,
    and 1e-10 whatever the spread (fixed steps and the sampled loop: 1e-12, above)."""
    sc = own(tmp_path, kind, "continuous", "rk45")
    python, compiled = both(sc)
    nudged = []
    with native.using("python"):
        for nudge in NUDGES:
            nudged.append(dataclasses.replace(sc, controller=dataclasses.replace(
                sc.controller, gamma=float(sc.controller.gamma) * (1.0 + nudge))).run())  # type: ignore[arg-type]
    for what in ("q", "tau", "theta_hat"):
        a, b = getattr(python, what), getattr(compiled, what)
        scale = float(np.abs(a).max())
        sensitivity = max(float(np.abs(a - getattr(c, what)).max()) for c in nudged) / scale
        assert 0.0 < sensitivity < 1e-10
        assert float(np.abs(a - b).max()) / scale <= min(max(4.0 * sensitivity, 1e-12), 1e-10), what


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_the_modifications_and_friction_agree(tmp_path: Path, kind: str) -> None:
    """σ-modification, dead zone, a bound that binds (an armature that rises to 5.5e-3 kg·m² with computed torque,
    held at 2e-3), friction columns."""
    sc = own(tmp_path, kind, "sampled", friction=True, sigma=0.2, dead_zone=1e-4,
             bounds={"joint2.armature": [0.0, 0.002]})
    python, compiled = both(sc)
    assert_same_run(python, compiled)
    armature = compiled.parameter_names.index("joint2.armature")
    assert compiled.theta_hat[:, :, armature].max() == 0.002  # the bound did bind


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_without_the_logdet_metric(tmp_path: Path, kind: str) -> None:
    sc = own(tmp_path, kind, "sampled", consistency="none", gamma="relative", freeze=["armature"])
    assert_same_run(*both(sc))


def test_a_run_that_stops_stops_alike(tmp_path: Path) -> None:
    """Armatures that adapt from 0 without the log-det metric go negative and D̂ stops being positive definite at
    4 ms: both cores stop there, with the same message (the compiled step fails, Python says why)."""
    sc = own(tmp_path, "mode_bank", "sampled", consistency="none", gamma="relative")
    messages = []
    for core in ("python", "native"):
        with native.using(core), pytest.raises(pa.SingularInertiaError) as error:  # type: ignore[arg-type]
            sc.run()
        messages.append(str(error.value))
    assert messages[0] == messages[1]
    assert "t = 0.004 s" in messages[0]


def steps(kind: str, tmp_path: Path, core: str, limit: float | None = None) -> tuple[list[Any], np.ndarray]:
    """A loop of our own around ``make_controller``: steps, switches, planner states, a gap, bad calls mixed in;
    every outcome (torque, or the error's type and message) and the bank at the end."""
    sc = own(tmp_path, kind, "sampled")
    rng = np.random.default_rng(3)
    with native.using(core):  # type: ignore[arg-type]
        ctrl = pa.make_controller(sc, torque_limit="none" if limit is None else limit)
    python_steps = []
    original = ctrl._step_python
    ctrl._step_python = lambda *a, **k: python_steps.append(a[0]) or original(*a, **k)  # type: ignore[method-assign]
    outcomes: list[Any] = []
    t = 0.0
    for k in range(400):
        t += 2e-3 if k != 200 else 0.2  # one gap of 100 periods: no adaptation there
        qd, vd, ad = sc.reference.evaluate(t)
        q, v = qd + rng.normal(0.0, 0.01, 4), vd + rng.normal(0.0, 0.05, 4)
        mode = ["empty", "part", "tool"][(k // 90) % 3]
        call: dict[str, Any] = {}
        if k % 7 == 3:  # a planner's state, off the reference
            call = {"q_des": qd + 0.01, "v_des": vd - 0.02, "a_des": ad + 0.1}
        if k % 41 == 9:  # a partial planner's state: refused
            call = {"v_des": vd}
        if k % 11 == 5:
            call["a_meas"] = rng.normal(0.0, 1.0, 4)
        bad = k % 37 == 17
        if bad:
            q = q.copy()
            q[k % 4] = np.nan
        try:
            outcomes.append(ctrl.step(t, q, v, mode, **call).copy())
            outcomes.append(("loop", ctrl.saturated, ctrl.skipped, ctrl.mode))  # what the step reported
        except PiecewiseAdaptiveError as error:
            outcomes.append((type(error).__name__, str(error)))
        if k % 53 == 20:  # a time that does not advance
            try:
                ctrl.step(t, q, v, mode)
            except ConfigError as error:
                outcomes.append(str(error))
    assert ctrl.bank is not None
    if core == "native":  # Python took the first step, the bad calls and the planner steps' neighbours
        assert len(python_steps) < 0.3 * len(outcomes)
    return outcomes, ctrl.bank.estimates.copy()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("limit", [None, 2.0])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_realtime_steps_agree(tmp_path: Path, kind: str, limit: float | None) -> None:
    python, bank_py = steps(kind, tmp_path, "python", limit)
    compiled, bank_c = steps(kind, tmp_path, "native", limit)
    assert len(python) == len(compiled)
    failures = 0
    for a, b in zip(python, compiled, strict=True):
        if isinstance(a, np.ndarray):
            assert isinstance(b, np.ndarray)
            assert_close(a, b, "torque")
        else:
            assert a == b  # the same error word for word, or the same saturation, skipped count and mode
            failures += a[0] != "loop"
    assert failures >= 11  # the NaN measurements and the repeated times, all refused
    assert_close(bank_py, bank_c, "bank")
    reports = [a for a in python if isinstance(a, tuple) and a[0] == "loop"]
    assert reports[-1][2] == 1  # the gap was skipped, once
    assert any(r[1] for r in reports) is (limit is not None)  # the limit binds on some steps


def test_a_failed_compiled_step_leaves_the_loop_as_it_was(tmp_path: Path) -> None:
    """A gain that throws an estimate out of the consistent set in one step: the compiled step fails, Python raises
    our error with its advice, and the bank, the estimate and the clock are those of the last good step."""
    sc = own(tmp_path, "mode_bank", "sampled", gamma=1e9)
    ctrl = pa.make_controller(sc)
    assert ctrl.law._native is not None  # type: ignore[attr-defined]
    qd, vd, _ = sc.reference.evaluate(0.002)
    ctrl.step(0.002, qd, vd, "empty")
    assert ctrl.bank is not None
    before = (ctrl.bank.estimates.copy(), ctrl.estimate, ctrl._t)
    q2, v2, _ = sc.reference.evaluate(0.004)
    with pytest.raises(EstimateConsistencyError, match="lower gamma"):
        ctrl.step(0.004, q2 + 0.3, v2 - 2.0, "empty")
    assert np.array_equal(ctrl.bank.estimates, before[0])
    assert np.array_equal(ctrl.estimate, before[1])
    assert ctrl._t == before[2]


@pytest.mark.numerics
def test_the_compiled_consistency_decision_is_pythons(tmp_path: Path, rng: np.random.Generator) -> None:
    """The compiled check applies the rule of ``consistency.CONSISTENCY_FLOOR`` (the same δ): bodies at 1e-18 of
    their largest eigenvalue (0 to rounding, either sign) are refused by both, bodies at 1e-12 accepted by both."""
    assert piecewise_adaptive_core.consistency_floor == pa.model.consistency.CONSISTENCY_FLOOR
    ctrl = pa.make_controller(own(tmp_path, "mode_bank", "sampled"))
    kernel = native.kernel_of(ctrl.law)
    assert kernel is not None
    theta = ctrl.law.robot.parameters()
    for s, expected in ((1e-18, False), (-1e-18, False), (0.0, False), (1e-12, True), (-1e-12, False)):
        z = theta.copy()
        z[10:20] = bodies_with_spectra(rng, [[0.3, 0.1, 0.02, s * 0.3]])[0]
        assert kernel.consistent(z) is expected, s
        assert pa.model.consistency.is_consistent(z[ctrl.law.robot.layout.inertial]) is expected, s


def test_estimate_is_a_copy(tmp_path: Path) -> None:
    """The compiled step reuses two buffers: what ``estimate`` returned must not change under the caller's feet."""
    sc = own(tmp_path, "mode_bank", "sampled")
    ctrl = pa.make_controller(sc)
    held = []
    for k in range(1, 6):
        qd, vd, _ = sc.reference.evaluate(2e-3 * k)
        ctrl.step(2e-3 * k, qd + 0.01, vd, "empty")
        held.append((ctrl.estimate, ctrl.estimate.copy()))
    for seen, copy in held:
        assert np.array_equal(seen, copy)
    assert not np.array_equal(held[0][1], held[-1][1])


def test_the_choice_of_core(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="'auto', 'native', 'python'"):
        native.set_core("fast")  # type: ignore[arg-type]
    assert native.core() == "auto"
    with native.using("python"):
        assert native.core() == "python"
        assert pa.make_controller(own(tmp_path, "mode_bank", "sampled")).law._native is None  # type: ignore[attr-defined]
    assert native.core() == "auto"
    assert pa.make_controller(own(tmp_path, "mode_bank", "sampled")).law._native is not None  # type: ignore[attr-defined]
    # composite learning has no plain compiled law (its step is the learning kernel's, RealtimeController's only)
    learning = pa.make_controller(own(tmp_path, "mode_bank", "sampled", learning="composite"))
    assert learning.law._native is None  # type: ignore[attr-defined]
    assert learning.law._native_learning is not None  # type: ignore[attr-defined]
    monkeypatch.setattr(native, "_MODULE", None)
    monkeypatch.setattr(native, "_WHY", "piecewise_adaptive_core is not installed; pip install ./native")
    with pytest.raises(ConfigError, match=r"pip install \./native"):
        native.set_core("native")
    assert pa.make_controller(own(tmp_path, "mode_bank", "sampled")).law._native is None  # type: ignore[attr-defined]


def test_a_core_built_for_another_pinocchio_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    """A stale build (another Pinocchio's ABI) would crash or compute garbage: it is refused with the fix."""
    monkeypatch.setattr(piecewise_adaptive_core, "pinocchio_version", "0.0.1")
    module, why = native._load()
    assert module is None
    assert "0.0.1" in why
    assert "pip install --force-reinstall ./native" in why


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_bad_measurements_are_refused_on_steps_that_do_not_adapt(tmp_path: Path, kind: str) -> None:
    """Found by the random call sequences of test_realtime: a saturated step does not adapt, so the compiled step
    read no q̈ and took a NaN ``a_meas``. Every step checks every input, whatever it then does with it."""
    sc = own(tmp_path, kind, "sampled")
    ctrl = pa.make_controller(sc, torque_limit=1e-6)  # every step saturates
    qd, vd, _ = sc.reference.evaluate(0.002)
    ctrl.step(0.002, qd, vd, "empty")
    assert ctrl.saturated
    for bad in (np.full(4, np.nan), np.zeros(3)):
        with pytest.raises((ConfigError, pa.ShapeError)):
            ctrl.step(0.004, qd, vd, "empty", a_meas=bad)
    assert ctrl._t == 0.002


@pytest.mark.parametrize("control", ["continuous", "sampled"])
@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_plant_friction_noise_and_a_noisy_loop_agree(tmp_path: Path, control: str) -> None:
    """The plant's own friction (in its model and plant-only), q̈ noise for the law, and the sampled loop's
    position, velocity and q̈ noise with a one-sample delay: the same draws reach both cores."""
    extra = {"viscous": 0.3, "coulomb": 0.2, "acceleration_noise": 0.5, "seed": 4}
    if control == "sampled":
        extra |= {"position_noise": 1e-4, "velocity_noise": 1e-3, "delay": 1, "acceleration": "noisy"}
    python, compiled = both(own(tmp_path, "mode_bank", control, friction=True, simulation=extra))
    assert_same_run(python, compiled)


class _Halved(pa.controllers.AdaptiveComputedTorque):  # type: ignore[name-defined]
    """A law of the user's own: half the update (a subclass overriding a compiled method)."""

    def state_derivative(self, state, z):  # type: ignore[no-untyped-def]
        return 0.5 * super().state_derivative(state, z)


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_law_whose_methods_are_replaced_runs_in_python(tmp_path: Path) -> None:
    """What the user changed is what runs: a subclass overriding a compiled method gets no compiled law, and a
    method replaced on the instance (a spy) makes the loops call it."""
    sc = own(tmp_path, "mode_bank", "continuous")
    law = sc.build_controller()
    halved = _Halved(law.robot, law.bank, law.gains, law.gamma, adaptation=law.adaptation)  # type: ignore[attr-defined]
    assert halved._native is None
    assert native.kernel_of(law) is not None
    assert native.compiled(law)
    calls = []
    original = law.state_derivative
    law.state_derivative = lambda state, z: calls.append(1) or original(state, z)  # type: ignore[method-assign]
    assert native.kernel_of(law) is None
    pa.simulate(sc.modes, sc.schedule, sc.reference, law, sc.q0, sc.v0, sc.simulation)
    assert len(calls) > 1000  # every stage of the 1.2 s run at 1 ms


def test_the_sampled_loop_reads_the_reference_at_its_samples(tmp_path: Path) -> None:
    """The loop evaluates the reference in blocks of samples; what the law is handed equals the reference there."""
    from piecewise_adaptive.simulation.sampled import _Grid  # noqa: PLC0415  (the loop's own helper)

    reference = own(tmp_path, "mode_bank", "sampled").reference
    grid = _Grid(reference, 2e-3)
    for k in [0, 1, 2047, 2048, 2049, 5000, 3]:
        for got, want in zip(grid.evaluate(k * 2e-3), reference.evaluate(k * 2e-3), strict=True):
            assert np.allclose(got, want, rtol=1e-14, atol=1e-14)
    off = grid.evaluate(0.0031)  # not a sample time: evaluated there
    assert np.array_equal(off[0], reference.evaluate(0.0031)[0])


@pytest.mark.slow
@pytest.mark.numerics
@pytest.mark.mutation
def test_a_method_replaced_after_the_loop_is_built_is_what_runs(tmp_path: Path) -> None:
    """From the independent check: a law's torque replaced after make_controller, or its update or error_norm (the
    dead zone's measure) replaced or overridden, ran in C++ as if nothing had changed."""
    sc = own(tmp_path, "mode_bank", "sampled", dead_zone=1e-3)
    ctrl = pa.make_controller(sc)
    law: Any = ctrl.law
    qd, vd, _ = sc.reference.evaluate(2e-3)
    ctrl.step(2e-3, qd, vd, "empty")
    calls = []
    torque = law.torque
    law.torque = lambda state, z: calls.append(1) or torque(state, z)
    for k in range(2, 12):
        qd, vd, _ = sc.reference.evaluate(2e-3 * k)
        ctrl.step(2e-3 * k, qd + 0.01, vd, "empty")
    assert len(calls) == 10

    class NoDeadZone(pa.controllers.AdaptiveComputedTorque):  # type: ignore[name-defined]
        def error_norm(self, state):  # type: ignore[no-untyped-def]
            return 0.0  # always inside the dead zone: no adaptation

    plain = sc.build_controller()
    still = NoDeadZone(plain.robot, plain.bank, plain.gains, plain.gamma, adaptation=plain.adaptation)  # type: ignore[attr-defined]
    assert still._native is None
    prior = still.bank.estimates.copy()
    pa.simulate(sc.modes, sc.schedule, sc.reference, still, sc.q0, sc.v0, sc.simulation)
    assert np.array_equal(still.bank.estimates, prior)


def test_arrays_the_binding_cannot_take_go_to_python(tmp_path: Path) -> None:
    """From the independent check: big-endian float64, object and longdouble arrays raised nanobind's TypeError
    in the compiled step; they take the Python path, with the torques Python gives."""
    torques = {}
    for core in ("python", "native"):
        with native.using(core):  # type: ignore[arg-type]
            ctrl = pa.make_controller(own(tmp_path, "mode_bank", "sampled"))
        sc = own(tmp_path, "mode_bank", "sampled")
        out = []
        for k, cast in enumerate([np.asarray, lambda x: x.astype(">f8"), lambda x: x.astype(object),
                                  lambda x: x.astype(np.longdouble), list], start=1):
            qd, vd, ad = sc.reference.evaluate(2e-3 * k)
            out.append(ctrl.step(2e-3 * k, cast(qd + 0.01), cast(vd), "empty", a_meas=cast(ad),
                                 q_des=cast(qd), v_des=cast(vd), a_des=cast(ad)).copy())
        torques[core] = np.array(out)
    assert_close(torques["python"], torques["native"], "torque")


def test_the_environment_variable_is_read_leniently(monkeypatch: pytest.MonkeyPatch) -> None:
    for value, expected in ((None, "auto"), ("", "auto"), (" Python ", "python"), ("NATIVE", "native")):
        assert native._from_environment(value) == expected
    with pytest.raises(ConfigError, match=r"environment variable PIECEWISE_ADAPTIVE_CORE.*one of"):
        native._from_environment("fastest")


def test_two_loop_states_at_the_same_version_do_not_share_the_compiled_regressor(tmp_path: Path) -> None:
    """The compiled Slotine–Li law caches Y per state version, keyed also by which LoopState it came from: two
    states each set once (both at version 1) with different measurements get their own torques and rates, those of
    the Python path, whatever the order they come in."""
    sc = own(tmp_path, "slotine_li_bank", "sampled")
    law = sc.build_controller()
    assert native.compiled(law)
    with native.using("python"):
        reference = sc.build_controller()
    assert not native.compiled(reference)
    rng = np.random.default_rng(8)
    states = []
    for _ in range(2):
        q, v, qd, vd, ad = rng.uniform(-0.5, 0.5, (5, 4))
        states.append(pa.LoopState(4).set(0.1, q, v, qd, vd, ad))
    assert states[0].version == states[1].version
    for each in (law, reference):
        each.begin_segment(1)
    z = law.begin_segment(1)
    for k in (0, 1, 0, 1, 1, 0):
        tau, expected = law.torque(states[k], z), reference.torque(states[k], z)
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)
        rate, expected_rate = law.state_derivative(states[k], z), reference.state_derivative(states[k], z)
        np.testing.assert_allclose(rate, expected_rate, rtol=1e-12, atol=1e-12)


def test_the_gap_rule_follows_a_rate_that_changes_while_compiled(tmp_path: Path) -> None:
    """The gap rule (a step more than max_gap typical periods after the last one does not adapt) takes the median
    of the last periods, compiled steps' included: 12 steps at 1 ms, then 12 at 5 ms, all but the first compiled,
    then one 30 ms later is not a gap (6 periods of 5 ms), and one 80 ms later is (16). With the compiled steps'
    periods left out, the median stayed at the first Python steps' and the 30 ms step counted as a gap."""
    sc = own(tmp_path, "mode_bank", "sampled")
    ctrl = pa.make_controller(sc)
    assert ctrl.law._native is not None  # type: ignore[attr-defined]
    python_steps: list[float] = []
    original = ctrl._step_python
    ctrl._step_python = lambda *a, **k: python_steps.append(a[0]) or original(*a, **k)  # type: ignore[method-assign]
    t = 0.0
    for h in [1e-3] * 12 + [5e-3] * 12:
        t += h
        qd, vd, _ = sc.reference.evaluate(t)
        ctrl.step(t, qd, vd, "empty")
    assert python_steps == [1e-3]  # the first step only: the others compiled
    assert ctrl.skipped == 0
    for gap, skipped in ((0.030, 0), (0.080, 1)):
        t += gap
        qd, vd, _ = sc.reference.evaluate(t)
        ctrl.step(t, qd, vd, "empty")
        assert ctrl.skipped == skipped, gap


def _compiled_run(sc: pa.Scenario, monkeypatch: pytest.MonkeyPatch) -> tuple[pa.Result, list[float]]:
    """The scenario run by the compiled core, and the times of the samples Python's step took."""
    times = _python_steps(monkeypatch)
    with native.using("native"):
        return sc.run(), times


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
def test_the_compiled_sampled_loop_takes_every_sample_but_the_first_the_last_and_the_switches(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: str,
) -> None:
    """The compiled core's reason to be: in the sampled loop, Python's step runs only where the mode is told anew
    (the first sample and the sample at each switch; the sample just before one whose period ends at it in
    floating point) and at the last; 6 of 601 samples here. A block cut short or never started would give the same
    run (the paths agree to 1e-12), only in Python."""
    sc = own(tmp_path, kind, "sampled")
    result, times = _compiled_run(sc, monkeypatch)
    switches = [s.start for s in sc.schedule.segments(1.2)[1:]]
    assert switches == pytest.approx([0.37, 0.74, 1.11])
    assert len(result.t) == 601
    assert times[0] == 0.0
    assert times[-1] == pytest.approx(1.2)
    period = 1.0 / sc.simulation.control_rate
    for t in times[1:-1]:
        assert min(abs(t - s) for s in switches) <= period + 1e-9, t
    assert len(times) <= 2 + 2 * len(switches)


def test_a_switch_inside_the_period_of_a_compiled_blocks_last_sample_is_left_to_python(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A compiled block runs to the sample before the last (600 samples at 500 Hz: one block); a switch at 1.199 s
    falls inside the period of that sample, which must end the block one sample early: its period is split at the
    switch by Python (so the runs agree to 1e-12), and it is the only Python step besides the first and the last
    (the switch's). A block that took it ran the plant past the switch in the old mode; one cut two samples early
    left one more to Python."""
    sc = own(tmp_path, "mode_bank", "sampled", schedule={"kind": "periodic", "sequence": ["empty", "part"],
                                                          "period": 1.199})
    python, compiled = both(sc)
    assert_same_run(python, compiled)
    _, times = _compiled_run(sc, monkeypatch)
    assert times == pytest.approx([0.0, 1.198, 1.2])  # the first, the sample whose period holds it, the last


def _python_steps(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """The times of the steps the sampled loop leaves to Python (RealtimeController.step), from now on."""
    times: list[float] = []
    step = pa.RealtimeController.step

    def counted(self: pa.RealtimeController, t: float, *args: Any, **kwargs: Any) -> Any:
        times.append(float(t))
        return step(self, t, *args, **kwargs)

    monkeypatch.setattr(pa.RealtimeController, "step", counted)
    return times


def test_a_differenced_acceleration_runs_compiled_as_in_python(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                                               ) -> None:
    """q̈ as a backward difference of the measured velocities (the plant's q̈ never computed): the compiled sampled
    loop takes every sample but the first, the last and those at the 3 switches, and the run is Python's to 1e-12."""
    sc = own(tmp_path, "mode_bank", "sampled", simulation={"acceleration": "finite_difference"})
    python, compiled = both(sc)
    assert_same_run(python, compiled)
    assert np.abs(compiled.theta_hat[-1] - compiled.theta_hat[0]).max() > 1e-3  # the law adapted on it
    times = _python_steps(monkeypatch)
    with native.using("native"):
        sc.run()
    assert 2 < len(times) <= 2 + 2 * 3


class _SeededGaps(pa.RealtimeController):
    """The sampled loop's controller with max_gap = 0.5 and a history of 8 periods (3 of 0.1 ms, 5 of 1000 s, as
    after irregular steps), its gap set from them by the rule (0.5 × the median, 1000 s: 500 s)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **{**kwargs, "max_gap": 0.5})
        self._periods = [1e-4] * 3 + [1e3] * 5
        self._gap = self.max_gap * sorted(self._periods)[len(self._periods) // 2]


def test_the_gap_rule_after_a_compiled_block_is_the_median_of_the_last_periods(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A compiled block of one sample (k = 1: a switch at 5 ms inside the period of sample 2) leaves the loop's gap
    rule where Python's steps would: max_gap × the median of the last 9 periods. After it they are 3 of 0.1 ms,
    2 ms (sample 1's) and 5 of 1000 s: the median is 1000 s, the gap 500 s, so the Python step at k = 2 (2 ms
    later) adapts. The block's lower third (2 ms: a gap of 1 ms) or max_gap over the median (0.5 ms) would make it
    a gap, the step would not adapt, and the estimate would differ from Python's, which agrees to 1e-12."""
    from piecewise_adaptive.simulation import sampled  # noqa: PLC0415  (the loop's own module)

    (tmp_path / "own4.urdf").write_text(arm_urdf(4, masses=(4.0, 2.5, 1.2, 0.5)))
    sc = pa.Scenario.from_dict({
        "robot": {"urdf": "own4.urdf"},
        "modes": [{"name": "empty"}, {"name": "part", "payloads": [{"mass": 1.5, "com": [0.02, 0.0, 0.05]}]}],
        "schedule": {"kind": "periodic", "sequence": ["empty", "part"], "period": 0.005},
        "reference": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 3, "fraction": 0.5},
        "controller": {"kind": "mode_bank", "learning": "gradient",
                       "initial_estimate": {"source": "true", "scale": 0.7}},
        "simulation": {"duration": 0.012, "control": "sampled", "control_rate": 500.0, "dt": 1e-3},
    }, tmp_path)
    monkeypatch.setattr(sampled, "RealtimeController", _SeededGaps)
    python, compiled = both(sc)
    assert_same_run(python, compiled)
    moved = np.abs(python.theta_hat[2] - python.theta_hat[1]).max()
    assert moved > 1e-5 * np.abs(python.theta_hat[1]).max()  # the step at k = 2 adapted: measured 1.9e-5 relative
    times = _python_steps(monkeypatch)
    with native.using("native"):
        sc.run()
    assert times == pytest.approx([0.0, 0.004, 0.006, 0.010, 0.012])  # samples 1 and 4 compiled, the rest Python


def test_a_joint_too_fast_inside_a_compiled_block_stops_the_run_as_in_python(tmp_path: Path) -> None:
    """max_speed = 1.3 rad/s on a run whose fastest joint speeds up from 1.0 to 1.35 rad/s over its first 80 ms:
    the crossing falls inside the first compiled block (samples 1 to 184), which stops with the state there;
    both cores raise the same DivergenceError, at the end of the period of the first sample whose plant speed (the
    unbounded run's, logged every sample) exceeds 1.3, in mode 'empty', naming the joint."""
    free = own(tmp_path, "mode_bank", "sampled")
    with native.using("python"):
        run = free.run()
    speeds = np.abs(run.v).max(axis=1)
    first = int(np.flatnonzero(speeds > 1.3)[0])
    assert 2 < first < 180  # measured 26 (t = 0.052 s): well inside the first block, before the switch at 0.37 s
    sc = own(tmp_path, "mode_bank", "sampled", simulation={"max_speed": 1.3})
    errors = []
    for core in ("python", "native"):
        with native.using(core), pytest.raises(pa.DivergenceError) as error:
            sc.run()
        errors.append(error.value)
    assert str(errors[0]) == str(errors[1])
    assert errors[1].t == pytest.approx(run.t[first], abs=1e-12)
    assert errors[1].mode == "empty"
    assert "> max_speed = 1.3" in errors[1].reason
    assert errors[1].reason.startswith("joint 'joint")


def test_the_compiled_offer_is_pythons_qr() -> None:
    """core.cpp's ``absorb`` (a stack row offered on the compiled core) against ``Stack.absorb`` (LAPACK's QR): from an
    empty stack of p = 24 through a full one, 7 rows an offer with 3 columns exactly zero, then 60 rows at once (more
    than p + 1). Each offer keeps the same number of rows, an upper triangular R, the Gram matrix, Φᵀy and yᵀy of all
    rows (measured 1.7e-16 of ‖ΦᵀΦ‖ under Haswell and Sandybridge, bound 1e-13) and the same R up to the signs of
    its rows (measured 1.0e-15 of the largest entry, bound 1e-12); a stack of rows written by hand (not triangular)
    and a non-finite row go to Python's."""
    rng = np.random.default_rng(13)
    p = 24
    ours, theirs = pa.estimators.Stack.empty(p), pa.estimators.Stack.empty(p)
    for offer in range(13):
        rows = rng.normal(size=(60 if offer == 12 else 7, p + 1)) * 10.0 ** rng.uniform(-2.0, 1.0)
        rows[:, [3, 11, 17]] = 0.0
        ours, theirs = native.absorb(ours, rows[:, :p], rows[:, p]), theirs.absorb(rows[:, :p], rows[:, p])
        assert (ours.rows, ours.count) == (theirs.rows, theirs.count)
        a, b = np.column_stack([ours.phi, ours.y]), np.column_stack([theirs.phi, theirs.y])
        assert np.all(np.tril(a, -1) == 0.0)
        gram = b.T @ b
        assert np.abs(a.T @ a - gram).max() <= 1e-13 * np.linalg.norm(gram)
        live = np.abs(np.diag(b)) > 1e-9 * np.abs(b).max()  # a row's sign is set by its diagonal entry
        signs = np.where(np.sign(np.diag(a)) == np.sign(np.diag(b)), 1.0, -1.0)
        assert np.abs((signs[:, None] * a - b)[live]).max() <= 1e-12 * np.abs(b).max()
    dense = rng.normal(size=(5, p))
    by_hand = pa.estimators.Stack(dense, rng.normal(size=5))
    new = rng.normal(size=(7, p)), rng.normal(size=7)
    expected = by_hand.absorb(*new)
    got = native.absorb(by_hand, *new)
    np.testing.assert_array_equal(got.phi, expected.phi)  # Python's dense QR, the same call
    bad = new[0].copy()
    bad[2, 4] = np.nan
    np.testing.assert_array_equal(native.absorb(theirs, bad, new[1]).phi, theirs.absorb(bad, new[1]).phi)


def _python_roots(theta: np.ndarray, gamma: np.ndarray, gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """BankLaw.metric_roots's S and S⁺, from consistency.metric_roots and the diagonal as it assembles them."""
    half = np.diag(np.sqrt(gamma))
    inverse = np.diag(np.where(gamma > 0.0, 1.0 / np.sqrt(np.where(gamma > 0.0, gamma, 1.0)), 0.0))
    roots, inverses = pa.model.consistency.metric_roots(theta[: 10 * gains.size].reshape(-1, 10), gains)
    for b in range(gains.size):
        block = slice(10 * b, 10 * b + 10)
        half[block, block], inverse[block, block] = roots[b], inverses[b]
    return half, inverse


@pytest.mark.parametrize("edge", [False, True])
def test_the_compiled_metric_roots_are_pythons(rng: np.random.Generator, edge: bool) -> None:
    """reload.cpp's ``metric_roots`` (a reload's first stage on the compiled core) against consistency.metric_roots
    and the diagonal (BankLaw.metric_roots): four bodies with pseudo-inertia spectra up to 1e4 apart, one frozen
    (γ_b = 0), then 6 diagonal entries, two frozen. The metric S Sᵀ is the same (measured 2e-16–3e-16 of its largest
    entry, 7e-18 on the Panda's; bound 1e-13: each factorisation is backward stable), S is a Cholesky factor, and S⁺
    inverts S on the live entries to ε κ(S) (measured 2e-16 κ; bound 1e-13 κ). ``edge``: a body's pseudo-inertia
    indefinite, so that Cholesky refuses its block: both take every block's symmetric root of its positive part, the
    same S Sᵀ (measured 1e-15–3e-15: the projection on the PSD cone is 1-Lipschitz). Any root gives the same A_w."""
    spectra = [[1.0, 0.5, 0.2, 0.1], [2.0, 1e-2, 3e-3, 1e-4], [1.0, 1.0, 1.0, 1.0], [3.0, 0.3, 0.03, 0.003]]
    if edge:
        spectra[1] = [1.0, 0.5, 0.2, -0.1]
    theta = np.concatenate([bodies_with_spectra(rng, spectra).ravel(), rng.uniform(0.1, 1.0, 6)])
    gains = np.array([0.5, 2.0, 0.0, 1.0])
    gamma = np.concatenate([np.repeat(gains, 10), [1.0, 0.0, 2.0, 3.0, 0.0, 0.5]])
    ours = native.metric_roots(theta, gamma, gains)
    assert ours is not None
    half, _ = _python_roots(theta, gamma, gains)
    metric = half @ half.T
    assert np.abs(ours[0] @ ours[0].T - metric).max() <= 1e-13 * np.abs(metric).max()
    if not edge:  # Cholesky factors: lower triangular blocks
        assert not np.any(np.triu(ours[0][:40, :40], 1))
        live = np.diag(gamma > 0.0).astype(float)
        kappa = np.linalg.cond(half[gamma > 0.0][:, gamma > 0.0])
        assert np.abs(ours[1] @ ours[0] - live).max() <= 1e-13 * kappa
    assert not np.any(ours[0][gamma == 0.0])  # frozen: 0 in both
    assert not np.any(ours[1][:, gamma == 0.0])
    assert native.metric_roots(theta, gamma[:-1], gains) is None  # (a size it does not take: Python's)


def test_the_compiled_largest_eigenvalue_is_pythons(rng: np.random.Generator) -> None:
    """reload.cpp's power iteration against learning._largest_eigenvalue (the same steps, in Python), on Gram
    matrices of rank 3 to full, spread over 10 orders: the same λ_max to rounding (measured 2e-16; bound 1e-12:
    at most 32 products of p terms each), at most λ_max and within 1 % of it; a non-finite matrix goes to Python."""
    from piecewise_adaptive.controllers import learning  # noqa: PLC0415

    for rank in (3, 20, 77):
        rows = rng.normal(size=(rank, 77)) * 10.0 ** rng.uniform(-5.0, 5.0, 77)
        gram = rows.T @ rows
        ours = native.largest_eigenvalue(gram, learning._POWER, learning._POWER_TOL)
        with native.using("python"):
            theirs = learning._largest_eigenvalue(gram)
        assert ours is not None
        assert abs(ours - theirs) <= 1e-12 * theirs
        top = float(np.linalg.eigvalsh(gram)[-1])
        assert 0.99 * top <= ours <= top * (1.0 + 1e-12)
    gram[0, 0] = np.nan
    assert native.largest_eigenvalue(gram, learning._POWER, learning._POWER_TOL) is None


@pytest.mark.parametrize("kind", ["mode_bank", "slotine_li_bank"])
@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
def test_the_rk45_stages_run_compiled_as_pythons(tmp_path: Path, kind: str, learning: str) -> None:
    """Every Dormand–Prince step of a compiled rk45 run takes its six stages in one call (``ClosedLoop.stages``), and
    they are Python's: every 25th step's stages and x(t + h) taken again by ``DormandPrince._stages``'s Python from
    the same k[0] and desired states (``evaluate_many``'s, which the compiled stages read; the right-hand side
    compiled either way) agree to rounding: a stage's sum (at most six terms) rounds differently in C++ and in NumPy's
    product, by a few ulp of x, and the next stage's right-hand side carries it times its Lipschitz constant (the
    light wrist's: h‖J‖ ≈ 1), so the bound is 1e-12 of the largest entry (measured 2e-15–3.1e-14 on the Zen and Haswell
    kernels, 0 on Sandybridge's, whose product sums in C++'s order; a wrong tableau entry moves a stage by h‖k‖, 1e-4
    of it). The error ratio, h (e · k) over the tolerance, moves by those stages' differences over the tolerance:
    measured 2e-11–2.3e-10, bound 1e-8 (a step is accepted alike unless its ratio is that close to 1). With the
    learner, its terms are held from its last observe, as the right-hand side holds them."""
    sc = own(tmp_path, kind, "continuous", "rk45", learning=learning)
    calls, worst = [0, 0], [0.0, 0.0]
    original = simulation_continuous.ClosedLoop.stages

    def spy(self: Any, t: float, h: float, x: np.ndarray, solver: DormandPrince) -> Any:
        first = solver.k[0].copy()
        out = original(self, t, h, x, solver)
        calls[0] += 1
        calls[1] += out is not None
        if out is not None and calls[0] % 25 == 0:
            reference, times = self.reference, t + h * solver.nodes
            rows = reference.evaluate_many(times)  # the compiled stages' desired states, read by Python's too
            table = {float(s): tuple(r[i] for r in rows) for i, s in enumerate(times)}
            self.reference = SimpleNamespace(evaluate=table.__getitem__)
            try:  # (a bound method's solver has no compiled stages: Python's)
                again = DormandPrince(self.__call__, solver.atol, solver.rtol, solver.max_step, solver.min_step)
                again.k[0] = first
                x_new, ratio = again._trial(t, h, x)
            finally:
                self.reference = reference
            python, compiled = np.vstack([again.k, x_new[None]]), np.vstack([solver.k, out[0][None]])
            worst[0] = max(worst[0], float(np.abs(compiled - python).max() / np.abs(python).max()))
            worst[1] = max(worst[1], abs(out[1] - ratio))
        return out

    simulation_continuous.ClosedLoop.stages = spy  # type: ignore[method-assign]
    try:
        with native.using("native"):
            sc.run()
    finally:
        simulation_continuous.ClosedLoop.stages = original  # type: ignore[method-assign]
    assert calls[0] > 100
    assert calls[1] == calls[0]  # every step's stages compiled
    assert worst[0] <= 1e-12
    assert worst[1] <= 1e-8
