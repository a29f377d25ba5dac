"""From URDF text to a checked Pinocchio model: continuous joints as revolute, locked joints removed, and
bad models refused at load, by name (joint types, mimic joints, masses, inertias, a singular D(q)).

Every refusal is a RobotLoadError naming the link or joint, the value and the rule; ``check=False`` skips the
physical checks (masses, inertias, D(q)), never the structural ones (floating, planar, unlocked mimic joints).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, RobotLoadError, UnknownNameError

#: URDF joint types the library controls (one coordinate each; continuous ones become revolute)
CONTROLLED_TYPES = ("revolute", "continuous", "prismatic", "fixed")
#: D(q) is refused when its Cholesky pivots span more than this ratio (condition ≈ 1e20)
SINGULAR_PIVOT_RATIO = 1e-10
#: random configurations at which D(q) is checked (and the neutral one)
CHECKED_CONFIGURATIONS = 12


def load_model(
    xml: str, where: str, locked_joints: Mapping[str, float] | None = None, *, check: bool = True
) -> tuple[pin.Model, str]:
    """(model, the URDF text it was built from) with ``locked_joints`` [rad or m] held fixed."""
    try:
        root = ET.fromstring(xml)  # noqa: S314 (the user's own URDF; Pinocchio parses it too)
    except ET.ParseError as error:
        raise RobotLoadError(where, f"not valid XML: {error}") from error
    locked = dict(locked_joints or {})
    _check_joints(root, where, locked)
    if check:
        _check_inertials(root, where)
    changed = _lock(root, locked, where)
    text = _revolute(root, xml, changed)
    try:
        model = pin.buildModelFromXML(text)
    except (ValueError, RuntimeError) as error:
        raise RobotLoadError(where, str(error).strip() or type(error).__name__) from error
    if model.nv == 0:
        raise RobotLoadError(where, "no moving joint is left to control")
    if check:
        check_joint_values(model, where)
        check_mass_matrix(model, where)
    return model, text


def _check_joints(root: ET.Element, where: str, locked: Mapping[str, float]) -> None:
    for joint in root.findall("joint"):
        name, kind = joint.get("name", "?"), joint.get("type", "?")
        if kind not in CONTROLLED_TYPES:
            raise RobotLoadError(
                where, f"joint {name!r} is of type {kind!r}: only fixed-base arms are supported, with joints of "
                       f"types {', '.join(CONTROLLED_TYPES)}"
            )
        _check_limit(joint, name, kind, where)
        if kind != "fixed" and name not in locked:
            _check_axis(joint, name, where)
        mimic = joint.find("mimic")
        if mimic is not None and kind != "fixed" and name not in locked:
            leader = mimic.get("joint", "?")
            raise RobotLoadError(
                where, f"joint {name!r} mimics joint {leader!r}: mimic joints are not controlled independently; "
                       f"lock it (locked_joints={{{name!r}: position}}, and {leader!r} too for a fixed gripper)"
            )


def _check_axis(joint: ET.Element, name: str, where: str) -> None:
    """A moving joint's <axis>, if written, is a direction (urdfdom reads <axis/> without xyz as a zero axis, and
    the joint then "moves no mass")."""
    axis = joint.find("axis")
    if axis is None:
        return  # URDF's default axis, x
    if axis.get("xyz") is None:
        raise RobotLoadError(where, f"joint {name!r}: <axis> has no xyz (read as a zero axis); write xyz=\"1 0 0\" "
                                    "(or leave <axis> out) for URDF's default x axis")
    _direction(joint, name, where, f"axis of joint {name!r}")


def _direction(joint: ET.Element, name: str, where: str, what: str) -> FloatArray:
    """A joint's unit axis: its <axis xyz>, URDF's default x without one; refused unless three finite numbers, not
    all 0 (``what`` names it in a number's error)."""
    axis = joint.find("axis")
    text = "1 0 0" if axis is None else axis.get("xyz", "1 0 0")
    values = np.array([_number(x, where, what) for x in text.split()])
    if values.shape != (3,) or not np.isfinite(values).all() or not values.any():
        raise RobotLoadError(where, f"joint {name!r}: axis xyz={text!r} is not a direction; expected three finite "
                                    "numbers, not all 0")
    out: FloatArray = values / np.linalg.norm(values)
    return out


def _check_limit(joint: ET.Element, name: str, kind: str, where: str) -> None:
    """The <limit> URDF requires (urdfdom's own message names neither the joint nor the attribute)."""
    limit = joint.find("limit")
    if limit is None:
        if kind in ("revolute", "prismatic"):
            raise RobotLoadError(where, f"joint {name!r} ({kind}) has no <limit>: URDF requires "
                                        '<limit lower="..." upper="..." effort="..." velocity="..."/> for it')
        return
    needed = ("effort", "velocity") + (("lower", "upper") if kind in ("revolute", "prismatic") else ())
    missing = [key for key in needed if limit.get(key) is None]
    if kind == "revolute" and missing == ["lower", "upper"]:
        missing = []  # urdfdom reads a revolute joint without range as [0, 0]: allowed, if unusual
    if missing:
        raise RobotLoadError(where, f"joint {name!r}: <limit> lacks {', '.join(missing)} (URDF requires effort [N·m or "
                                    "N] and velocity [rad/s or m/s]; 0 leaves a limit open here)")
    for key in ("effort", "velocity", "lower", "upper"):
        if limit.get(key) is not None:
            _number(limit.get(key), where, f"joint {name!r} limit {key}")


def _check_inertials(root: ET.Element, where: str) -> None:
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        mass_el, el = inertial.find("mass"), inertial.find("inertia")
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        missing = (["<mass value>"] if mass_el is None or mass_el.get("value") is None else []) + (
            ["<inertia>"] if el is None else [k for k in keys if el.get(k) is None])
        if missing:  # urdfdom drops such an <inertial> whole (a message on stderr): the link would be massless
            raise RobotLoadError(where, f"link {name!r}: <inertial> lacks {', '.join(missing)}; URDF requires "
                                        '<mass value="..."/> and <inertia ixx= ixy= ixz= iyy= iyz= izz=/> (urdfdom '
                                        "drops the whole <inertial> otherwise: the link would be massless)")
        mass = _number(mass_el.get("value"), where, f"mass of link {name!r}")  # type: ignore[union-attr]
        if mass < 0.0:
            raise RobotLoadError(where, f"link {name!r} has mass {mass:g} kg: a mass must be >= 0")
        i = {k: _number(el.get(k), where, f"{k} of link {name!r}") for k in keys}  # type: ignore[union-attr]
        matrix = np.array([[i["ixx"], i["ixy"], i["ixz"]],
                           [i["ixy"], i["iyy"], i["iyz"]],
                           [i["ixz"], i["iyz"], i["izz"]]])
        problem = _checks.inertia_problem(matrix)
        if problem:
            raise RobotLoadError(where, f"link {name!r}: {problem}")


def check_joint_values(model: pin.Model, where: str) -> None:
    """RobotLoadError naming the first joint whose armature, damping, friction or effort limit is negative or not
    finite (an effort limit may be inf) or whose range is reversed, or for gravity that is not finite."""
    names = [str(model.names[j]) for j in range(1, model.njoints) for _ in range(model.joints[j].nv)]
    for key, unit in (("armature", "kg·m²"), ("damping", "N·m·s/rad"), ("friction", "N·m"), ("effortLimit", "N·m")):
        values = np.asarray(getattr(model, key), dtype=float)
        bad = np.flatnonzero(~(values >= 0.0) | (np.isinf(values) & (key != "effortLimit")))
        if bad.size:
            k = int(bad[0])
            raise RobotLoadError(where, f"joint {names[k]!r} has {key} {values[k]:g} {unit}: it must be finite and >= 0"
                                        + (" (inf: no limit)" if key == "effortLimit" else ""))
    low, high = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    bad = np.flatnonzero(np.isnan(low) | np.isnan(high) | (low > high))
    if bad.size:
        k = int(bad[0])
        raise RobotLoadError(where, f"joint {names[k]!r} has the range [{low[k]:g}, {high[k]:g}]: the lower limit "
                                    "must be at most the upper one")
    if not np.all(np.isfinite(model.gravity.linear)):
        raise RobotLoadError(where, f"gravity {np.asarray(model.gravity.linear).tolist()} m/s² is not finite")


def check_mass_matrix(model: pin.Model, where: str) -> None:
    """RobotLoadError if D(q) is not positive definite at configurations the arm can reach, naming the joint.

    They are the neutral configuration brought inside the joint limits (a prismatic joint whose range starts at
    0.2 m never sits at 0) and ``CHECKED_CONFIGURATIONS`` random ones within the limits (±π where none is given).
    """
    data = model.createData()
    rng = np.random.default_rng(0)
    low, high = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    finite = np.isfinite(low) & np.isfinite(high) & (high > low)
    low, high = np.where(finite, low, -np.pi), np.where(finite, high, np.pi)
    names = [str(n) for n in list(model.names)[1:]]
    for k in range(CHECKED_CONFIGURATIONS + 1):
        q = neutral_within_limits(model) if k == 0 else rng.uniform(low, high)
        upper = np.triu(pin.crba(model, data, q))
        d = upper + np.triu(upper, 1).T
        diag = np.diag(d)
        weak = np.flatnonzero(diag <= SINGULAR_PIVOT_RATIO * max(float(diag.max()), 1e-300))
        if weak.size:
            dof = int(weak[0])
            joint, value = names[dof], float(diag[dof])
            some = "no" if value == 0.0 else "almost no"
            unit = "kg" if is_prismatic(str(model.joints[dof + 1].shortname())) else "kg·m²"
            raise RobotLoadError(
                where, f"joint {joint!r} moves {some} mass: the links after it have {some} mass and inertia about "
                       f"its axis (D[{joint}, {joint}] = {value:.3g} {unit}, at most {SINGULAR_PIVOT_RATIO:g} of D's "
                       f"largest diagonal entry, {float(diag.max()):.3g}); give them an <inertial> (in code: a body "
                       "inertia) or lock the joint"
            )
        try:
            pivots = np.diag(np.linalg.cholesky(d))
        except np.linalg.LinAlgError:
            pivots = np.zeros(1)
        if pivots.min() <= np.sqrt(SINGULAR_PIVOT_RATIO) * pivots.max():
            worst = names[int(np.argmax(np.abs(np.linalg.eigh(d)[1][:, 0])))]
            raise RobotLoadError(
                where, f"the mass matrix D(q) is singular at q = {np.round(q, 3).tolist()} (near joint {worst!r}): "
                       "two joints move the same mass in the same way, or a link has no inertia"
            )


def is_prismatic(shortname: str) -> bool:
    """True for Pinocchio's prismatic joint models ('JointModelPZ', 'JointModelPrismaticUnaligned', ...)."""
    kind = shortname.removeprefix("JointModel")
    return kind.startswith("P") and not kind.startswith("Planar")


def neutral_within_limits(model: pin.Model) -> FloatArray:
    """The neutral configuration (all zeros) [rad or m] brought inside the joint limits where they are finite: a
    slide whose range starts at 0.2 m sits at 0.2 m, one whose range is the one position 0.3 m at 0.3 m."""
    low, high = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    finite = np.isfinite(low) & np.isfinite(high) & (high >= low)
    neutral = np.array(pin.neutral(model))
    out: FloatArray = np.where(finite, np.clip(neutral, low, high), neutral)
    return out


def _number(text: str | None, where: str, what: str) -> float:
    try:
        return float(text if text is not None else "0")
    except ValueError as error:
        raise RobotLoadError(where, f"{what} is {text!r}, not a number") from error


def _revolute(root: ET.Element, xml: str, changed: bool) -> str:
    """The URDF with continuous joints turned into revolute ones with limits ±2π (one angle per joint)."""
    for joint in root.findall("joint"):
        if joint.get("type") == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", str(-2 * np.pi))
            limit.set("upper", str(2 * np.pi))
            changed = True
    return ET.tostring(root, encoding="unicode") if changed else xml


def _lock(root: ET.Element, locked: Mapping[str, float], where: str) -> bool:
    """Turn each locked joint into a fixed one at its position [rad or m]; True if any was locked.

    The joint's origin absorbs the motion (a rotation about its axis, or a translation along it), so
    the model, its frames and the URDF the viewer draws all show the arm with the joint held there.
    """
    joints = {j.get("name", ""): j for j in root.findall("joint") if j.get("type") != "fixed"}
    for name, value in locked.items():
        if name not in joints:
            raise UnknownNameError(f"joint to lock in {where}", name, sorted(joints))
        joint = joints[name]
        position = _checks.scalar(value, f"position of locked joint {name!r}")
        limit = joint.find("limit")
        if joint.get("type") != "continuous" and limit is not None:
            low = _number(limit.get("lower", "0"), where, f"lower limit of {name!r}")
            high = _number(limit.get("upper", "0"), where, f"upper limit of {name!r}")
            # a range the URDF gives (one end or both, one position too); none given reads [0, 0]: no range
            ranged = limit.get("lower") is not None or limit.get("upper") is not None
            if ranged and high >= low and not low - 1e-9 <= position <= high + 1e-9:
                raise ConfigError(f"position of locked joint {name!r}", position, f"a value in [{low:g}, {high:g}]")
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = np.array([_number(x, where, f"origin of {name!r}") for x in origin.get("xyz", "0 0 0").split()])
        rpy = np.array([_number(x, where, f"origin of {name!r}") for x in origin.get("rpy", "0 0 0").split()])
        axis = _direction(joint, name, where, f"axis of {name!r}")
        rotation = pin.rpy.rpyToMatrix(*rpy)
        if joint.get("type") == "prismatic":
            xyz = xyz + rotation @ (axis * position)
        else:
            rotation = rotation @ pin.AngleAxis(position, axis).matrix()
        origin.set("xyz", " ".join(repr(float(x)) for x in xyz))
        origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(rotation)))
        joint.set("type", "fixed")
        for child in ("mimic", "limit", "axis", "dynamics", "safety_controller", "calibration"):
            for element in joint.findall(child):
                joint.remove(element)
    return bool(locked)


def default_tool_frame(model: pin.Model) -> str:
    """The frame fixed to the last moving joint that lies farthest down the tree (a URDF's flange or tool link).

    Among frames at the same depth, a name with tool, tcp, flange, ee or eef wins, then the first.
    """
    last = model.njoints - 1
    hints = ("tool", "tcp", "flange", "eef", "ee", "end_effector")
    best: tuple[int, int, int] | None = None
    for index, frame in enumerate(model.frames):
        if frame.parentJoint != last or frame.type != pin.FrameType.BODY:
            continue
        depth, parent = 0, frame.parentFrame
        while depth < model.nframes and model.frames[parent].parentJoint == last \
                and model.frames[parent].type != pin.FrameType.JOINT:
            depth, parent = depth + 1, model.frames[parent].parentFrame
        hinted = int(any(h in str(frame.name).lower() for h in hints))
        key = (depth, hinted, -index)
        if best is None or key > best:
            best = key
    if best is None:
        return str(model.names[last])
    return str(model.frames[-best[2]].name)
