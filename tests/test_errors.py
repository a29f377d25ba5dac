"""Our errors: one root, exported from pa, carrying the offending value, the time and the mode."""

from __future__ import annotations

import inspect
import pickle

import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import errors


def test_every_error_has_the_root_and_is_exported() -> None:
    classes = [c for _, c in inspect.getmembers(errors, inspect.isclass) if issubclass(c, Exception)]
    assert len(classes) >= 15
    for cls in classes:
        assert issubclass(cls, pa.PiecewiseAdaptiveError), cls
        assert getattr(pa, cls.__name__) is cls, f"{cls.__name__} is not exported from piecewise_adaptive"


def test_messages_carry_what_is_needed() -> None:
    error = pa.ConfigError("K0", -1.0, "positive entries")
    assert (error.what, error.value, str(error)) == ("K0", -1.0, "K0: got -1.0, expected positive entries")
    unknown = pa.UnknownNameError("mode", "tool", ["empty", "carrying"])
    assert str(unknown) == "unknown mode 'tool'; valid choices: 'carrying', 'empty'"
    assert isinstance(unknown, KeyError)
    stop = pa.DivergenceError(1.25, "carrying", "q̇ became non-finite")
    assert (stop.t, stop.mode) == (1.25, "carrying")
    assert str(stop) == "simulation stopped at t = 1.25 s in mode 'carrying': q̇ became non-finite"
    long = pa.ConfigError("x", list(range(100)), "short")
    assert "..." in str(long)
    assert len(str(long)) < 200


@pytest.mark.parametrize(
    "error",
    [
        pa.ConfigError("simulation dt [s]", 0.5, "at most 0.1"),
        pa.ShapeError("q [rad]", (2,), (6,)),
        pa.UnknownNameError("mode", "tool", ["empty", "carrying"]),
        pa.RobotLoadError("arm.urdf", "no joints"),
        pa.ScenarioError("[schedule]", "missing key"),
        pa.BankFileError("another robot"),
        pa.SingularInertiaError(1.5, "carrying", "D̂ is not positive definite"),
        pa.DivergenceError(0.2, "empty", "joint 'elbow' too fast"),
    ],
)
def test_every_error_survives_pickling_whole(error: pa.PiecewiseAdaptiveError) -> None:
    """A run that stops in a joblib or Dask worker reaches the caller as itself (the default pickling re-calls
    __init__ with the message alone, which failed: 'BrokenProcessPool: a result has failed to un-serialize')."""
    error.add_note("in the gains of mode 'carrying'")
    back = pickle.loads(pickle.dumps(error))  # noqa: S301 (our own bytes)
    assert type(back) is type(error)
    assert str(back) == str(error)
    assert back.__dict__ == error.__dict__  # the attributes (t, mode, value, choices...) and the note


@pytest.mark.slow
def test_a_sweep_run_refused_in_a_worker_raises_our_error_in_the_caller() -> None:
    bad = {"robot": {"example": "two_link"}, "modes": [{"name": "only"}],
           "schedule": {"kind": "periodic", "sequence": ["only"], "period": 1.0},
           "reference": {"kind": "sinusoid"}, "simulation": {"duration": 0.01, "dt": 0.5}}
    with pytest.raises(pa.ConfigError, match=r"simulation dt \[s\]: got 0.5"):
        pa.sweep([bad, bad], n_jobs=2)


def test_the_health_monitors_error_and_warning() -> None:
    """HealthError is a stop like the others (t, mode) and says what failed, on which joint, at which value; it
    pickles whole. HealthWarning is a UserWarning (the suite errors on RuntimeWarning only) and one of ours."""
    stop = pa.HealthError(2.0, "part", "clipping", "joint2", 0.92, "health: torque clipped at t = 2 s ...")
    assert isinstance(stop, pa.SimulationError)
    assert (stop.t, stop.mode, stop.what, stop.joint, stop.value) == (2.0, "part", "clipping", "joint2", 0.92)
    assert str(stop).startswith("simulation stopped at t = 2 s in mode 'part': health: torque clipped")
    back = pickle.loads(pickle.dumps(stop))  # noqa: S301 (our own bytes)
    assert back.__dict__ == stop.__dict__
    assert issubclass(pa.HealthWarning, UserWarning)
    assert issubclass(pa.HealthWarning, pa.PiecewiseAdaptiveError)
    assert not issubclass(pa.HealthWarning, RuntimeWarning)
