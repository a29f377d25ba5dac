"""Sampled (digital) control: the controller's ``step`` at ``control_rate``, torques held in between.

The plant (ABA of the active mode, plant-only friction) is integrated with RK4 substeps of at most
dt between samples, and a mode switch inside a sampling period is applied to the plant exactly at its
instant; the controller reads the mode, like q and q̇, at its samples. Measurements: position and
velocity noise, an optional one-sample delay, and q̈ exact (the plant's at the sample), noisy, or a
backward difference of the measured velocities. Torques are clipped to the limits and each clipped
sample counted.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.bank_law import BankLaw
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import (
    ConfigError,
    EstimateConsistencyError,
    EstimateInertiaError,
    HealthWarning,
    InconsistentEstimateError,
    SingularInertiaError,
)
from piecewise_adaptive.kernel_types import LawKernel
from piecewise_adaptive.loop.realtime import LATE, RealtimeController
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, Schedule
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.result import Result
from piecewise_adaptive.simulation import torque_budget, visit_check
from piecewise_adaptive.simulation.health import HealthMonitor
from piecewise_adaptive.simulation.mode_map import ModeMap
from piecewise_adaptive.simulation.recording import Log, LogHealth, Progress, StateNames, check_state, run_info
from piecewise_adaptive.simulation.settings import HealthSettings, SimulationSettings
from piecewise_adaptive.simulation.step_check import check_step


def torque_limits(robot: Robot, setting: str | ArrayLike) -> FloatArray:
    """Limits [N·m] per joint: the URDF's effort limits ("urdf", 0 meaning none), "none", or given values (one, or
    one per joint, a sequence or an array; inf: none)."""
    n = robot.nv
    if isinstance(setting, str):
        if setting == "none":
            return np.full(n, np.inf)
        if setting == "urdf":
            lim = robot.effort_limit.copy()
            lim[lim <= 0.0] = np.inf
            return lim
        raise ConfigError("torque_limit", setting, "'urdf', 'none', or [N·m] one number or one per joint")
    return _checks.limits(setting, n, "torque_limit [N·m]")


def simulate_sampled(
    modes: Sequence[Mode],
    schedule: Schedule,
    reference: Reference,
    controller: Controller,
    q0: FloatArray,
    v0: FloatArray,
    settings: SimulationSettings,
    *,
    progress: bool = False,
    name: str = "run",
) -> Result:
    """Run the loop of a digital controller at ``settings.control_rate`` and return the Result.

    The arguments are ``simulate``'s; the controller is stepped through a ``RealtimeController`` (a detecting law
    is told only the first mode). Raises UnknownNameError (a schedule mode not in ``modes``), ShapeError (q0 or v0
    of the wrong length), ConfigError (not a law, e.g. a RealtimeController: pass its ``.law``; controller modes
    the plant lacks; a first or hidden mode the controller cannot take; a control rate too low for the closed
    loop's fastest rate), SingularInertiaError, InconsistentEstimateError, DivergenceError and HealthError as
    ``simulate``.
    """
    names = [m.name for m in modes]
    schedule.check_modes(names)
    mode_map = ModeMap.make(modes, controller)
    check_step(modes, schedule, reference, controller, settings)
    n = modes[0].robot.nv
    q = _checks.vector(q0, n, "initial q [rad]").copy()
    v = _checks.vector(v0, n, "initial v [rad/s]").copy()
    period = 1.0 / settings.control_rate
    samples = math.floor(settings.duration * settings.control_rate + 1e-9)
    substeps = max(1, math.ceil(period / settings.dt - 1e-9))
    segments = schedule.segments(settings.duration)
    switches = np.array([s.start for s in segments[1:]])
    plant_modes = [names.index(s.mode) for s in segments]
    if plant_modes[0] in mode_map.hidden:
        raise ConfigError("first mode of the schedule", names[plant_modes[0]],
                          f"a declared mode (the controller is told it at t = 0): {mode_map.controller}")
    theta_true = np.array([m.robot.parameters() for m in modes])
    limits = torque_limits(modes[0].robot, settings.torque_limit)
    viscous, coulomb = settings.plant_friction(n)
    rng = np.random.default_rng(settings.seed)
    grid = _Grid(reference, period)
    # watched here, from the log; the plant's state is the truth: divergence is the run's max_speed's to say
    loop = RealtimeController(controller, grid, mode_map.controller, torque_limit=limits,
                              health=HealthSettings(enabled=False), max_speed=np.inf, range_slack=np.inf)
    log = Log(samples // settings.log_every + 2, n, controller)
    bar = Progress(samples, name, progress)
    robot = modes[0].robot
    monitor = HealthMonitor.of_robot(settings.health, robot, names, limits, estimates=bool(controller.n_state))
    monitor.before_run(torque_budget.of_schedule(modes, segments, reference, settings.duration, limits), 3)
    short = visit_check.short_first_visit(controller, segments)
    if short is not None and settings.health.enabled:
        warnings.warn(HealthWarning(short), stacklevel=3)
        if isinstance(controller, BankLaw):  # said once: not again when it happens
            controller.warned_early = True
    health = LogHealth(monitor, log, grid, period * settings.log_every, settings.log_every, clipping=True)
    state_names = StateNames(robot.joint_names, robot.parameter_names() if controller.n_state else [])
    previous: tuple[FloatArray, FloatArray] | None = None
    a_plant = np.zeros(n)
    tau = np.zeros(n)
    saturated_since_log = 0
    held = _HeldTorque([m.robot for m in modes], viscous, coulomb)
    cut = 0  # index of the next switch in ``switches``
    exact = settings.acceleration != "finite_difference"
    noise = _Noise(rng, n, settings.position_noise, settings.velocity_noise,
                   settings.acceleration_noise if settings.acceleration == "noisy" else 0.0)
    detector = getattr(controller, "detector", None)
    detection = getattr(controller, "detection", None) if detector is not None else None
    kernel = native.kernel_of(controller) if held._kernel is not None else None  # the compiled law and plant
    switch_times = switches.tolist()
    k = 0
    while k <= samples:
        t = k * period
        while cut < len(switch_times) and switch_times[cut] <= t:
            cut += 1
        mode = plant_modes[cut]
        if kernel is not None and 0 < k < samples and loop._told == names[mode]:
            # a run of samples in the mode of the last one, no switch inside their periods: in C++
            ahead = switch_times[cut] if cut < len(switch_times) else math.inf
            done, status, saturated_since_log, a_plant, previous = _compiled(
                kernel, loop, held, log, noise, k, samples, period, substeps, ahead, mode, settings,
                saturated_since_log, q, v, a_plant, previous)
            if done:
                k += done
                bar.update(k)
                health.poll()
                if status == 2:  # a joint too fast in the last sample done: stop with the state there
                    check_state(np.concatenate([q, v, loop.estimate]), n, (k - 1) * period + period, names[mode],
                                settings.max_speed, state_names)
                continue  # else the next sample: in C++ again, or (status 1) in Python, which raises
        draws = noise.take(k)
        measured = (q if draws[0] is None else q + draws[0], v if draws[1] is None else v + draws[1])
        q_meas, v_meas = previous if settings.delay and previous is not None else measured
        previous = measured
        a_meas: FloatArray | None = None
        if exact and k > 0:
            a_meas = a_plant + (0.0 if draws[2] is None else draws[2])
        try:  # a detecting controller is told only the first mode (and, if set, the hint of the true one)
            told = names[mode] if detection is None or k == 0 else None
            hint = detection.hint_of(names[mode]) if detection is not None and detection.give_hint else None
            tau = loop.step(t, q_meas, v_meas, told, a_meas, hint=hint)
        except EstimateInertiaError as error:
            raise SingularInertiaError(t, names[mode], str(error)) from error
        except EstimateConsistencyError as error:
            raise InconsistentEstimateError(t, names[mode], str(error)) from error
        saturated_since_log += int(loop.saturated)
        if k % settings.log_every == 0 or k == samples:
            log.record(t, np.concatenate([q, v, loop.estimate]), mode, tau, saturated_since_log, loop.mode_used)
            saturated_since_log = 0
            health.poll()
        if k == samples:
            break
        # the plant over one period, torque held, split exactly at a switch inside it
        t_end, a, piece = t + period, t, cut
        while a < t_end:
            b = min(t_end, float(switches[piece])) if piece < switches.size else t_end
            m = max(1, math.ceil(substeps * (b - a) / period - 1e-9))
            q, v = held.advance(plant_modes[piece], q, v, tau, (b - a) / m, m)
            a, piece = b, piece + 1 if b < t_end else piece
        if exact:
            a_plant = held.accel(plant_modes[piece], q, v, tau)
        if not (np.abs(v).max() <= settings.max_speed):  # also catches NaN
            check_state(np.concatenate([q, v, loop.estimate]), n, t_end, names[mode], settings.max_speed,
                        state_names)
        k += 1
        bar.update(k)
    health.feed()
    bar.close()
    info = run_info(modes, controller, settings, name, monitor.events)
    return log.result(names, modes[0].robot.parameter_names(), theta_true, info, reference, mode_map)


def _compiled(
    kernel: LawKernel, loop: RealtimeController, held: _HeldTorque, log: Log, noise: _Noise, k: int,
    samples: int, period: float, substeps: int, ahead: float, mode: int, settings: SimulationSettings,
    clipped: int, q: FloatArray, v: FloatArray, a_plant: FloatArray, previous: tuple[FloatArray, FloatArray] | None,
) -> tuple[int, int, int, FloatArray, tuple[FloatArray, FloatArray] | None]:
    """Samples k, k + 1, ... in one call of the compiled law, up to the sample whose period holds the next switch
    (at ``ahead`` [s]), the last sample, or the end of the blocks of reference and noise at hand. Updates q, v
    and the loop in place; returns (samples done, status, clipped samples since the last log row, a_plant, the
    delayed measurement)."""
    end = min(samples, k + _Grid.BLOCK)
    while end > k and (end - 1) * period + period > ahead:  # the period of sample end - 1 must end by the switch
        end = min(end - 1, max(k, math.floor(ahead / period)))
    grid = loop.reference
    if end <= k or not isinstance(grid, _Grid):
        return 0, 0, clipped, a_plant, previous
    qd, vd, ad = grid.rows(k, end)
    count, draws = noise.rows(k, k + len(qd))
    end = k + count
    qd, vd, ad = qd[:count], vd[:count], ad[:count]
    none = np.zeros((0, q.size))
    prev_q, prev_v = (q.copy(), v.copy()) if previous is None else (previous[0].copy(), previous[1].copy())
    law = loop.law
    bank = law.bank.estimates  # type: ignore[attr-defined]
    accel = 2 if settings.acceleration == "finite_difference" else (0 if draws[2] is None else 1)
    done, clipped, saturated, skipped, logged, periods, status, repeated, late, clipped_all, t_fresh = kernel.sampled(
        k, end, period, loop._mode, law._slot, held._kernel, mode, mode, loop._mode, substeps,  # type: ignore[attr-defined]
        qd, vd, ad, *(none if d is None else d for d in draws), accel, bool(settings.delay),
        settings.max_speed, loop.limit, loop._limited, loop.max_gap, LATE, loop._t_fresh, loop._periods, clipped, q, v,
        a_plant, prev_q,
        prev_v, loop._z, law._ref, loop._v_prev, loop._q_prev, loop._tau_prev, bank, settings.log_every, log.i,  # type: ignore[attr-defined]
        log.t, log.q, log.v, log.mode, log.used, log.tau, log.saturations, log.theta.reshape(len(log.t), -1))  # type: ignore[union-attr]
    if done:
        log.i += logged
        loop._periods = periods
        typical = sorted(periods)[len(periods) // 2]
        loop._gap, loop._longest = loop.max_gap * typical, LATE * typical
        loop._t, loop._t_fresh = (k + done - 1) * period, t_fresh
        loop.saturated = saturated
        loop.skipped += skipped
        loop.visit_log.steps(loop._t, done, repeated, late, skipped, clipped_all)
        previous = (prev_q, prev_v) if settings.delay else None  # not read without a delay
    return done, status, clipped, a_plant, previous


class _Noise:
    """The measurement noise of every sample, N(0, σ²) per joint, drawn ``BLOCK`` samples at a time in the order
    the loop reads it (position, velocity, then from sample 1 on q̈), so that the compiled loop and the Python one
    read the same draws."""

    BLOCK = 2048

    def __init__(self, rng: np.random.Generator, n: int, position: float, velocity: float, acceleration: float) -> None:
        self.rng, self.n = rng, n
        self.scales = (position, velocity, acceleration)
        self.start = self.stop = 0  # samples [start, stop) drawn
        self.drawn: list[FloatArray | None] = [None, None, None]

    def _draw(self, k: int) -> None:
        """Draw the samples from k (sample 0 alone: it reads no q̈)."""
        count = 1 if k == 0 else self.BLOCK
        live = [i for i, scale in enumerate(self.scales) if scale > 0.0 and (i < 2 or k > 0)]
        z = self.rng.standard_normal((count, len(live), self.n)) if live else np.zeros((count, 0, self.n))
        self.drawn = [None, None, None]
        for column, i in enumerate(live):
            self.drawn[i] = self.scales[i] * z[:, column]
        self.start, self.stop = k, k + count

    def rows(self, k0: int, k1: int) -> tuple[int, list[FloatArray | None]]:
        """The draws of samples k0 (the next to read) up to k1 or the end of the block drawn: how many samples, and
        their rows per channel (None for a channel without noise)."""
        if k0 >= self.stop or k0 < self.start:
            self._draw(k0)
        stop = min(k1, self.stop)
        return stop - k0, [None if d is None else d[k0 - self.start : stop - self.start] for d in self.drawn]

    def take(self, k: int) -> tuple[FloatArray | None, FloatArray | None, FloatArray | None]:
        """The draws of sample k, which the loop reads now."""
        _, rows = self.rows(k, k + 1)
        return tuple(None if d is None else d[0] for d in rows)  # type: ignore[return-value]


class _Grid(Reference):
    """The reference at the loop's sample times k·period, evaluated ``BLOCK`` samples at a time (``evaluate_many``)
    and read by index: one vectorised evaluation instead of one per sample."""

    BLOCK = 2048

    def __init__(self, reference: Reference, period: float) -> None:
        self.reference, self.period, self.n = reference, period, reference.n
        self._start = 0
        self._rows: tuple[FloatArray, FloatArray, FloatArray] | None = None

    def evaluate(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        k = round(t / self.period)
        if k * self.period != t:  # not a sample time
            return self.reference.evaluate(t)
        i = k - self._start
        if self._rows is None or not 0 <= i < self.BLOCK:
            self._start, i = k, 0
            self._rows = self.reference.evaluate_many((k + np.arange(self.BLOCK, dtype=float)) * self.period)
        q, v, a = self._rows
        return q[i], v[i], a[i]

    def evaluate_many(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return self.reference.evaluate_many(t)

    def rows(self, k0: int, k1: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The rows of samples k0 up to k1 or the end of the block that holds k0."""
        self.evaluate(k0 * self.period)  # the block from k0 on, if k0 is not in the one at hand
        i = k0 - self._start
        stop = min(k1 - k0, self.BLOCK - i)
        q, v, a = self._rows  # type: ignore[misc]
        return q[i : i + stop], v[i : i + stop], a[i : i + stop]


class _HeldTorque:
    """The plant under a torque held over a period: ABA of each mode's model with the model's own joint friction
    (a robot loaded with ``friction = true``, as the continuous loop's plant), plus the plant-only friction."""

    def __init__(self, robots: Sequence[Robot], viscous: FloatArray, coulomb: FloatArray) -> None:
        self.models = [(r.model, r.data) for r in robots]
        self.viscous = [viscous + (r.model.damping if r.friction else 0.0) for r in robots]
        self.coulomb = [coulomb + (r.model.friction if r.friction else 0.0) for r in robots]
        self.friction = [bool(np.any(a) or np.any(b)) for a, b in zip(self.viscous, self.coulomb, strict=True)]
        self._kernel = native.plant_kernel([r.model for r in robots], self.viscous, self.coulomb)

    def advance(self, mode: int, q: FloatArray, v: FloatArray, tau: FloatArray, h: float, steps: int
                ) -> tuple[FloatArray, FloatArray]:
        """(q, q̇) after ``steps`` RK4 steps of h [s] (new arrays; the compiled plant where it is built)."""
        kernel = self._kernel
        if kernel is not None:
            q_new, v_new = q.copy(), v.copy()
            if kernel.rk4(mode, q_new, v_new, tau, h, steps):
                return q_new, v_new
        for _ in range(steps):
            q, v = self.rk4(mode, q, v, tau, h)
        return q, v

    def accel(self, mode: int, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """q̈ [rad/s²] of ``mode``'s plant."""
        kernel = self._kernel
        if kernel is not None:
            out = np.empty(q.shape)
            if kernel.accel(mode, q, v, tau, out):
                return out
        model, data = self.models[mode]
        if self.friction[mode]:
            tau = tau - self.viscous[mode] * v - self.coulomb[mode] * np.sign(v)
        return np.asarray(pin.aba(model, data, q, v, tau))

    def rk4(self, mode: int, q: FloatArray, v: FloatArray, tau: FloatArray, h: float) -> tuple[FloatArray, FloatArray]:
        """One classical RK4 step of length h [s] of (q, q̇)."""
        accel, half = self.accel, 0.5 * h
        a1 = accel(mode, q, v, tau)
        v2 = v + half * a1
        a2 = accel(mode, q + half * v, v2, tau)
        v3 = v + half * a2
        a3 = accel(mode, q + half * v2, v3, tau)
        v4 = v + h * a3
        a4 = accel(mode, q + h * v3, v4, tau)
        sixth = h / 6.0
        return q + sixth * (v + 2.0 * (v2 + v3) + v4), v + sixth * (a1 + 2.0 * (a2 + a3) + a4)


#: the sampled loop's plant (the torque held over a period), for the studies and benchmarks that drive a loop of
#: their own on it
HeldTorque = _HeldTorque
