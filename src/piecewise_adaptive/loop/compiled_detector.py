"""A detector's step on the compiled core (``native.detect_step``): ``Detector.observe`` in one call on the steps
whose decision keeps the mode in use or switches to a known one, and Python's ``observe`` on the untouched state for
every other (a new payload or a slot created, a hint that rules the mode in use out, a value the kernel does not
take). A detector whose ``observe`` was replaced runs in Python.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from piecewise_adaptive import native
from piecewise_adaptive._typing import NEW_MODE_STARTS, FloatArray
from piecewise_adaptive.controllers.change_test import MEASURE_TIME, MEDIAN, TRACK, WINSOR
from piecewise_adaptive.controllers.detection import RESOLUTION, Detector

#: detect.cpp's settings vector, in its order
SETTINGS = ("alpha", "beta", "forgetting", "bandwidth", "novelty", "novelty_dwell", "dwell", "hysteresis", "margin",
            "threshold", "learn_time")
#: detect.cpp's output, in its order: the detector's attribute and its shape in (modes k, joints n)
LAYOUT = (("p_last", "kn"), ("beta_last", "kn"), ("w_p", "kn"), ("w_beta", "kn"), ("w_u", "n"), ("memory", "k"),
          ("index", "k"), ("floors", "k"), ("noise", "k2n"), ("measured", "k"), ("evidence", "k2"), ("score", "k2"),
          ("spread", "n"))

_CACHE: weakref.WeakKeyDictionary[Detector, CompiledDetector] = weakref.WeakKeyDictionary()


class CompiledDetector:
    """The compiled step of one ``Detector`` (its settings, hint masks and output layout, fixed when it was built)."""

    def __init__(self, detector: Detector, function: Callable[..., tuple[int, float, float, bool]]) -> None:
        s = detector.settings
        k, n = len(detector.mode_names), detector.robot.nv
        self._k, self._n, self._function = k, n, function
        self._automatic = detector.auto.astype(float)
        self._created = bool(s.new_slots)  # the modes a hint allows then change as slots are taken up
        start = float(NEW_MODE_STARTS.index(s.new_from))  # detect.cpp's kPrior: 0 closest, 1 prior, 2 transferred
        self._settings = np.array([float(getattr(s, name)) for name in SETTINGS]
                                  + [start, RESOLUTION, WINSOR, MEASURE_TIME, TRACK, MEDIAN])
        self._masks: dict[str | None, FloatArray] = {None: np.ones(k)}
        for hint, modes in detector.allowed.items():
            mask = np.zeros(k)
            mask[modes] = 1.0
            self._masks[hint] = mask
        coulomb = detector.robot.layout.coulomb
        self._smooth = detector.robot.n_parameters if coulomb is None else coulomb.start
        self._coulomb = -1 if coulomb is None else coulomb.start
        shapes = {"kn": (k, n), "n": (n,), "k": (k,), "k2n": (k, 2, n), "k2": (k, 2)}
        self._views, start = [], 0
        for name, shape in LAYOUT:
            size = int(np.prod(shapes[shape]))
            self._views.append((name, start, start + size, shapes[shape]))
            start += size
        self._size = start

    def observe(self, det: Detector, q: FloatArray, v: FloatArray, h: float, torque: FloatArray,
                estimates: FloatArray, hint: str | None, pieces: tuple[FloatArray, FloatArray],
                python: bool = True) -> int:
        """``det.observe(q, v, h, torque, estimates, hint, pieces)``, compiled where it keeps the mode in use or
        switches to a known one; elsewhere Python's observe, or with ``python`` False -1 and ``det`` untouched."""
        mask = self._masks.get(hint)
        if mask is not None and hint is not None and self._created:
            mask = np.zeros(self._k)
            mask[det.modes_allowed(hint, self._k)] = 1.0
        if mask is None:  # (an unknown hint: Python's observe names it)
            return det.observe(q, v, h, torque, estimates, hint, pieces) if python else -1
        test, out = det.test, np.empty(self._size)
        inertias = det.regressor.inertias(q, estimates).reshape(self._k, -1)  # every mode's D_i(q)
        code, power, unexplained, alone = self._function(
            estimates, pieces[0], pieces[1], inertias, self._smooth, self._coulomb, v, torque, h, det.p_last,
            det.beta_last, det.v_last, det.v_before, det.v_oldest, det.w_p, det.w_beta, det.w_u, det.memory,
            det.index, det.power, det.floors, det.age, det.since, det.used_for, det.unexplained, det.mode, det.left,
            mask, hint is not None, self._automatic, test.noise.reshape(self._k, 2 * self._n), test.measured,
            test.evidence, test.score, test.spread, self._settings, out)
        if code < 0:
            return det.observe(q, v, h, torque, estimates, hint, pieces) if python else -1
        values: dict[str, Any] = {name: out[a:b].reshape(shape) for name, a, b, shape in self._views}
        det.p_last, det.beta_last, det.w_p, det.w_beta = (values["p_last"], values["beta_last"], values["w_p"],
                                                          values["w_beta"])
        det.w_u, det.memory, det.index, det.floors = values["w_u"], values["memory"], values["index"], values["floors"]
        test.noise, test.measured, test.evidence, test.score = (values["noise"], values["measured"],
                                                                values["evidence"], values["score"])
        test.spread = values["spread"]
        det.v_last, det.v_before, det.v_oldest = v.copy(), det.v_last, det.v_before
        det.power, det.unexplained, det.alone, det.new_payload = power, unexplained, alone, False
        det.since += h
        det.age += h
        det.used_for[det.mode] += h  # (in place, as observe: snapshots copy it)
        if code >= self._k:  # the sequential test's switch (Detector._tested): a declared mode's first use is new
            code -= self._k
            det.new_payload = bool(det.used_for[code] == 0.0)
            det.closest = det.mode if det.new_payload else det.closest
        if code != det.mode:  # a switch (the test's evidence was reset, its unexplained time too)
            det.left, det.mode, det.since = det.mode, code, 0.0
        return det.mode


def compiled_detector(detector: Detector) -> CompiledDetector | None:
    """The compiled step of ``detector`` (built once, kept while it lives), or None where Python's observe runs."""
    function = native.detect_function()
    if function is None or type(detector) is not Detector or "observe" in vars(detector):
        return None
    kernel = _CACHE.get(detector)
    if kernel is None:
        kernel = _CACHE[detector] = CompiledDetector(detector, function)
    return kernel
