"""JointLog: its sizes, a slice of its rows as a log of its own, its columns put in a model's order (with or without
logged velocities), everything else carried along."""

from __future__ import annotations

import numpy as np
import pytest

from piecewise_adaptive.identification.log import JointLog

NAMES = ("a", "b", "c")


def sample_log(*, velocity: bool = True, samples: int = 7) -> JointLog:
    """Every entry distinct, so a wrong row or column shows: q = 10·row + column, v = q + 0.1, tau = q + 0.2."""
    t = 0.001 * np.arange(samples)
    q = 10.0 * np.arange(samples)[:, None] + np.arange(3)[None, :]
    return JointLog(t, q, q + 0.1 if velocity else None, q + 0.2, NAMES, source="rec.csv", mode="carry",
                    notes=("first note",))


def test_sizes() -> None:
    log = sample_log(samples=7)
    assert log.n_samples == 7
    assert log.n_joints == 3
    assert JointLog(np.zeros(0), np.zeros((0, 2)), None, np.zeros((0, 2)), ("x", "y")).n_samples == 0
    assert isinstance(log.n_samples, int)


@pytest.mark.parametrize("velocity", [True, False])
def test_rows_is_the_slice_of_every_signal(velocity: bool) -> None:
    log = sample_log(velocity=velocity)
    part = log.rows(2, 5)
    assert part.n_samples == 3
    np.testing.assert_array_equal(part.t, log.t[2:5])
    np.testing.assert_array_equal(part.q, log.q[2:5])
    np.testing.assert_array_equal(part.tau, log.tau[2:5])
    if velocity:
        assert part.v is not None
        assert log.v is not None
        np.testing.assert_array_equal(part.v, log.v[2:5])
    else:
        assert part.v is None
    assert (part.joint_names, part.source, part.mode, part.notes) == (NAMES, "rec.csv", "carry", ("first note",))
    # Python's slice rules: an empty slice, and a stop past the end
    assert log.rows(4, 4).n_samples == 0
    assert log.rows(5, 100).n_samples == 2


@pytest.mark.parametrize("velocity", [True, False])
def test_reordered_moves_the_columns_with_their_names(velocity: bool) -> None:
    log = sample_log(velocity=velocity)
    out = log.reordered(["c", "a", "b"])
    assert out.joint_names == ("c", "a", "b")
    order = [2, 0, 1]
    np.testing.assert_array_equal(out.q, log.q[:, order])
    np.testing.assert_array_equal(out.tau, log.tau[:, order])
    np.testing.assert_array_equal(out.t, log.t)
    if velocity:
        assert out.v is not None
        assert log.v is not None
        np.testing.assert_array_equal(out.v, log.v[:, order])
    else:
        assert out.v is None
    assert (out.source, out.mode, out.notes) == ("rec.csv", "carry", ("first note",))
    # each column still holds its own joint: q mod 10 is the joint's original column
    for k, name in enumerate(out.joint_names):
        np.testing.assert_array_equal(out.q[:, k] % 10, NAMES.index(name))
    # back again: the original
    back = out.reordered(NAMES)
    np.testing.assert_array_equal(back.q, log.q)


def test_reordered_to_a_subset_and_an_unknown_name() -> None:
    log = sample_log()
    sub = log.reordered(("b",))
    assert sub.n_joints == 1
    np.testing.assert_array_equal(sub.q[:, 0], log.q[:, 1])
    with pytest.raises(ValueError, match="not in tuple"):
        log.reordered(["a", "z", "b"])


def test_frozen() -> None:
    log = sample_log()
    with pytest.raises(AttributeError):
        log.source = "other"  # type: ignore[misc]
