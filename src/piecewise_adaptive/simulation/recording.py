"""What the simulators share: the log of a run, its health watched from the log, its progress bar, the state check
and the run's record."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.controllers.base import Controller, LoopState, Trace
from piecewise_adaptive.errors import DivergenceError
from piecewise_adaptive.modes import Mode
from piecewise_adaptive.reference import Reference
from piecewise_adaptive.result import HealthEvent, Result, RobotRecord, RunInfo
from piecewise_adaptive.simulation.health import HealthMonitor
from piecewise_adaptive.simulation.mode_map import ModeMap
from piecewise_adaptive.simulation.settings import SimulationSettings


def run_info(modes: Sequence[Mode], controller: Controller, settings: SimulationSettings, name: str,
             health: Sequence[HealthEvent] = (), plant: str = "model", plant_file: str = "") -> RunInfo:
    """The typed record of a run: what the viewer and the reports need to know about it, what the controller's model
    and the plant came from, and what failed."""
    robot = modes[0].robot
    return RunInfo(
        name=name, controller=controller.kind, control=settings.control, dt=settings.dt,
        duration=settings.duration,
        robot=RobotRecord(robot.name, robot.urdf_xml, robot.package_dirs, tuple(robot.locked_joints.items()),
                          robot.file or ""),
        payloads=tuple((m.name, m.robot.payloads) for m in modes), health=tuple(health), plant=plant,
        plant_file=plant_file,
    )


def check_state(
    x: FloatArray, n: int, t: float, mode: str, max_speed: float, names: StateNames | None = None
) -> None:
    """DivergenceError naming the joint or parameter when x = (q, q̇, θ̂) is non-finite or a joint is faster
    than ``max_speed`` [rad/s or m/s]."""
    if np.abs(x[n : 2 * n]).max() <= max_speed and np.abs(x).max() < np.inf:  # the usual case, in two reductions
        return
    if not np.all(np.isfinite(x)):
        k = int(np.flatnonzero(~np.isfinite(x))[0])
        what = names.describe(k) if names is not None else f"state component {k}"
        raise DivergenceError(t, mode, f"{what} became non-finite (lower the adaptation gain, or use a smaller step)")
    speeds = np.abs(x[n : 2 * n])
    j = int(np.argmax(speeds))
    if speeds[j] > max_speed:
        joint = f"joint {names.joints[j]!r}" if names is not None else f"joint #{j}"
        raise DivergenceError(t, mode, f"{joint} reached a speed of {speeds[j]:.3g} > max_speed = {max_speed:g} "
                                       "(the closed loop is unstable: a gain too high for the step or the arm)")


@dataclass(frozen=True)
class StateNames:
    """Names for the components of x = (q, q̇, θ̂ of the active slot), for messages."""

    joints: Sequence[str]
    parameters: Sequence[str]

    def describe(self, k: int) -> str:
        n = len(self.joints)
        if k < n:
            return f"the position of joint {self.joints[k]!r}"
        if k < 2 * n:
            return f"the velocity of joint {self.joints[k - n]!r}"
        if k - 2 * n < len(self.parameters):
            return f"the estimate of parameter {self.parameters[k - 2 * n]!r}"
        return "a filtered torque of the learning filter"


class Progress:
    """A progress bar on stderr (tqdm), or nothing when ``enabled`` is False."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self._bar = tqdm(total=total, desc=label[:28], unit="step", leave=True, mininterval=0.5) if enabled else None
        self._done = 0

    def update(self, done: int) -> None:
        """Show ``done`` steps of the total."""
        if self._bar is not None and done - self._done >= 1:
            self._bar.update(done - self._done)
            self._done = done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class LogHealth:
    """A run's health monitor fed from its log once per window: each row weighs ``interval`` [s] and stands for
    ``per_row`` control samples; q_d comes from ``reference`` at the rows' times, τ from the log where it has it
    (``clipping``: the clipped samples counted)."""

    def __init__(self, monitor: HealthMonitor, log: Log, reference: Reference, interval: float, per_row: int = 1,
                 *, clipping: bool = False) -> None:
        self.monitor, self.log, self.reference = monitor, log, reference
        self.interval, self.per_row, self.clipping = interval, per_row, clipping
        self.fed = 0

    def poll(self) -> None:
        """Feed the rows logged since the last feed once they reach the end of the monitor's window (else nothing)."""
        i = self.log.i
        if i > self.fed and self.log.t[i - 1] >= self.monitor.due and self.monitor.enabled:
            self.feed()

    def feed(self) -> None:
        """Feed every row logged since the last feed (a window they do not end waits for the next)."""
        log, a, b = self.log, self.fed, self.log.i
        if b <= a or not self.monitor.enabled:
            return
        t = log.t[a:b]
        q_des = self.reference.evaluate_many(t)[0]
        theta = None if log.theta is None else log.theta[a:b]
        tau = log.tau[a:b] if self.clipping else None
        self.fed = b
        self.monitor.rows(t, log.q[a:b], q_des, log.saturations[a:b], tau, theta, log.mode[a:b], self.interval,
                          self.per_row)


class Log:
    """Preallocated arrays filled at logged samples; what can wait (q_d, V, torques) is computed at the end.

    ``record`` keeps t [s], q, q̇, every slot's estimate, the active mode and, where the loop knows it
    (the sampled loop's clipped torque), u [N·m]; ``result`` evaluates the reference, the missing
    torques and the Lyapunov function over all samples at once, so that logging costs the run little.
    """

    def __init__(self, rows: int, n: int, controller: Controller) -> None:
        shape = controller.estimate_shape
        self.i = 0
        self.t = np.empty(rows)
        self.q = np.empty((rows, n))
        self.v = np.empty((rows, n))
        self.tau = np.full((rows, n), np.nan)
        self.mode = np.empty(rows, dtype=np.int64)
        self.used = np.empty(rows, dtype=np.int64)
        self.theta = np.empty((rows, *shape)) if shape != (0, 0) else None
        self.saturations = np.zeros(rows, dtype=np.int64)
        self.controller = controller

    def record(
        self, t: float, x: FloatArray, mode: int, tau: FloatArray | None = None, saturations: int = 0,
        used: int | None = None,
    ) -> None:
        """One sample: time [s], x = (q, q̇, z) with z the active estimate, the active (true) mode, the applied
        torque if known, the clipped samples since the last one, and the mode the controller used (detection;
        the true one by default)."""
        i, n = self.i, self.q.shape[1]
        self.t[i], self.q[i], self.v[i] = t, x[:n], x[n : 2 * n]
        self.mode[i], self.saturations[i] = mode, saturations
        self.used[i] = mode if used is None else used
        if tau is not None:
            self.tau[i] = tau
        if self.theta is not None:
            self.theta[i] = self.controller.estimates(x[2 * n :])
        self.i += 1

    def result(
        self, names: list[str], pnames: list[str], theta_true: FloatArray, info: RunInfo, reference: Reference,
        modes: ModeMap | None = None,
    ) -> Result:
        """The logged samples as a Result, with q_d, the torques not recorded and V computed now. ``names`` and
        ``theta_true`` are the plant's modes; ``modes`` maps them to the controller's (the mode used is logged as
        the controller's index), when the controller has modes the plant does not or the other way round."""
        k, law = self.i, self.controller
        p = theta_true.shape[1]
        theta = self.theta[:k].copy() if self.theta is not None else np.zeros((k, 0, p))
        qd, vd, ad = reference.evaluate_many(self.t[:k])
        mode, used = self.mode[:k].copy(), self.used[:k].copy()
        own = _ControllerView.make(modes, mode, used, theta_true) if modes is not None else None
        trace = Trace(self.t[:k], self.q[:k], self.v[:k], qd, vd, mode if own is None else own.mode, theta)
        tau = self.tau[:k].copy()
        missing = np.flatnonzero(np.isnan(tau[:, 0]))
        if missing.size:
            tau[missing] = _torques(law, trace, ad, missing)
        count = len(names) if modes is None else len(modes.controller)
        slots = law.slot_of_mode() if theta.shape[1] else np.zeros(count, dtype=np.int64)
        if slots.shape[0] != count:
            slots = np.zeros(count, dtype=np.int64)
        found_as = np.arange(len(names), dtype=np.int64)
        v_law = law.lyapunov_many(trace, theta_true if own is None else own.theta_true)
        if own is not None and modes is not None:
            names, theta_true, slots, found_as = modes.names, own.run_theta_true(modes), own.run_slots(modes, slots), \
                own.found_as(modes)
            used = modes.of_controller[used]
        return Result(
            t=self.t[:k].copy(), q=self.q[:k].copy(), v=self.v[:k].copy(), q_des=qd, v_des=vd, tau=tau,
            mode=mode, theta_hat=theta, theta_true=theta_true, V=v_law, slot_of_mode=np.asarray(slots, dtype=np.int64),
            mode_names=names, parameter_names=pnames, info=info, saturations=self.saturations[:k].copy(),
            mode_used=used, found_as=found_as,
        )


@dataclass(frozen=True)
class _ControllerView:
    """A run seen in the controller's modes: ``mode`` the controller's index of the true mode at each sample (the
    one used where the true mode is hidden from it), ``theta_true`` per controller mode (a created slot: the true
    parameters of the hidden mode it was found for, else its placeholder's), ``found`` hidden plant index -> the
    controller's created slot used most while that mode was active (-1: none was)."""

    mode: IntArray
    theta_true: FloatArray
    found: dict[int, int]
    most: dict[int, int]  # hidden plant index -> the controller mode used most while it was active
    plant_theta: FloatArray

    @classmethod
    def make(cls, modes: ModeMap, plant_mode: IntArray, used: IntArray, theta_true: FloatArray) -> _ControllerView:
        of_plant = np.array([modes.controller.index(n) if n in modes.controller else -1 for n in modes.plant])
        told = of_plant[plant_mode]
        created = np.array([n not in modes.plant for n in modes.controller])
        found, most = {}, {}
        for h in modes.hidden:
            active = used[plant_mode == h]
            taken = active[created[active]]
            found[h] = int(np.bincount(taken).argmax()) if taken.size else -1
            most[h] = int(np.bincount(active).argmax()) if active.size else 0
        placeholder = theta_true[int(np.flatnonzero(of_plant >= 0)[0])]
        own = np.array([theta_true[modes.plant.index(n)] if n in modes.plant else placeholder
                        for n in modes.controller])
        for h, c in found.items():
            if c >= 0:
                own[c] = theta_true[h]
        return cls(np.where(told >= 0, told, used), own, found, most, theta_true)

    def run_theta_true(self, modes: ModeMap) -> FloatArray:
        """θ* per run mode: the plant's, then each created slot's (as in ``theta_true``)."""
        extra = [self.theta_true[modes.controller.index(n)] for n in modes.names[len(modes.plant):]]
        return np.concatenate([self.plant_theta, np.array(extra).reshape(-1, self.plant_theta.shape[1])])

    def run_slots(self, modes: ModeMap, slots: IntArray) -> IntArray:
        """The slot of each run mode: a hidden mode's is the slot of the created one found for it (or, if none was,
        the slot the controller used most while it was active)."""
        out = np.zeros(len(modes.names), dtype=np.int64)
        for c, r in enumerate(modes.of_controller):
            out[r] = slots[c]
        for h in modes.hidden:
            out[h] = slots[self.found[h] if self.found[h] >= 0 else self.most[h]]
        return out

    def found_as(self, modes: ModeMap) -> IntArray:
        """Per run mode, the run mode that is right for it: itself, or for a hidden one the created slot found for it
        (-1: none)."""
        out = np.arange(len(modes.names), dtype=np.int64)
        for h, c in self.found.items():
            out[h] = modes.of_controller[c] if c >= 0 else -1
        return out


def _torques(law: Controller, trace: Trace, a_des: FloatArray, rows: IntArray) -> FloatArray:
    """The law's torque u [N·m] at the logged samples ``rows`` (after the run: the gains of each row's mode)."""
    saved = law.segment_state()
    state = LoopState(trace.q.shape[1])
    active = trace.active(law.slot_of_mode())
    out = np.empty((rows.size, trace.q.shape[1]))
    try:
        for i, row in enumerate(rows):
            law.select_mode(int(trace.mode[row]))
            state.set(float(trace.t[row]), trace.q[row], trace.v[row], trace.q_des[row], trace.v_des[row], a_des[row])
            out[i] = law.torque(state, active[row])
    finally:
        law.restore_segment(saved)
    return out
