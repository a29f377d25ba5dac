"""ModeBank: slots, mapping of modes to slots, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa


def test_per_mode_bank_has_one_slot_per_mode() -> None:
    bank = pa.ModeBank.per_mode({"a": np.zeros(3), "b": np.ones(3)})
    assert bank.n_slots == 2
    assert bank.slot("b") == 1
    bank.store("a", np.full(3, 2.0))
    assert np.array_equal(bank.estimate("a"), np.full(3, 2.0))
    assert np.array_equal(bank.estimate("b"), np.ones(3))


def test_single_bank_shares_one_slot() -> None:
    bank = pa.ModeBank.single(["a", "b", "c"], np.arange(4.0))
    assert bank.n_slots == 1
    bank.store("c", np.zeros(4))
    assert np.array_equal(bank.estimate("a"), np.zeros(4))


def test_copy_is_independent() -> None:
    bank = pa.ModeBank.per_mode({"a": np.zeros(2)})
    other = bank.copy()
    other.store("a", np.ones(2))
    assert np.array_equal(bank.estimate("a"), np.zeros(2))


def test_unknown_mode_and_bad_shapes() -> None:
    bank = pa.ModeBank.per_mode({"a": np.zeros(2), "b": np.zeros(2)})
    with pytest.raises(pa.UnknownNameError, match="'a', 'b'"):
        bank.slot("c")
    with pytest.raises(pa.UnknownNameError):
        bank.slot(5)
    with pytest.raises(pa.ShapeError):
        pa.ModeBank(["a"], [0], np.zeros(3))
    with pytest.raises(pa.ConfigError, match="slot"):
        pa.ModeBank(["a", "b"], [0, 2], np.zeros((2, 3)))
    with pytest.raises(pa.ConfigError, match="distinct"):
        pa.ModeBank(["a", "a"], [0, 1], np.zeros((2, 3)))
