"""Joint limits of a robot, and a check that a reference stays inside them.

A URDF writes "no limit" as 0 or leaves it out (Pinocchio then stores ±inf or ±1.8e308): such
limits are skipped. Positions are in [rad] for revolute joints and [m] for prismatic ones
(Pinocchio joint models ``JointModelPX/PY/PZ`` and ``JointModelPrismaticUnaligned``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.model.urdf import is_prismatic
from piecewise_adaptive.reference.base import Reference

_NO_LIMIT = 1e300  # Pinocchio's "unlimited" is the largest double
_CHUNK = 100_000  # times evaluated at once by check_limits
_MAX_SAMPLES = 100_000_001  # the longest grid check_limits samples (27.8 h at 1 ms: minutes of evaluation)


@dataclass(frozen=True)
class JointLimit:
    """Limits of one degree of freedom; absent ones are ∓inf (positions) or inf (speed)."""

    name: str
    prismatic: bool
    lower: float  # [rad] or [m]; -inf when absent
    upper: float  # [rad] or [m]; inf when absent
    velocity: float  # [rad/s] or [m/s]; inf when absent

    @property
    def unit(self) -> str:
        """'m' for a prismatic joint, 'rad' otherwise."""
        return "m" if self.prismatic else "rad"

    @property
    def has_position(self) -> bool:
        """Both position limits are given."""
        return math.isfinite(self.lower) and math.isfinite(self.upper)

    @property
    def has_velocity(self) -> bool:
        return math.isfinite(self.velocity)


def joint_limits(robot: Robot) -> list[JointLimit]:
    """One ``JointLimit`` per degree of freedom, in the order of q (robot.joint_names)."""
    model = robot.model
    found: dict[int, JointLimit] = {}
    for j in range(1, model.njoints):
        joint = model.joints[j]
        prismatic = is_prismatic(str(joint.shortname()))
        for d in range(int(joint.nv)):
            iq, iv = int(joint.idx_q) + d, int(joint.idx_v) + d
            lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
            vel = float(model.velocityLimit[iv])
            if lo == hi == 0.0:  # "no limit" (continuous joint)
                lo, hi = -math.inf, math.inf
            lo = lo if math.isfinite(lo) and abs(lo) < _NO_LIMIT else -math.inf
            hi = hi if math.isfinite(hi) and abs(hi) < _NO_LIMIT else math.inf
            vel = vel if math.isfinite(vel) and 0.0 < vel < _NO_LIMIT else math.inf
            name = str(model.names[j]) if joint.nv == 1 else f"{model.names[j]}[{d}]"
            found[iv] = JointLimit(name, prismatic, lo, hi, vel)
    return [found[i] for i in range(robot.nv)]


def check_limits(
    reference: Reference, robot: Robot, duration: float, *, margin: float = 0.0, step: float = 1e-3
) -> None:
    """ConfigError when q_d leaves a joint's position range or |q̇_d| exceeds its velocity limit.

    The reference is sampled every ``step`` [s] over [0, ``duration``] [s] and at its knots (the
    break times of a piecewise reference). ``margin`` in [0, 1) keeps a fraction of each limit
    free: q_d must stay in [lower + margin·(upper − lower)/2, upper − margin·(upper − lower)/2]
    and |q̇_d| ≤ (1 − margin)·velocity limit. The error names the first violation in time: the
    joint by name, the time [s], the value and the limit, in [rad], [rad/s] or [m], [m/s] for a
    prismatic joint. Limits that the URDF leaves open (0 or infinite) are skipped.
    """
    if reference.n != robot.nv:
        raise ConfigError("reference", f"{reference.n} joints", f"{robot.nv} joints, as robot {robot.name!r}")
    end = _checks.positive(duration, "limit check duration [s]")
    frac = _checks.nonnegative(margin, "limit check margin")
    if frac >= 1.0:
        raise ConfigError("limit check margin", margin, "a fraction in [0, 1)")
    dt = _checks.positive(step, "limit check step [s]")
    limits = joint_limits(robot)
    lower = np.array([lim.lower for lim in limits])
    upper = np.array([lim.upper for lim in limits])
    both = np.isfinite(lower) & np.isfinite(upper)
    span = np.where(both, upper - lower, 0.0)  # inf - inf would warn
    shrink = 0.5 * frac * span
    lower, upper = lower + shrink, upper - shrink
    speed = (1.0 - frac) * np.array([lim.velocity for lim in limits])

    count = max(2, math.ceil(end / dt) + 1)
    if count > _MAX_SAMPLES:
        raise ConfigError("limit check duration [s]", duration,
                          f"at most {(_MAX_SAMPLES - 1) * dt:.6g} s sampled every {dt:g} s (shorten the run)")
    knots = getattr(reference, "knots", None)
    extra = np.asarray(knots(), dtype=float) if callable(knots) else np.empty(0)
    extra = extra[(extra >= 0.0) & (extra <= end)]
    step_t = end / (count - 1)
    for i0 in range(0, count, _CHUNK):  # the grid made chunk by chunk, each with the knots inside it, in time order
        i1 = min(i0 + _CHUNK, count)
        times: FloatArray = np.arange(i0, i1, dtype=float) * step_t
        if i1 == count:
            times[-1] = end
        inside = (extra >= times[0]) & ((extra <= end) if i1 == count else (extra < i1 * step_t))
        times = np.union1d(times, extra[inside]).astype(float, copy=False)
        q, v, _ = reference.evaluate_many(times)
        bad = (q < lower) | (q > upper) | (np.abs(v) > speed)
        if not bad.any():
            continue
        row = int(np.argmax(bad.any(axis=1)))
        j = int(np.argmax(bad[row]))
        lim, t = limits[j], float(times[row])
        unit = lim.unit
        note = "" if frac == 0.0 else f" less a margin of {frac:g} of the limit"
        where = f"reference at t = {t:.6g} s: joint {lim.name!r}"
        if q[row, j] < lower[j] or q[row, j] > upper[j]:
            expected = f"within [{lower[j]:.6g}, {upper[j]:.6g}] {unit} (the joint's position limits{note})"
            raise ConfigError(f"{where} position [{unit}]", float(q[row, j]), expected)
        expected = f"|speed| <= {speed[j]:.6g} {unit}/s (the joint's velocity limit{note})"
        raise ConfigError(f"{where} velocity [{unit}/s]", float(v[row, j]), expected)


def check_configuration(q: FloatArray, robot: Robot, what: str) -> None:
    """ConfigError when a configuration q [rad or m] (an initial state) leaves a joint's position range, naming the
    joint, the value and the range in its unit. Limits that the URDF leaves open are skipped."""
    for lim, value in zip(joint_limits(robot), q.tolist(), strict=True):
        if not lim.lower - 1e-12 <= value <= lim.upper + 1e-12:
            raise ConfigError(f"{what} of joint {lim.name!r} [{lim.unit}]", value,
                              f"a value within its limits [{lim.lower:g}, {lim.upper:g}] {lim.unit}")
