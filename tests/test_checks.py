"""Input checks: each bad value raises our error naming it and what is valid."""

from __future__ import annotations

import re

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive import _checks


def test_vectors_and_scalars() -> None:
    assert np.array_equal(_checks.vector([1, 2], 2, "q"), [1.0, 2.0])
    with pytest.raises(pa.ShapeError, match=r"q: got an array of shape \(3,\), expected shape \(2,\)"):
        _checks.vector([1, 2, 3], 2, "q")
    with pytest.raises(pa.ConfigError, match="finite"):
        _checks.vector([1, np.nan], 2, "q")
    with pytest.raises(pa.ConfigError, match="numbers"):
        _checks.array(["a", "b"], "q")
    for bad in (True, "1", None, [1.0]):
        with pytest.raises(pa.ConfigError, match="a number"):
            _checks.scalar(bad, "x")
    with pytest.raises(pa.ConfigError, match="> 0"):
        _checks.positive(0.0, "dt")
    with pytest.raises(pa.ConfigError, match=">= 0"):
        _checks.nonnegative(-1e-9, "sigma")


def test_gains_and_matrices() -> None:
    assert np.array_equal(_checks.diagonal_gain(3.0, 2, "K0"), [3.0, 3.0])
    with pytest.raises(pa.ConfigError, match="positive entries"):
        _checks.diagonal_gain([1.0, 0.0], 2, "K0")
    assert np.array_equal(_checks.spd_matrix([1.0, 2.0], 2, "KD"), np.diag([1.0, 2.0]))
    with pytest.raises(pa.ConfigError, match="symmetric"):
        _checks.spd_matrix([[1.0, 0.5], [0.0, 1.0]], 2, "KD")
    with pytest.raises(pa.ConfigError, match="positive-definite"):
        _checks.spd_matrix([[1.0, 2.0], [2.0, 1.0]], 2, "KD")
    assert np.array_equal(_checks.inertia_matrix(None, "I"), np.zeros((3, 3)))
    with pytest.raises(pa.ConfigError, match="positive semidefinite"):
        _checks.inertia_matrix([1.0, -1.0, 1.0], "I")
    with pytest.raises(pa.ConfigError, match="triangle inequality"):
        _checks.inertia_matrix([0.1, 0.1, 0.5], "I")
    assert _checks.inertia_problem(np.diag([0.1, 0.1, 0.2])) is None  # a thin disc: exactly on the boundary


def test_choice_and_mode_index() -> None:
    assert _checks.choice("b", ("a", "b"), "option") == "b"
    with pytest.raises(pa.UnknownNameError, match="unknown option 'c'; valid choices: 'a', 'b'"):
        _checks.choice("c", ("a", "b"), "option")
    names = ["empty", "carrying"]
    assert _checks.mode_index("carrying", names) == 1
    assert _checks.mode_index(np.int64(0), names) == 0
    with pytest.raises(pa.UnknownNameError, match=r"mode index 2; valid choices: .0 \(empty\)., .1 \(carrying\)."):
        _checks.mode_index(2, names)
    with pytest.raises(pa.UnknownNameError, match="'carrying', 'empty'"):
        _checks.mode_index("tool", names)
    with pytest.raises(pa.UnknownNameError):
        _checks.mode_index(True, names)  # a bool is not an index
    with pytest.raises(pa.UnknownNameError, match="'carrying', 'empty'"):
        _checks.mode_index(np.array([0, 1]), names)  # raised NumPy's "truth value is ambiguous" (independent check)


def test_inertias_near_the_largest_float_are_judged_without_overflow() -> None:
    """Found by fuzzing scenarios: -9e307 overflowed to -inf in the symmetrisation and was accepted (then Pinocchio
    raised its RuntimeError); 1e308 made NumPy's eigvalsh raise LinAlgError."""
    with pytest.raises(pa.ConfigError, match="negative principal moment"):
        _checks.inertia_matrix([-8.98846567431158e307, 0.8, 0.8], "inertia")
    assert np.array_equal(np.diag(_checks.inertia_matrix([1e308, 1e308, 1e308], "inertia")), [1e308] * 3)
    with pytest.raises(pa.ConfigError, match="triangle"):
        _checks.inertia_matrix([1.0, 1.0, 2.5], "inertia")
    assert _checks.inertia_problem(np.full((3, 3), np.inf)) is not None


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (np.array([True, False]),
         r"got array\(\[ True, False\]\), expected numbers \(real ones, not true/false values: NumPy dtype bool\)"),
        ([True, 1.0], None),  # NumPy makes one float array of it: a bool among numbers is a number
        (np.array([1.0 + 2.0j, 0.0]),
         r"got .*, expected numbers \(real ones, not complex numbers: NumPy dtype complex128\)"),
        (np.array([1.0, 2.0]).astype("datetime64[s]"),
         r"got .*, expected numbers \(real ones, not dates: NumPy dtype datetime64\[s\]\)"),
        (np.array(["a", "b"]), r"got .*, expected numbers \(real ones, not text: NumPy dtype <U1\)"),
        ([1.0, None], r"got \[1.0, None\], expected numbers \(real ones, not None\)"),
        (np.array([True, None], dtype=object), r"got .*, expected numbers \(real ones, not None or True or False\)"),
        (np.ma.masked_array([1.0, 2.0, 3.0], mask=[False, True, False]),
         r"got \[1.0, None, 3.0\], expected numbers \(masked entries hold no value: fill or drop them\)"),
        ([[1.0, 2.0], [3.0]], r"got \[\[1.0, 2.0\], \[3.0\]\], expected numbers$"),
    ],
)
def test_what_is_not_real_numbers_is_refused_and_never_converted_quietly(value: object, match: str | None) -> None:
    """From the independent check: bool and datetime arrays were taken as numbers, a complex one lost its imaginary
    part with only NumPy's warning, and a masked one its mask (the hidden values used)."""
    if match is None:
        assert _checks.array(value, "x").tolist() == [1.0, 1.0]  # type: ignore[arg-type]
        return
    with pytest.raises(pa.ConfigError, match=re.compile(f"^x: {match}", re.DOTALL)):
        _checks.array(value, "x")  # type: ignore[arg-type]


def test_a_masked_array_without_masked_entries_and_exact_fractions_are_numbers() -> None:
    from fractions import Fraction  # noqa: PLC0415

    assert _checks.array(np.ma.masked_array([1.0, 2.0], mask=False), "x").tolist() == [1.0, 2.0]
    assert _checks.array([Fraction(1, 4), 2], "x").tolist() == [0.25, 2.0]


def test_limits_are_one_number_or_one_per_joint_positive_and_inf_is_none() -> None:
    np.testing.assert_array_equal(_checks.limits(None, 2, "limit"), [np.inf, np.inf])
    np.testing.assert_array_equal(_checks.limits(3, 2, "limit"), [3.0, 3.0])
    np.testing.assert_array_equal(_checks.limits([1.0, np.inf], 2, "limit"), [1.0, np.inf])
    for bad, error in ((0.0, pa.ConfigError), ([1.0, -2.0], pa.ConfigError), ([np.nan, 1.0], pa.ConfigError),
                       ([1.0, 2.0, 3.0], pa.ShapeError), ("x", pa.ConfigError)):
        with pytest.raises(error, match="limit"):
            _checks.limits(bad, 2, "limit")  # type: ignore[arg-type]
