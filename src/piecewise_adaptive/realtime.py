"""The controller as a robot's loop runs it: ``step(t, q, q̇, mode)`` at the control period.

The estimate is updated by a discrete-time rule (explicit Euler over the time since the last step)
from the same law as the continuous-time simulation; q̈, where the law reads it, is the caller's
``a_meas`` or a backward difference of the velocities. Every input is checked before anything
changes, so a bad call leaves the bank as it was. The state is of fixed size: nothing grows with
the length of a run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers import BankLaw, Controller
from piecewise_adaptive.errors import ConfigError, ShapeError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.reference import Reference

if TYPE_CHECKING:
    from piecewise_adaptive.scenario import Scenario

FloatArray = NDArray[np.float64]


class RealtimeController:
    """A control law with its own state for a sampled loop: ``tau = ctrl.step(t, q, v, mode=...)``."""

    def __init__(
        self, law: Controller, reference: Reference, mode_names: list[str], torque_limit: ArrayLike | None = None
    ) -> None:
        """``torque_limit`` [N·m] per joint (None: none): torques are clipped, and adaptation pauses on a
        clipped sample (anti-windup: the law's error model does not hold while the actuator saturates)."""
        self.law = law
        self.reference = reference
        self.mode_names = list(mode_names)
        self.n = reference.n
        self._mode: int | None = None
        self._z = np.zeros(law.n_state)
        self._t: float | None = None
        self._v_prev = np.zeros(self.n)
        self.limit = np.full(self.n, np.inf) if torque_limit is None else np.broadcast_to(
            np.asarray(torque_limit, dtype=float), (self.n,)).copy()
        self.saturated = False

    @property
    def bank(self) -> ModeBank | None:
        """The estimates (the active slot brought up to date), or None for a law without estimates."""
        self.flush()
        return self.law.bank if isinstance(self.law, BankLaw) else None

    @property
    def estimate(self) -> FloatArray:
        """The active estimate θ̂ (empty for a law without one)."""
        return self._z

    def flush(self) -> None:
        """Write the active estimate back into the bank (``bank`` and a mode switch do it too)."""
        if isinstance(self.law, BankLaw) and self._mode is not None:
            self.law.bank.estimates[int(self.law.bank.slot_of_mode[self._mode])] = self._z

    def step(
        self, t: float, q: ArrayLike, v: ArrayLike, mode: str | int, a_meas: ArrayLike | None = None
    ) -> FloatArray:
        """Joint torques u [N·m] for time t [s], measured q [rad] and q̇ [rad/s], in ``mode``."""
        q_, v_ = self._vector(q, "q [rad]"), self._vector(v, "v [rad/s]")
        a_ = None if a_meas is None else self._vector(a_meas, "a_meas [rad/s²]")
        index = self._index(mode)
        if not isinstance(t, (int, float)) or isinstance(t, bool) or not math.isfinite(t):
            raise ConfigError("t [s]", t, "a finite number")
        if self._t is not None and t <= self._t:
            raise ConfigError("t [s]", t, f"a time after the previous step's {self._t!r} (time cannot go back)")
        # every check passed: only now does the state change
        law = self.law
        if index != self._mode:
            if self._mode is not None:
                law.end_segment(self._mode, self._z.copy())
            self._z = law.begin_segment(index)
            self._mode = index
        qd, vd, ad = self.reference.evaluate(float(t))
        raw = law.torque(float(t), q_, v_, self._z, qd, vd, ad)
        tau: FloatArray = np.clip(raw, -self.limit, self.limit)
        self.saturated = bool(np.any(tau != raw))
        if self._t is not None and law.n_state and not self.saturated:
            h = float(t) - self._t
            a = a_ if a_ is not None else (v_ - self._v_prev) / h
            self._z += h * law.state_derivative(q_, v_, a, self._z, qd, vd, ad)
            law.post_step(self._z)
        self._t = float(t)
        self._v_prev[:] = v_
        return tau

    def _vector(self, value: ArrayLike, what: str) -> FloatArray:
        out = np.asarray(value, dtype=float)
        if out.shape != (self.n,):
            raise ShapeError(what, out.shape, (self.n,))
        if not np.all(np.isfinite(out)):
            raise ConfigError(what, out.tolist(), "finite numbers")
        return out

    def _index(self, mode: str | int) -> int:
        return _checks.mode_index(mode, self.mode_names)


def make_controller(scenario: Scenario | str | Path, bank: ModeBank | None = None) -> RealtimeController:
    """The scenario's law as a RealtimeController (``scenario`` a Scenario, a TOML path or a bundled name)."""
    from piecewise_adaptive.scenario import load_scenario  # noqa: PLC0415 (scenario imports this module)

    sc = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
    return RealtimeController(sc.build_controller(bank), sc.reference, sc.mode_names)
