"""Is this log in the model's units? Two checks made before any work, each naming the joint and what it saw.

- Positions inside the model's joint ranges, with a margin of a tenth of the range plus 0.1 [rad or m]: degrees
  logged for radians, millimetres for metres, or a log of another arm leave them at once.
- Logged velocities agree with dq/dt over windows of ``WINDOW`` samples (long enough that stamp jitter, repeated
  samples and a velocity lag average out), within a factor ``FACTOR``: a velocity in other units than position per
  second (degrees per second, a time column in milliseconds) is off by 57 or 1000.
"""

from __future__ import annotations

import math

import numpy as np

from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.reference.limits import joint_limits

MARGIN_FRACTION, MARGIN = 0.1, 0.1  # of the joint's range; [rad or m]
WINDOW = 100  # [samples] over which dq/dt is compared with the logged velocity
FACTOR = 2.0


def check_units(log: JointLog, robot: Robot) -> None:
    """LogError if ``log`` (its columns in ``robot``'s joint order) is not in the model's units."""
    for j, limit in enumerate(joint_limits(robot)):
        if not (math.isfinite(limit.lower) and math.isfinite(limit.upper)):
            continue
        margin = MARGIN_FRACTION * (limit.upper - limit.lower) + MARGIN
        column = log.q[:, j]
        k = int(np.argmax(np.maximum(limit.lower - margin - column, column - limit.upper - margin)))
        if not limit.lower - margin <= column[k] <= limit.upper + margin:
            unit = robot.joint_unit(j, "position")
            raise LogError(log.source, f"joint {log.joint_names[j]!r} is at {column[k]:.6g} {unit} at row {k}, outside "
                                       f"its range [{limit.lower:.4g}, {limit.upper:.4g}] {unit} by more than "
                                       f"{margin:.3g}: a log in other units (degrees, mm) or of another arm?")
    if log.v is None or log.n_samples < 2 * WINDOW:
        return
    stride = slice(0, log.n_samples - WINDOW, WINDOW // 2)
    dq = log.q[WINDOW:][stride] - log.q[:-WINDOW][stride]  # (windows, n)
    dt = (log.t[WINDOW:] - log.t[:-WINDOW])[stride]
    cumulative = np.concatenate([np.zeros((1, log.n_joints)), np.cumsum(log.v, axis=0)])
    mean_v = (cumulative[WINDOW:-1][stride] - cumulative[:-WINDOW - 1][stride]) / WINDOW
    predicted = mean_v * dt[:, None]
    for j in range(log.n_joints):
        size = float(np.sqrt(np.mean(dq[:, j] ** 2)))
        if size == 0.0 or not np.any(np.abs(predicted[:, j]) > 0.0):
            continue
        ratio = float(np.sum(predicted[:, j] * dq[:, j]) / np.sum(dq[:, j] ** 2))  # v·Δt ≈ ratio·Δq
        if not 1.0 / FACTOR <= ratio <= FACTOR:
            raise LogError(log.source, f"the logged velocity of joint {log.joint_names[j]!r} is {ratio:.3g} × dq/dt "
                                       f"(over {WINDOW}-sample windows): velocity, position and time in other units "
                                       "than [rad or m], [rad/s or m/s] and [s]? (degrees: 57, milliseconds: 1e3)")
