"""ModeBank: slots, mapping of modes to slots, bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.estimators import Stack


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
    with pytest.raises(pa.BankFileError, match=r"an arm of 7 joints; this one \('ur5'\) has 6"):
        pa.ModeBank(names, [0, 0], [theta], nv=7).check_compatible(ur5, names)
    with pytest.raises(pa.BankFileError, match="parameter layout differs"):
        pa.ModeBank(names, [0, 0], [theta], parameter_names=list("x" * theta.size)).check_compatible(ur5, names)
    with pytest.raises(pa.BankFileError, match="has 3 parameters, the robot 66"):
        pa.ModeBank(names, [0, 0], [[1.0, 2.0, 3.0]]).check_compatible(ur5, names)
    with pytest.raises(pa.BankFileError, match=r"\['empty', 'part'\] are not the controller's \['part', 'empty'\]: "
                                               "the same names in the same order"):
        pa.ModeBank(names, [0, 0], [theta]).check_compatible(ur5, ["part", "empty"])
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


def _bank_with_stacks() -> pa.ModeBank:
    """Two modes, three parameters, a stack of two rows in slot 0, an empty one in slot 1, ``b`` found."""
    bank = pa.ModeBank.per_mode({"a": np.arange(3.0), "b": np.ones(3)})
    bank.stacks = [Stack(np.array([[0.5, 0.25, 1.0], [1.0, 0.0, -1.0]]), np.array([2.0, -0.5]), 40), Stack.empty(3)]
    bank.found = ("b",)
    return bank


def _same_stacks(a: pa.ModeBank, b: pa.ModeBank) -> bool:
    return len(a.stacks) == len(b.stacks) and all(
        np.array_equal(x.phi, y.phi) and np.array_equal(x.y, y.y) and x.count == y.count
        for x, y in zip(a.stacks, b.stacks, strict=True))


def test_a_copy_keeps_the_stacks_and_the_found_modes() -> None:
    bank = _bank_with_stacks()
    other = bank.copy()
    assert _same_stacks(other, bank)
    assert other.found == ("b",)
    other.stacks[1] = Stack(np.ones((1, 3)), np.ones(1))
    assert bank.stacks[1].rows == 0  # the copy's list is its own


def test_every_format_version_loads_with_what_it_holds(tmp_path: Path) -> None:
    """Version 6 (the one written) holds the arm's kinematics (here none: a bank made without a robot), version 5
    stacks with their row counts, found modes and provenance, version 4 stacks without counts (each counts its rows),
    version 3 no provenance, version 2 stacks only, version 1 neither: each loads what it holds, and what it does not
    hold starts empty."""
    bank = _bank_with_stacks()
    bank.provenance = {"b": {"source": "b.bag"}}
    bank.save(tmp_path / "v6.bank")
    data = json.loads((tmp_path / "v6.bank").read_text())
    assert data["version"] == 6
    assert data["robot"]["kinematics"] is None
    assert [st["count"] for st in data["stacks"]] == [40, 0]
    (tmp_path / "v5.bank").write_text(json.dumps(data | {"version": 5}))
    v4 = data | {"version": 4, "stacks": [{"phi": st["phi"], "y": st["y"]} for st in data["stacks"]]}
    (tmp_path / "v4.bank").write_text(json.dumps(v4))
    five = pa.ModeBank.load(tmp_path / "v5.bank")
    assert _same_stacks(five, bank)
    assert [st.count for st in pa.ModeBank.load(tmp_path / "v4.bank").stacks] == [2, 0]
    bank.stacks = [Stack(st.phi, st.y) for st in bank.stacks]  # what the older versions hold: rows counted
    v3 = {k: v for k, v in v4.items() if k != "provenance"} | {"version": 3}
    v2 = {k: v for k, v in v3.items() if k != "found"} | {"version": 2}
    v1 = {k: v for k, v in v2.items() if k != "stacks"} | {"version": 1}
    for name, content in [("v3", v3), ("v2", v2), ("v1", v1)]:
        (tmp_path / f"{name}.bank").write_text(json.dumps(content))
    four, three, two, one = (pa.ModeBank.load(tmp_path / f"{v}.bank") for v in ("v4", "v3", "v2", "v1"))
    assert four.provenance == {"b": {"source": "b.bag"}}
    assert three.provenance == {}
    assert _same_stacks(four, bank)
    assert _same_stacks(three, bank)
    assert three.found == ("b",)
    assert _same_stacks(two, bank)
    assert two.found == ()
    assert [s.rows for s in one.stacks] == [0, 0]
    assert one.found == ()
    for loaded in (four, three, two, one):
        assert np.array_equal(loaded.estimates, bank.estimates)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(stacks=d["stacks"][:1]), r"'stacks' must hold one entry per slot \(2\)"),
        (lambda d: d.update(stacks={"0": d["stacks"][0]}), r"'stacks' must hold one entry per slot \(2\)"),
        (lambda d: d["stacks"][0]["y"].__setitem__(1, float("nan")), r"the stack of slot 0 is malformed"),
        (lambda d: d["stacks"][0]["phi"][0].__setitem__(2, float("inf")), r"the stack of slot 0 is malformed"),
        (lambda d: d["stacks"][0]["y"].append(1.0), r"the stack of slot 0 is malformed \(rows \(2, 3\), values \(3,\)"),
        (lambda d: d["stacks"][0].update(count=1), r"the stack of slot 0 has count 1; expected a whole number of rows, "
                                                   r"at least its 2"),
        (lambda d: d["stacks"][0].update(count=2.5), r"the stack of slot 0 has count 2.5"),
        (lambda d: d["stacks"][0].pop("count"), r"the stack of slot 0 has no count"),
        (lambda d: d.update(found=["b", "b"]), r"'found' must list distinct modes of the bank \(a, b\)"),
        (lambda d: d.update(found=["c"]), r"'found' must list distinct modes of the bank \(a, b\), got \['c'\]"),
    ],
)
def test_a_malformed_stack_or_found_list_is_refused_naming_the_file(
    tmp_path: Path, edit: object, match: str,
) -> None:
    _bank_with_stacks().save(tmp_path / "b.bank")
    data = json.loads((tmp_path / "b.bank").read_text())
    edit(data)  # type: ignore[operator]
    path = tmp_path / "edited.bank"
    path.write_text(json.dumps(data))
    with pytest.raises(pa.BankFileError, match=f"^{re.escape(str(path))}: {match}"):
        pa.ModeBank.load(path)


def test_stacks_written_by_hand_with_whole_numbers_load_as_floats(tmp_path: Path) -> None:
    """A stack row later swapped in place must not be truncated to integers."""
    _bank_with_stacks().save(tmp_path / "b.bank")
    data = json.loads((tmp_path / "b.bank").read_text())
    data["stacks"][0] = {"phi": [[1, 0, 2], [0, 1, 0]], "y": [3, 1], "count": 2}
    (tmp_path / "ints.bank").write_text(json.dumps(data))
    stack = pa.ModeBank.load(tmp_path / "ints.bank").stacks[0]
    assert stack.phi.dtype == np.float64
    assert stack.y.dtype == np.float64
    assert stack.phi.tolist() == [[1.0, 0.0, 2.0], [0.0, 1.0, 0.0]]
    assert stack.y.tolist() == [3.0, 1.0]


@pytest.mark.numerics
def test_a_full_stack_absorbs_rows_by_the_triangular_update_as_a_dense_qr_would() -> None:
    """Offers of 7 rows into a stack of p = 24 parameters, 3 of whose columns are exactly zero (a regressor's
    unidentifiable ones), past p + 1 rows: from then on the triangular-pentagonal update (dtpqrt) runs. After each
    offer the stack keeps at most p + 1 rows and never more than it counts, is upper triangular, and has the Gram
    matrix, Φᵀy and yᵀy of every row (a QR's backward error: measured 2.3e-16 of ‖ΦᵀΦ‖, bound 1e-13); its R is the
    dense QR's up to the signs of its rows (measured 6.6e-16 of the largest entry, Haswell and Sandybridge; bound
    1e-12)."""
    rng = np.random.default_rng(12)
    p = 24
    stack, everything = Stack.empty(p), np.zeros((0, p + 1))
    for offer in range(12):
        rows = rng.normal(size=(7, p + 1)) * 10.0 ** rng.uniform(-2.0, 1.0)
        rows[:, [3, 11, 17]] = 0.0
        dense = np.linalg.qr(np.vstack([np.column_stack([stack.phi, stack.y]), rows]), mode="r")[: p + 1]
        stack, everything = stack.absorb(rows[:, :p], rows[:, p]), np.vstack([everything, rows])
        assert stack.count == 7 * (offer + 1)
        assert stack.rows == min(stack.count, p + 1)
        r = np.column_stack([stack.phi, stack.y])
        assert np.all(np.tril(r, -1) == 0.0)
        gram = everything.T @ everything
        assert np.abs(r.T @ r - gram).max() <= 1e-13 * np.linalg.norm(gram)
        signs = np.where(np.sign(np.diag(r)) == np.sign(np.diag(dense[:, : r.shape[0]])), 1.0, -1.0)
        live = np.abs(np.diag(dense)) > 1e-9 * np.abs(dense).max()  # a row's sign is set by its diagonal entry
        assert np.abs((signs[:, None] * r - dense)[live]).max() <= 1e-12 * np.abs(dense).max()


def test_a_mode_is_learnt_when_its_slots_stack_holds_rows() -> None:
    """``learnt()`` per mode, through ``slot_of_mode``: two modes sharing a slot with rows, one without."""
    bank = pa.ModeBank(["a", "b", "c"], [0, 1, 0], np.zeros((2, 3)))
    assert bank.learnt() == [False, False, False]
    bank.stacks[0] = Stack.empty(3).absorb(np.ones((1, 3)), np.ones(1))
    assert bank.learnt() == [True, False, True]
