"""The loop's health: say when a run is failing, on which joint and by how much, or stop it.

A ``HealthMonitor`` judges the loop once per ``window`` [s] of control steps (``HealthSettings``): each joint's RMS
tracking error against a bound set from the run itself, the share of samples whose torque was clipped, the norm of
the estimate against its first value, each joint's extremes against its position limits, and (a loop whose period
is known only once it runs) whether the period resolves the closed loop's fastest rate. Between two judgements a
step costs one compiled call (``native.accumulate``; NumPy's seven in-place operations without the core): no
allocation, no Python loop over joints; a judgement allocates a few vectors once per window. The onset of a failure
(a kind failing in a window after one in which it did not) is an event: kept in ``events``, warned of once per kind
(HealthWarning), or with ``on_failure = "stop"`` raised as HealthError before the monitor changes anything.

``step`` takes one control step (RealtimeController); ``rows`` takes the samples of a simulator's log, a window at
a time (the simulators log at a fixed interval, so that every row weighs the same).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from piecewise_adaptive import native
from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.errors import HealthError, HealthWarning
from piecewise_adaptive.result import HealthEvent
from piecewise_adaptive.simulation.settings import HealthSettings

if TYPE_CHECKING:
    from piecewise_adaptive.model.robot import Robot

#: the kinds of failure, in the order a window reports them
KINDS = ("range", "tracking", "clipping", "estimate", "step", "gravity")
LABELS = {"range": "a joint past its range", "tracking": "tracking error", "clipping": "torque clipped",
          "estimate": "estimate drifting", "step": "period too long", "gravity": "torque limit below gravity"}
#: events kept per run (their counts go on in ``counts``)
MAX_EVENTS = 1000
_QUIET: tuple[HealthEvent, ...] = ()

#: (rate [1/s], the gain that sets it, the joint it acts on or "") of a mode's closed loop at q
RateOf = Callable[[int, FloatArray], tuple[float, str, str]]


class HealthMonitor:
    """The health of one loop over ``joints`` with position limits ``lower``/``upper`` [rad or m] (unlimited where
    lower ≥ upper or not finite), torque limits [N·m] (None: none), estimate ``parameters`` and ``modes`` (names);
    ``units`` per joint ("rad" or "m")."""

    def __init__(
        self, settings: HealthSettings, joints: Sequence[str], lower: FloatArray, upper: FloatArray,
        torque_limit: FloatArray | None, parameters: Sequence[str], modes: Sequence[str],
        units: Sequence[str] | None = None, rate: RateOf | None = None,
    ) -> None:
        n = len(joints)
        self.settings = settings
        self.joints, self.parameters, self.modes = list(joints), list(parameters), list(modes)
        self.units = list(units) if units is not None else ["rad"] * n
        self.rate = rate
        self._primed: tuple[int, tuple[float, str, str]] | None = None  # (mode, its rate) taken at a loop's first step
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        limited = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
        self._lower = np.where(limited, lower, -np.inf)
        self._upper = np.where(limited, upper, np.inf)
        self._limit = np.full(n, np.inf) if torque_limit is None else np.broadcast_to(
            np.asarray(torque_limit, dtype=float), (n,)).copy()
        self._e, self._abs, self._at = np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool)
        self._compiled = native.accumulate_function() is not None  # ``step`` accumulates in one compiled call
        self._acc = np.zeros(n)  # Σ e² over the window's terms (its steps, or its log's rows) [rad²]
        self._clips = np.zeros(n)  # samples of the window clipped, per joint
        self._qmax, self._qmin = np.full(n, -np.inf), np.full(n, np.inf)  # the window's extremes of q
        self._dmax, self._dmin = np.full(n, -np.inf), np.full(n, np.inf)  # the run's extremes of q_d
        self._time, self._samples, self._clipped, self._terms = 0.0, 0, 0, 0
        self._rms0: float | None = None  # RMS ‖q − q_d‖ over the first window [rad]
        self._theta0: FloatArray | None = None
        self._norm0 = 0.0
        self._failing: dict[str, int] = {}  # kind failing in the last window -> its event's index (-1: not kept)
        self._warned: set[str] = set()
        self.events: list[HealthEvent] = []
        self.counts = dict.fromkeys(KINDS, 0)
        self.windows = 0
        self._edge = settings.window * (1.0 - 1e-9)  # a window of steps ends at its length less round-off
        self.due = -math.inf  # rows: the time [s] that ends the window (-inf before the first row)
        self._tail: tuple[int, FloatArray | None, FloatArray] = (0, None, self._e)  # rows: the last row's mode, θ̂, q
        self._rehearse()

    def _rehearse(self) -> None:
        """Judge a window of zeros once, its verdict dropped: the first judgement's one-off allocations (NumPy's
        caches, the rate's first call) happen now, not at the end of a loop's first window."""
        n, zeros = len(self.joints), np.zeros(len(self.joints))
        inside = np.clip(zeros, self._lower, self._upper)  # q = 0 brought inside the joint limits (D may be singular
        saved, self._rms0 = self._rms0, 1.0  # at 0: a slide at zero reach)
        try:
            self._judge(0.0, 0, zeros, 1, 1.0, 1, 0, zeros, inside, inside, zeros, zeros, None, inside)
            if self.rate is not None and n:
                self.rate(0, inside)
        finally:
            self._rms0 = saved

    @classmethod
    def of_robot(cls, settings: HealthSettings, robot: Robot, modes: Sequence[str],
                 torque_limit: FloatArray | None = None, *, estimates: bool = True, rate: RateOf | None = None
                 ) -> HealthMonitor:
        """The monitor of a loop on ``robot``: its joints, position limits, units and (``estimates``) parameters."""
        model = robot.model
        units = [robot.joint_unit(j) for j in range(robot.nv)]
        lower, upper = np.array(model.lowerPositionLimit, dtype=float), np.array(model.upperPositionLimit, dtype=float)
        free = _continuous(robot.urdf_xml)  # loaded as revolute within ±2π, but free to turn
        endless = np.array([name in free for name in robot.joint_names], dtype=bool)
        lower[endless], upper[endless] = -np.inf, np.inf
        return cls(settings, robot.joint_names, lower, upper, torque_limit,
                   robot.parameter_names() if estimates else [], modes, units, rate)

    @classmethod
    def of_loop(cls, settings: HealthSettings, robot: Robot | None, n: int, modes: Sequence[str],
                torque_limit: FloatArray, p: int, rate: RateOf | None) -> HealthMonitor:
        """The monitor of a loop over n joints with p estimated parameters: on ``robot`` where it is the loop's
        arm, else on joints and parameters named by their index, unlimited."""
        if robot is None:
            return cls(settings, [f"#{j}" for j in range(n)], np.full(n, -np.inf), np.full(n, np.inf), torque_limit,
                       [f"#{k}" for k in range(p)], modes)
        monitor = cls.of_robot(settings, robot, modes, torque_limit, rate=rate)
        if len(monitor.parameters) != p:
            monitor.parameters = [f"#{k}" for k in range(p)]
        return monitor

    def set_torque_limit(self, limit: FloatArray) -> None:
        """Judge clipping against ``limit`` [N·m or N] from now on."""
        self._limit[:] = limit

    @property
    def enabled(self) -> bool:
        return self.settings.enabled

    # ------------------------------------------------------------------ one control step
    def step(self, t: float, h: float, q: FloatArray, q_des: FloatArray, saturated: bool, tau: FloatArray,
             theta: FloatArray | None, mode: int) -> tuple[HealthEvent, ...]:
        """One control step of ``h`` [s] ending at ``t`` [s] in ``mode`` (index): q and q_d [rad or m], whether τ
        [N·m] was clipped, θ̂ (None without). The events to warn of now (mostly none; ``warn`` them once the step
        is committed); HealthError, with nothing changed, where a failure must stop the loop."""
        if not self.settings.enabled or not h > 0.0:
            return _QUIET
        within = self._time + h < self._edge
        if not (within and self._compiled and native.accumulate(q, q_des, self._e, self._acc, self._qmax, self._qmin,
                                                                 self._dmax, self._dmin)):
            np.subtract(q, q_des, out=self._e)
            np.multiply(self._e, self._e, out=self._e)
            if within:
                np.add(self._acc, self._e, out=self._acc)
                np.maximum(self._qmax, q, out=self._qmax)
                np.minimum(self._qmin, q, out=self._qmin)
                np.maximum(self._dmax, q_des, out=self._dmax)
                np.minimum(self._dmin, q_des, out=self._dmin)
        if within:  # within the window: accumulated in place
            if self._theta0 is None and theta is not None:
                self._first_estimate(theta)
            self._time += h
            self._samples += 1
            self._terms += 1
            if saturated:
                self._clipped += 1
                np.abs(tau, out=self._abs)
                np.greater_equal(self._abs, self._limit, out=self._at)
                np.add(self._clips, self._at, out=self._clips)
            return _QUIET
        # the step that closes the window, judged on copies: a stop leaves the monitor as it was
        clips = self._clips + (np.abs(tau) >= self._limit) if saturated else self._clips
        dmax, dmin = np.maximum(self._dmax, q_des), np.minimum(self._dmin, q_des)
        found = self._judge(t, mode, self._acc + self._e, self._terms + 1, self._time + h, self._samples + 1,
                            self._clipped + int(saturated), clips, np.maximum(self._qmax, q),
                            np.minimum(self._qmin, q), dmax, dmin, theta, q)
        warn = self._close(found, dmax, dmin, self._acc + self._e, self._terms + 1)
        if self._theta0 is None and theta is not None:
            self._first_estimate(theta)
        return warn

    def prime(self, mode: int, q: FloatArray) -> None:
        """Take the closed loop's rate in ``mode`` at q [rad] now (a loop's first step), for the period check at the
        first window's end: there it cost up to 1 ms inside a step, the first time in a process."""
        if self.rate is not None and self.windows == 0 and self.settings.enabled:
            self._primed = (mode, self.rate(mode, q))

    def before_run(self, event: HealthEvent | None, stacklevel: int = 3) -> None:
        """A failure found before the first step (``torque_budget``): kept in ``events`` and counted, then warned
        of, or raised (HealthError) with ``on_failure = "stop"``; nothing without an event or with the monitor
        off."""
        if event is None or not self.settings.enabled:
            return
        self.counts[event.kind] += 1
        if len(self.events) < MAX_EVENTS:
            self.events.append(event)
        self._warned.add(event.kind)
        if self.settings.on_failure == "stop":
            raise HealthError(event.t, event.mode, event.kind, event.joint, event.value, event.message, before=True)
        warnings.warn(HealthWarning(event.message), stacklevel=stacklevel)

    def warn(self, events: Sequence[HealthEvent], stacklevel: int = 3) -> None:
        """HealthWarning for each of ``events`` (what ``step`` returned)."""
        for event in events:
            warnings.warn(f"{event.message} (the run goes on: its later failures are counted in the run's "
                          "info.health, not warned of; [simulation.health] on_failure = 'stop' stops it)",
                          HealthWarning, stacklevel=stacklevel)

    # ------------------------------------------------------------------ a log's rows
    def rows(self, t: FloatArray, q: FloatArray, q_des: FloatArray, clipped: IntArray, tau: FloatArray | None,
             theta: FloatArray | None, mode: IntArray, interval: float, per_row: int) -> None:
        """Logged samples in time order, one every ``interval`` [s] and ``per_row`` control samples: t [s], q and
        q_d [rad or m], ``clipped`` samples since the row before, τ at the rows [N·m] (None: not known), θ̂ at the
        rows (None without), the mode (index). Each window whose end they reach is judged: a failure warns (the
        first of its kind) or raises HealthError (stop). The rows of a window not ended wait for the next call."""
        if not self.settings.enabled or not len(t):
            return
        if self.due == -math.inf:
            self.due = float(t[0]) + self.settings.window
        if self._theta0 is None and theta is not None:
            self._first_estimate(theta[0])
        i = 0
        while True:
            j = int(np.searchsorted(t, self.due, side="left"))
            if j > i:
                self._add_rows(q[i:j], q_des[i:j], clipped[i:j], None if tau is None else tau[i:j], interval,
                               per_row)
                self._tail = (int(mode[j - 1]), None if theta is None else theta[j - 1], q[j - 1])
            if j >= len(t):
                return
            if self._samples:  # else a window without a row (a gap in the log): nothing to judge
                last_mode, last_theta, last_q = self._tail  # the window's last row, maybe of an earlier call
                found = self._judge(self.due, last_mode, self._acc, self._terms, self._time, self._samples,
                                    self._clipped,
                                    self._clips, self._qmax, self._qmin, self._dmax, self._dmin, last_theta, last_q)
                self.warn(self._close(found, self._dmax.copy(), self._dmin.copy(), self._acc, self._terms),
                          stacklevel=5)
            self.due += self.settings.window
            i = j

    def _add_rows(self, q: FloatArray, q_des: FloatArray, clipped: IntArray, tau: FloatArray | None,
                  interval: float, per_row: int) -> None:
        e = q - q_des
        self._acc += np.einsum("ij,ij->j", e, e)
        self._terms += len(q)
        self._time += interval * len(q)
        self._samples += per_row * len(q)
        self._clipped += int(clipped.sum())
        np.maximum(self._qmax, q.max(axis=0), out=self._qmax)
        np.minimum(self._qmin, q.min(axis=0), out=self._qmin)
        np.maximum(self._dmax, q_des.max(axis=0), out=self._dmax)
        np.minimum(self._dmin, q_des.min(axis=0), out=self._dmin)
        if tau is not None and clipped.any():
            self._clips += np.count_nonzero((np.abs(tau) >= self._limit) & (clipped > 0)[:, None], axis=0)

    # ------------------------------------------------------------------ judgement
    def _estimates(self, theta: FloatArray) -> FloatArray:
        """θ̂ as rows of parameters: every slot of a log's row, or the active estimate (the head of a law's state)."""
        p = len(self.parameters) or theta.shape[-1]
        return theta.reshape(-1, p) if theta.ndim == 2 else theta[:p].reshape(1, p)

    def _first_estimate(self, theta: FloatArray) -> None:
        rows = self._estimates(theta)
        norm = float(np.linalg.norm(rows, axis=1).max())
        if norm > 0.0:
            self._theta0, self._norm0 = rows.copy(), norm

    def _judge(self, t: float, mode: int, acc: FloatArray, terms: int, time: float, samples: int, clipped: int,
               clips: FloatArray, qmax: FloatArray, qmin: FloatArray, dmax: FloatArray, dmin: FloatArray,
               theta: FloatArray | None, q: FloatArray) -> list[HealthEvent]:
        """The kinds failing over a window ending at t [s], each on its worst joint."""
        s, out = self.settings, []
        name = self.modes[mode] if 0 <= mode < len(self.modes) else str(mode)

        def event(kind: str, joint: str, value: float, bound: float, detail: str) -> None:
            out.append(HealthEvent(kind, t, name, joint, value, bound,
                                   f"health: {LABELS[kind]} at t = {t:.6g} s in mode {name!r}: {detail}", t - time, t))

        over = np.maximum(qmax - self._upper, self._lower - qmin)
        j = int(np.argmax(over))
        if over[j] > s.range_margin:
            unit, high = self.units[j], qmax[j] - self._upper[j] >= self._lower[j] - qmin[j]
            event("range", self.joints[j], float(over[j]), s.range_margin,
                  f"joint {self.joints[j]!r} reached {qmax[j] if high else qmin[j]:.4g} {unit}, {over[j]:.3g} {unit} "
                  f"past its range [{self._lower[j]:.4g}, {self._upper[j]:.4g}] (range_margin {s.range_margin:g})")
        bound = self._error_bound(dmax, dmin)
        if bound is not None:
            rms = np.sqrt(acc / terms)
            ratio = rms / bound
            j = int(np.argmax(ratio))
            if not ratio[j] <= 1.0:
                unit = self.units[j]
                event("tracking", self.joints[j], float(rms[j]), float(bound[j]),
                      f"joint {self.joints[j]!r} tracked with an RMS error of {rms[j]:.3g} {unit} over the last "
                      f"{time:.3g} s, beyond its bound of {bound[j]:.3g} {unit} ({self._bound_rule()})")
        if samples and clipped > s.clip_share * samples:
            j = int(np.argmax(clips))
            joint = self.joints[j] if clips[j] > 0 else ""
            unit = "N" if joint and self.units[j] == "m" else "N·m"
            on = f"joint {joint!r}'s torque most often at its limit of {self._limit[j]:.4g} {unit}" if joint else \
                "the torque at its limit"
            event("clipping", joint, clipped / samples, s.clip_share,
                  f"{on}: {clipped} of the last {samples} samples ({clipped / samples:.0%}) clipped, "
                  f"more than clip_share = {s.clip_share:g} (adaptation pauses on a clipped sample; the arm cannot "
                  "follow this reference with these limits)")
        if theta is not None and self._theta0 is not None:
            found = self._drift(theta)
            if found is not None:
                event("estimate", *found)
        if self.rate is not None and self.windows == 0 and samples:
            period = time / samples
            primed = self._primed
            rate, gain, joint = primed[1] if primed is not None and primed[0] == mode else self.rate(mode, q)
            if rate * period > 1.0:
                event("step", joint, rate * period, 1.0,
                      f"steps of {period:.3g} s cannot follow the closed loop's rate of {rate:.3g} 1/s (set by "
                      f"{gain}): |λ| T = {rate * period:.2g} > 1; step at {math.ceil(rate):g} Hz or more, or lower "
                      "that gain")
        return out

    def _error_bound(self, dmax: FloatArray, dmin: FloatArray) -> FloatArray | None:
        """Each joint's bound on the window's RMS tracking error (None before the first window ends)."""
        s = self.settings
        if s.error_bound is not None:
            return np.full(self._acc.shape, s.error_bound)
        if self._rms0 is None:
            return None
        span = np.where(dmax >= dmin, dmax - dmin, 0.0)
        out: FloatArray = np.maximum(s.error_floor, np.minimum(s.error_factor * self._rms0, s.reference_share * span))
        return out

    def _bound_rule(self) -> str:
        """How ``_error_bound`` was set, for a message (formatted only when one is given)."""
        s = self.settings
        if s.error_bound is not None:
            return "error_bound"
        return (f"max(error_floor {s.error_floor:g}, min({s.error_factor:g} × the first window's RMS "
                f"{self._rms0:.3g}, {s.reference_share:g} × the span of its q_d so far))")

    def _drift(self, theta: FloatArray) -> tuple[str, float, float, str] | None:
        """(joint, ‖θ̂‖/‖θ̂(0)‖, drift, message) when the estimate has drifted or is not finite; else None."""
        rows = self._estimates(theta)
        ratio = math.sqrt(float(np.einsum("ij,ij->i", rows, rows).max())) / self._norm0  # (NaN where θ̂ is)
        if ratio <= self.settings.drift or self._theta0 is None:
            return None
        base, p = self._theta0, rows.shape[1]
        change = np.abs(rows - (base if base.shape == rows.shape else base[:1]))
        k = int(np.argmax(np.where(np.isnan(change), np.inf, change))) % p
        parameter = self.parameters[k] if k < len(self.parameters) else f"#{k}"
        joint = self._joint_of(k)
        return joint, ratio, self.settings.drift, (
            f"the estimate's norm is {ratio:.3g} × its first value (more than drift = {self.settings.drift:g}), "
            f"parameter {parameter!r} the furthest from its start: the estimate drifts without bound (lower the "
            "adaptation gain, add sigma or bounds, or check the reference's excitation)")

    def _joint_of(self, k: int) -> str:
        """The joint of parameter k: 10 inertial parameters per body, then one armature (and friction) per joint."""
        n = len(self.joints)
        if not n or len(self.parameters) < 10 * n:
            return ""
        return self.joints[k // 10] if k < 10 * n else self.joints[(k - 10 * n) % n]

    def _close(self, found: list[HealthEvent], dmax: FloatArray, dmin: FloatArray, acc: FloatArray, terms: int
               ) -> tuple[HealthEvent, ...]:
        """Stop on a failure (HealthError, nothing changed) or commit the window: onsets recorded, the window reset;
        the events to warn of (each kind's first)."""
        if found and self.settings.on_failure == "stop":
            first = found[0]
            raise HealthError(first.t, first.mode, first.kind, first.joint, first.value, first.message)
        if self._rms0 is None and terms:
            self._rms0 = math.sqrt(float(acc.sum()) / terms)
        self._dmax[:], self._dmin[:] = dmax, dmin
        self._acc[:] = 0.0
        self._clips[:] = 0.0
        self._qmax[:], self._qmin[:] = -np.inf, np.inf
        self._time, self._samples, self._clipped, self._terms = 0.0, 0, 0, 0
        self.windows += 1
        onsets = [e for e in found if e.kind not in self._failing]
        failing = {}
        for e in found:
            if e.kind in self._failing:  # the same failure goes on: its episode lasts one window longer
                index = failing[e.kind] = self._failing[e.kind]
                if index >= 0:
                    last = self.events[index]
                    self.events[index] = dataclasses.replace(last, end=e.end, windows=last.windows + 1)
                continue
            self.counts[e.kind] += 1
            failing[e.kind] = len(self.events) if len(self.events) < MAX_EVENTS else -1
            if failing[e.kind] >= 0:
                self.events.append(e)
        self._failing = failing
        warn = tuple(e for e in onsets if e.kind not in self._warned)
        self._warned.update(e.kind for e in warn)
        return warn


def _continuous(urdf_xml: str | None) -> set[str]:
    """The names of a URDF's continuous joints (none without a URDF)."""
    if not urdf_xml or "continuous" not in urdf_xml:
        return set()
    root = ET.fromstring(urdf_xml)  # noqa: S314 (the robot's own checked URDF)
    return {str(j.get("name")) for j in root.iter("joint") if j.get("type") == "continuous"}
