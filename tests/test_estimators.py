"""ModeBank: slots, mapping of modes to slots, bad input."""

from __future__ import annotations

from pathlib import Path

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


def test_a_bank_knows_its_arm_through_copies_files_and_single_slots(ur5: pa.Robot, tmp_path: Path) -> None:
    theta = ur5.parameters()
    banks = [pa.ModeBank.per_mode({"empty": theta, "part": 1.1 * theta}, robot=ur5),
             pa.ModeBank.single(["empty", "part"], theta, robot=ur5)]
    banks.append(banks[0].copy())
    banks[0].save(tmp_path / "b.bank")
    banks.append(pa.ModeBank.load(tmp_path / "b.bank"))
    for bank in banks:
        assert (bank.robot_name, bank.nv, bank.parameter_names) == ("ur5", 6, ur5.parameter_names())
        assert np.issubdtype(bank.slot_of_mode.dtype, np.integer)
    assert banks[2].estimates is not banks[0].estimates  # a copy, not a view
    assert pa.ModeBank.load(tmp_path / "b.bank", ur5).mode_names == ["empty", "part"]  # modes as saved


def test_a_bank_of_another_size_or_layout_is_refused(ur5: pa.Robot) -> None:
    theta = ur5.parameters()
    names = ["empty", "part"]
    with pytest.raises(pa.BankFileError, match="nv = 7, the robot 6"):
        pa.ModeBank(names, [0, 0], [theta], nv=7).check_compatible(ur5, names)
    with pytest.raises(pa.BankFileError, match="parameter layout differs"):
        pa.ModeBank(names, [0, 0], [theta], parameter_names=list("x" * theta.size)).check_compatible(ur5, names)
    with pytest.raises(pa.BankFileError, match="has 3 parameters, the robot 66"):
        pa.ModeBank(names, [0, 0], [[1.0, 2.0, 3.0]]).check_compatible(ur5, names)
    slots = pa.ModeBank(names, [0.0, 0.0], [theta]).slot_of_mode  # type: ignore[list-item]
    assert np.issubdtype(slots.dtype, np.integer)


def test_bank_errors_name_what_is_wrong(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match="estimates"):
        pa.ModeBank(["a"], [0], [[np.nan]])
    with pytest.raises(pa.ConfigError, match="bank path"):
        pa.ModeBank(["a"], [0], [[1.0]]).save(tmp_path / "missing" / "b.bank")
    (tmp_path / "list.bank").write_text("[1, 2]")
    with pytest.raises(pa.BankFileError, match=r"is not a piecewise_adaptive\.mode_bank file"):
        pa.ModeBank.load(tmp_path / "list.bank")


def test_bank_errors_name_the_estimates_and_the_path(tmp_path: Path) -> None:
    with pytest.raises(pa.ConfigError, match=r"^estimates: got"):
        pa.ModeBank(["empty"], [0], [["a", "b"]])
    bank = pa.ModeBank.single(["empty", "carrying"], np.ones(3))
    with pytest.raises(pa.ConfigError, match=r"^bank path: got .*does not exist"):
        bank.save(tmp_path / "missing" / "x.bank")
