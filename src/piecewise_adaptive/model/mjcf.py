"""From an MJCF file (MuJoCo's format: the Menagerie's arms) to a checked Pinocchio model, refusing by name.

Pinocchio's ``buildModelFromMJCF`` builds the model (bodies, inertias, hinge and slide joints with their armature,
damping and frictionloss, sites as frames); MuJoCo's own compiler reads what Pinocchio does not (defaults applied to
actuators, couplings) and checks Pinocchio's reading, so loading needs the extra ``piecewise_adaptive[mujoco]``.

- **Torque limits** [N·m or N], per joint: the smaller of its ``actuatorfrcrange`` and the sum, over the actuators
  on it, of |gear| × the actuator's force bound. That bound is its ``forcerange`` when force-limited; a motor (fixed
  gain, no bias: ``<motor>``, or ``<general>`` without ``biastype``; no or filter dynamics) is also bounded by
  |gain| × ``ctrlrange``. A servo's ctrlrange (``<position>``, ``<velocity>``, ``<general biastype="affine">``) is a
  position or a speed, not a force: only its forcerange bounds it. A range's smaller end is the limit; a range
  that does not straddle 0 is refused (torques are clipped symmetrically); nothing read: no limit (inf).
- **A gripper**: joints coupled by an ``<equality>`` or an active ``<tendon>`` (limited, actuated, with stiffness,
  damping, friction or armature) that lie off the way to the tool are locked, with every joint after them, at their
  ``ref`` brought into range, unless ``locked_joints`` is given (then every coupling must be locked whole).
- **The tool frame**: the site ``attachment_site``; else a site named like attachment, flange, tcp, tool or ee; else
  a site of the last body; else ``urdf.default_tool_frame``. Pinocchio imports sites as frames.
- **Refused**: free and ball joints, two joints in one body, unnamed joints or bodies, two moving trees, joint
  springs, gravity compensation, flexes, couplings of arm joints, ``<frame>``, ``<replicate>``, ``<attach>``.
  MuJoCo's compiler refuses bad masses, inertias and axes by body or joint (always: it reads the actuators). With
  ``check``: D(q) not positive definite (as for a URDF), and Pinocchio's D(q), c(q, q̇) + g(q), armature,
  damping or frictionloss differing from MuJoCo's (a compiler option Pinocchio ignores, e.g. inertiafromgeom).
"""

from __future__ import annotations

import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, RobotLoadError
from piecewise_adaptive.model import mjcf_parts as parts
from piecewise_adaptive.model import urdf

if TYPE_CHECKING:
    from mujoco import MjData, MjModel

#: share of the largest entry by which Pinocchio's D(q) and c + g may differ from MuJoCo's: rounding of an n-joint
#: recursion is a few n ε (measured at most 2.1e-14, 13.6 n ε, on four Menagerie arms), and a file's numbers have
#: about six digits, so a reading that differs shows at 1e-6 or more
AGREEMENT = 1e-9
#: elements inside <worldbody> that Pinocchio's reader cannot read
UNREAD = ("frame", "replicate", "attach", "composite", "flexcomp")
#: configurations at which Pinocchio's dynamics are compared with MuJoCo's
COMPARED_CONFIGURATIONS = 8


@dataclass(frozen=True)
class Loaded:
    """What ``load_model`` read: the model, the file, the locked joints [rad or m], the tool frame (None: the
    default of Robot), and where each controlled joint's torque limit came from."""

    model: pin.Model
    path: str
    locked: dict[str, float]
    tool_frame: str | None
    limit_sources: tuple[str, ...]


def load_model(
    path: str | Path, locked_joints: Mapping[str, float] | None = None, tool_frame: str | None = None, *,
    gravity: FloatArray | None = None, check: bool = True,
) -> Loaded:
    """Read an MJCF file into a checked Pinocchio model (see the module docstring); ``gravity`` [m/s²] replaces
    the file's ``<option gravity>``."""
    file = Path(path)
    where = str(file)
    if tool_frame is not None and not isinstance(tool_frame, str):
        raise ConfigError("tool_frame", tool_frame, "a site or body name")
    if not file.is_file():
        raise RobotLoadError(file, "no such file")
    root = read_xml(file)
    mujoco = parts.import_mujoco(f"MJCF file {where}")
    mj = _compile(mujoco, file, where)
    if check:  # before MuJoCo runs the model: a negative armature fills MUJOCO_LOG.TXT with singular-matrix warnings
        _check_dofs(mj, where)
    tree = parts.Tree(mj)
    tree.check(where)
    couplings = [c for c in parts.couplings_of(mujoco, mj, tree) if c.active]
    coupled = {j: c.label for c in reversed(couplings) for j in c.joints if j not in (locked_joints or {})}
    tool, _ = parts.tool_site(mj, tree, coupled, tool_frame, where)
    locked = parts.locked_joints(mj, tree, couplings, locked_joints, where)
    parts.check_physics(mj, tree, locked, where)
    model = _pinocchio(root, tree, where)
    model.gravity.linear = np.array(mj.opt.gravity, dtype=float)
    limits, sources = parts.effort_limits(mujoco, mj, where, skip=locked)
    model.effortLimit = limits
    if check:
        urdf.check_joint_values(model, where)
        compare(mujoco, model, mj, where)
    if gravity is not None:
        model.gravity.linear = gravity
    model = _reduce(model, locked)
    if model.nv == 0:
        raise RobotLoadError(where, "no moving joint is left to control")
    if check:
        urdf.check_mass_matrix(model, where)
    kept = tuple(s for name, s in zip(tree.joints, sources, strict=True) if name not in locked)
    return Loaded(model, str(file.resolve()), locked, tool, kept)


# ---------------------------------------------------------------------------------------------------- the text
def read_xml(file: Path) -> ET.Element:
    """The file's <mujoco> element with its <include>s put in place (paths relative to the file's folder)."""
    root = _parse(file, str(file))
    if root.tag != "mujoco":
        hint = " (a URDF: Robot.from_urdf reads those)" if root.tag == "robot" else ""
        raise RobotLoadError(file, f"not an MJCF file: its root element is <{root.tag}>, not <mujoco>{hint}")
    _include(root, file.parent, str(file), {file.resolve()})
    for body in root.iter("worldbody"):
        for tag in UNREAD:
            if body.find(f".//{tag}") is not None:
                raise RobotLoadError(file, f"<{tag}> is not supported (Pinocchio's MJCF reader cannot read it); "
                                           f"supported: {parts.SUPPORTED}")
    return root


def _parse(file: Path, where: str) -> ET.Element:
    try:
        return ET.fromstring(file.read_text())  # noqa: S314 (the user's own model file)
    except (OSError, UnicodeDecodeError) as error:
        raise RobotLoadError(where, str(error)) from error
    except ET.ParseError as error:
        raise RobotLoadError(where, f"not valid XML: {error}") from error


def _include(element: ET.Element, base: Path, where: str, seen: set[Path]) -> None:
    for child in list(element):
        if child.tag != "include":
            _include(child, base, where, seen)
            continue
        name = child.get("file")
        file = base / (name or "")
        if name is None or not file.is_file():
            raise RobotLoadError(where, f"<include file={name!r}>: no such file ({file})")
        if file.resolve() in seen:
            raise RobotLoadError(where, f"<include file={name!r}> includes itself")
        sub = _parse(file, f"{where} (its <include file={name!r}>)")
        _include(sub, base, where, seen | {file.resolve()})
        at = list(element).index(child)
        element.remove(child)
        for k, grand in enumerate(list(sub)):
            element.insert(at + k, grand)


@contextmanager
def _quiet() -> Iterator[list[str]]:
    """Hold what C++ code writes on stderr (file descriptor 2); the list gets it at the end."""
    said: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield said
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            said.append(sink.read().decode(errors="replace").strip())


def _check_dofs(mj: MjModel, where: str) -> None:
    """RobotLoadError naming the first joint whose armature, damping or frictionloss is negative or not finite."""
    for key, unit in (("armature", "kg·m²"), ("damping", "N·m·s/rad"), ("frictionloss", "N·m")):
        values = np.asarray(getattr(mj, f"dof_{key}"), dtype=float)
        bad = np.flatnonzero(~(values >= 0.0) | ~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            joint = str(mj.joint(int(mj.dof_jntid[k])).name)
            raise RobotLoadError(where, f"joint {joint!r} has {key} {values[k]:g} {unit}: it must be finite and >= 0")


def _compile(mujoco: ModuleType, file: Path, where: str) -> MjModel:
    with _quiet():
        try:
            return mujoco.MjModel.from_xml_path(str(file))
        except ValueError as error:
            reason = " ".join(str(error).split())
    raise RobotLoadError(where, f"MuJoCo cannot compile it: {reason}")


def _pinocchio(root: ET.Element, tree: parts.Tree, where: str) -> pin.Model:
    """Pinocchio's model of the arm's tree alone (its reader builds the first body of <worldbody> only)."""
    for world in root.iter("worldbody"):
        for body in world.findall("body"):
            if body.get("name") != tree.bodies[tree.arm_root]:
                world.remove(body)
    with tempfile.TemporaryDirectory() as folder:
        text = Path(folder) / "model.xml"
        text.write_text(ET.tostring(root, encoding="unicode"))
        try:
            with _quiet():
                model = pin.buildModelFromMJCF(str(text))
        except (ValueError, RuntimeError) as error:
            reason = " ".join(str(error).split("message:")[-1].split()) or type(error).__name__
            raise RobotLoadError(where, f"Pinocchio cannot read it: {reason}") from error
    names = [str(n) for n in list(model.names)[1:]]
    if names != tree.joints:
        raise RobotLoadError(where, f"Pinocchio reads the joints {names}, MuJoCo {tree.joints}")
    return model


# ---------------------------------------------------------------------------------------------------- checks
def full_mass_matrix(mujoco: ModuleType, mj: MjModel, data: MjData) -> FloatArray:
    """MuJoCo's D(q) [kg·m² or kg] as a dense matrix (armature included), after ``mj_forward``."""
    out = np.zeros((mj.nv, mj.nv))
    try:
        mujoco.mj_fullM(mj, data, out)  # MuJoCo 4
    except TypeError:
        mujoco.mj_fullM(mj, out, data.qM)  # MuJoCo 3
    return out


def compare(mujoco: ModuleType, model: pin.Model, mj: MjModel, where: str) -> None:
    """RobotLoadError unless Pinocchio's model has MuJoCo's joint terms and, at random configurations within the
    limits, its D(q) and c(q, q̇) + g(q), to ``AGREEMENT`` of their largest entries."""
    names = [str(n) for n in list(model.names)[1:]]
    for what, ours, theirs in (("armature", model.armature, mj.dof_armature), ("damping", model.damping,
                               mj.dof_damping), ("frictionloss", model.friction, mj.dof_frictionloss)):
        off = np.flatnonzero(np.abs(np.asarray(ours) - theirs) > AGREEMENT * np.maximum(np.abs(theirs), 1e-300))
        if off.size:
            j = int(off[0])
            raise RobotLoadError(where, f"joint {names[j]!r}: Pinocchio reads {what} {float(ours[j]):g}, MuJoCo "
                                        f"{float(theirs[j]):g}")
    data, pdata, rng = mujoco.MjData(mj), model.createData(), np.random.default_rng(0)
    low, high = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    finite = np.isfinite(low) & np.isfinite(high) & (high > low)
    low, high = np.where(finite, low, -np.pi), np.where(finite, high, np.pi)
    for _ in range(COMPARED_CONFIGURATIONS):
        q, v = rng.uniform(low, high), rng.uniform(-1.0, 1.0, model.nv)
        data.qpos[:], data.qvel[:] = q, v
        mujoco.mj_forward(mj, data)
        d_mj = full_mass_matrix(mujoco, mj, data)
        upper = np.triu(pin.crba(model, pdata, q))
        scale = float(np.abs(d_mj).max())
        for what, ours, theirs, size in (("D(q)", upper + np.triu(upper, 1).T, d_mj, scale), (
                "c(q, q̇) + g(q)", pin.rnea(model, pdata, q, v, np.zeros(model.nv)), np.array(data.qfrc_bias),
                max(scale, float(np.abs(data.qfrc_bias).max())))):
            gap = np.abs(ours - theirs)
            if gap.max() > AGREEMENT * size:
                joint = names[int(np.unravel_index(np.argmax(gap), gap.shape)[0])]
                raise RobotLoadError(where, f"Pinocchio's {what} differs from MuJoCo's by {gap.max():.3g} (of "
                                            f"{size:.3g}) near joint {joint!r} at q = {np.round(q, 3).tolist()}: a "
                                            "compiler option Pinocchio does not apply (inertiafromgeom, "
                                            "balanceinertia, settotalmass, boundmass, boundinertia) or an inertia "
                                            "from a mesh? Give each body an <inertial> (check=False skips this)")


def _reduce(model: pin.Model, locked: Mapping[str, float]) -> pin.Model:
    """The model with the locked joints held at their positions [rad or m] (Pinocchio's reduced model)."""
    if not locked:
        return model
    q = urdf.neutral_within_limits(model)
    ids = [model.getJointId(name) for name in locked]
    for name, j in zip(locked, ids, strict=True):
        q[model.joints[j].idx_q] = locked[name]
    return pin.buildReducedModel(model, ids, q)
