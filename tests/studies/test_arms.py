"""The studies' own arms (studies/_arms.py): a rod chain that Pinocchio loads with the masses, axes and frame asked."""

from __future__ import annotations

import numpy as np

import piecewise_adaptive as pa
from piecewise_adaptive.studies._arms import rod_arm_urdf


def test_a_rod_arm_has_the_links_joints_and_tool_asked() -> None:
    urdf = rod_arm_urdf("rods", ("0 0 1", "1 0 0"), (0.5, 0.2), (2.0, 0.25), effort=40.0, spin=1e-3, tool="tip")
    arm = pa.Robot.from_urdf_text(urdf)
    assert arm.joint_names == ["joint1", "joint2"]
    assert "tip" in arm.frame_names
    theta = arm.parameters()
    assert (theta[0], theta[10]) == (2.0, 0.25)  # each body's mass first
    assert theta[1:4].tolist() == [0.0, 0.0, 2.0 * 0.25]  # m·c: the centre halfway up the rod
    np.testing.assert_array_equal(arm.effort_limit, [40.0, 40.0])
    assert arm.model.upperPositionLimit.tolist() == [3.0, 3.0]
