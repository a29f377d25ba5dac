"""What MuJoCo's compiled model says of an arm that Pinocchio does not: its tree, its couplings (a gripper's or
the arm's), the joints to lock, the default tool site and the actuators' torque limits (rules: ``mjcf``)."""

from __future__ import annotations

import importlib
import itertools
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, RobotLoadError, UnknownNameError

if TYPE_CHECKING:
    from mujoco import MjModel

#: site names that make a default tool frame (after ``attachment_site`` itself)
HINTS = ("attachment", "flange", "tcp", "tool", "eef", "ee", "end_effector")
#: what an arm's file may have
SUPPORTED = ("bodies with at most one hinge or slide joint each, <inertial>, <geom>, <site>, <camera>, <light>; "
             "actuators; equalities and tendons within a gripper")


@dataclass(frozen=True)
class Coupling:
    """An equality or a tendon of the file: its kind ('equality' or 'tendon'), index, label and joints."""

    kind: str
    index: int
    label: str
    joints: frozenset[str]
    active: bool = True


def import_mujoco(what: str) -> ModuleType:
    """The mujoco module, or ConfigError naming the extra."""
    try:
        return importlib.import_module("mujoco")
    except ImportError as error:
        raise ConfigError(what, "mujoco is not installed", "pip install 'piecewise_adaptive[mujoco]'") from error


class Tree:
    """MuJoCo's bodies and joints, by index: names, parents, the joints on the way from a body to the world."""

    def __init__(self, mj: MjModel) -> None:
        self.mj = mj
        self.bodies = [str(mj.body(b).name) for b in range(mj.nbody)]
        self.joints = [str(mj.joint(j).name) for j in range(mj.njnt)]
        self.parent = [int(p) for p in mj.body_parentid]
        self.arm_root = 0

    def own(self, body: int) -> list[int]:
        start = int(self.mj.body_jntadr[body])
        return list(range(start, start + int(self.mj.body_jntnum[body])))

    def path(self, body: int) -> list[int]:
        """The joints from the world down to ``body`` (indices)."""
        out: list[int] = []
        while body > 0:
            out = self.own(body) + out
            body = self.parent[body]
        return out

    def below(self, body: int) -> set[int]:
        """The joints of ``body`` and of every body after it."""
        return {j for b in range(len(self.bodies)) if body in self.ancestry(b) for j in self.own(b)}

    def ancestry(self, body: int) -> list[int]:
        out = [body]
        while body > 0:
            body = self.parent[body]
            out.append(body)
        return out

    def check(self, where: str) -> None:
        mj, kinds = self.mj, {0: "free", 1: "ball"}  # mjtJoint's mjJNT_FREE, mjJNT_BALL
        if mj.njnt == 0:
            raise RobotLoadError(where, "it has no joint: nothing to control")
        for j, name in enumerate(self.joints):
            body = self.bodies[int(mj.jnt_bodyid[j])] or f"#{int(mj.jnt_bodyid[j])}"
            if int(mj.jnt_type[j]) in kinds:
                kind = kinds[int(mj.jnt_type[j])]
                raise RobotLoadError(where, f"joint {name or f'#{j}'!r} (body {body!r}) is a {kind} joint: only "
                                            "fixed-base arms with hinge and slide joints are supported")
            if not name:
                raise RobotLoadError(where, f"joint #{j} (body {body!r}) has no name: name it (joints are addressed "
                                            "by name)")
        for b in range(1, len(self.bodies)):
            if int(mj.body_jntnum[b]) > 1:
                raise RobotLoadError(where, f"body {self.bodies[b]!r} has {int(mj.body_jntnum[b])} joints "
                                            f"{[self.joints[j] for j in self.own(b)]}: one joint per body is "
                                            "supported (give each its own body)")
        roots = sorted({int(mj.body_rootid[int(mj.jnt_bodyid[j])]) for j in range(mj.njnt)})
        if len(roots) > 1:
            raise RobotLoadError(where, f"<worldbody> has {len(roots)} moving trees (bodies "
                                        f"{[self.bodies[r] for r in roots]}): one arm per file is supported")
        self.arm_root = roots[0] if roots else 0
        unnamed = [b for b in range(1, len(self.bodies)) if not self.bodies[b] and int(mj.body_rootid[b]) in roots]
        if unnamed:
            raise RobotLoadError(where, f"body #{unnamed[0]} (in the tree of {self.bodies[roots[0]]!r}) has no name: "
                                        "Pinocchio's reader needs every body of the arm named")
        if int(getattr(mj, "nflex", 0)):
            raise RobotLoadError(where, f"flexes (deformable bodies) are not supported; supported: {SUPPORTED}")

    def between(self, a: int, b: int) -> set[int]:
        """The joints on the way from body ``a`` to body ``b`` (those a loop through both would close)."""
        return set(self.path(a)) ^ set(self.path(b))


def couplings_of(mujoco: ModuleType, mj: MjModel, tree: Tree) -> list[Coupling]:
    """Every tendon (``active`` if it does anything) and every equality of the file, with the joints it couples."""
    out: list[Coupling] = []
    wrap, trn, eq = mujoco.mjtWrap, mujoco.mjtTrn, mujoco.mjtEq
    tendon_joints: list[set[int]] = []
    for t in range(mj.ntendon):
        joints: set[int] = set()
        bodies: list[int] = []
        for w in range(int(mj.tendon_adr[t]), int(mj.tendon_adr[t] + mj.tendon_num[t])):
            kind, obj = int(mj.wrap_type[w]), int(mj.wrap_objid[w])
            if kind == wrap.mjWRAP_JOINT:
                joints.add(obj)
            elif kind == wrap.mjWRAP_SITE:
                bodies.append(int(mj.site_bodyid[obj]))
        for a, b in itertools.pairwise(bodies):
            joints |= tree.between(a, b)
        tendon_joints.append(joints)
        acted = any(int(mj.actuator_trntype[a]) == trn.mjTRN_TENDON and int(mj.actuator_trnid[a, 0]) == t
                    for a in range(mj.nu))
        effects = [mj.tendon_limited[t], mj.tendon_stiffness[t], mj.tendon_damping[t], mj.tendon_frictionloss[t],
                   getattr(mj, "tendon_armature", np.zeros(mj.ntendon))[t]]
        active = acted or any(float(np.max(np.abs(e))) != 0.0 for e in effects)
        out.append(Coupling("tendon", t, f"tendon {mj.tendon(t).name or f'#{t}'!r}", _names(tree, joints), active))
    for e in range(mj.neq):
        kind, one, two = int(mj.eq_type[e]), int(mj.eq_obj1id[e]), int(mj.eq_obj2id[e])
        if kind == eq.mjEQ_JOINT:
            joints = {one} | ({two} if two >= 0 else set())
        elif kind == eq.mjEQ_TENDON:
            joints = tendon_joints[one] | (tendon_joints[two] if two >= 0 else set())
        elif kind in (eq.mjEQ_CONNECT, eq.mjEQ_WELD):
            site = int(mj.eq_objtype[e]) == mujoco.mjtObj.mjOBJ_SITE
            ends = [int(mj.site_bodyid[o]) if site and o >= 0 else max(o, 0) for o in (one, two)]
            joints = tree.between(*ends)
        else:
            joints = set(range(mj.njnt))  # a flex or distance constraint: refused where it touches the arm
        label = f"equality {mj.eq(e).name or f'#{e}'!r} ({eq(kind).name.removeprefix('mjEQ_').lower()})"
        out.append(Coupling("equality", e, label, _names(tree, joints)))
    return out


def _names(tree: Tree, joints: set[int]) -> frozenset[str]:
    return frozenset(tree.joints[j] for j in joints)


def tool_site(mj: MjModel, tree: Tree, coupled: Mapping[str, str], tool_frame: str | None, where: str) -> tuple[
        str | None, int]:
    """The tool frame (``tool_frame``, else a site or the last body, see ``mjcf``) and its body; on its way to the
    world no joint may be ``coupled`` (joint -> the coupling's label; that coupling would be the arm's: refused)."""
    sites = {str(mj.site(s).name): int(mj.site_bodyid[s]) for s in range(mj.nsite) if mj.site(s).name}

    def coupled_on(body: int) -> list[str]:
        return [tree.joints[j] for j in tree.path(body) if tree.joints[j] in coupled]

    name: str | None
    if tool_frame is not None:
        if tool_frame not in sites and tool_frame not in tree.bodies:
            raise UnknownNameError(f"tool frame in {where}", tool_frame, [*sites, *filter(None, tree.bodies)])
        name, body = tool_frame, sites[tool_frame] if tool_frame in sites else tree.bodies.index(tool_frame)
    else:
        moving = {n: b for n, b in sites.items() if tree.path(b)}
        hinted = sorted((n for n in moving if any(h in n.lower() for h in HINTS)),
                        key=lambda n: (n != "attachment_site", bool(coupled_on(moving[n])), -len(tree.path(moving[n]))))
        if hinted:
            return _arm_to(tree, hinted[0], moving[hinted[0]], coupled_on(moving[hinted[0]]), coupled, where)
        depth = [len(tree.ancestry(b)) for b in range(len(tree.bodies))]
        body = max(range(len(tree.bodies)), key=lambda b: (len(tree.path(b)) - len(coupled_on(b)),
                                                          -len(coupled_on(b)), depth[b]))
        on_it = [n for n, b in sites.items() if b == body]
        name = on_it[0] if on_it else tree.bodies[body] or None
    return _arm_to(tree, name, body, coupled_on(body), coupled, where)


def _arm_to(tree: Tree, name: str | None, body: int, coupled: list[str], by: Mapping[str, str],
            where: str) -> tuple[str | None, int]:
    if coupled:
        labels = ", ".join(dict.fromkeys(by[j] for j in coupled))
        raise RobotLoadError(where, f"joints {coupled} on the way to the tool ({name!r}, body {tree.bodies[body]!r}) "
                                    f"are coupled ({labels}): coupled arm joints are not supported (lock them with "
                                    f"locked_joints, or remove the coupling); supported: {SUPPORTED}")
    return name, body


def locked_joints(mj: MjModel, tree: Tree, couplings: Sequence[Coupling], given: Mapping[str, float] | None,
                  where: str) -> dict[str, float]:
    """The joints held fixed [rad or m]: ``given``, checked, or a gripper's (see the module docstring)."""
    moving = tree.joints
    if given is None:
        joints = {j for c in couplings for name in c.joints for j in tree.below(int(mj.jnt_bodyid[moving.index(name)]))}
        locked = {moving[j]: _rest(mj, j) for j in sorted(joints)}
    else:
        locked = {}
        for name, value in given.items():
            if name not in moving:
                raise UnknownNameError(f"joint to lock in {where}", name, moving)
            position = _checks.scalar(value, f"position of locked joint {name!r}")
            j = moving.index(name)
            low, high = (float(x) for x in mj.jnt_range[j])
            if mj.jnt_limited[j] and not low - 1e-9 <= position <= high + 1e-9:
                raise ConfigError(f"position of locked joint {name!r}", position, f"a value in [{low:g}, {high:g}]")
            locked[name] = position
    for c in couplings:
        free = sorted(c.joints - set(locked))
        if free:
            raise RobotLoadError(where, f"{c.label} couples joints {sorted(c.joints)}, of which {free} would be "
                                        "controlled: coupled joints cannot be controlled one by one; lock all of "
                                        f"them (locked_joints={{{', '.join(repr(n) + ': ...' for n in free)}}})")
    return locked


def _rest(mj: MjModel, j: int) -> float:
    """Where a gripper joint is locked: its reference position [rad or m] brought into its range."""
    ref = float(mj.qpos0[int(mj.jnt_qposadr[j])])
    low, high = (float(x) for x in mj.jnt_range[j])
    return float(np.clip(ref, low, high)) if mj.jnt_limited[j] and high >= low else ref


def check_physics(mj: MjModel, tree: Tree, locked: Mapping[str, float], where: str) -> None:
    """What MuJoCo simulates that the library's models have not: joint springs, gravity compensation."""
    for j, name in enumerate(tree.joints):
        poly = getattr(mj, "jnt_stiffnesspoly", np.zeros((mj.njnt, 1)))  # MuJoCo 4's nonlinear springs
        spring = float(mj.jnt_stiffness[j]) + float(np.abs(poly[j]).sum())
        if name not in locked and spring:
            raise RobotLoadError(where, f"joint {name!r} has stiffness {spring:g} (a spring): the library's models "
                                        "have none; remove it or lock the joint")
    moving = {j for j, name in enumerate(tree.joints) if name not in locked}
    for b in range(1, len(tree.bodies)):
        if float(mj.body_gravcomp[b]) and moving & set(tree.path(b)):
            raise RobotLoadError(where, f"body {tree.bodies[b]!r} has gravcomp {float(mj.body_gravcomp[b]):g}: "
                                        "gravity compensation is not supported (the controller compensates gravity)")


def effort_limits(mujoco: ModuleType, mj: MjModel, where: str, skip: Collection[str] = ()) -> tuple[
        FloatArray, list[str]]:
    """Each joint's torque limit [N·m or N] and where it came from (rule: ``mjcf``); ``skip``: joints not read."""
    limits, sources = np.full(mj.njnt, np.inf), ["none"] * mj.njnt
    for j in range(mj.njnt):
        if mj.joint(j).name in skip:
            continue
        if mj.jnt_actfrclimited[j]:
            limits[j] = _magnitude(mj.jnt_actfrcrange[j], f"joint {mj.joint(j).name!r} actuatorfrcrange", where)
            sources[j] = "actuatorfrcrange"
    total = np.zeros(mj.njnt)
    names: list[list[str]] = [[] for _ in range(mj.njnt)]
    trn = mujoco.mjtTrn
    for a in range(mj.nu):
        j = int(mj.actuator_trnid[a, 0])
        if int(mj.actuator_trntype[a]) in (trn.mjTRN_JOINT, trn.mjTRN_JOINTINPARENT) and mj.joint(j).name not in skip:
            bound, how = _actuator_bound(mujoco, mj, a, where)
            total[j] += bound
            names[j].append(f"actuator {mj.actuator(a).name or f'#{a}'!r} {how}")
    for j in range(mj.njnt):
        if names[j] and total[j] < limits[j]:
            limits[j], sources[j] = total[j], " + ".join(names[j])
    return limits, sources


def _actuator_bound(mujoco: ModuleType, mj: MjModel, a: int, where: str) -> tuple[float, str]:
    """|gear| × the actuator's force bound [N·m or N], and how it was read."""
    name, gear = f"actuator {mj.actuator(a).name or f'#{a}'!r}", abs(float(mj.actuator_gear[a, 0]))
    bounds = {}
    if mj.actuator_forcelimited[a]:
        bounds["forcerange"] = _magnitude(mj.actuator_forcerange[a], f"{name} forcerange", where)
    motor = (int(mj.actuator_gaintype[a]) == mujoco.mjtGain.mjGAIN_FIXED
             and int(mj.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_NONE
             and int(mj.actuator_dyntype[a]) in (mujoco.mjtDyn.mjDYN_NONE, mujoco.mjtDyn.mjDYN_FILTER,
                                                  getattr(mujoco.mjtDyn, "mjDYN_FILTEREXACT", -1)))
    if motor and mj.actuator_ctrllimited[a]:
        gain = abs(float(mj.actuator_gainprm[a, 0]))
        bounds["|gain| × ctrlrange"] = gain * _magnitude(mj.actuator_ctrlrange[a], f"{name} ctrlrange", where)
    if not bounds:
        return np.inf, "(no force bound)"
    how = min(bounds, key=lambda k: bounds[k])
    return gear * bounds[how], f"{how} × |gear| {gear:g}"


def _magnitude(span: Sequence[float], what: str, where: str) -> float:
    low, high = float(span[0]), float(span[1])
    if not low < 0.0 < high:
        raise RobotLoadError(where, f"{what} is [{low:g}, {high:g}]: it pushes one way only; the library clips "
                                    "torques symmetrically, so give a range around 0")
    return min(-low, high)
