"""Exceptions of piecewise_adaptive: one root, subclasses that carry the offending value."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence


class PiecewiseAdaptiveError(Exception):
    """Root of every error this library raises on purpose."""

    def __reduce__(self) -> tuple[object, ...]:
        # pickled whole (message, attributes, notes), not re-built from the message through __init__: a run that
        # stops in a joblib or Dask worker reaches the caller as itself
        return _rebuild, (type(self), self.args, self.__dict__)


def _rebuild(cls: type[PiecewiseAdaptiveError], args: tuple[object, ...], state: dict[str, object]) -> Exception:
    error = cls.__new__(cls)
    error.args = args
    error.__dict__.update(state)
    return error


class ConfigError(PiecewiseAdaptiveError, ValueError):
    """A value given by the user is out of its valid range or has the wrong shape.

    ``what``: the value's name (with its unit, e.g. ``"t [s]"``), ``value``: what was given, ``expected``: what is
    valid."""

    def __init__(self, what: str, value: object, expected: str) -> None:
        self.what = what
        self.value = value
        self.expected = expected
        super().__init__(f"{what}: got {_short(value)}, expected {expected}")


class ShapeError(ConfigError):
    """An array has the wrong shape.

    ``shape``: the shape given (``expected`` says the one wanted)."""

    def __init__(self, what: str, shape: Sequence[int], expected: Sequence[int] | str) -> None:
        exp = expected if isinstance(expected, str) else f"shape {tuple(expected)}"
        super().__init__(what, tuple(shape), exp)
        self.shape = tuple(shape)
        self.args = (f"{what}: got an array of shape {self.shape}, expected {exp}",)


class UnknownNameError(PiecewiseAdaptiveError, KeyError):
    """A name (robot, frame, link, mode, controller kind...) is not among the valid ones.

    ``kind``: what the name is of, ``name``: the name given, ``choices``: the valid ones, sorted."""

    def __init__(self, kind: str, name: object, choices: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.choices = sorted(str(c) for c in choices)
        listed = ", ".join(repr(c) for c in self.choices[:60]) or "none"
        more = "" if len(self.choices) <= 60 else f", ... ({len(self.choices)} in all)"
        super().__init__(f"unknown {kind} {name!r}; valid choices: {listed}{more}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class RobotLoadError(PiecewiseAdaptiveError):
    """A robot model (a URDF or MJCF file, a model built in code) could not be read or breaks a check.

    The message names the joint or link, the value and the rule; ``path``: the file, or what the model came from."""

    def __init__(self, path: object, reason: str) -> None:
        self.path = path
        super().__init__(f"cannot load robot from {path}: {reason}")


class LogError(PiecewiseAdaptiveError):
    """A robot's log cannot be read, or does not match the model (a joint missing, a column malformed).

    ``source``: the log."""

    def __init__(self, source: object, reason: str) -> None:
        self.source = source
        super().__init__(f"log {source}: {reason}")


class ScenarioError(PiecewiseAdaptiveError):
    """A scenario file or dict is malformed (missing key, unknown key, bad value).

    ``where``: the table or key, e.g. ``"[robot]"``."""

    def __init__(self, where: str, reason: str) -> None:
        self.where = where
        super().__init__(f"scenario {where}: {reason}")


class BankFileError(PiecewiseAdaptiveError):
    """A saved ModeBank cannot be read, or belongs to another robot or mode set."""


class ResultFileError(PiecewiseAdaptiveError):
    """A saved Result cannot be read: missing, truncated, not a result file, or another format version."""


class SimulationError(PiecewiseAdaptiveError):
    """A run had to stop: it says when [s], in which mode, and why.

    ``t``: when [s], ``mode``: the active mode's name, ``reason``: why."""

    def __init__(self, t: float, mode: str, reason: str) -> None:
        self.t = t
        self.mode = mode
        self.reason = reason
        super().__init__(f"simulation stopped at t = {t:.6g} s in mode {mode!r}: {reason}")


class HealthError(SimulationError):
    """The health monitor stopped the run (``on_failure = "stop"``): ``what`` failed ("tracking", "clipping",
    "estimate", "range", "step", "gravity") on ``joint``, at ``value`` (the rule's own unit, in the message);
    ``before``: found before the first step (a torque limit below a reference pose's gravity), nothing run yet."""

    def __init__(self, t: float, mode: str, what: str, joint: str, value: float, reason: str,
                 before: bool = False) -> None:
        self.what = what
        self.joint = joint
        self.value = value
        super().__init__(t, mode, reason)
        if before:
            self.args = (f"stopped before the first step: {reason}",)


class HealthWarning(PiecewiseAdaptiveError, UserWarning):  # noqa: N818 (a warning: warnings.warn issues it)
    """A loop is failing (``on_failure = "warn"``, the default): said once per kind of failure and run."""


def user_stacklevel() -> int:
    """The ``stacklevel`` that makes a ``warnings.warn`` by the caller name the first frame outside this package (the
    user's own line, however deep the library's path to it)."""
    frame, level = sys._getframe(1), 1
    while frame is not None and str(frame.f_globals.get("__name__", "")).startswith("piecewise_adaptive"):
        frame, level = frame.f_back, level + 1  # type: ignore[assignment]
    return level


class SingularInertiaError(SimulationError):
    """The estimated inertia matrix D̂ became singular or not positive definite."""


class DivergenceError(SimulationError):
    """The state became non-finite or left the configured bounds."""


class InconsistentEstimateError(SimulationError):
    """An estimate left the physically consistent set (the step is too coarse for the gain)."""


class EstimateConsistencyError(PiecewiseAdaptiveError):
    """An update would make an estimate physically inconsistent (raised by a law; the simulator adds t and mode)."""


class EstimateBoundError(EstimateConsistencyError):
    """An estimate left the consistent set with a mass held at its bound: the bound leaves the true mass out (a
    shorter step does not help; the message names the bound to widen)."""


class EstimateInertiaError(PiecewiseAdaptiveError):
    """D̂(θ̂, q) cannot be factorised (raised by a law; the simulator adds t and mode)."""


class VizError(PiecewiseAdaptiveError):
    """The viewer cannot do what was asked (no recorded robot, server gone, bad output path)."""


def _short(value: object, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
