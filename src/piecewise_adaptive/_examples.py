"""Catalogue of bundled arms: our two-link planar arm and the fixed-base arms of example-robot-data."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from piecewise_adaptive.errors import RobotLoadError, UnknownNameError

_PACKAGE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Example:
    """Where a bundled arm's files are."""

    urdf: Path
    package_dirs: tuple[str, ...]
    srdf: Path | None = None


# name -> (path below example-robot-data's robots/ folder, SRDF with rotor parameters or None)
_ERD: dict[str, tuple[str, str | None]] = {
    "ur3": ("ur_description/urdf/ur3_robot.urdf", None),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", None),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", None),
    "panda": ("panda_description/urdf/panda.urdf", None),
    "talos_arm": ("talos_data/robots/talos_left_arm.urdf", "talos_data/srdf/talos.srdf"),
    "kinova": ("kinova_description/robots/kinova.urdf", None),
    "z1": ("z1_description/urdf/z1.urdf", None),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None),
    "so100": ("so_arm_description/urdf/so100.urdf", None),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None),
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
        return Example(urdf=bundled_urdf_dir() / "two_link_planar.urdf", package_dirs=())
    if name not in _ERD:
        raise UnknownNameError("robot", name, names())
    urdf, srdf = _ERD[name]
    root = robots_dir()
    share = str(root.parent.parent)  # package://example-robot-data/robots/... resolves from share/
    return Example(urdf=root / urdf, package_dirs=(share,), srdf=root / srdf if srdf else None)
