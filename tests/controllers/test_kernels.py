"""A controller pickles and deep-copies (controllers.kernels): a compiled one's kernels are built again on load and
the copy steps as the original does; a copy runs on its original's core, Python's where the loader chose Python."""

from __future__ import annotations

import copy
import dataclasses
import pickle
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import native
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.kernels import KERNELS
from piecewise_adaptive.simulation.sampled import HeldTorque
from tests.test_native import own


class _Loop:
    """A loop of our own arm at 500 Hz on its plant (RK4 over the held torque), the mode ``mode(k)`` at sample k."""

    def __init__(self, sc: pa.Scenario) -> None:
        self.sc = sc
        self.plant = HeldTorque([m.robot.copy() for m in sc.modes], np.zeros(4), np.zeros(4))
        self.q, self.v, _ = (x.copy() for x in sc.reference.evaluate(0.0))

    def step(self, k: int, ctrls: Sequence[pa.RealtimeController], told: bool) -> list[np.ndarray]:
        mode = (k * 2e-3 // 0.37) % 2  # empty and part in 0.37 s visits
        given = self.sc.modes[int(mode)].name if told or k == 0 else None
        taus = [c.step(k * 2e-3, self.q, self.v, given) for c in ctrls]
        self.q, self.v = self.plant.advance(int(mode), self.q, self.v, taus[0], 5e-4, 4)
        return taus


def _stepped(tmp_path: Path, kind: str, learning: str, detect: bool) -> tuple[pa.RealtimeController, _Loop]:
    sc = own(tmp_path, kind, "sampled", learning=learning)
    if detect:  # learnt after 0.25 s of a 0.37 s visit: the copies detect the later switches
        detection = Detection(enabled=True, learn_time=0.25, settle=0.1)
        sc = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, detection=detection))
    with native.using("native"):
        ctrl = pa.make_controller(sc)
    loop = _Loop(sc)
    for k in range(300):
        loop.step(k, [ctrl], not detect)
    return ctrl, loop


@pytest.mark.filterwarnings("ignore::piecewise_adaptive.errors.HealthWarning")  # (a first visit left early)
@pytest.mark.parametrize(("kind", "learning", "detect"), [("mode_bank", "gradient", False),
                                                          ("slotine_li_bank", "composite", False),
                                                          ("mode_bank", "concurrent", True)])
def test_a_compiled_controller_copies_and_pickles(tmp_path: Path, kind: str, learning: str, detect: bool) -> None:
    """Mid-run, a deep copy and a pickled copy stay compiled and give the original's torques over 300 more steps (the
    same computation on the same inputs: equal), told switches and the learner's offers among them."""
    ctrl, loop = _stepped(tmp_path, kind, learning, detect)
    assert native.compiled(ctrl.law)
    copies = [copy.deepcopy(ctrl), pickle.loads(pickle.dumps(ctrl))]  # noqa: S301 (our own bytes)
    for other in copies:
        assert native.compiled(other.law)
        assert all(getattr(other.law, name) is not getattr(ctrl.law, name) for name in KERNELS
                   if getattr(ctrl.law, name) is not None)
    used = set()
    for k in range(300, 800):
        taus = loop.step(k, [ctrl, *copies], not detect)
        for tau in taus[1:]:
            np.testing.assert_array_equal(tau, taus[0])
        assert all(c.mode == ctrl.mode for c in copies)
        used.add(ctrl.mode)
    assert len(used) > 1  # switches among the steps compared (told, or detected)
    for other in copies:
        np.testing.assert_array_equal(other.bank.estimates, ctrl.bank.estimates)  # type: ignore[union-attr]


def test_a_copy_loaded_with_the_python_core_runs_python(tmp_path: Path) -> None:
    """The core is chosen when a copy is loaded, as when a law is built: under ``using("python")`` none is built."""
    ctrl, _ = _stepped(tmp_path, "mode_bank", "concurrent", False)
    data = pickle.dumps(ctrl)
    with native.using("python"):
        other = pickle.loads(data)  # noqa: S301 (our own bytes)
    assert not native.compiled(other.law)
    assert other.bounds.compiled is None


def test_a_copy_runs_on_its_originals_core(tmp_path: Path) -> None:
    """A controller built on the Python core copies as one (the core it ran on, whatever is chosen when the copy is
    made): its copy gives its torques exactly."""
    sc = own(tmp_path, "slotine_li_bank", "sampled", learning="concurrent")
    with native.using("python"):
        ctrl = pa.make_controller(sc)
    loop = _Loop(sc)
    for k in range(100):
        loop.step(k, [ctrl], True)
    with native.using("native"):
        copies = [copy.deepcopy(ctrl), pickle.loads(pickle.dumps(ctrl))]  # noqa: S301 (our own bytes)
    assert not any(native.compiled(c.law) for c in copies)
    assert all(c.bounds.compiled is None for c in copies)
    for k in range(100, 300):
        taus = loop.step(k, [ctrl, *copies], True)
        for tau in taus[1:]:
            np.testing.assert_array_equal(tau, taus[0])
