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
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import (
    ConfigError,
    EstimateConsistencyError,
    EstimateInertiaError,
    InconsistentEstimateError,
    SingularInertiaError,
)
from piecewise_adaptive.modes import Mode, Schedule
from piecewise_adaptive.realtime import RealtimeController
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.result import Result
from piecewise_adaptive.robot import Robot
from piecewise_adaptive.simulation.mode_map import ModeMap
from piecewise_adaptive.simulation.recording import Log, Progress, StateNames, check_state, run_info
from piecewise_adaptive.simulation.settings import SimulationSettings
from piecewise_adaptive.simulation.step_check import check_step


def torque_limits(robot: Robot, setting: str | float | tuple[float, ...]) -> FloatArray:
    """Limits [N·m] per joint: the URDF's effort limits ("urdf", 0 meaning none), "none", or given values."""
    n = robot.nv
    if setting == "none":
        return np.full(n, np.inf)
    if setting == "urdf":
        lim = robot.effort_limit.copy()
        lim[lim <= 0.0] = np.inf
        return lim
    value = np.broadcast_to(_checks.array(setting, "simulation torque_limit [N·m]"), (n,)).copy()
    if np.any(value <= 0.0):
        raise ConfigError("simulation torque_limit [N·m]", setting, "positive numbers")
    return value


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
    """Run the loop of a digital controller at ``settings.control_rate`` and return the Result."""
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
    loop = RealtimeController(controller, _Grid(reference, period), mode_map.controller, torque_limit=limits)
    log = Log(samples // settings.log_every + 2, n, controller)
    bar = Progress(samples, name, progress)
    robot = modes[0].robot
    state_names = StateNames(robot.joint_names, robot.parameter_names() if controller.n_state else [])
    previous: tuple[FloatArray, FloatArray] | None = None
    a_plant = np.zeros(n)
    tau = np.zeros(n)
    saturated_since_log = 0
    held = _HeldTorque([m.robot for m in modes], viscous, coulomb)
    cut = 0  # index of the next switch in ``switches``
    noisy_q, noisy_v = settings.position_noise > 0.0, settings.velocity_noise > 0.0
    exact = settings.acceleration != "finite_difference"
    detector = getattr(controller, "detector", None)
    detection = getattr(controller, "detection", None) if detector is not None else None
    for k in range(samples + 1):
        t = k * period
        while cut < switches.size and switches[cut] <= t:
            cut += 1
        mode = plant_modes[cut]
        measured = (q + rng.normal(0.0, settings.position_noise, n) if noisy_q else q,
                    v + rng.normal(0.0, settings.velocity_noise, n) if noisy_v else v)
        q_meas, v_meas = previous if settings.delay and previous is not None else measured
        previous = measured
        a_meas: FloatArray | None = None
        if exact and k > 0:
            a_meas = a_plant + (rng.normal(0.0, settings.acceleration_noise, n)
                                if settings.acceleration == "noisy" else 0.0)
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
        bar.update(k + 1)
    bar.close()
    info = run_info(modes, controller, settings, name)
    return log.result(names, modes[0].robot.parameter_names(), theta_true, info, reference, mode_map)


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
