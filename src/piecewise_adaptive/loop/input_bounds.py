"""What a measurement may be: finite values beyond physical sense are bad input, refused by joint before any work.

``InputBounds`` holds, per joint, the speed [rad/s or m/s], the positions [rad or m] and the measured torque [N·m or
N] beyond which a sample cannot be the arm's (a torn read, a unit error), and the longest time step [s]; the
defaults come from the model's limits (the constants below). ``RealtimeController.step`` refuses a sample outside
them with ConfigError naming the joint, the value and the bound, before anything changes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, native
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model.robot import Robot

#: the speed bound is this multiple of a joint's velocity limit: a rated limit, which a joint falling under a weak
#: torque passes (measured: 2.0× on a test arm with 4 N·m limits on MuJoCo), but ten times it is no arm's motion
DEFAULT_SPEED_FACTOR = 10.0
#: [rad/s] for a revolute joint without a velocity limit, [m/s] for a prismatic one (no arm joint moves that fast)
DEFAULT_SPEED = (100.0, 10.0)
#: a position further outside its range than this share of the range's width, on either side, is a fault
RANGE_SLACK = 0.5
#: [s] a longer time step is a clock fault (a time stamp in µs read as s), not a loop's period
MAX_TIME_STEP = 60.0
#: a measured joint torque beyond this multiple of the joint's effort limit is a sensor fault (a drive cannot
#: apply it; ten times it is no torque the arm's structure carries); no bound where the model gives no limit
TORQUE_FACTOR = 10.0


@dataclass(frozen=True)
class InputBounds:
    """Per joint, the largest plausible |q̇| (``speed``) and the plausible positions [``low``, ``high``] (the range
    widened by ``slack`` of its width); the longest time step ``max_time_step`` [s]; ``names`` the joints' names
    (messages) and ``units`` their position units."""

    speed: FloatArray
    low: FloatArray
    high: FloatArray
    slack: float
    max_time_step: float
    names: tuple[str, ...]
    units: tuple[str, ...]
    torque: FloatArray | None = None  # the largest plausible |τ_meas| [N·m or N] per joint (None: no bound)
    #: ``inside``'s test compiled (``native.inside_function``, chosen when the bounds are built), or None
    compiled: Callable[[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray], bool] | None = field(
        default=None, repr=False, compare=False)

    @classmethod
    def of_robot(cls, robot: Robot, speed: ArrayLike | None = None, max_time_step: float = MAX_TIME_STEP,
                 range_slack: float = RANGE_SLACK) -> InputBounds:
        """The defaults of the module docstring, or ``speed`` [rad/s or m/s, number or one per joint] and
        ``range_slack`` [share of each range's width; inf: no position bound] given."""
        n, slides = robot.nv, robot.prismatic
        limit = np.asarray(robot.model.velocityLimit, dtype=float)
        default = np.where(np.isfinite(limit) & (limit > 0.0), DEFAULT_SPEED_FACTOR * limit,
                           np.where(slides, DEFAULT_SPEED[1], DEFAULT_SPEED[0]))
        bound = default if speed is None else _checks.limits(speed, n, "max_speed [rad/s or m/s]")
        lo = np.asarray(robot.model.lowerPositionLimit, dtype=float)
        hi = np.asarray(robot.model.upperPositionLimit, dtype=float)
        closed = np.isfinite(lo) & np.isfinite(hi)
        share = np.inf if range_slack == np.inf else _checks.nonnegative(range_slack, "range_slack [share of a "
                                                                                     "joint's range]")
        slack = np.where(closed, share * (hi - lo), np.inf) if share < np.inf else np.full(n, np.inf)
        effort = np.asarray(robot.model.effortLimit, dtype=float)
        torque = np.where(np.isfinite(effort) & (effort > 0.0) & (effort < 1e300), TORQUE_FACTOR * effort, np.inf)
        return cls(bound, np.where(closed, lo - slack, -np.inf), np.where(closed, hi + slack, np.inf), share,
                   _checks.positive(max_time_step, "max_time_step [s]"), tuple(robot.joint_names),
                   tuple(robot.joint_unit(j) for j in range(n)), torque, native.inside_function())

    def __getstate__(self) -> dict[str, object]:  # (the compiled test is a C++ function: taken again on load)
        return {**self.__dict__, "compiled": self.compiled is not None}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state, compiled=native.inside_function() if state["compiled"] else None)

    def inside(self, q: FloatArray, v: FloatArray) -> bool:
        """Whether q and q̇ are within their bounds, finite (NaN fails every comparison): the usual case, cheaply."""
        if self.compiled is not None:
            try:
                return self.compiled(q, v, self.low, self.high, self.speed)
            except TypeError:  # (an array the binding cannot take as it is)
                pass
        return bool((np.abs(v) <= self.speed).all() and (q >= self.low).all() and (q <= self.high).all())

    def check(self, q: FloatArray, v: FloatArray) -> None:
        """ConfigError naming the first joint whose q or q̇ is beyond its bound (q and q̇ finite, checked before)."""
        if self.inside(q, v):
            return
        fast = np.flatnonzero(~(np.abs(v) <= self.speed))
        if fast.size:
            j = int(fast[0])
            raise ConfigError(f"v of joint {self.names[j]!r} [{self.units[j]}/s]", float(v[j]),
                              f"|v| at most {self.speed[j]:.4g} (no joint of this arm moves that fast: a sensor "
                              "fault, or a loop that diverged; RealtimeController's max_speed sets the bound)")
        j = int(np.flatnonzero((q < self.low) | (q > self.high))[0])
        raise ConfigError(f"q of joint {self.names[j]!r} [{self.units[j]}]", float(q[j]),
                          f"within [{self.low[j]:.4g}, {self.high[j]:.4g}] (its range widened by {self.slack:g} of "
                          "its width on each side: further out it cannot be the arm's position; a sensor fault, or a "
                          "loop that diverged; RealtimeController's range_slack sets the bound)")

    def check_torque(self, tau: FloatArray) -> None:
        """ConfigError naming the first joint whose measured torque (finite) is beyond its bound."""
        bound = self.torque
        if bound is None or (np.abs(tau) <= bound).all():
            return
        j = int(np.flatnonzero(~(np.abs(tau) <= bound))[0])
        unit = "N" if self.units[j] == "m" else "N·m"
        raise ConfigError(f"tau_meas of joint {self.names[j]!r} [{unit}]", float(tau[j]),
                          f"|tau_meas| at most {bound[j]:.4g} ({TORQUE_FACTOR:g} × its effort limit: no drive applies "
                          "more; a sensor fault or a unit error)")

    def check_step(self, t: float, previous: float) -> None:
        """ConfigError if t [s] is more than ``max_time_step`` after the previous step's time."""
        if t - previous > self.max_time_step:
            raise ConfigError("t [s]", t, f"at most max_time_step = {self.max_time_step:g} s after the previous step's "
                                          f"{previous!r} s (a clock in µs? after a long pause, build a new "
                                          "controller from the saved bank)")
