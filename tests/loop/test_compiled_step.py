"""The realtime step with the learner on the compiled core against the Python path: the same torques, estimates,
filters and stacks to 1e-12 over steps that switch, saturate, repeat, come late, give a measured torque, offer stack
rows and reload the stack (those two in Python)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.learning import _RANK
from piecewise_adaptive.loop import compiled_step
from tests.test_native import assert_close, own
from tests.test_native_passes import CENTRAL

pytestmark = pytest.mark.numerics

KINDS = ["mode_bank", "slotine_li_bank"]
#: Φ: Python's filter takes Ḋ q̇ by a central difference, the compiled one exactly (native/src/passes.hpp); they differ
#: by the difference's error (tests/test_native_passes.CENTRAL: up to 1.1e-10 of the pieces; measured 1.1e-11 of Φ
#: here)
PHI = CENTRAL
#: what follows from Φ (torques, estimates, y, ρ) carries its difference at about a tenth: measured 3e-14–1.03e-12 on
#: the Zen, Haswell and Sandybridge kernels over these runs
LEARNT = 1e-11


@pytest.fixture(autouse=True)
def _auto_core() -> Any:
    with native.using("auto"):
        yield


def run(tmp_path: Path, kind: str, method: str, core: str, limit: float | None, friction: bool = False
        ) -> dict[str, Any]:
    """500 steps of 2 ms of a loop of our own: three told modes (two told switches), a planner's state every 7th step,
    a measured torque every 5th, a repeated sample every 13th, one sample 3 periods late; outcomes and the learner's
    state.
    ``friction``: the arm's joint friction is learnt too (θ's viscous and Coulomb entries), over 700 steps (the
    first mode's return uses its stack: ρ_c > 0)."""
    stick = {"stick_speed": 0.01} if friction else {}
    sc = own(tmp_path, kind, "sampled", friction=friction, learning=method, **stick)
    rng = np.random.default_rng(5)
    with native.using(core):  # type: ignore[arg-type]
        ctrl = pa.make_controller(sc, torque_limit="none" if limit is None else limit)
    compiled, switched = [], []
    original, original_switch = compiled_step.step, compiled_step.switched

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        compiled.append(out[0] >= 0)
        return out

    def spy_switch(*args: Any, **kwargs: Any) -> Any:
        out = original_switch(*args, **kwargs)
        switched.append(out.code >= 0)
        return out

    compiled_step.step, compiled_step.switched = spy, spy_switch  # type: ignore[assignment]
    try:
        outcomes: list[Any] = []
        t, q, v = 0.0, np.zeros(4), np.zeros(4)
        for k in range(700 if friction else 500):
            t += 2e-3 if k != 250 else 6e-3
            qd, vd, ad = sc.reference.evaluate(t)
            if k % 13 != 12:  # else the last sample again (repeated)
                q, v = qd + rng.normal(0.0, 0.01, 4), vd + rng.normal(0.0, 0.05, 4)
            mode = ["empty", "part", "tool"][(k // 170) % 3]
            call: dict[str, Any] = {}
            if k % 7 == 3:
                call = {"q_des": qd + 0.01, "v_des": vd - 0.02, "a_des": ad + 0.1}
            if k % 5 == 1:
                call["tau_meas"] = rng.normal(0.0, 2.0, 4)
            outcomes.append(ctrl.step(t, q, v, mode, **call).copy())
            outcomes.append((ctrl.saturated, ctrl.skipped, ctrl.mode))
            if friction:  # the stick indicator's sections and last q̇ (TorqueFilter.taint), ρ_c
                outcomes.append(np.concatenate(ctrl.law.learner.filter.taint))  # type: ignore[attr-defined]
                outcomes.append(float(ctrl.law.learner.rho_c))  # type: ignore[attr-defined]
    finally:
        compiled_step.step, compiled_step.switched = original, original_switch  # type: ignore[assignment]
    learner = ctrl.law.learner  # type: ignore[attr-defined]
    assert ctrl.bank is not None
    return {"outcomes": outcomes, "bank": ctrl.bank.estimates.copy(), "z": ctrl._z.copy(),
            "phi": learner.phi.copy(), "y": learner.y.copy(), "rho": learner.rho, "rows": [s.rows for s in
                                                                                         ctrl.bank.stacks],
            "compiled": compiled, "switched": switched, "ridges": learner.ridges.copy()}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("method", ["composite", "concurrent"])
@pytest.mark.parametrize("limit", [None, 2.0])
@pytest.mark.slow
def test_realtime_steps_with_the_learner_agree(tmp_path: Path, kind: str, method: str, limit: float | None) -> None:
    python = run(tmp_path, kind, method, "python", limit)
    compiled = run(tmp_path, kind, method, "native", limit)
    assert not python["compiled"]  # the Python core never calls the kernel
    share = float(np.mean(compiled["compiled"]))
    assert share > 0.8, f"only {share:.0%} of the told steps ran compiled"
    assert not python["switched"]
    assert compiled["switched"] == [True, True]  # the two told switches (BankLaw.begin_segment, then the kernel)
    for a, b in zip(python["outcomes"], compiled["outcomes"], strict=True):
        if isinstance(a, np.ndarray):
            assert_close(a, b, "torque", LEARNT)
        else:
            assert a == b  # the same saturation, skipped count and mode
    for what in ("bank", "z", "phi", "y"):
        assert_close(python[what], compiled[what], what, PHI if what == "phi" else LEARNT)
    assert python["rho"] == pytest.approx(compiled["rho"], rel=LEARNT)
    assert python["rows"] == compiled["rows"]
    if method == "concurrent":
        assert sum(python["rows"]) > 0  # rows were offered (in Python, between compiled steps)
        assert_close(python["ridges"], compiled["ridges"], "ridges", 1e-9)
    saturated = [a[0] for a in python["outcomes"] if isinstance(a, tuple)]
    assert any(saturated) is (limit is not None)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.slow
def test_the_learnt_friction_agrees(tmp_path: Path, kind: str) -> None:
    """To LEARNT until the stack is first in use (ρ_c > 0; measured 3.4e-13–7.8e-13), then to ε_mach / _RANK:
    b_w = S⁺ᵀ(M + εI)⁻¹Sᵀb carries the rows' rounding times κ(M + εI) ≤ λ_max/ε ≤ 1/_RANK (measured: 5.6e-7 here)."""
    python = run(tmp_path, kind, "concurrent", "python", None, friction=True)
    compiled = run(tmp_path, kind, "concurrent", "native", None, friction=True)
    assert float(np.mean(compiled["compiled"])) > 0.8
    tol, rho_c = LEARNT, 0.0
    for a, b in zip(python["outcomes"], compiled["outcomes"], strict=True):
        if isinstance(a, np.ndarray):
            assert_close(a, b, "torque or taint", tol)
        elif isinstance(a, float):
            rho_c = max(rho_c, a)
            tol = LEARNT if rho_c == 0.0 else np.finfo(float).eps / _RANK
        else:
            assert a == b  # the same saturation, skipped count and mode
    assert rho_c > 0.0  # the stack in use
    for what in ("bank", "z", "phi", "y"):
        assert_close(python[what], compiled[what], what, tol)
    assert np.abs(python["phi"][:, -8:]).max() > 0.0  # Φ's friction columns are in play
    taint = np.array([a for a in python["outcomes"] if isinstance(a, np.ndarray) and a.size == 12])
    assert 0.0 < taint[:, 4:8].max() < 1.0  # the stick indicator's H² in play (q̇'s noise 0.05 rad/s)


def test_a_learner_fed_by_a_replaced_observe_runs_in_python(tmp_path: Path) -> None:
    """A law whose ``observe`` is replaced on the instance (a spy, a patch) runs in Python, so that what it changed is
    what runs; without the replacement the same loop's steps run compiled."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    for replaced in (False, True):
        with native.using("native"):
            ctrl = pa.make_controller(sc)
        seen: list[float] = []
        if replaced:
            observe = ctrl.law.observe

            def spy(*args: Any, _observe: Any = observe, _seen: list[float] = seen) -> Any:
                _seen.append(args[3])
                return _observe(*args)

            ctrl.law.observe = spy  # type: ignore[method-assign]
        assert (native.learning_kernel_of(ctrl.law) is None) is replaced
        for k in range(1, 30):
            qd, vd, _ = sc.reference.evaluate(k * 2e-3)
            ctrl.step(k * 2e-3, qd + 1e-3 * k, vd, "empty")
        assert len(seen) == (28 if replaced else 0)  # every step after the first, observed in Python


@pytest.mark.parametrize("friction", [False, True])
def test_the_filters_state_stays_in_the_compiled_steps_buffers(tmp_path: Path, friction: bool) -> None:
    """After a compiled step the filter's state is views of the buffers it wrote (``TorqueFilter.packed``), which the
    next step takes as they are: packing it anew gives the same values; a Python step (a told switch) drops them."""
    stick = {"stick_speed": 0.01} if friction else {}
    sc = own(tmp_path, "mode_bank", "sampled", friction=friction, learning="concurrent", **stick)
    with native.using("native"):
        ctrl = pa.make_controller(sc)
    flt = ctrl.law.learner.filter  # type: ignore[attr-defined]
    for k in range(1, 40):
        qd, vd, _ = sc.reference.evaluate(k * 2e-3)
        ctrl.step(k * 2e-3, qd + 1e-3 * np.sin(k), vd, "empty" if k < 30 else "part")
        if k == 30:  # the switch: its filter restarted in Python
            assert flt.packed is None
        elif k > 1:
            block, vectors = flt.packed
            assert flt.states[0].base is block
            assert flt.phi.base is block
            assert flt.y.base is vectors
            state, state_vectors = flt.repacked()
            np.testing.assert_array_equal(state, block[: 6 * 4])
            np.testing.assert_array_equal(np.delete(state_vectors, np.s_[8:12]), np.delete(vectors, np.s_[8:12]))


def test_a_reload_stage_is_taken_only_when_the_step_commits(tmp_path: Path) -> None:
    """A step that does not commit (the binding refuses an array and Python redoes it, or a health warning made an
    error refuses it) must not have moved the reload under way: its stage is computed on the side and taken at the
    commit, so Python's redo takes it once."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    with native.using("native"):
        ctrl = pa.make_controller(sc)
    learner = ctrl.law.learner  # type: ignore[attr-defined]
    k = 0
    while learner.pending is None or learner.pending[0] != 1:
        k += 1
        qd, vd, _ = sc.reference.evaluate(k * 2e-3)
        ctrl.step(k * 2e-3, qd + 1e-3, vd, "empty")
    before = (learner.pending, learner.a_matrix, learner.rho_c)

    class Refusing:
        def __init__(self, kernel: Any) -> None:
            self.kernel = kernel

        def learn_step(self, *args: Any) -> Any:
            raise TypeError("an array the binding cannot take")

    kernel = native.learning_kernel_of(ctrl.law)
    t = (k + 1) * 2e-3
    qd, vd, ad = sc.reference.evaluate(t)
    with pytest.raises(TypeError):
        compiled_step.step(ctrl, compiled_step.Compiled(Refusing(kernel), True, False), 0, 0, t, 2e-3, 2e-3,  # type: ignore[arg-type]
                           qd + 1e-3, vd, False, vd, qd, vd, ad, None, np.empty(4))
    assert learner.pending is before[0]  # the same objects: nothing taken
    assert learner.a_matrix is before[1]
    assert learner.rho_c == before[2]
    code, commit, undo, mode, started = compiled_step.step(
        ctrl, compiled_step.Compiled(kernel, True, False), 0, 0, t, 2e-3, 2e-3, qd + 1e-3, vd, False, vd, qd,  # type: ignore[arg-type]
        vd, ad, None, np.empty(4))
    assert code >= 0
    assert commit is not None
    assert undo is None  # (no detector)
    assert (mode, started) == (0, None)  # the mode it was given, the estimate it began from
    assert learner.pending is before[0]  # computed, not yet taken
    commit()
    assert learner.pending is not None
    assert learner.pending[0] == 2


@pytest.mark.parametrize(("kind", "method", "hinted"), [("mode_bank", "composite", False),
                                                        ("slotine_li_bank", "gradient", False),
                                                        ("slotine_li_bank", "concurrent", True)])
@pytest.mark.slow
def test_detecting_steps_agree(tmp_path: Path, kind: str, method: str, hinted: bool) -> None:
    """A detecting loop (our own arm's sampled loop, 2.5 s, three modes in 0.37 s visits, learnt after 0.3 s, so that
    both the index rule and the sequential test decide; ``hinted``: given the gripper's hint at every sample) runs its
    law's steps and its detector compiled: the same run as the Python core to rounding, the same modes used, and most
    steps compiled, the switches too (Python decides a new payload and a hint's; the kernel takes the new mode's
    step)."""
    sc = own(tmp_path, kind, "sampled", learning=method, simulation={"duration": 2.5})
    hints = {"open": ["empty"], "closed": ["part", "tool"]} if hinted else {}
    detection = Detection(enabled=True, learn_time=0.3, settle=0.1, hints=hints, give_hint=hinted)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=detection))
    calls: list[bool] = []
    switches: list[bool] = []  # each compiled step's: whether it switched
    original = compiled_step.step

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        calls.append(out.code >= 0)
        if out.code >= 0:
            switches.append(out.mode != args[2])  # (step's mode argument: the mode in use before it)
        return out

    with native.using("python"):
        python = sc.run()
    compiled_step.step = spy  # type: ignore[assignment]
    try:
        with native.using("native"):
            compiled = sc.run()
    finally:
        compiled_step.step = original  # type: ignore[assignment]
    share = float(np.mean(calls))
    assert share > 0.9, f"only {share:.0%} of the detecting steps ran compiled"
    assert np.array_equal(python.mode_used, compiled.mode_used)
    total = int((np.diff(compiled.mode_used) != 0).sum())
    assert sum(switches) > total / 2, f"{sum(switches)} of {total} switches compiled"
    assert len(np.unique(python.mode_used)) == 3  # every mode was detected
    tol = 1e-9 if method == "concurrent" else 1e-12  # a stack reload amplifies rounding (the learner's tests)
    for what in ("q", "v", "tau", "theta_hat"):
        assert_close(getattr(python, what), getattr(compiled, what), what, tol)


def test_a_refused_detecting_step_leaves_the_detector_as_it_was(tmp_path: Path) -> None:
    """The detector's step runs between the compiled step and its commit: a step refused after it (a health warning
    made an error) gives the detector back its state, so that the step taken again sees what the first one saw."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    detection = Detection(enabled=True, learn_time=0.3)
    with native.using("native"):
        ctrl = pa.make_controller(dataclasses.replace(sc, controller=dataclasses.replace(sc.controller,
                                                                                        detection=detection)))
    detector = ctrl.law.detector  # type: ignore[attr-defined]
    for k in range(20):
        qd, vd, _ = sc.reference.evaluate(k * 2e-3)
        ctrl.step(k * 2e-3, qd + 1e-3, vd, "empty" if k == 0 else None)
    assert native.detecting_kernel_of(ctrl.law) is not None
    before = detector.snapshot()

    def refusing(*_: Any, **__: Any) -> None:
        raise RuntimeError("a warning made an error")

    t = 20 * 2e-3
    qd, vd, _ = sc.reference.evaluate(t)
    health = ctrl.health
    health.step, health.warn = (lambda *_: ("event",)), refusing  # type: ignore[method-assign]
    with pytest.raises(RuntimeError, match="made an error"):
        ctrl.step(t, qd + 2e-3, vd)
    for a, b in zip(detector.snapshot(), before, strict=True):  # type: ignore[arg-type]
        np.testing.assert_array_equal(a, b)
    del health.step, health.warn
    ctrl.step(t, qd + 2e-3, vd)
    assert detector.age > before[13]  # type: ignore[index]  # the step taken again: the detector moved on


@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
def test_a_refused_told_switch_leaves_the_controller_as_it_was(tmp_path: Path, learning: str) -> None:
    """A told switch runs compiled (``compiled_step.switched``: the segment begun and the learner restarted before the
    kernel's step); refused after that (a health warning made an error), it gives back the bank, the learner and the
    estimate, and the steps after it, in the old mode and then switching again, are those of a twin controller that
    never saw the refusal."""
    sc = own(tmp_path, "mode_bank", "sampled", learning=learning)
    with native.using("native"):
        ctrl, twin = pa.make_controller(sc), pa.make_controller(sc)
    switched: list[int] = []
    original = compiled_step.switched

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        switched.append(out.code)
        return out

    def drive(loop: pa.RealtimeController, k: int, mode: str) -> np.ndarray:
        qd, vd, _ = sc.reference.evaluate(k * 2e-3)
        return loop.step(k * 2e-3, qd + 1e-3 * np.sin(k), vd, mode)

    for k in range(300):
        drive(ctrl, k, "empty"), drive(twin, k, "empty")
    learner = ctrl.law.learner  # type: ignore[attr-defined]
    before = (ctrl.bank.estimates.copy(), ctrl._z.copy(), ctrl.mode,  # type: ignore[union-attr]
              None if learner is None else [s.phi.copy() for s in learner.bank.stacks])
    health = ctrl.health
    health.step = lambda *_: ("event",)  # type: ignore[method-assign]
    health.warn = lambda *_, **__: (_ for _ in ()).throw(RuntimeError("a warning made an error"))  # type: ignore[method-assign]
    compiled_step.switched = spy  # type: ignore[assignment]
    try:
        with pytest.raises(RuntimeError, match="made an error"):
            drive(ctrl, 300, "part")
        assert len(switched) == 1  # it ran compiled, then was refused
        assert switched[0] >= 0
        np.testing.assert_array_equal(ctrl.bank.estimates, before[0])  # type: ignore[union-attr]
        np.testing.assert_array_equal(ctrl._z, before[1])
        assert ctrl.mode == before[2] == "empty"
        if learner is not None:
            for a, b in zip(learner.bank.stacks, before[3], strict=True):  # type: ignore[arg-type]
                np.testing.assert_array_equal(a.phi, b)
        del health.step, health.warn
        for k in range(300, 340):  # the old mode goes on, then the switch is taken again
            mode = "empty" if k < 320 else "part"
            np.testing.assert_array_equal(drive(ctrl, k, mode), drive(twin, k, mode))  # (the same computation)
        np.testing.assert_array_equal(ctrl.bank.estimates, twin.bank.estimates)  # type: ignore[union-attr]
    finally:
        compiled_step.switched = original  # type: ignore[assignment]
    assert len(switched) == 3  # the refused switch, then the one taken again and the twin's, all compiled
    assert min(switched) >= 0


@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
def test_a_refused_detected_switch_leaves_the_controller_as_it_was(tmp_path: Path, learning: str) -> None:
    """A detected switch runs compiled (``_decided``: the learner's commit and ``BankLaw.decided`` before the new mode's
    step); refused after that, it gives back the bank and the estimate, and the steps after it are a twin's that never
    saw the refusal (each detector made to choose the same modes at the same steps)."""
    sc = own(tmp_path, "mode_bank", "sampled", learning=learning)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller,
                                                                detection=Detection(enabled=True, learn_time=0.3)))
    with native.using("native"):
        ctrl, twin = pa.make_controller(sc), pa.make_controller(sc)
    plan = {"k": 0}
    for loop in (ctrl, twin):
        loop.law.detector.observe = lambda *_, **__: 0 if plan["k"] < 320 else 1  # type: ignore[attr-defined]

    def drive(loop: pa.RealtimeController, k: int) -> np.ndarray:
        plan["k"] = k
        qd, vd, _ = sc.reference.evaluate(k * 2e-3)
        return loop.step(k * 2e-3, qd + 1e-3 * np.sin(k), vd, "empty" if k == 0 else None)

    for k in range(300):
        drive(ctrl, k), drive(twin, k)
    before = ctrl.bank.estimates.copy(), ctrl._z.copy()  # type: ignore[union-attr]
    health = ctrl.health
    health.step = lambda *_: ("event",)  # type: ignore[method-assign]
    health.warn = lambda *_, **__: (_ for _ in ()).throw(RuntimeError("a warning made an error"))  # type: ignore[method-assign]
    ctrl.law.detector.observe = lambda *_, **__: 1  # type: ignore[attr-defined]  # a switch, at this step only
    with pytest.raises(RuntimeError, match="made an error"):
        drive(ctrl, 300)
    assert ctrl.law.detector.mode == 0  # type: ignore[attr-defined]
    np.testing.assert_array_equal(ctrl.bank.estimates, before[0])  # type: ignore[union-attr]
    np.testing.assert_array_equal(ctrl._z, before[1])
    assert ctrl.mode == "empty"
    del health.step, health.warn
    ctrl.law.detector.observe = twin.law.detector.observe  # type: ignore[attr-defined]
    for k in range(300, 340):  # the old mode goes on, then the switch (at 320)
        np.testing.assert_array_equal(drive(ctrl, k), drive(twin, k))  # (the same computation)
    assert ctrl.mode == twin.mode == "part"
    np.testing.assert_array_equal(ctrl.bank.estimates, twin.bank.estimates)  # type: ignore[union-attr]


@pytest.mark.parametrize("learning", ["gradient", "concurrent"])
def test_a_detecting_law_has_only_the_realtime_kernel(tmp_path: Path, learning: str) -> None:
    """A detecting law's compiled law is RealtimeController's alone: neither the plain kernel (which the continuous and
    sampled loops run whole segments on, without a detector) nor the told learner's, and none on the Python core."""
    sc = own(tmp_path, "slotine_li_bank", "sampled", learning=learning)
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=Detection(enabled=True)))
    with native.using("native"):
        law = pa.make_controller(sc).law
    assert native.kernel_of(law) is None
    assert native.learning_kernel_of(law) is None
    found = compiled_step.compiled_for(law)
    assert found is not None
    assert (found.learns, found.detects) == (learning != "gradient", True)
    with native.using("python"):
        assert compiled_step.compiled_for(pa.make_controller(sc).law) is None


@pytest.mark.slow
def test_a_detecting_controller_told_its_mode_keeps_it(tmp_path: Path) -> None:
    """A mode given to a detecting controller is taken as told at every step: the detector observes and decides
    nothing, and the steps are those of the same controller without detection (the independent check's finding: told
    "box" at every step, it used empty for one step at 0.8 s and its torques drifted 6.7 N·m from the told one's)."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    detecting = dataclasses.replace(sc, controller=dataclasses.replace(
        sc.controller, detection=Detection(enabled=True, learn_time=0.1)))
    rng = np.random.default_rng(3)
    with native.using("python"):
        told, ctrl = pa.make_controller(sc), pa.make_controller(detecting)
    worst = 0.0
    for k in range(600):
        t = (k + 1) * 2e-3
        qd, vd, _ = sc.reference.evaluate(t)
        q, v = qd + rng.normal(0.0, 0.02, 4), vd + rng.normal(0.0, 0.1, 4)
        mode = ["empty", "part", "tool"][(k // 150) % 3]
        a, b = told.step(t, q, v, mode), ctrl.step(t, q, v, mode)
        assert ctrl.mode == told.mode
        worst = max(worst, float(np.abs(a - b).max()))
    assert worst == 0.0  # the same computation: the detector's work touches neither the law nor the learner
    assert ctrl.law.detector.age > 1.0  # type: ignore[attr-defined]  # (it observed)


def test_a_time_from_a_numpy_array_keeps_the_step_compiled(tmp_path: Path) -> None:
    """t as np.float64 (``ts[k]`` of a log or a clock array) runs the compiled step, as a float does."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    with native.using("native"):
        ctrl = pa.make_controller(sc)
    calls: list[int] = []
    original = compiled_step.step

    def spy(*args: Any, **kwargs: Any) -> Any:
        out = original(*args, **kwargs)
        calls.append(out[0])
        return out

    compiled_step.step = spy  # type: ignore[assignment]
    try:
        for t in np.arange(1, 21) * 2e-3:
            qd, vd, _ = sc.reference.evaluate(float(t))
            ctrl.step(t, qd + 1e-3, vd, "empty")
    finally:
        compiled_step.step = original  # type: ignore[assignment]
    assert len(calls) == 19  # every step after the first
    assert min(calls) >= 0


@pytest.mark.slow
def test_hinted_detecting_steps_agree_with_repeated_samples_and_a_wrong_hint(tmp_path: Path) -> None:
    """With a hint at every step a detecting step stays compiled; a repeated sample with a hint is news (Python's
    rule: it is observed), so that step is Python's; an unknown hint is refused the same way by both cores, and the
    loop goes on unchanged."""
    sc = own(tmp_path, "mode_bank", "sampled", learning="concurrent")
    detection = Detection(enabled=True, learn_time=0.2, hints={"open": ["empty"], "closed": ["part", "tool"]})
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=detection))
    runs = []
    for core in ("python", "native"):
        with native.using(core):  # type: ignore[arg-type]
            ctrl = pa.make_controller(sc)
        rng = np.random.default_rng(4)
        out, errors = [], []
        q = v = np.zeros(4)
        for k in range(400):
            t = (k + 1) * 2e-3
            qd, vd, _ = sc.reference.evaluate(t)
            if k % 7 != 6:
                q, v = qd + rng.normal(0.0, 0.01, 4), vd + rng.normal(0.0, 0.05, 4)
            hint = "open" if (k // 100) % 2 == 0 else "closed"
            if k == 250:
                with pytest.raises(pa.UnknownNameError) as caught:
                    ctrl.step(t, q, v, None if k else "empty", hint="ajar")
                errors.append(str(caught.value))
            out.append(ctrl.step(t, q, v, None if k else "empty", hint=hint).copy())
        runs.append((np.array(out), errors, ctrl.law.detector.age))  # type: ignore[attr-defined]
    (python, p_errors, p_age), (compiled, c_errors, c_age) = runs
    assert_close(python, compiled, "torque", 1e-9)  # (concurrent learning's reloads amplify rounding)
    assert p_errors == c_errors
    assert p_age == pytest.approx(c_age, rel=1e-12)

