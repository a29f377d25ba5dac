"""What each slot knows of its mode's dynamics: the relative torque prediction error on a validation motion.

A tracking error says how well the arm followed *this* motion; it does not say whether the estimate θ̂_i
of mode i has learnt the mode's dynamics. The validation error does: on a motion the controller never
tracked (by default a random Fourier excitation inside the joint limits), it compares the torques the
estimate predicts with the true ones,

    ε_i = ‖W (θ̂_i − θ*_i)‖ / ‖W θ*_i‖,

with W the regressor stacked over the validation samples (friction and armature columns included where
the model has them). It measures only the identifiable part of θ: a parameter that no motion excites
(the regressor's null space) does not count, so ε is well posed where single parameters are not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.reference import Fourier, Reference


class Run(Protocol):
    """What ``validation_errors`` reads of a run: a ``pa.Result`` (which offers it as a method, so this module may
    not import it)."""

    theta_hat: FloatArray
    theta_true: FloatArray
    slot_of_mode: IntArray
    mode_names: list[str]
    parameter_names: list[str]
    info: Any

    def segments(self) -> list[tuple[int, int]]: ...

    def visits(self) -> Sequence[Any]: ...


@dataclass(frozen=True)
class ValidationVisit:
    """The prediction error of a mode's estimate at the end of one of its visits."""

    mode: str  #: the mode's name
    number: int  #: 1 for the mode's first visit...
    end: float  #: [s] the end of the visit, where its estimate is read
    prediction_error: float  #: ‖W(θ̂ − θ*)‖ / ‖Wθ*‖ [-] on the validation motion (0.01 = 1 %)
    #: the same per joint, over that joint's rows of W [-] (empty where not computed): a light wrist's error is a small
    #: share of the whole
    joint_errors: tuple[float, ...] = ()
    worst_joint: str = ""  #: the joint whose error is the largest ("" where not computed)


class ValidationVisits(list[ValidationVisit]):
    """The validation errors of a run, visit after visit, printed as a table."""

    def by_mode(self) -> dict[str, list[float]]:
        """Each mode's prediction error [-], visit after visit."""
        out: dict[str, list[float]] = {}
        for v in self:
            out.setdefault(v.mode, []).append(v.prediction_error)
        return out

    def __str__(self) -> str:
        head = f"{'mode':<14}{'visit':>6}{'end':>9}{'pred. err':>11}  {'worst joint':<16}{'its err':>9}"
        rows = [head, "-" * len(head)]
        rows += [f"{v.mode:<14}{v.number:>6}{v.end:>9.2f}{100 * v.prediction_error:>10.2f}%  "
                 + (f"{v.worst_joint:<16}{100 * max(v.joint_errors):>8.2f}%" if v.joint_errors else "") for v in self]
        return "\n".join(rows)


def validation_motion(robot: Robot, seed: int = 1) -> Fourier:
    """The default validation motion: a Fourier excitation (base 0.2 Hz, 3 harmonics) within 80 % of every
    joint's range and speed limit, drawn with ``seed`` (an integer, else ConfigError)."""
    return Fourier.within_limits(robot, base_frequency=0.2, harmonics=3, fraction=0.8, seed=seed)


def stacked_regressor(robot: Robot, reference: Reference, duration: float, samples: int) -> FloatArray:
    """W over ``samples`` instants evenly spread on [0, ``duration``] [s] of ``reference``, stacked
    [(samples·nv) × n_parameters]."""
    if reference.n != robot.nv:
        raise ConfigError("validation reference", f"{reference.n} joints", f"{robot.nv} joints, as the robot")
    if not (isinstance(samples, int) and samples >= 1):
        raise ConfigError("validation samples", samples, "an integer >= 1")
    if not (np.isfinite(duration) and duration > 0.0):
        raise ConfigError("validation duration [s]", duration, "a positive number of seconds")
    q, v, a = reference.evaluate_many(np.linspace(0.0, duration, samples))
    return np.vstack([robot.regressor(q[k], v[k], a[k]) for k in range(samples)])


def prediction_error(w: FloatArray, theta_hat: FloatArray, theta_true: FloatArray) -> FloatArray:
    """‖W(θ̂ − θ*)‖ / ‖Wθ*‖ for each row of ``theta_hat`` (one θ* per row, or one for all)."""
    true = np.broadcast_to(theta_true, theta_hat.shape)
    num = np.linalg.norm((theta_hat - true) @ w.T, axis=-1)
    den = np.linalg.norm(true @ w.T, axis=-1)
    out: FloatArray = num / den
    return out


def _per_joint(w: FloatArray, theta_hat: FloatArray, theta_true: FloatArray, n: int) -> FloatArray:
    """``prediction_error`` over each joint's rows of W [rows of ``theta_hat`` × n]: 0 where a joint's predicted
    and true torques are both 0 on the motion, inf where only the true one is."""
    err = (theta_hat - theta_true) @ w.T  # [visits × (samples·n)], joint j in the columns j, j + n, ...
    true = theta_true @ w.T
    num = np.linalg.norm(err.reshape(len(err), -1, n), axis=1)
    den = np.linalg.norm(true.reshape(len(true), -1, n), axis=1)
    out: FloatArray = np.divide(num, den, out=np.where(num > 0.0, np.inf, 0.0), where=den > 0.0)
    return out


def validation_errors(
    result: Run, robot: Robot, reference: Reference | None = None, *, duration: float | None = None,
    samples: int = 500,
) -> ValidationVisits:
    """Per visit, the prediction error of the visited mode's estimate at the visit's end.

    ``robot`` is the controller's model of the run (its parameter layout must be the run's);
    ``reference`` the validation motion (default ``validation_motion(robot)``), sampled at ``samples``
    instants over ``duration`` [s] (default: its period, else 10 s). Raises ConfigError (a run without estimates,
    a ``robot`` whose parameter layout is not the run's, a reference for another number of joints, ``samples`` < 1,
    ``duration`` ≤ 0).
    """
    if result.theta_hat.shape[1] == 0:
        raise ConfigError("validation_errors", result.info.controller, "a run with an adaptive controller")
    names = robot.parameter_names()
    if names != result.parameter_names:
        raise ConfigError("validation robot", robot.name,
                          f"the run's model: {len(result.parameter_names)} parameters "
                          f"({', '.join(result.parameter_names[:3])}, ...), not {len(names)}")
    motion = validation_motion(robot) if reference is None else reference
    span = float(getattr(motion, "period", 10.0)) if duration is None else duration
    w = stacked_regressor(robot, motion, span, samples)
    visits = result.visits()
    ends = [i1 - 1 for _, i1 in result.segments()]
    modes = [result.mode_names.index(v.mode) for v in visits]
    est = np.array([result.theta_hat[i, result.slot_of_mode[m]] for i, m in zip(ends, modes, strict=True)])
    errors = prediction_error(w, est, result.theta_true[modes])
    joints = _per_joint(w, est, result.theta_true[modes], robot.nv)
    names = robot.joint_names
    return ValidationVisits(
        ValidationVisit(v.mode, v.number, v.end, float(e), tuple(float(x) for x in per), names[int(np.argmax(per))])
        for v, e, per in zip(visits, errors, joints, strict=True)
    )
