"""A loop's inputs (loop_inputs.py): named with their units, refused with our error before any work."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.loop.inputs import A_DES, Q_DES, TAU_MEAS, LoopInputs, Q, V, finite


def test_names_carry_units_and_a_slide_says_both() -> None:
    assert LoopInputs(2, False).names[Q] == "q [rad]"
    assert LoopInputs(2, True).names[TAU_MEAS] == "tau_meas [N·m or N]"


@pytest.mark.parametrize(("value", "error", "match"), [
    (np.zeros(3), pa.ShapeError, r"v \[rad/s\]"),
    ([1.0, float("nan")], pa.ConfigError, r"finite numbers \(entry 1 is nan\)"),
    ([1.0, float("inf")], pa.ConfigError, r"finite numbers \(entry 1 is inf\)"),
    ("ab", pa.ConfigError, r"v \[rad/s\]"),
    ([True, False], pa.ConfigError, r"v \[rad/s\]"),
])
def test_a_bad_vector_is_named(value: object, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        LoopInputs(2, False).vector(value, V)  # type: ignore[arg-type]


def test_a_value_not_finite_is_named_by_its_joint() -> None:
    with pytest.raises(pa.ConfigError, match=r"^q_des \[rad\]: got \[0.0, nan\], expected finite numbers "
                                             r"\(joint 'elbow' is nan\)"):
        LoopInputs(2, False, ["shoulder", "elbow"]).vector(np.array([0.0, np.nan]), Q_DES)


def test_a_float_vector_is_taken_as_it_is_and_lists_are_converted() -> None:
    inputs = LoopInputs(2, False)
    x = np.array([1.0, 2.0])
    assert inputs.vector(x, Q) is x
    np.testing.assert_array_equal(inputs.vector([1, 2], Q), x)


def test_the_desired_state_is_all_three_or_the_references() -> None:
    inputs = LoopInputs(2, False)
    with pytest.raises(pa.ConfigError, match=r"\['q_des'\]"):
        inputs.desired(0.0, np.zeros(2), None, None, None)
    with pytest.raises(pa.ConfigError, match="this controller has no reference"):
        inputs.desired(0.0, None, None, None, None)
    with pytest.raises(pa.ShapeError, match=r"a_des \[rad/s²\]"):
        inputs.desired(0.0, np.zeros(2), np.zeros(2), np.zeros(3), None)
    assert A_DES == 5


def test_finite_has_no_warning_and_catches_nan_and_inf() -> None:
    import warnings  # noqa: PLC0415

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert finite(np.array([1e308, -1e308]))
        assert not finite(np.array([np.nan, 0.0]))
        assert not finite(np.array([0.0, -np.inf]))
