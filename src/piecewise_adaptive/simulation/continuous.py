"""Continuous-time closed loop: Pinocchio's ABA on the active mode's true model.

The state integrated is x = (q, q̇, z) with z the controller's active estimate, so the adaptive law
runs in continuous time like the thesis's analysis. Switch instants are hard breakpoints: each segment
of the schedule is integrated on its own, and no step straddles a switch. ``integrator = "rk45"``
(the default) controls the error of every step; ``"rk4"`` takes whole fixed steps of at most dt that
end exactly on the switch instant, and is what the thesis reproduction uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.base import Controller, LoopState
from piecewise_adaptive.errors import (
    ConfigError,
    DivergenceError,
    EstimateConsistencyError,
    EstimateInertiaError,
    InconsistentEstimateError,
    SimulationError,
    SingularInertiaError,
)
from piecewise_adaptive.kernel_types import PlantKernel
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, Schedule, Segment
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.result import Result
from piecewise_adaptive.simulation.health import HealthMonitor
from piecewise_adaptive.simulation.integrators import DormandPrince, StepSizeError, rk4_step
from piecewise_adaptive.simulation.recording import Log, LogHealth, Progress, StateNames, check_state, run_info
from piecewise_adaptive.simulation.settings import SimulationSettings
from piecewise_adaptive.simulation.step_check import check_step


def simulate(
    modes: Sequence[Mode],
    schedule: Schedule,
    reference: Reference,
    controller: Controller,
    q0: ArrayLike,
    v0: ArrayLike,
    settings: SimulationSettings,
    *,
    progress: bool = False,
    name: str = "run",
) -> Result:
    """Run the closed loop and return the logged Result.

    ``modes``: the plant's modes, each with its true robot; ``schedule``: which mode is active when [s];
    ``reference``: q_d(t) [rad]; ``controller``: the law (``pa.build_controller``), its estimates updated in
    place; ``q0`` [rad], ``v0`` [rad/s]: the initial state; ``progress``: show a progress bar; ``name``: the run's
    name in its record. Raises UnknownNameError (a schedule mode not in ``modes``), ShapeError (q0 or v0 of the
    wrong length), ConfigError (a detecting controller: detection needs ``simulate_sampled``; rk45 with Coulomb
    friction in the plant; a step too coarse
    for the closed loop's fastest rate), SingularInertiaError (D̂ not positive definite), InconsistentEstimateError
    (an estimate left the physically consistent set), DivergenceError (a non-finite state, a speed beyond
    max_speed, a step below min_step), HealthError (a health failure with on_failure = "stop"; else HealthWarning
    is warned).
    """
    names = [m.name for m in modes]
    schedule.check_modes(names)
    if getattr(controller, "detector", None) is not None:
        raise ConfigError("[detection] enabled", True, "[simulation] control = 'sampled': the controller decides at "
                                                       "its samples, from the torque it held over each")
    coulomb = [m.name for m in modes if m.robot.friction and np.any(m.robot.model.friction != 0.0)]
    if settings.integrator == "rk45" and coulomb:  # as the plant-only coulomb key: error control stalls at reversals
        raise ConfigError("[simulation] integrator", "rk45", f"'rk4' (fixed steps of dt) or control = 'sampled': the "
                          f"plant of mode {coulomb[0]!r} has Coulomb friction (the robot's friction = true), whose "
                          "F_c·sign(q̇) jumps at every velocity reversal, where error control cannot get small enough")
    check_step(modes, schedule, reference, controller, settings)
    segments = schedule.segments(settings.duration)
    run = _Run(modes, reference, controller, settings, progress, name, len(segments))
    x = np.concatenate([_checks.vector(q0, run.n, "initial q [rad]"), _checks.vector(v0, run.n, "initial v [rad/s]"),
                        np.zeros(controller.n_state)])
    for seg in segments:
        x = run.segment(seg, x)
    # a last sample at the end of the run, in the last mode
    last = names.index(segments[-1].mode)
    controller.begin_segment(last)
    run.log.record(settings.duration, x, last)
    run.health.feed()
    run.bar.close()
    info = run_info(modes, controller, settings, name, run.health.monitor.events)
    return run.log.result(names, modes[0].robot.parameter_names(), run.theta_true, info, reference)


class _Run:
    """The state of one simulation: the log, the progress bar, the integrator and the output times."""

    def __init__(
        self, modes: Sequence[Mode], reference: Reference, controller: Controller, settings: SimulationSettings,
        progress: bool, name: str, n_segments: int,
    ) -> None:
        self.modes, self.reference, self.controller, self.settings = modes, reference, controller, settings
        self.names = [m.name for m in modes]
        robot = modes[0].robot
        self.n = robot.nv
        self.theta_true = np.array([m.robot.parameters() for m in modes])
        self.viscous, self.coulomb = settings.plant_friction(self.n)
        self.rng = np.random.default_rng(settings.seed)
        self.interval = settings.dt * settings.log_every  # [s] between logged samples
        rows = math.floor(settings.duration / self.interval + 1e-9) + 2
        # rk4: whole steps per segment, each segment's count rounded up
        fixed_steps = math.ceil(settings.duration / settings.dt - 1e-9) + n_segments + 2
        self.log = Log(max(rows, fixed_steps // settings.log_every + 2), self.n, controller)
        self.bar = Progress(max(1, round(settings.duration * 1000)), name, progress)  # in ms of simulated time
        self.state_names = StateNames(robot.joint_names, robot.parameter_names() if controller.n_state else [])
        monitor = HealthMonitor.of_robot(settings.health, robot, self.names, estimates=bool(controller.n_state))
        self.health = LogHealth(monitor, self.log, reference, self.interval)  # no torque limits in this loop
        self.done_steps = 0
        self.next_output = 0  # index of the next output time k · interval (rk45)
        self.integrator: DormandPrince | None = None

    def segment(self, seg: Segment, x: FloatArray) -> FloatArray:
        mode = self.names.index(seg.mode)
        x = x.copy()
        x[2 * self.n :] = self.controller.begin_segment(mode)
        self.controller.restart(x[: self.n], x[self.n : 2 * self.n], x[2 * self.n :])
        rhs = ClosedLoop(self.modes[mode].robot, self.controller, self.reference, self.viscous, self.coulomb)
        step = self._rk4 if self.settings.integrator == "rk4" else self._rk45
        x = step(seg, mode, rhs, x)
        self.controller.end_segment(mode, x[2 * self.n :].copy())
        self.bar.update(round(seg.end * 1000))
        return x

    # ------------------------------------------------------------------ fixed steps
    def _rk4(self, seg: Segment, mode: int, rhs: ClosedLoop, x: FloatArray) -> FloatArray:
        settings, n = self.settings, self.n
        n_steps = max(1, math.ceil((seg.end - seg.start) / settings.dt - 1e-9))
        h = (seg.end - seg.start) / n_steps
        for k in range(n_steps):
            t = seg.start + k * h
            if settings.acceleration_noise > 0.0:
                rhs.noise = self.rng.normal(0.0, settings.acceleration_noise, n)
            try:
                k1 = rhs(t, x)
                if self.done_steps % settings.log_every == 0:
                    self.log.record(t, x, mode, rhs.tau)
                x = rk4_step(rhs, t, h, x, k1)
            except EstimateInertiaError as error:
                raise SingularInertiaError(t, seg.mode, str(error)) from error
            try:
                self.controller.post_step(x[2 * n :])
            except EstimateConsistencyError as error:
                raise InconsistentEstimateError(t + h, seg.mode, str(error)) from error
            self.controller.observe(x[:n], x[n : 2 * n], x[2 * n :], h)
            self.done_steps += 1
            check_state(x, n, t + h, seg.mode, settings.max_speed, self.state_names)
            self.health.poll()
        return x

    # ------------------------------------------------------------------ error control
    def _rk45(self, seg: Segment, mode: int, rhs: ClosedLoop, x: FloatArray) -> FloatArray:
        settings, n = self.settings, self.n
        if self.integrator is None:
            self.integrator = DormandPrince(rhs, self._atol(x), settings.rtol, settings.max_step, settings.min_step)
            self.integrator.h = min(settings.max_step, settings.dt)
        solver = self.integrator
        solver.rhs = rhs
        try:
            f0 = rhs(seg.start, x)
        except EstimateInertiaError as error:
            raise SingularInertiaError(seg.start, seg.mode, str(error)) from error
        self._log_until(solver, seg, mode, rhs, seg.start, 0.0, x, x, include_start=True)

        def accept(t: float, h: float, x_old: FloatArray, x_new: FloatArray) -> FloatArray | None:
            z = x_new[2 * n :]
            before = z.copy()
            try:
                self.controller.post_step(z)  # before logging: an output time at the step's end logs x_new as kept
            except EstimateConsistencyError as error:
                raise InconsistentEstimateError(t + h, seg.mode, str(error)) from error
            self._log_until(solver, seg, mode, rhs, t, h, x_old, x_new, include_start=False)
            self.bar.update(round((t + h) * 1000))
            check_state(x_new, n, t + h, seg.mode, settings.max_speed, self.state_names)
            self.health.poll()
            learnt = self._observe(solver, x_old, x_new, h)  # then f(x_new) is stale
            return x_new if learnt or not np.array_equal(z, before) else None

        try:
            x, _ = solver.segment(seg.start, seg.end, x, f0, accept)
        except StepSizeError as error:
            raise self._step_error(seg, error) from error
        return x

    def _observe(self, solver: DormandPrince, x_old: FloatArray, x_new: FloatArray, h: float) -> bool:
        """Hand the controller the accepted step, split into pieces of at most its ``observe_step`` at the step's
        dense output (a learning filter's hold stays fine on rk45's long steps)."""
        n, controller = self.n, self.controller
        pieces = math.ceil(h / controller.observe_step - 1e-9) if h > controller.observe_step else 1
        learnt = False
        for k in range(1, pieces):
            x = solver.dense(x_old, h, k / pieces)
            learnt = controller.observe(x[:n], x[n : 2 * n], x[2 * n :], h / pieces) or learnt
        z = x_new[2 * n :]
        return controller.observe(x_new[:n], x_new[n : 2 * n], z, h / pieces) or learnt

    def _atol(self, x: FloatArray) -> FloatArray:
        """atol for q and q̇; for θ̂, rtol times a scale of each kind of parameter: its largest true value, and
        for the armature and friction (often 0) at least the arm's largest D_jj at q(0) [kg·m²], in their units."""
        atol = np.full(x.shape[0], self.settings.atol)
        if self.controller.n_state:
            robot = self.modes[0].robot
            theta = np.abs(self.theta_true).max(axis=0)
            lay = robot.layout
            floor = float(np.diag(robot.mass_matrix(x[: self.n])).max())
            scale = np.empty_like(theta)
            for group in [slice(i, lay.inertial.stop, 10) for i in range(10)]:
                scale[group] = max(float(theta[group].max()), 1e-12)
            scale[lay.inertial.stop :] = np.maximum(theta[lay.inertial.stop :].max(), floor)
            p = scale.shape[0]
            atol[2 * self.n : 2 * self.n + p] = self.settings.rtol * scale
            atol[2 * self.n + p :] = np.inf  # the learning filter's torque sections: slow (a), not error-controlled
        return atol

    def _log_until(
        self, solver: DormandPrince, seg: Segment, mode: int, rhs: ClosedLoop, t: float, h: float,
        x_old: FloatArray, x_new: FloatArray, *, include_start: bool,
    ) -> None:
        """Log every output time in (t, t + h] (or [t, t] at a segment's start) that lies before the segment's end."""
        while True:
            t_out = self.next_output * self.interval
            if t_out >= seg.end - 1e-12 * max(1.0, seg.end) or t_out > t + h + 1e-12:
                return
            if t_out < t - 1e-12 and not include_start:
                self.next_output += 1
                continue
            if h == 0.0 or t_out <= t:
                x_out = x_old
            elif abs(t_out - (t + h)) <= 1e-12:
                x_out = x_new
            else:
                x_out = solver.dense(x_old, h, (t_out - t) / h)
            if x_out is not x_old and x_out is not x_new:  # interpolated: inside the bounds as the steps are
                self.controller.project(x_out[2 * self.n :])
            self.log.record(t_out, x_out, mode)
            self.next_output += 1

    def _step_error(self, seg: Segment, error: StepSizeError) -> SimulationError:
        """The error of a step that cannot get small enough: the stage's own failure if one kept failing."""
        if isinstance(error.cause, EstimateInertiaError):
            return SingularInertiaError(error.t, seg.mode, str(error.cause))
        if isinstance(error.cause, EstimateConsistencyError):
            return InconsistentEstimateError(error.t, seg.mode, str(error.cause))
        k = error.component
        what = self.state_names.describe(k) if k >= 0 else "a stage of the step"
        if k >= 2 * self.n:
            what += f" (mode {seg.mode!r})"
        cause = f" ({error.cause})" if error.cause is not None else ""
        return DivergenceError(
            error.t, seg.mode,
            f"the step fell below min_step = {self.settings.min_step:g} s: {what} changes faster than "
            f"rtol = {self.settings.rtol:g} can follow{cause}; lower the adaptation gain or the gain "
            "that drives it, raise rtol, or lower min_step",
        )


class ClosedLoop:
    """ẋ = f(t, x) of the closed loop in one mode; keeps the last torque for logging.

    ``viscous`` [N·m·s/rad] and ``coulomb`` [N·m] are the plant's own joint friction, which the
    controller's model may lack; ``noise`` [rad/s²] is added to the q̈ the law reads.
    """

    def __init__(
        self, plant: Robot, controller: Controller, reference: Reference, viscous: FloatArray, coulomb: FloatArray,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.reference = reference
        self.n = plant.nv
        self.tau = np.zeros(self.n)
        self.friction = bool(np.any(viscous) or np.any(coulomb))
        self.viscous, self.coulomb = viscous, coulomb
        self.noise: FloatArray | None = None
        self.state = LoopState(self.n)
        # the compiled law and plant (piecewise_adaptive.native): the whole right-hand side in one call
        self._kernel = native.kernel_of(controller)
        # with the learner: its terms at its last observe's Φ, y, A_w (the accepted step's observe stays Python's)
        self._learning = native.learning_kernel_of(controller) if self._kernel is None else None
        self._plant: PlantKernel | None = None
        if self._kernel is not None or self._learning is not None:
            own = plant.friction
            self._plant = native.plant_kernel([plant.model], [viscous + (plant.model.damping if own else 0.0)],
                                              [coulomb + (plant.model.friction if own else 0.0)])

    def stages(self, t: float, h: float, x: FloatArray, solver: DormandPrince) -> tuple[FloatArray, float] | None:
        """``solver``'s stages 2–7 of a step of h [s] from x at t [s] into its k (the first row f(t, x)) and its error
        ratio, in one compiled call (with the learner: its terms of the last observe, as ``__call__``'s): (x(t + h),
        ratio), or None where Python computes them (no compiled law, noise, a failure, a value not finite)."""
        kernel, learning, plant = self._kernel, self._learning, self._plant
        if (kernel is None and learning is None) or plant is None or self.noise is not None:
            return None
        law: Any = self.controller
        q_d, v_d, a_d = self.reference.evaluate_many(t + h * solver.nodes)
        desired, x_new, tau = np.hstack((q_d, v_d, a_d)), np.empty(x.shape), np.empty(self.n)
        if kernel is not None:
            ratio = kernel.dp_stages(law.mode, law._slot, h, x, solver.k, *solver.tableau, solver.atol, solver.rtol,
                                     desired, plant, 0, law._ref, law._adapting, x_new, tau)
        else:
            learner = law.learner
            ratio = learning.dp_stages_learning(  # type: ignore[union-attr]
                law.mode, law._slot, h, x, solver.k, *solver.tableau, solver.atol, solver.rtol, desired, plant, 0,
                law._ref, law._adapting, learner.phi, learner.y, learner.rho, learner.a_matrix, learner.b_vector,
                learner.rho_c, x_new, tau)
        if ratio < 0.0:
            return None
        self.tau = tau
        return x_new, ratio

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        n = self.n
        kernel, plant = self._kernel, self._plant
        if kernel is not None and plant is not None:
            law: Any = self.controller
            out, tau, noise = np.empty(x.shape), np.empty(n), self.noise
            q_d, v_d, a_d = self.reference.evaluate(t)
            if kernel.closed_loop(law.mode, law._slot, x, q_d, v_d, a_d, plant, 0, noise is not None,
                                  q_d if noise is None else noise, law._ref, law._adapting, out, tau):
                self.tau = tau
                return out  # else Python computes it, raising the error that fits
        learning = self._learning
        if learning is not None and plant is not None:
            law, learner = self.controller, self.controller.learner  # type: ignore[attr-defined]
            out, tau, noise = np.empty(x.shape), np.empty(n), self.noise
            q_d, v_d, a_d = self.reference.evaluate(t)
            if learning.closed_loop_learning(
                    law.mode, law._slot, x, q_d, v_d, a_d, plant, 0, noise is not None, q_d if noise is None else noise,
                    law._ref, law._adapting, learner.phi, learner.y, learner.rho, learner.a_matrix, learner.b_vector,
                    learner.rho_c, out, tau):
                self.tau = tau
                return out
        q, v, z = x[:n], x[n : 2 * n], x[2 * n :]
        state = self.state.set(t, q, v, *self.reference.evaluate(t))
        tau = self.controller.torque(state, z)
        self.tau = tau
        applied = tau - self.viscous * v - self.coulomb * np.sign(v) if self.friction else tau
        a = self.plant.forward_dynamics_unchecked(q, v, applied)
        state.a = a if self.noise is None else a + self.noise
        dz = self.controller.state_derivative(state, z)
        return np.concatenate([v, a, dz])
