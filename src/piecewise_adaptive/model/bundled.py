"""Catalogue of bundled arms: our two-link planar arm and the fixed-base arms of example-robot-data."""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from piecewise_adaptive.errors import RobotLoadError, UnknownNameError

_PACKAGE = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Example:
    """Where a bundled arm's files are, the gripper joints it comes with locked [rad or m], its tool frame."""

    urdf: Path
    package_dirs: tuple[str, ...]
    srdf: Path | None = None
    locked: Mapping[str, float] = field(default_factory=dict)
    tool: str | None = None


@dataclass(frozen=True)
class _Entry:
    path: str  # below example-robot-data's robots/ folder
    srdf: str | None = None  # with rotor parameters (armature)
    locked: Mapping[str, float] = field(default_factory=dict)  # gripper joints held still
    tool: str | None = None


_ERD: dict[str, _Entry] = {
    "ur3": _Entry("ur_description/urdf/ur3_robot.urdf", tool="tool0"),
    "ur5": _Entry("ur_description/urdf/ur5_robot.urdf", tool="tool0"),
    "ur10": _Entry("ur_description/urdf/ur10_robot.urdf", tool="tool0"),
    "panda": _Entry("panda_description/urdf/panda.urdf",
                    locked={"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}, tool="panda_hand_tcp"),
    "talos_arm": _Entry("talos_data/robots/talos_left_arm.urdf", "talos_data/srdf/talos.srdf",
                        locked={"gripper_left_joint": 0.0}, tool="gripper_left_base_link"),
    "kinova": _Entry("kinova_description/robots/kinova.urdf", tool="j2s6s200_end_effector"),
    "z1": _Entry("z1_description/urdf/z1.urdf", locked={"jointGripper": 0.0}, tool="gripperStator"),
    "xarm7": _Entry("xarm_description/urdf/xarm7.urdf", tool="link_eef"),
    "so100": _Entry("so_arm_description/urdf/so100.urdf", locked={"gripper": 0.0}, tool="gripper"),
    "double_pendulum": _Entry("double_pendulum_description/urdf/double_pendulum.urdf", tool="link2"),
}

#: a note on each arm (grippers, prismatic joints, rotor data), shown by the reference page of bundled arms
NOTES: dict[str, str] = {
    "two_link": "the thesis's planar arm (this package's URDF)",
    "ur3": "", "ur5": "", "ur10": "",
    "panda": "gripper: two prismatic fingers (finger 2 mimics finger 1), locked open at 0.04 m",
    "talos_arm": "rotor data (armature 0.1 kg·m² from its SRDF); gripper locked",
    "kinova": "fingers fixed in the URDF", "z1": "gripper joint locked", "xarm7": "",
    "so100": "jaw joint ('gripper') locked", "double_pendulum": "",
}


def names() -> list[str]:
    """Every name ``Robot.from_example`` accepts."""
    return sorted(["two_link", *_ERD])


def bundled_urdf_dir() -> Path:
    """The folder of URDF files shipped inside this package."""
    return _PACKAGE / "urdf"


def robots_dir() -> Path:
    """example-robot-data's ``robots/`` folder inside the installed wheel."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise RobotLoadError("example-robot-data", "the package is not installed (pip install example-robot-data)")


def lookup(name: str) -> Example:
    """Files of a bundled arm, or UnknownNameError listing the valid names."""
    if name == "two_link":
        return Example(urdf=bundled_urdf_dir() / "two_link_planar.urdf", package_dirs=(), tool="tool")
    if name not in _ERD:
        raise UnknownNameError("robot", name, names())
    entry = _ERD[name]
    root = robots_dir()
    share = str(root.parent.parent)  # package://example-robot-data/robots/... resolves from share/
    return Example(urdf=root / entry.path, package_dirs=(share,), srdf=root / entry.srdf if entry.srdf else None,
                   locked=entry.locked, tool=entry.tool)
