"""A torque limit below the gravity torque of a pose the reference passes through, named before the run.

Holding a pose takes at least its gravity torque g(q) = τ(q, 0, 0); where a joint's limit is below it, every
sample there is clipped whatever the law does. Where the reference's poses and each mode's model are known (a
simulated run: its schedule says which mode holds at each pose; a loop with a reference: every declared mode's
estimate, the limit named only when it is below the lightest mode's need), the worst such joint is named before
the first step, as the health monitor's kind "gravity" (``HealthMonitor.before_run``: warned of, or with
``on_failure = "stop"`` raised).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.result import HealthEvent

if TYPE_CHECKING:
    from piecewise_adaptive.estimators import ModeBank
    from piecewise_adaptive.model.robot import Robot
    from piecewise_adaptive.reference import Reference

#: the mode named where the need is the least over every declared mode's estimate
EVERY = "every mode"
#: poses checked per run at most, and the finest spacing between them [s]
MAX_POSES = 2000
SPACING = 0.01

#: the gravity torques [N·m] of poses (rows of q) in one mode
GravityOf = Callable[[FloatArray], FloatArray]


@dataclasses.dataclass(frozen=True)
class Stretch:
    """The reference's poses over [start, end] [s] in one mode, and that mode's gravity torque."""

    mode: str
    start: float
    end: float
    gravity: GravityOf


def times(start: float, end: float, duration: float) -> FloatArray:
    """The times [s] checked in [start, end] of a run of ``duration`` [s]: both ends, and at most MAX_POSES in all."""
    spacing = max(SPACING, duration / MAX_POSES)
    count = max(2, int((end - start) / spacing) + 1)
    return np.linspace(start, end, count)


def shortfall(stretches: Sequence[Stretch], poses: Callable[[FloatArray], FloatArray], duration: float,
              limit: FloatArray, joints: Sequence[str], units: Sequence[str]) -> HealthEvent | None:
    """The event naming the joint whose limit [N·m or N] falls furthest short of a pose's gravity torque, or None;
    ``poses`` maps times [s] to rows of q_d."""
    if not np.isfinite(limit).any():
        return None
    worst: tuple[float, float, str, int, float] | None = None  # (ratio, t, mode, joint, gravity)
    for stretch in stretches:
        t = times(stretch.start, stretch.end, duration)
        g = np.abs(stretch.gravity(poses(t)))
        ratio = g / limit
        k, i = (int(x) for x in np.unravel_index(int(np.argmax(ratio)), ratio.shape))
        if ratio[k, i] > 1.0 and (worst is None or ratio[k, i] > worst[0]):
            worst = (float(ratio[k, i]), float(t[k]), stretch.mode, i, float(g[k, i]))
    if worst is None:
        return None
    share, t0, mode, j, g0 = worst
    unit = "N" if units[j] == "m" else "N·m"
    where = f"in mode {mode!r}" if mode != EVERY else "in every mode (on the controller's estimates)"
    message = (f"health: torque limit below gravity at t = {t0:.6g} s {where}: joint {joints[j]!r} needs "
               f"{g0:.4g} {unit} to hold the reference's pose there, {share:.3g} × its limit of {limit[j]:.4g} {unit}; "
               "every sample there will be clipped (raise the limit, or plan the reference through other poses)")
    return HealthEvent("gravity", t0, mode, joints[j], g0, float(limit[j]), message, t0, t0)


def gravity_of(robot: object) -> GravityOf:
    """The gravity torques [N·m] of rows of q on a ``Robot`` (its inverse dynamics at rest)."""
    def gravity(q: FloatArray) -> FloatArray:
        zero = np.zeros(q.shape[1])
        return np.array([robot.inverse_dynamics(row, zero, zero) for row in q])  # type: ignore[attr-defined]
    return gravity


def gravity_of_estimates(robot: object, thetas: FloatArray) -> GravityOf:
    """The smallest gravity torque [N·m] per joint over the estimates ``thetas`` [modes × parameters]: W(q, 0, 0) θ̂
    on the controller's own model, the least any of its modes needs."""
    def gravity(q: FloatArray) -> FloatArray:
        zero = np.zeros(q.shape[1])
        out = np.empty_like(q)
        for k, row in enumerate(q):
            g = robot.regressor(row, zero, zero) @ thetas.T  # type: ignore[attr-defined]  # [joints × modes]
            out[k] = g[np.arange(len(g)), np.abs(g).argmin(axis=1)]
        return out
    return gravity


def of_schedule(modes: Sequence[object], segments: Sequence[object], reference: object, duration: float,
                limit: FloatArray) -> HealthEvent | None:
    """``shortfall`` of a simulated run: each segment of its schedule on its mode's plant model (``Mode``s)."""
    names = [m.name for m in modes]  # type: ignore[attr-defined]
    robot = modes[0].robot  # type: ignore[attr-defined]
    stretches = [Stretch(s.mode, s.start, min(s.end, duration),  # type: ignore[attr-defined]
                         gravity_of(modes[names.index(s.mode)].robot))  # type: ignore[attr-defined]
                 for s in segments if s.start < duration or s.start == 0.0]  # type: ignore[attr-defined]
    return shortfall(stretches, lambda t: reference.evaluate_many(t)[0], duration, limit,  # type: ignore[attr-defined]
                     robot.joint_names, [robot.joint_unit(j) for j in range(robot.nv)])


def of_reference(robot: object, reference: object, thetas: FloatArray, limit: FloatArray,
                 joints: Sequence[str], units: Sequence[str]) -> HealthEvent | None:
    """``shortfall`` of a loop with a reference that has a ``duration``, ``period`` or ``cycle_time`` [s] (else
    None): its poses over one of those on the least any of the estimates ``thetas`` [modes × parameters] needs."""
    span = next((float(v) for v in (getattr(reference, k, None) for k in ("duration", "period", "cycle_time"))
                 if isinstance(v, (int, float)) and 0.0 < v < np.inf), None)
    if span is None or not len(thetas):
        return None
    stretch = Stretch(EVERY, 0.0, span, gravity_of_estimates(robot, thetas))
    return shortfall([stretch], lambda t: reference.evaluate_many(t)[0], span, limit,  # type: ignore[attr-defined]
                     joints, units)


def of_loop(robot: Robot | None, reference: Reference | None, bank: ModeBank | None, limit: FloatArray,
            modes: int, units: Sequence[str]) -> HealthEvent | None:
    """``shortfall`` of a loop before its first step (``RealtimeController``): on its reference's poses, the least
    any of its ``modes`` declared modes' estimates needs; None without a limit, a reference or a bank on its arm."""
    if (not np.isfinite(limit).any() or robot is None or reference is None or bank is None
            or bank.estimates.shape[1] != robot.n_parameters):
        return None
    thetas = bank.estimates[np.asarray(bank.slot_of_mode)[:modes]]
    return of_reference(robot, reference, thetas, limit, robot.joint_names, units)
