"""Closed-loop simulation: Pinocchio's ABA on the active mode's true model, fixed-step RK4.

The state integrated is x = (q, q̇, z) with z the controller's active estimate, so the adaptive law
runs in continuous time like the thesis's analysis. Steps never straddle a switch: each segment of
the schedule gets a whole number of steps of length ≤ dt that end exactly on its switch instant.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.errors import (
    ConfigError,
    DivergenceError,
    EstimateConsistencyError,
    EstimateInertiaError,
    InconsistentEstimateError,
    SingularInertiaError,
    UnknownNameError,
)
from piecewise_adaptive.modes import Mode, Schedule
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.result import Result

FloatArray = NDArray[np.float64]


CONTROL_MODES = ("continuous", "sampled")
ACCELERATIONS = ("exact", "finite_difference", "noisy")


@dataclass(frozen=True)
class SimulationSettings:
    """Step dt [s], duration [s], log every n-th step, speed bound [rad/s] that counts as divergence.

    What the model lacks, for robustness studies: ``viscous`` [N·m·s/rad] and ``coulomb`` [N·m] joint
    friction in the plant only (numbers or one per joint), and Gaussian noise of standard deviation
    ``acceleration_noise`` [rad/s²] on the q̈ the controller reads (drawn once per step, ``seed``).
    """

    dt: float
    duration: float
    log_every: int = 1
    max_speed: float = 1e4
    viscous: float | tuple[float, ...] = 0.0
    coulomb: float | tuple[float, ...] = 0.0
    acceleration_noise: float = 0.0
    seed: int = 0
    control: str = "continuous"
    control_rate: float = 1000.0
    acceleration: str = "exact"
    position_noise: float = 0.0
    velocity_noise: float = 0.0
    delay: int = 0
    torque_limit: str | float | tuple[float, ...] = "urdf"

    def __post_init__(self) -> None:
        if self.control not in CONTROL_MODES:
            raise UnknownNameError("simulation control", self.control, CONTROL_MODES)
        if self.acceleration not in ACCELERATIONS:
            raise UnknownNameError("simulation acceleration", self.acceleration, ACCELERATIONS)
        _checks.positive(self.control_rate, "simulation control_rate [Hz]")
        _checks.nonnegative(self.position_noise, "simulation position_noise [rad]")
        _checks.nonnegative(self.velocity_noise, "simulation velocity_noise [rad/s]")
        if self.delay not in (0, 1):
            raise ConfigError("simulation delay", self.delay, "0 or 1 (samples)")
        if isinstance(self.torque_limit, str) and self.torque_limit not in ("urdf", "none"):
            raise UnknownNameError("simulation torque_limit", self.torque_limit, ("urdf", "none", "a number"))
        _checks.nonnegative(self.acceleration_noise, "simulation acceleration_noise [rad/s²]")
        for name in ("viscous", "coulomb"):
            value = _checks.array(getattr(self, name), f"simulation {name}")
            if np.any(value < 0.0):
                raise ConfigError(f"simulation {name}", getattr(self, name), "numbers >= 0")
        _checks.positive(self.dt, "simulation dt [s]")
        _checks.positive(self.duration, "simulation duration [s]")
        _checks.positive(self.max_speed, "simulation max_speed [rad/s]")
        if not isinstance(self.log_every, int) or isinstance(self.log_every, bool) or self.log_every < 1:
            raise ConfigError("simulation log_every", self.log_every, "an integer >= 1")
        if self.dt > self.duration:
            raise ConfigError("simulation dt [s]", self.dt, f"at most the duration ({self.duration} s)")

    def plant_friction(self, n: int) -> tuple[FloatArray, FloatArray]:
        """Plant-only viscous [N·m·s/rad] and Coulomb [N·m] coefficients, one per joint."""
        viscous = np.broadcast_to(_checks.array(self.viscous, "simulation viscous"), (n,)).copy()
        coulomb = np.broadcast_to(_checks.array(self.coulomb, "simulation coulomb"), (n,)).copy()
        return viscous, coulomb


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
    meta: dict[str, object] | None = None,
) -> Result:
    """Run the closed loop and return the logged Result."""
    names = [m.name for m in modes]
    schedule.check_modes(names)
    n = modes[0].robot.nv
    q0 = _checks.vector(q0, n, "initial q [rad]")
    v0 = _checks.vector(v0, n, "initial v [rad/s]")
    segments = schedule.segments(settings.duration)
    steps = [max(1, math.ceil((s.end - s.start) / settings.dt - 1e-9)) for s in segments]
    total = sum(steps)
    n_log = total // settings.log_every + 2
    theta_true = np.array([m.robot.parameters() for m in modes])
    log = _Log(n_log, n, controller, len(names))
    x = np.concatenate([q0, v0, np.zeros(controller.n_state)])
    viscous, coulomb = settings.plant_friction(n)
    rng = np.random.default_rng(settings.seed)
    bar = _Progress(total, name) if progress else None
    done = 0
    t = 0.0
    for seg, n_steps in zip(segments, steps, strict=True):
        mode = names.index(seg.mode)
        plant = modes[mode].robot
        x[2 * n :] = controller.begin_segment(mode)
        h = (seg.end - seg.start) / n_steps
        rhs = _Dynamics(plant, controller, reference, n, viscous, coulomb)
        for k in range(n_steps):
            t = seg.start + k * h
            if settings.acceleration_noise > 0.0:
                rhs.noise = rng.normal(0.0, settings.acceleration_noise, n)
            try:
                k1 = rhs(t, x)
                if done % settings.log_every == 0:
                    log.record(t, x, rhs.tau, mode, reference, theta_true)
                k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1)
                k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2)
                k4 = rhs(t + h, x + h * k3)
            except EstimateInertiaError as error:
                raise SingularInertiaError(t, seg.mode, str(error)) from error
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            try:
                controller.post_step(x[2 * n :])
            except EstimateConsistencyError as error:
                raise InconsistentEstimateError(t + h, seg.mode, str(error)) from error
            done += 1
            _check_state(x, n, t + h, seg.mode, settings.max_speed)
            if bar is not None:
                bar.update(done)
        controller.end_segment(mode, x[2 * n :].copy())
        t = seg.end
    # a last sample at the end of the run, in the last mode
    last = names.index(segments[-1].mode)
    controller.begin_segment(last)
    x_end = x.copy()
    rhs = _Dynamics(modes[last].robot, controller, reference, n, viscous, coulomb)
    try:
        rhs(t, x_end)
    except EstimateInertiaError as error:
        raise SingularInertiaError(t, segments[-1].mode, str(error)) from error
    log.record(t, x_end, rhs.tau, last, reference, theta_true)
    if bar is not None:
        bar.close()
    result = log.result(names, modes[0].robot.parameter_names(), theta_true, controller, settings, name)
    result.meta.update(_provenance(modes))
    result.meta.update(meta or {})
    return result


def _provenance(modes: Sequence[Mode]) -> dict[str, object]:
    """What the viewer needs to draw the run again: the arm's URDF and each mode's payloads."""
    robot = modes[0].robot
    payloads = {m.name: list(m.robot.payloads) for m in modes}
    frames = [str(p["frame"]) for m in modes for p in m.robot.payloads]
    return {
        "robot": {"name": robot.name, "urdf_xml": robot.urdf_xml, "package_dirs": list(robot.package_dirs)},
        "payloads": payloads,
        "payload_frame": frames[0] if frames else None,
    }


class _Dynamics:
    """ẋ = f(t, x) of the closed loop in one mode; keeps the last torque for logging."""

    def __init__(
        self, plant: object, controller: Controller, reference: Reference, n: int,
        viscous: FloatArray, coulomb: FloatArray,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.reference = reference
        self.n = n
        self.tau = np.zeros(n)
        self.friction = bool(np.any(viscous) or np.any(coulomb))
        self.viscous, self.coulomb = viscous, coulomb
        self.noise: FloatArray | None = None

    def __call__(self, t: float, x: FloatArray) -> FloatArray:
        n = self.n
        q, v, z = x[:n], x[n : 2 * n], x[2 * n :]
        qd, vd, ad = self.reference.evaluate(t)
        tau = self.controller.torque(t, q, v, z, qd, vd, ad)
        self.tau = tau
        applied = tau - self.viscous * v - self.coulomb * np.sign(v) if self.friction else tau
        a = self.plant.forward_dynamics_unchecked(q, v, applied)  # type: ignore[attr-defined]
        measured = a if self.noise is None else a + self.noise
        dz = self.controller.state_derivative(q, v, measured, z, qd, vd, ad)
        return np.concatenate([v, a, dz])


def _check_state(x: FloatArray, n: int, t: float, mode: str, max_speed: float) -> None:
    if not np.all(np.isfinite(x)):
        bad = "q or q̇" if not np.all(np.isfinite(x[: 2 * n])) else "the parameter estimate"
        raise DivergenceError(t, mode, f"{bad} became non-finite (try a smaller dt or adaptation gain)")
    speed = float(np.abs(x[n : 2 * n]).max())
    if speed > max_speed:
        raise DivergenceError(t, mode, f"a joint speed reached {speed:.3g} rad/s > max_speed = {max_speed:g}")


class _Log:
    """Preallocated arrays filled at logged steps."""

    def __init__(self, rows: int, n: int, controller: Controller, n_modes: int) -> None:
        shape = controller.estimate_shape
        self.i = 0
        self.t = np.empty(rows)
        self.q = np.empty((rows, n))
        self.v = np.empty((rows, n))
        self.qd = np.empty((rows, n))
        self.vd = np.empty((rows, n))
        self.tau = np.empty((rows, n))
        self.mode = np.empty(rows, dtype=np.int64)
        self.V = np.empty(rows)
        self.theta = np.empty((rows, *shape)) if shape != (0, 0) else None
        self.saturations = np.zeros(rows, dtype=np.int64)
        self.controller = controller

    def record(
        self, t: float, x: FloatArray, tau: FloatArray, mode: int, ref: Reference, theta_true: FloatArray
    ) -> None:
        i, n = self.i, self.q.shape[1]
        q, v, z = x[:n], x[n : 2 * n], x[2 * n :]
        qd, vd, _ = ref.evaluate(t)
        self.t[i], self.q[i], self.v[i], self.qd[i], self.vd[i] = t, q, v, qd, vd
        self.tau[i], self.mode[i] = tau, mode
        self.V[i] = self.controller.lyapunov(q, v, z, qd, vd, theta_true)
        if self.theta is not None:
            self.theta[i] = self.controller.estimates(z)
        self.i += 1

    def result(
        self, names: list[str], pnames: list[str], theta_true: FloatArray, controller: Controller,
        settings: SimulationSettings, name: str,
    ) -> Result:
        k = self.i
        p = theta_true.shape[1]
        theta = self.theta[:k] if self.theta is not None else np.zeros((k, 0, p))
        slots = getattr(getattr(controller, "bank", None), "slot_of_mode", np.zeros(len(names), dtype=np.int64))
        return Result(
            t=self.t[:k].copy(), q=self.q[:k].copy(), v=self.v[:k].copy(),
            q_des=self.qd[:k].copy(), v_des=self.vd[:k].copy(), tau=self.tau[:k].copy(),
            mode=self.mode[:k].copy(), theta_hat=theta.copy(), theta_true=theta_true,
            V=self.V[:k].copy(), slot_of_mode=np.asarray(slots, dtype=np.int64),
            mode_names=names, parameter_names=pnames,
            meta={"controller": controller.kind, "dt": settings.dt, "duration": settings.duration, "name": name,
                  "control": settings.control},
            saturations=self.saturations[:k].copy(),
        )


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, label: str) -> None:
        self.total = total
        self.label = label
        self.start = time.perf_counter()
        self.shown = -1

    def update(self, done: int) -> None:
        pct = 100 * done // self.total
        pct -= pct % 5
        if pct == self.shown:
            return
        self.shown = pct
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (self.total - done) / max(done, 1)
        bar = "#" * (pct // 4)
        sys.stderr.write(f"\r{self.label[:28]:<28} [{bar:<25}] {pct:3d}%  {elapsed:5.1f} s, {eta:5.1f} s left")
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\n")
        sys.stderr.flush()
