"""What identifies a bank's arm (model.identity): each joint's placement and axis, compared to 1e-9, each kind of
difference named by its joint; the numbers a bank holds checked."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import arm_urdf

import piecewise_adaptive as pa
from piecewise_adaptive.model.identity import PER_JOINT, check_kinematics, kinematics, same_kinematics


def _edited(text: str, joint: str, old: str, new: str) -> str:
    """``text`` with ``old`` replaced by ``new`` in the element of ``joint`` only."""
    i = text.index(f'<joint name="{joint}"')
    j = text.index("</joint>", i)
    return text[:i] + text[i:j].replace(old, new, 1) + text[j:]


def test_the_same_arm_read_again_is_the_same() -> None:
    text = arm_urdf(3)
    first, again = pa.Robot.from_urdf_text(text, name="a"), pa.Robot.from_urdf_text(text, name="b")
    assert len(kinematics(first)) == 3 * PER_JOINT
    assert kinematics(first) == kinematics(again)
    same_kinematics(kinematics(first), again, "a")  # (another name: the same arm)


def test_each_kind_of_other_arm_is_named_by_its_joint() -> None:
    """Another origin (a link longer by 1e-8 m, just beyond the tolerance: the gap printed), a joint turned at its
    origin, an axis flipped, a revolute joint made prismatic (the axis linear): each refused, naming joint2."""
    text = arm_urdf(3)
    arm = pa.Robot.from_urdf_text(text, name="arm")
    known = kinematics(arm)
    origin = text[text.index('<joint name="joint2"'):].split("<origin ", 1)[1].split("/>", 1)[0]
    z = float(origin.split('"')[1].split()[2])
    longer = _edited(text, "joint2", f"0 0 {z:.6g}", f"0 0 {z + 1e-8!r}")
    cases = {
        longer: r"joint 'joint2' is placed at .* \('other'; up to 1e-08 apart, beyond 1e-09\)",
        _edited(text, "joint2", "<origin ", '<origin rpy="0 0 0.3" '): "joint 'joint2' is turned otherwise",
        _edited(text, "joint2", '<axis xyz="0 1 0"', '<axis xyz="0 -1 0"'): r"joint 'joint2' is moving along or about",
        _edited(text, "joint2", 'type="revolute"', 'type="prismatic"'): r"joint 'joint2' is moving along or about",
    }
    for other, match in cases.items():
        with pytest.raises(pa.BankFileError, match=match):
            same_kinematics(known, pa.Robot.from_urdf_text(other, name="other"), "arm")


def test_a_revolute_and_a_prismatic_joints_axes() -> None:
    arm = pa.Robot.from_urdf_text(arm_urdf(2, prismatic=(1,)), name="arm")
    k = np.asarray(kinematics(arm)).reshape(2, PER_JOINT)
    assert np.count_nonzero(k[0, 12:15]) == 0  # a revolute joint turns: its subspace is angular
    assert np.abs(k[0, 15:]).max() == pytest.approx(1.0)
    assert np.abs(k[1, 12:15]).max() == pytest.approx(1.0)  # a prismatic one slides
    assert np.count_nonzero(k[1, 15:]) == 0


@pytest.mark.parametrize(("values", "nv"), [([0.0] * 23, None), ([0.0] * 36, 3), ([[0.0] * 18] * 2, 2),
                                            (1.0, None), ([np.nan] * 18, 1), ("abc", None)])
def test_a_banks_numbers_are_checked(values: object, nv: int | None) -> None:
    with pytest.raises(pa.ConfigError, match="robot kinematics"):
        check_kinematics(values, nv)  # type: ignore[arg-type]
