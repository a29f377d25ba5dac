"""The detector's compiled step against Python's ``Detector.observe``: at every step of a detecting loop, the same
decision and the same state to rounding, and Python's observe wherever the compiled step leaves the decision to it."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from piecewise_adaptive import native
from piecewise_adaptive.controllers.detection import Detection, Detector
from piecewise_adaptive.loop import compiled_detector
from piecewise_adaptive.loop.compiled_detector import CompiledDetector
from tests.test_native import own

pytestmark = pytest.mark.numerics


@pytest.fixture(autouse=True)
def _auto_core() -> Any:
    with native.using("auto"):
        yield


#: the state's tolerances, relative to each quantity's largest magnitude: every mode's p and β (the snapshot's 3 and
#: 4) are sums of p products, so within γ_p ε ≈ 5e-15 of them (measured: at most 9.6e-16); the filters, indices, floors
#: and the test's noise and evidence carry dp/h, which amplifies p's rounding by |p|/|dp| ~ 1e3 at 1 ms, and the
#: evidence sums differences of squares over the steps (measured: at most 7.9e-12, on four runs): 1e-10
MODEL, FILTERED = 1e-14, 1e-10


def _same(a: Any, b: Any, where: str, tol: float) -> None:
    """Equal to ``tol`` of the quantity's largest magnitude (NaN where NaN); the rest exactly."""
    if isinstance(a, np.ndarray):
        assert a.shape == b.shape, where
        assert np.array_equal(np.isnan(a), np.isnan(b)), where
        scale = max(float(np.nanmax(np.abs(a), initial=0.0)), 1e-300)
        gap = float(np.nanmax(np.abs(a - b), initial=0.0))
        assert gap <= tol * scale, f"{where}: {gap / scale:.3g} relative"
    elif isinstance(a, float) and not (math.isinf(a) and a == b):
        assert abs(a - b) <= tol * max(abs(a), 1e-300), f"{where}: {a} against {b}"
    else:
        assert a == b, f"{where}: {a} against {b}"


def _checked_run(tmp_path: Path, kind: str, learning: str, hints: dict[str, list[str]], new_slots: int = 0,
                 noise: bool = False, new_from: str = "prior") -> tuple[int, int, int, int]:
    """Our arm's detecting loop (2.5 s, three modes in 0.37 s visits, learnt after 0.3 s, so that the index rule and
    the sequential test both decide; with ``new_slots``, the tool is the plant's only, for a created slot to take)
    on the compiled core, each detector step taken twice from the same state: by the compiled step and by Python's
    observe, compared, Python's kept (or, where the compiled step refuses a step its caller then redoes in Python,
    -1 and the state untouched, as the compiled detector does). Returns (steps, compiled, switches, the modes
    used); a switch between known modes is decided compiled too. ``noise``: the study's (1e-4 rad, 1e-3 rad/s), so
    that the candidates are carried into the noise of the mode in use (``change_test.carried``); ``new_from``
    "transferred": the declared modes never used too."""
    simulation: dict[str, Any] = {"duration": 2.5}
    if noise:
        simulation.update(position_noise=1e-4, velocity_noise=1e-3, seed=3)
    sc = own(tmp_path, kind, "sampled", learning=learning, simulation=simulation)
    detection = Detection(enabled=True, learn_time=0.3, settle=0.1, hints=hints, give_hint=bool(hints),
                          new_slots=new_slots, new_from=new_from)  # type: ignore[arg-type]
    sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=detection))
    if new_slots:
        sc = dataclasses.replace(sc, modes=[*sc.modes[:2], dataclasses.replace(sc.modes[2], declared=False)])
    counts = {"steps": 0, "compiled": 0, "switches": 0, "by the test": 0, "by the index": 0}
    original = CompiledDetector.observe

    def twice(self: CompiledDetector, det: Detector, *args: Any, python: bool = True) -> int:
        saved, kernel = det.snapshot(), self._function
        codes: list[int] = []

        def recorded(*call: Any) -> Any:
            out = kernel(*call)
            codes.append(out[0])
            return out

        self._function = recorded
        try:
            chosen = original(self, det, *args)
        finally:
            self._function = kernel
        ours = det.snapshot()
        det.restore(saved)
        theirs = Detector.observe(det, *args)
        reference = det.snapshot()
        assert chosen == theirs
        for i, (a, b) in enumerate(zip(ours, reference, strict=True)):
            _same(a, b, f"detector state {i} at step {counts['steps']}", MODEL if i in (3, 4) else FILTERED)
        counts["steps"] += 1
        done = len(codes) == 1 and codes[0] >= 0  # decided compiled: the mode to use (k + it: by the test)
        counts["compiled"] += done
        switched = theirs != saved[14]  # (the snapshot's mode)
        counts["switches"] += switched
        if done and switched:  # a switch decided compiled, by the index rule or (code k + mode) the sequential test
            counts["by the test" if codes[0] >= len(det.mode_names) else "by the index"] += 1
        if not python and not done:  # refused: the detector untouched, the step redone in Python
            det.restore(saved)
            return -1
        return theirs

    CompiledDetector.observe = twice  # type: ignore[method-assign]
    try:
        with native.using("native"):
            result = sc.run()
    finally:
        CompiledDetector.observe = original  # type: ignore[method-assign]
    assert counts["by the test"] + counts["by the index"] > 0, counts  # switches decided compiled too
    return counts["steps"], counts["compiled"], counts["switches"], len(np.unique(result.mode_used))


@pytest.mark.parametrize(("kind", "learning", "hinted", "new_slots", "noise", "new_from"), [
    ("mode_bank", "concurrent", False, 0, False, "prior"), ("slotine_li_bank", "gradient", True, 0, False, "prior"),
    ("mode_bank", "concurrent", True, 1, False, "prior"), ("mode_bank", "gradient", False, 0, True, "prior"),
    ("mode_bank", "concurrent", False, 0, True, "transferred")])
@pytest.mark.slow
def test_every_step_agrees_with_pythons_observe(tmp_path: Path, kind: str, learning: str, hinted: bool,
                                                new_slots: int, noise: bool, new_from: str) -> None:
    hints = {"open": ["empty"], "closed": ["part"] + ([] if new_slots else ["tool"])} if hinted else {}
    steps, compiled, switches, used = _checked_run(tmp_path, kind, learning, hints, new_slots, noise, new_from)
    assert steps > 1200  # (2.5 s at 500 Hz)
    assert switches >= 3  # both rules decided
    assert used == 3  # every mode found (with new_slots, the tool by a created slot)
    assert compiled > 0.9 * steps, f"only {compiled} of {steps} detector steps compiled"


def test_a_detector_whose_observe_is_replaced_runs_in_python(tmp_path: Path) -> None:
    sc = own(tmp_path, "mode_bank", "sampled")
    robot, names = sc.robot, ["empty", "part", "tool"]
    assert compiled_detector.compiled_detector(Detector(robot, Detection(enabled=True), names)) is not None
    spied = Detector(robot, Detection(enabled=True), names)
    spied.observe = lambda *args, **kwargs: 0  # type: ignore[method-assign]
    assert compiled_detector.compiled_detector(spied) is None
    with native.using("python"):
        assert compiled_detector.compiled_detector(Detector(robot, Detection(enabled=True), names)) is None
