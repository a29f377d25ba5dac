"""The controller as a robot's loop runs it: ``tau = ctrl.step(t, q, q̇, mode)`` at the control period.

The estimate is updated by explicit Euler (``estimate_update``) of the continuous-time law, q̈ is ``a_meas`` or a
backward difference; a step is all or nothing (every input checked first, a failure leaves the state as it was), of
fixed size, one call into the compiled core (``native``) in the previous step's mode where it can, else Python, and
watched by a health monitor. Its policy for faulty samples, and why: the site's "The digital loop" page.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import MEASURED_TORQUES, FloatArray, MeasuredTorque
from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.controllers.base import Controller, LoopState
from piecewise_adaptive.errors import ConfigError, EstimateConsistencyError, UnknownNameError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.loop import compiled_step, estimate_update
from piecewise_adaptive.loop.input_bounds import MAX_TIME_STEP, RANGE_SLACK, InputBounds
from piecewise_adaptive.loop.inputs import A_MEAS, TAU_MEAS, LoopInputs, Q, V, finite
from piecewise_adaptive.loop.visits import LoopVisits, VisitLog
from piecewise_adaptive.reference import Reference

if TYPE_CHECKING:
    from piecewise_adaptive.simulation.health import HealthMonitor
    from piecewise_adaptive.simulation.settings import HealthSettings

#: [typical periods] the longest Euler step of an update: within Euler's stability region (|λ|h < 2) wherever the
#: health monitor's period check (|λ| T ≤ 1) passes; a later sample adapts over this much, not over its whole gap
LATE = 1.5


class RealtimeController:
    """A law with its own state for a sampled loop: ``tau = ctrl.step(t, q, v, mode=...)``.

    ``reference`` (optional) gives q_d, q̇_d, q̈_d when ``step`` is not handed them. ``torque_limit`` [N·m] (one or one
    per joint; None: none): torques are clipped and adaptation pauses on a clipped sample (anti-windup). ``max_gap``
    [typical periods]: a step more than this after the last fresh sample does not adapt (counted in ``skipped``); one
    more than 1.5 periods (``LATE``) after it adapts over 1.5 periods; a sample repeating the last fresh q and q̇
    exactly only controls (``visits()`` counts each kind). ``max_speed`` [rad/s or m/s] (default ten times the model's
    velocity limits), ``range_slack`` [share of a range's width] and ``max_time_step`` [s]: a measured speed or time
    step beyond them, or a position further outside its range than ``range_slack`` of its width, is refused as bad
    input (``bounds``). ``health``: the thresholds of the loop's health monitor, ``health`` (default
    ``HealthSettings()``: warn; ``HealthSettings(enabled=False)`` turns it off); the steps after a gap are not judged.
    With ``on_failure = "stop"`` a failing loop's steps are refused (HealthError) until ``set_health``.
    ``measured_torque``: what a step's ``tau_meas`` is, "sampled" (a torque sensor read at t with q and q̇: the torque
    over the last period is taken linear between two such samples) or "held" (the torque the drive applied over the
    period that ends at t, e.g. a simulated plant's zero-order hold). Raises ConfigError (neither a reference nor
    ``n``, ``max_gap`` ≤ 0, a bad bound or torque limit), ShapeError (a torque limit not one number nor n),
    UnknownNameError (``measured_torque``), HealthError (``on_failure = "stop"``: a limit below a pose's gravity).
    """

    def __init__(
        self, law: Controller, reference: Reference | None, mode_names: list[str], n: int | None = None,
        torque_limit: ArrayLike | None = None, max_gap: float = 10.0, health: HealthSettings | None = None,
        measured_torque: MeasuredTorque = "sampled", max_speed: ArrayLike | None = None,
        max_time_step: float = MAX_TIME_STEP, range_slack: float = RANGE_SLACK,
    ) -> None:
        if reference is None and n is None:
            raise ConfigError("RealtimeController", "neither a reference nor n", "a reference or the number of joints")
        self.law = law
        self.reference = reference
        created = getattr(law, "detector", None)  # a detecting law's created slots come after the declared modes
        self.mode_names = list(mode_names) + ([] if created is None else created.mode_names[len(mode_names):])
        self.n = int(n if n is not None else reference.n)  # type: ignore[union-attr]
        robot = getattr(law, "robot", None) or next(iter(getattr(law, "robots", [])), None)
        self._inputs = LoopInputs(self.n, robot is not None and bool(robot.prismatic.any()),
                                  () if robot is None else robot.joint_names)
        self._mode: int | None = None
        self._z = np.zeros(law.n_state)
        self._z_next = np.zeros(law.n_state)  # the compiled step's output, swapped with _z when it commits
        self._told: object = None  # the mode argument of the last step, as given
        self._gap = math.inf  # max_gap × the median of the recent periods [s]
        self._longest = math.inf  # LATE × that median: the longest Euler step [s]
        self._t: float | None = None
        self._t_fresh = -math.inf  # the time of the last fresh sample (not a repeat) [s]
        self._v_prev = np.zeros(self.n)  # q̇ and q of the last fresh sample
        self._q_prev = np.zeros(self.n)
        self._tau_prev = np.zeros(self.n)
        self._tau_sum = np.zeros(self.n)  # ∫ of the commands held from the last fresh sample to the last step [N·m·s]
        self._tau_meas: FloatArray | None = None  # the last step's measured torque (None: that step had none)
        self._p = law.estimate_shape[1]
        self._learns = law.n_state > self._p  # z carries the filtered torque: the law learns from it
        self._periods: list[float] = []
        self._state = LoopState(self.n)
        #: the torque limit per joint [N·m or N] (inf: none)
        self.limit = _checks.limits(torque_limit, self.n, "torque_limit [N·m]").copy()
        self._limited = bool(np.isfinite(self.limit).any())
        self.max_gap = _checks.positive(max_gap, "max_gap [periods]")
        self.measured_torque: MeasuredTorque = _checks.choice(measured_torque, MEASURED_TORQUES, "measured_torque")
        self.saturated = False  #: whether the last step clipped a torque
        self.skipped = 0  #: steps that came after a gap and did not adapt, in all
        self.refused = 0  #: steps refused, in all (visits() has them per visit)
        self.visit_log = VisitLog()  # what each step was, per stay in a mode
        self._robot = robot
        #: what a measured state may be (input_bounds): refused beyond it, by joint, before any work
        self.bounds = InputBounds.of_robot(robot, max_speed, max_time_step, range_slack) if robot is not None and \
            robot.nv == self.n else None
        self.health: HealthMonitor
        self.set_health(health)
        from piecewise_adaptive.simulation import torque_budget  # noqa: PLC0415 (simulation imports this module)

        if self.health.enabled:  # a limit below the gravity of the reference's poses: named now
            self.health.before_run(torque_budget.of_loop(self._robot if self._robot is not None and
                                                         self._robot.nv == self.n else None, self.reference,
                                                         self.bank, self.limit, len(mode_names), self.health.units), 4)

    def set_health(self, settings: HealthSettings | None = None) -> None:
        """A new health monitor, with ``settings`` (None: the current ones, or the defaults): its windows, counts
        and events start again from the next step."""
        from piecewise_adaptive.simulation.health import HealthMonitor  # noqa: PLC0415 (simulation imports this module)
        from piecewise_adaptive.simulation.settings import HealthSettings  # noqa: PLC0415
        from piecewise_adaptive.simulation.step_check import loop_rate  # noqa: PLC0415

        previous = getattr(self, "health", None)
        chosen = settings or (previous.settings if previous is not None else HealthSettings())
        robot = self._robot if self._robot is not None and self._robot.nv == self.n else None
        rate = None if robot is None else functools.partial(loop_rate, self.law, robot)  # picklable
        self.health = HealthMonitor.of_loop(chosen, robot, self.n, self.mode_names, self.limit, self._p, rate)

    @property
    def bank(self) -> ModeBank | None:
        """The estimates, always up to date (every step writes the active slot), or None without estimates."""
        return self.law.bank if isinstance(self.law, BankLaw) else None

    @property
    def estimate(self) -> FloatArray:
        """The active estimate θ̂ (a copy; empty for a law without one)."""
        return self._z[: self._p].copy()

    @property
    def mode(self) -> str | None:
        """The mode of the last step (None before the first): the one told, or the one detected."""
        return None if self._mode is None else self.mode_names[self._mode]

    @property
    def mode_used(self) -> int | None:
        """Index of the mode the last step used (None before the first)."""
        return self._mode

    @property
    def indices(self) -> FloatArray | None:
        """The detection indices J_i of every mode at the last step [-] (None without detection)."""
        detector = getattr(self.law, "detector", None)
        return None if detector is None else np.asarray(detector.index).copy()

    def set_torque_limit(self, limit: ArrayLike | None) -> None:
        """Clip from the next step on at ``limit`` [N·m or N] per joint (one number for all; None or inf: none), e.g.
        a drive that derates; the health monitor judges clipping against it. Raises ShapeError (not one number nor n)
        or ConfigError (not positive), nothing changed."""
        value = _checks.limits(limit, self.n, "torque_limit [N·m]")
        self.limit[:] = value
        self._limited = bool(np.isfinite(value).any())
        self.health.set_torque_limit(value)

    def visits(self) -> LoopVisits:
        """One row per stay in a mode (its last 256), in time order (copies): ``mode``, ``number``, ``start`` and
        ``end`` [s], its ``steps``, and how many ``adapted``, were ``repeated``, came ``late``, were ``skipped``,
        ``clipped`` or ``refused``, and updates ``shortened`` to keep the estimate consistent."""
        return self.visit_log.table()

    def step(
        self, t: float, q: ArrayLike, v: ArrayLike, mode: str | int | None = None, a_meas: ArrayLike | None = None,
        *, q_des: ArrayLike | None = None, v_des: ArrayLike | None = None, a_des: ArrayLike | None = None,
        hint: str | None = None, tau_meas: ArrayLike | None = None,
    ) -> FloatArray:
        """Joint torques u [N·m] for time t [s], measured q [rad] and q̇ [rad/s], in ``mode`` (name or index).

        A prismatic joint's are in [N], [m], [m/s]. ``q_des``, ``v_des``, ``a_des`` [rad, rad/s, rad/s²]: the desired
        state from your planner (all three, or none to use the controller's reference). ``a_meas`` [rad/s²]: measured
        q̈ for the laws that read it. A controller built with detection takes ``mode=None`` (it decides; ``mode_used``
        and ``indices`` say what it chose) and an optional ``hint`` (one of its detection hints, e.g. "closed"); a
        mode given to it is taken as told. ``tau_meas`` [N·m]: the joint torque the robot measured at t (its torque
        sensors, or motor currents times torque constants, friction included): what composite and concurrent
        learning and detection learn from; without it they use the torque this controller commanded.

        Raises, with nothing changed but the count of refused steps: ConfigError or ShapeError (a wrong length, a
        value not finite or beyond physical sense, t not after the last step's, a desired state given in part),
        UnknownNameError (an unknown mode or hint), HealthError (``on_failure = "stop"``), EstimateConsistencyError or
        EstimateBoundError (an update that leaves the consistent set even halved), EstimateInertiaError (D̂ singular).
        """
        try:
            return self._step(t, q, v, mode, a_meas, q_des, v_des, a_des, hint, tau_meas)
        except Exception:
            self.refused += 1
            self.visit_log.refuse()
            raise

    def _step(
        self, t: float, q: ArrayLike, v: ArrayLike, mode: str | int | None, a_meas: ArrayLike | None,
        q_des: ArrayLike | None, v_des: ArrayLike | None, a_des: ArrayLike | None, hint: str | None,
        tau_meas: ArrayLike | None,
    ) -> FloatArray:
        compiled = compiled_step.compiled_for(self.law)  # None without one or once a compiled method is replaced
        told, switch = (False, None) if compiled is None else compiled_step.told(compiled, mode, self._told, self._mode,
                                                                                  self.mode_names)
        if (told and (hint is None or compiled.detects) and self._t is not None  # type: ignore[union-attr]
                and type(q) is np.ndarray and type(v) is np.ndarray and q.dtype == _F64 and v.dtype == _F64
                and (a_meas is None or (type(a_meas) is np.ndarray and a_meas.shape == (self.n,)
                                        and a_meas.dtype == _F64))
                and type(t) in _TIMES
                and self._t < t < math.inf and q.shape == v.shape == (self.n,)):
            meas = None if tau_meas is None else self._inputs.vector(tau_meas, TAU_MEAS)  # unread by a compiled law
            bounds = self.bounds  # (outside them, or not finite: the Python path says which)
            if bounds is None or (t - self._t <= bounds.max_time_step and bounds.inside(q, v)):
                if meas is not None and bounds is not None:
                    bounds.check_torque(meas)
                tau = self._step_native(compiled, float(t), q, v, a_meas, q_des, v_des, a_des, meas, hint, switch)  # type: ignore[arg-type]
                if tau is not None:
                    self._told = mode
                    return tau
        return self._step_python(t, q, v, mode, a_meas, q_des, v_des, a_des, hint, tau_meas)

    def _step_native(
        self, compiled: compiled_step.Compiled, t: float, q: FloatArray, v: FloatArray, a_meas: FloatArray | None,
        q_des: ArrayLike | None, v_des: ArrayLike | None, a_des: ArrayLike | None, tau_meas: FloatArray | None,
        hint: str | None = None, switch: int | None = None,
    ) -> FloatArray | None:
        """A compiled step in the last step's mode or told to ``switch``; None where it is Python's (nothing done)."""
        if q_des is None and v_des is None and a_des is None and self.reference is not None:
            qd, vd, ad = self.reference.evaluate(t)
        elif type(q_des) is type(v_des) is type(a_des) is np.ndarray and q_des.dtype == v_des.dtype == a_des.dtype \
                == _F64 and q_des.shape == v_des.shape == a_des.shape == q.shape:
            qd, vd, ad = q_des, v_des, a_des  # (one not finite: the kernel refuses it)
        elif q_des is not None and v_des is not None and a_des is not None:
            qd, vd, ad = self._inputs.desired(t, q_des, v_des, a_des, self.reference)
        else:
            return None
        h = t - self._t  # type: ignore[operator]
        fresh = t - self._t_fresh  # the finite difference's step
        law, mode = self.law, self._mode
        if mode is None:
            return None
        tau, measured, a = np.empty(self.n), a_meas is not None, v if a_meas is None else a_meas
        try:
            out = compiled_step.step(self, compiled, mode, law._slot, t, fresh, min(fresh, self._longest), q, v,  # type: ignore[attr-defined]
                                     measured, a, qd, vd, ad, tau_meas, tau, hint) if switch is None else \
                compiled_step.switched(self, compiled, switch, fresh, min(fresh, self._longest), q, v, measured, a, qd,
                                       vd, ad, tau)
        except TypeError:  # an array the binding cannot take as it is (a planner's q_des as a list, say): Python
            return None
        if (code := out.code) < 0:
            return None
        mode, slot = out.mode, law._slot  # type: ignore[attr-defined]  # (the mode a detector switched to)
        saturated = bool(code & 1)
        started = self._z if out.started is None else out.started  # the estimate the step began from
        # judged before the commit: a stop leaves the controller as it was
        events = self.health.step(t, h, q, qd, saturated, tau, self._z_next if code & 2 else started, mode) \
            if fresh <= self._gap else ()
        if events:  # warned before the commit: a warning made an error (-W error) refuses the step whole
            with compiled_step.undone_on_error(out.undo):  # (and so the detector's step, taken before)
                self.health.warn(events, stacklevel=5)
        # adapted: the new estimate is the state, and the bank's slot (as a switch's new slot's is)
        self._z, self._z_next = (self._z_next, self._z) if code & 2 else (started, self._z_next)
        if code & 2 or out.started is not None:
            law.bank.estimates[slot] = self._z[: self._p]  # type: ignore[attr-defined]
        if out.commit is not None:
            out.commit()
        self._mode = mode
        self._commit(t, h, code, fresh, mode, q, v, tau, tau_meas)
        return tau

    def _commit(self, t: float, h: float | None, code: int, fresh: float, mode: int, q: FloatArray, v: FloatArray,
                tau: FloatArray, tau_meas: FloatArray | None) -> None:
        """The loop's bookkeeping after a step in ``mode`` succeeded (mode and estimate committed): ``code`` saturated |
        adapted << 1 | repeated << 2 (as the compiled step's), ``fresh`` [s] the time since the last fresh sample."""
        saturated, repeated = bool(code & 1), bool(code & 4)
        skipped = not code & 7 and h is not None and fresh > self._gap and bool(self.law.n_state)
        self.skipped += skipped
        self.visit_log.step(t, mode, self.mode_names[mode], code, fresh > self._longest, skipped)
        if h is None:  # the first step: the closed loop's rate taken now, not in the step that ends the first window
            self.health.prime(mode, q)
        else:
            periods = self._periods
            periods.append(h)
            del periods[:-9]
            typical = sorted(periods)[len(periods) // 2]
            self._gap, self._longest = self.max_gap * typical, LATE * typical
        if repeated:  # the command held over the period that ended here, summed until the next fresh sample
            self._tau_sum += h * self._tau_prev  # type: ignore[operator]  # (a repeated step is never the first)
        else:
            if self._t != self._t_fresh:  # (the last step was repeated: its command is in the sum; else it is 0)
                self._tau_sum[:] = 0.0
            self._t_fresh = t
            self._v_prev[:] = v
            self._q_prev[:] = q
            self._tau_meas = None if tau_meas is None else tau_meas.copy()  # (a stale sample's is stale too)
        self._tau_prev[:] = tau
        self._t, self.saturated = t, saturated

    def _step_python(
        self, t: float, q: ArrayLike, v: ArrayLike, mode: str | int | None, a_meas: ArrayLike | None,
        q_des: ArrayLike | None, v_des: ArrayLike | None, a_des: ArrayLike | None, hint: str | None,
        tau_meas: ArrayLike | None,
    ) -> FloatArray:
        inputs = self._inputs
        q_, v_ = inputs.vector(q, Q), inputs.vector(v, V)
        a_ = None if a_meas is None else inputs.vector(a_meas, A_MEAS)
        meas = None if tau_meas is None else inputs.vector(tau_meas, TAU_MEAS)
        detector = getattr(self.law, "detector", None)
        if mode is None:
            if detector is None:
                raise ConfigError("mode", None, "a mode name or index (this controller is told its mode; build it "
                                                "with [detection] enabled = true to let it detect)")
            index = self._mode if self._mode is not None else self.law.mode
        else:
            index = _checks.mode_index(mode, self.mode_names)
        if hint is not None and detector is None:
            raise ConfigError("hint", hint, "None: this controller does not detect modes (build it with [detection] "
                                            "enabled = true and hints)")
        if hint is not None and detector is not None and hint not in detector.allowed:
            raise UnknownNameError("detection hint", hint, sorted(detector.allowed))
        given: object = t  # typed a float; a 0-d array of a number is one too
        if isinstance(given, np.ndarray) and given.ndim == 0 and given.dtype.kind in "fiu":
            t = given.item()
        if (not isinstance(t, (int, float, np.integer, np.floating)) or isinstance(t, (bool, np.bool_))
                or not math.isfinite(t)):
            raise ConfigError("t [s]", t, "a finite number")
        t = float(t)
        if self._t is not None and t <= self._t:
            raise ConfigError("t [s]", t, f"a time strictly later than the previous step's {self._t!r} s")
        if self.bounds is not None:
            if self._t is not None:
                self.bounds.check_step(t, self._t)
            self.bounds.check(q_, v_)
            if meas is not None:
                self.bounds.check_torque(meas)
        desired = inputs.desired(t, q_des, v_des, a_des, self.reference)
        # every check passed: the step is computed on the side and committed only if all of it succeeds
        law = self.law
        switching = index != self._mode
        repeated = (self._t is not None and hint is None and bool((q_ == self._q_prev).all())  # (a hint is news)
                    and bool((v_ == self._v_prev).all()))
        fresh = t - self._t_fresh
        saved = law.segment_state()
        z = law.begin_segment(index) if switching else (self._z.copy() if detector is not None else self._z)
        try:
            state = self._state.set(t, q_, v_, *desired)
            if self._learns or detector is not None:
                if switching or self._t is None:
                    law.restart(q_, v_, z)
                elif not repeated:  # the torque since the last fresh sample: measured at both ends, or held
                    applied = self._applied(meas, t)
                    torque = applied[0] if applied[0] is applied[1] else 0.5 * (applied[0] + applied[1])
                    told = {"told": True} if mode is not None and isinstance(law, BankLaw) and law.detector else {}
                    law.observe(q_, v_, z, fresh, applied, torque, hint, **told)  # a told mode is kept
                    index = law.mode  # the mode a detecting law chose
            tau: FloatArray = law.torque(state, z)
            if not finite(tau):
                raise EstimateConsistencyError(f"the torque became non-finite ({tau.tolist()})")
            saturated = self._limited and bool((np.abs(tau) > self.limit).any())
            if saturated:
                tau = np.clip(tau, -self.limit, self.limit)
            z_new, shortened = z, False
            if self._t is not None and law.n_state and not saturated and not repeated and fresh <= self._gap:
                state.a = a_ if a_ is not None else (v_ - self._v_prev) / fresh
                z_new, shortened = estimate_update.update(law, z, law.state_derivative(state, z),
                                                          min(fresh, self._longest))
            events = self.health.step(t, t - self._t, q_, desired[0], saturated, tau, z_new if law.n_state else None,
                                      index) if self._t is not None and fresh <= self._gap else ()
            if events:  # warned before the commit: a warning made an error (-W error) refuses the step whole
                self.health.warn(events, stacklevel=5)
        except BaseException:
            law.restore_segment(saved)
            raise
        # commit
        if switching and self._mode is not None:
            law.end_segment(self._mode, self._z)
        self._z = z_new if z_new is not z else z
        if law.n_state:
            law.end_segment(index, self._z)  # the bank always holds the active estimate
        self._mode, self._told = index, mode
        code = int(saturated) | (2 if z_new is not z else 0) | (4 if repeated else 0) | (8 if shortened else 0)
        self._commit(t, None if self._t is None else t - self._t, code, fresh, index, q_, v_, tau, meas)
        return tau

    def _applied(self, tau_meas: FloatArray | None, t: float) -> tuple[FloatArray, FloatArray]:
        """The torque [N·m] at the start and the end of the time since the last fresh sample (to t [s]): linear
        between two sampled measurements, the measurement held ("held", or the first one), or the commands held
        (the same array twice: the previous step's, or after repeated samples the mean of those held since)."""
        if tau_meas is None:
            if self._t == self._t_fresh:
                return self._tau_prev, self._tau_prev
            mean = (self._tau_sum + (t - self._t) * self._tau_prev) / (t - self._t_fresh)  # type: ignore[operator]
            return mean, mean
        before = self._tau_meas
        if before is None or self.measured_torque == "held":
            return tau_meas, tau_meas
        return before, tau_meas


_F64 = np.dtype(np.float64)  # native byte order
_TIMES = (float, int, np.float64)  # the types of t the compiled step takes as they are (np.float64: ts[k])

