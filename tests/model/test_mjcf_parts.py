"""What MuJoCo's compiled model says of an arm: each actuator kind's torque bound by the stated rule, checked
against what MuJoCo itself applies (a motor's output clamped where the rule says it is), and the couplings."""

from __future__ import annotations

import numpy as np
import pytest

import piecewise_adaptive as pa
from piecewise_adaptive.model import mjcf_parts

mujoco = pytest.importorskip("mujoco", reason="the [mujoco] extra (make test installs it)")


def _one_joint(actuators: str, joint: str = "", compiler: str = "") -> object:
    return mujoco.MjModel.from_xml_string(
        f'<mujoco><compiler {compiler}/><worldbody><body name="a"><joint name="j" {joint}/><inertial pos="0.1 0 0" '
        f'mass="1" diaginertia="0.01 0.01 0.01"/></body></worldbody><actuator>{actuators}</actuator></mujoco>')


@pytest.mark.parametrize(("actuators", "joint", "compiler", "limit", "source"), [
    ('<motor joint="j" gear="3" ctrlrange="-2 2"/>', "", "", 6.0, "|gain| × ctrlrange × |gear| 3"),
    ('<general joint="j" gainprm="5" ctrlrange="-1 1.5"/>', "", "", 5.0, "|gain| × ctrlrange"),
    ('<motor joint="j" gear="3" ctrlrange="-2 2" forcerange="-1 1"/>', "", "", 3.0, "forcerange × |gear| 3"),
    ('<position joint="j" kp="100" ctrlrange="-3 3"/>', "", "", np.inf, "none"),  # a position, not a force
    ('<velocity joint="j" kv="10" ctrlrange="-3 3"/>', "", "", np.inf, "none"),
    ('<general joint="j" biastype="affine" gainprm="100" biasprm="0 -100 0" ctrlrange="-3 3" forcerange="-7 7"/>',
     "", "", 7.0, "forcerange"),
    ('<position joint="j" kp="100" ctrlrange="-3 3"/>', 'actuatorfrcrange="-9 9"', "", 9.0, "actuatorfrcrange"),
    ('<motor joint="j" forcerange="-20 20"/>', 'actuatorfrcrange="-9 12"', "", 9.0, "actuatorfrcrange"),
    ('<motor joint="j" forcerange="-2 2"/><motor joint="j" gear="2" forcerange="-1 1"/>', "", "", 4.0, " + "),
    # a forcerange with forcelimited="false" does nothing in MuJoCo, so nothing here either
    ('<motor joint="j" forcerange="-2 2" forcelimited="false"/>', "", 'autolimits="false"', np.inf, "none"),
    ('<motor joint="j" forcerange="-2 2" forcelimited="true"/>', "", 'autolimits="false"', 2.0, "forcerange"),
    ('<motor joint="j"/>', "", "", np.inf, "none"),
])
def test_each_actuator_kind_is_bounded_by_the_rule(actuators: str, joint: str, compiler: str, limit: float,
                                                   source: str) -> None:
    mj = _one_joint(actuators, joint, compiler)
    limits, sources = mjcf_parts.effort_limits(mujoco, mj, "here")
    assert limits.tolist() == [limit]
    assert source in sources[0]


@pytest.mark.parametrize("actuators", [
    '<motor joint="j" gear="3" ctrlrange="-2 2"/>', '<general joint="j" gainprm="5" ctrlrange="-1 1.5"/>',
    '<motor joint="j" gear="3" ctrlrange="-2 2" forcerange="-1 1"/>',
    '<motor joint="j" forcerange="-2 2"/><motor joint="j" gear="2" forcerange="-1 1"/>',
])
def test_the_bound_is_the_torque_mujoco_lets_through(actuators: str) -> None:
    """Every control at either extreme: the smaller of MuJoCo's own two actuator torques on the joint is the bound
    read (torques are clipped symmetrically)."""
    mj = _one_joint(actuators)
    data = mujoco.MjData(mj)
    reached = []
    for extreme in (1e6, -1e6):
        data.ctrl[:] = extreme
        mujoco.mj_forward(mj, data)
        reached.append(abs(float(data.qfrc_actuator[0])))
    assert min(reached) == pytest.approx(mjcf_parts.effort_limits(mujoco, mj, "here")[0][0], rel=1e-12)


def test_a_one_sided_range_is_refused() -> None:
    with pytest.raises(pa.RobotLoadError, match=r"joint 'j' actuatorfrcrange is \[0, 5\]: it pushes one way only"):
        mjcf_parts.effort_limits(mujoco, _one_joint("", 'actuatorfrcrange="0 5"'), "here")
    skipped = mjcf_parts.effort_limits(mujoco, _one_joint("", 'actuatorfrcrange="0 5"'), "here", skip={"j"})
    assert skipped[0].tolist() == [np.inf]


def test_couplings_name_their_joints() -> None:
    mj = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="a"><joint name="j1"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 '
        '0.01"/><body name="b"><joint name="j2"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>'
        '<site name="s"/></body><body name="c"><joint name="j3"/><inertial pos="0.1 0 0" mass="1" diaginertia="0.01 '
        '0.01 0.01"/></body></body></worldbody><tendon><fixed name="idle"><joint joint="j1" coef="1"/></fixed>'
        '<fixed name="belt" damping="1"><joint joint="j2" coef="1"/><joint joint="j3" coef="1"/></fixed></tendon>'
        '<equality><connect body1="b" body2="c" anchor="0 0 0"/></equality></mujoco>')
    tree = mjcf_parts.Tree(mj)
    found = {c.label: (sorted(c.joints), c.active) for c in mjcf_parts.couplings_of(mujoco, mj, tree)}
    assert found == {"tendon 'idle'": (["j1"], False), "tendon 'belt'": (["j2", "j3"], True),
                     "equality '#0' (connect)": (["j2", "j3"], True)}
