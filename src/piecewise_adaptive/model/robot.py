"""Robot: a Pinocchio model with its parameter vector θ (layout: ``model.parameters``) and the regressor
W(q, q̇, q̈), with ``W(q, q̇, q̈) @ θ == inverse_dynamics(q, q̇, q̈)`` exactly."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import RobotLoadError, UnknownNameError
from piecewise_adaptive.model import bundled, checks, mjcf, payloads, urdf
from piecewise_adaptive.model.parameters import BODY_PARAMETER_NAMES, ParameterLayout, set_model_parameters
from piecewise_adaptive.model.payloads import Payload


class Robot:
    """A fixed-base arm: Pinocchio model, parameters θ and regressor W with ``W θ = τ``. ``Robot(model, name=...)``
    checks a model built in code as a file's would be (``check=False`` skips that). Raises RobotLoadError (a joint
    that is not revolute or prismatic, a non-physical mass or inertia, D(q) not positive definite...), ConfigError."""

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str,
        friction: bool = False,
        urdf_xml: str | None = None,
        package_dirs: tuple[str, ...] = (),
        locked_joints: Mapping[str, float] | None = None,
        mjcf_path: str | None = None,
        urdf_path: str | None = None,
        check: bool = True,
    ) -> None:
        checks.admit(model, name, check)  # a file's model was checked as it was read (check=False then)
        self.model = model
        self.data = model.createData()
        self.name = name
        self.friction = friction
        self.urdf_xml = urdf_xml
        self.package_dirs = package_dirs
        self.mjcf_path, self.urdf_path = mjcf_path, urdf_path  # the file the model came from (``file``)
        self.locked_joints: dict[str, float] = dict(locked_joints or {})  #: [rad or m], removed from the model
        self.payloads: tuple[Payload, ...] = ()  #: what with_payload added
        nb, nv = model.njoints - 1, model.nv
        offset = 10 * nb
        self.layout = ParameterLayout.of(nb, nv, friction)
        self.tool_frame = urdf.default_tool_frame(model)
        self._diag = np.arange(nv)
        self._zero = np.zeros(nv)
        self._tmp = np.zeros((nv, offset))
        self._block = np.zeros((nv, offset))
        self._W = np.zeros((nv, self.layout.size))

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        package_dirs: list[str] | tuple[str, ...] | None = None,
        gravity: ArrayLike | None = None,
        *,
        name: str | None = None,
        friction: bool = False,
        locked_joints: Mapping[str, float] | None = None,
        tool_frame: str | None = None,
        check: bool = True,
    ) -> Robot:
        """Load a fixed-base arm from a URDF file; continuous joints become plain revolute ones.

        ``gravity`` [m/s²] in the base frame (default ``[0, 0, -9.81]``); ``locked_joints`` maps joint names to the
        position [rad or m] they are held at (a gripper's fingers, say): they leave the controlled joints.
        ``tool_frame`` is where payloads go by default (default: see ``Robot.tool_frame``). ``check=False`` skips the
        physical checks (masses, inertias, D(q)), not the structural ones. Raises RobotLoadError (no or unreadable
        file, a bad model, named), UnknownNameError (a locked joint or tool frame not in the file), ConfigError.
        """
        path = Path(path)
        if not path.is_file():
            raise RobotLoadError(path, "no such file")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as error:
            raise RobotLoadError(path, str(error)) from error
        return cls.from_urdf_text(text, package_dirs, gravity, name=name or path.stem, friction=friction,
                                  locked_joints=locked_joints, tool_frame=tool_frame, check=check, source=str(path))

    @classmethod
    def from_urdf_text(
        cls,
        xml: str,
        package_dirs: list[str] | tuple[str, ...] | None = None,
        gravity: ArrayLike | None = None,
        *,
        name: str = "robot",
        friction: bool = False,
        locked_joints: Mapping[str, float] | None = None,
        tool_frame: str | None = None,
        check: bool = True,
        source: str | None = None,
    ) -> Robot:
        """Load a fixed-base arm from URDF text (see ``from_urdf``; raises as it does)."""
        where = source or f"URDF text of {name!r}"
        model, text = urdf.load_model(xml, where, locked_joints, check=check)
        if gravity is not None:
            model.gravity.linear = _checks.vector(gravity, 3, "gravity [m/s²]")
        dirs = tuple(str(d) for d in (package_dirs or ()))
        robot = cls(model, name=name, friction=friction, urdf_xml=text, package_dirs=dirs,
                    locked_joints=dict(locked_joints or {}), urdf_path=source, check=False)
        if tool_frame is not None:
            robot.tool_frame = tool_frame
        return robot

    @classmethod
    def from_mjcf(cls, path: str | Path, *, name: str | None = None, friction: bool = False,
                  gravity: ArrayLike | None = None, locked_joints: Mapping[str, float] | None = None,
                  tool_frame: str | None = None, check: bool = True) -> Robot:
        """Load a fixed-base arm from a MuJoCo MJCF file (the ``[mujoco]`` extra), as ``from_urdf`` a URDF; a gripper
        coupled by an equality or tendon is locked, the tool frame is the file's attachment or tool site. ``gravity``
        [m/s²]: default the file's. Raises RobotLoadError (no file, a model MuJoCo or Pinocchio cannot read or that
        breaks a check), UnknownNameError (a tool frame not in the file), ConfigError (MuJoCo not installed)."""
        g = None if gravity is None else _checks.vector(gravity, 3, "gravity [m/s²]")
        loaded = mjcf.load_model(path, locked_joints, tool_frame, gravity=g, check=check)
        robot = cls(loaded.model, name=name or Path(path).stem, friction=friction, locked_joints=loaded.locked,
                    mjcf_path=loaded.path, check=False)
        robot.tool_frame = loaded.tool_frame or robot.tool_frame
        return robot

    @classmethod
    def from_example(
        cls, name: str, *, gravity: ArrayLike | None = None, friction: bool = False,
        locked_joints: Mapping[str, float] | None = None,
    ) -> Robot:
        """Load a bundled arm by name (see ``Robot.examples()``); raises UnknownNameError for another name.

        Arms with a gripper come with its joints locked (the Panda's fingers open at 0.04 m): pass ``locked_joints``
        to choose others, e.g. ``{}`` for every joint of the URDF (a mimic joint, like the Panda's
        ``panda_finger_joint2``, must still be locked, else RobotLoadError)."""
        entry = bundled.lookup(name)
        locked = entry.locked if locked_joints is None else locked_joints
        robot = cls.from_urdf(entry.urdf, package_dirs=list(entry.package_dirs), gravity=gravity, name=name,
                              friction=friction, locked_joints=locked)
        if entry.srdf is not None:
            pin.loadRotorParameters(robot.model, str(entry.srdf), False)
        if entry.tool is not None and robot.model.existFrame(entry.tool):
            robot.tool_frame = entry.tool
        return robot

    @staticmethod
    def examples() -> list[str]:
        """Names accepted by ``from_example``."""
        return bundled.names()

    # ------------------------------------------------------------------ sizes and names
    @property
    def file(self) -> str | None:
        """The URDF or MJCF file the model was read from (None: URDF text, or a model built in code)."""
        return self.mjcf_path or self.urdf_path

    @property
    def nv(self) -> int:
        """Number of degrees of freedom."""
        return int(self.model.nv)

    @property
    def n_parameters(self) -> int:
        """Length of θ."""
        return self.layout.size

    @property
    def joint_names(self) -> list[str]:
        """The controlled joints' names, in the order of q."""
        return [str(n) for n in list(self.model.names)[1:]]

    @property
    def frame_names(self) -> list[str]:
        """Every frame's name (links, joints, fixed frames, an MJCF file's sites)."""
        return [str(f.name) for f in self.model.frames]

    @property
    def link_names(self) -> list[str]:
        """The names of the links (Pinocchio's BODY frames)."""
        return [str(f.name) for f in self.model.frames if f.type == pin.FrameType.BODY]

    @property
    def gravity(self) -> FloatArray:
        """Gravity vector [m/s²] in the base frame."""
        return np.array(self.model.gravity.linear, dtype=float)

    @property
    def tool_frame(self) -> str:
        """The frame payloads attach to by default: the arm's tool or flange frame (set: UnknownNameError if none)."""
        return self._tool_frame

    @tool_frame.setter
    def tool_frame(self, name: str) -> None:
        self.frame_index(name)
        self._tool_frame = str(name)

    @property
    def prismatic(self) -> NDArray[np.bool_]:
        """True for the joints that slide (units [m], [m/s], [N]) rather than turn ([rad], [rad/s], [N·m])."""
        joints = self.model.joints
        return np.array([urdf.is_prismatic(str(joints[j].shortname())) for j in range(1, self.model.njoints)])

    def joint_unit(self, index: int, quantity: str = "position") -> str:
        """The unit of a joint's ``quantity`` ("position", "velocity", "acceleration", "effort"): "rad" or "m", ..."""
        table = {"position": ("rad", "m"), "velocity": ("rad/s", "m/s"), "acceleration": ("rad/s²", "m/s²"),
                 "effort": ("N·m", "N")}
        return table[quantity][int(self.prismatic[index])]

    @property
    def effort_limit(self) -> FloatArray:
        """The model's effort limits [N·m or N] per joint (inf: none)."""
        return np.array(self.model.effortLimit, dtype=float)

    def parameter_names(self) -> list[str]:
        """One name per entry of θ, e.g. ``'upper_arm_link.m'`` or ``'elbow_joint.armature'``."""
        bodies = [self.body_name(j) for j in range(1, self.model.njoints)]
        names = [f"{b}.{p}" for b in bodies for p in BODY_PARAMETER_NAMES]
        joints = self.joint_names
        names += [f"{j}.armature" for j in joints]
        if self.friction:
            names += [f"{j}.viscous" for j in joints] + [f"{j}.coulomb" for j in joints]
        return names

    def body_name(self, joint: int) -> str:
        """The URDF link moved by joint ``joint`` (Pinocchio's index, 1 for the first joint)."""
        for frame in self.model.frames:
            if frame.type == pin.FrameType.BODY and frame.parentJoint == joint:
                return str(frame.name)
        return str(self.model.names[joint])

    # ------------------------------------------------------------------ parameters
    def parameters(self) -> FloatArray:
        """θ of the model as loaded: per body m [kg], m·c [kg·m] and I at the joint frame [kg·m²] (10 numbers), then
        an armature per joint [kg·m²], then with friction a viscous [N·m·s/rad] and a Coulomb [N·m] term per joint."""
        model, lay = self.model, self.layout
        theta = np.empty(lay.size)
        theta[lay.inertial] = np.concatenate(
            [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
        )
        theta[lay.armature] = model.armature
        if lay.viscous is not None and lay.coulomb is not None:
            theta[lay.viscous] = model.damping
            theta[lay.coulomb] = model.friction
        return theta

    def with_parameters(self, theta: ArrayLike) -> Robot:
        """A copy of this robot whose model carries the parameters θ; ShapeError or ConfigError for a bad θ."""
        theta = _checks.vector(theta, self.layout.size, "theta")
        return self.copy().assign_parameters(theta)

    def assign_parameters(self, theta: FloatArray) -> Robot:
        """Write θ into this robot's own model, in place, unchecked (hot path of a law's private copy)."""
        set_model_parameters(self.model, self.layout, theta)
        return self

    def copy(self, model: pin.Model | None = None) -> Robot:
        """An independent copy (its own Pinocchio model and data), optionally with another model."""
        robot = Robot(model if model is not None else self.model.copy(), name=self.name, friction=self.friction,
                      urdf_xml=self.urdf_xml, package_dirs=self.package_dirs, locked_joints=self.locked_joints,
                      mjcf_path=self.mjcf_path, urdf_path=self.urdf_path, check=False)
        robot.payloads = self.payloads
        robot.tool_frame = self.tool_frame
        return robot

    # ------------------------------------------------------------------ dynamics
    def regressor(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """W(q, q̇, q̈) [nv × n_parameters] with ``W @ θ == inverse_dynamics(q, q̇, q̈)``; q [rad], q̇ [rad/s], q̈ [rad/s²]
        ([m], [m/s], [m/s²] for a slide). Raises ShapeError (not nv entries), ConfigError (not finite)."""
        q, v, a = self._state(q, v, a, "a [rad/s²]")
        return self.regressor_into(self._W, q, v, a).copy()

    def regressor_into(self, out: FloatArray, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """Hot-path regressor: fills ``out`` (nv × n_parameters) without checking its inputs."""
        out[:, self.layout.inertial] = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)
        return self._diagonal_columns(out, a, v, v)

    def _diagonal_columns(self, out: FloatArray, a: FloatArray, v: FloatArray, v_sign: FloatArray) -> FloatArray:
        """The armature (a) and friction (v, sign v_sign) columns of a regressor, which are diagonal."""
        lay, diag = self.layout, self._diag
        out[diag, lay.armature.start + diag] = a
        if lay.viscous is not None and lay.coulomb is not None:
            out[diag, lay.viscous.start + diag], out[diag, lay.coulomb.start + diag] = v, np.sign(v_sign)
        return out

    def slotine_li_regressor(self, q: ArrayLike, v: ArrayLike, v_r: ArrayLike, a_r: ArrayLike) -> FloatArray:
        """Y(q, q̇, q̇_r, q̈_r) with ``Y @ θ == D(q) q̈_r + C(q, q̇) q̇_r + g(q)`` (+ F_v q̇_r + F_c sign q̇_r) [N·m].

        C is the Christoffel-consistent Coriolis matrix (Ḋ − 2C skew-symmetric); ``Y(q, v, v, a)`` equals ``regressor(q,
        v, a)``. Units and raises as ``regressor``."""
        n = self.nv
        q_, v_ = _checks.vector(q, n, "q"), _checks.vector(v, n, "v")
        vr, ar = _checks.vector(v_r, n, "v_r"), _checks.vector(a_r, n, "a_r")
        return self.slotine_li_regressor_into(np.zeros((n, self.layout.size)), q_, v_, vr, ar).copy()

    def slotine_li_regressor_into(
        self, out: FloatArray, q: FloatArray, v: FloatArray, v_r: FloatArray, a_r: FloatArray
    ) -> FloatArray:
        """Hot-path Slotine–Li regressor into ``out``, from three Pinocchio regressor calls, unchecked.

        c(v, w) = C(q, v) w is a symmetric bilinear form with c(x, x) = W(q, x, 0)θ − g(q), so by polarisation
        C(q, v) v_r = ¼[W(q, v + v_r, 0) − W(q, v − v_r, 0)]θ."""
        out[:, self.layout.inertial] = self.slotine_li_inertial_into(self._block, q, v, v_r, a_r)
        return self._diagonal_columns(out, a_r, v_r, v_r)

    def slotine_li_inertial_into(
        self, out: FloatArray, q: FloatArray, v: FloatArray, v_r: FloatArray, a_r: FloatArray
    ) -> FloatArray:
        """The inertial block of Y [nv × 10 n_bodies] into ``out`` (contiguous): the hot path of Slotine–Li.

        Pinocchio returns its regressor in one buffer that the next call overwrites: the first two are copied out."""
        model, data, zero, tmp = self.model, self.data, self._zero, self._tmp
        np.copyto(out, pin.computeJointTorqueRegressor(model, data, q, zero, a_r))  # D a_r + g
        np.copyto(tmp, pin.computeJointTorqueRegressor(model, data, q, v + v_r, zero))
        tmp -= pin.computeJointTorqueRegressor(model, data, q, v - v_r, zero)
        tmp *= 0.25  # ¼[W(q, v + v_r, 0) − W(q, v − v_r, 0)] = the C(q, v) v_r block
        out += tmp
        return out

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """τ = D(q) q̈ + C(q, q̇) q̇ + g(q) (+ friction when modelled) [N·m]; units and raises as ``regressor``."""
        q, v, a = self._state(q, v, a, "a [rad/s²]")
        tau = np.array(pin.rnea(self.model, self.data, q, v, a))
        if self.friction:
            tau += self.model.damping * v + self.model.friction * np.sign(v)
        return tau

    def forward_dynamics(self, q: ArrayLike, v: ArrayLike, tau: ArrayLike) -> FloatArray:
        """q̈ [rad/s²] at q [rad], q̇ [rad/s] under τ [N·m] (Pinocchio's ABA, our friction); raises as ``regressor``."""
        q, v, tau = self._state(q, v, tau, "tau [N·m]")
        return self.forward_dynamics_unchecked(q, v, tau)

    def forward_dynamics_unchecked(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """Hot-path forward dynamics without input checks."""
        if self.friction:
            tau = tau - self.model.damping * v - self.model.friction * np.sign(v)
        return np.asarray(pin.aba(self.model, self.data, q, v, tau))

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """D(q) [kg·m²] at q [rad], symmetric, armature included; ShapeError or ConfigError for a bad q."""
        return self.mass_matrix_unchecked(_checks.vector(q, self.nv, "q"))

    def mass_matrix_unchecked(self, q: FloatArray) -> FloatArray:
        """D(q) without input checks: CRBA's upper triangle mirrored."""
        upper: FloatArray = np.triu(pin.crba(self.model, self.data, q))
        full: FloatArray = upper + np.triu(upper, 1).T
        return full

    def _state(self, q: ArrayLike, v: ArrayLike, a: ArrayLike, what: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        n = self.nv
        return _checks.vector(q, n, "q [rad]"), _checks.vector(v, n, "v [rad/s]"), _checks.vector(a, n, what)

    # ------------------------------------------------------------------ modes
    def with_payload(
        self,
        mass: float,
        com: ArrayLike,
        inertia: ArrayLike | None = None,
        frame: str | None = None,
    ) -> Robot:
        """This arm carrying a rigid payload: ``mass`` [kg] ≥ 0, ``com`` [m] and ``inertia`` [kg·m², 3 principal values
        or 3×3 about the payload's centre of mass; default a point mass] in the axes of ``frame`` (default:
        ``tool_frame``). Raises UnknownNameError (no such frame), ConfigError (a negative mass, an inertia no body has,
        a frame fixed to the base), ShapeError."""
        mass = _checks.nonnegative(mass, "payload mass [kg]")
        com_v = _checks.vector(com, 3, "payload com [m]")
        rot = _checks.inertia_matrix(inertia, "payload inertia [kg·m²]")
        name = frame if frame is not None else self.tool_frame
        model = payloads.add_payload(self.model, self.frame_index(name), pin.Inertia(mass, com_v, rot))
        robot = self.copy(model)
        robot.payloads = (*self.payloads, Payload(name, mass, tuple(com_v.tolist()), tuple(rot.ravel().tolist())))
        return robot

    def with_link_inertia(self, link: str, mass: float, com: ArrayLike, inertia: ArrayLike) -> Robot:
        """This arm with the inertial parameters of one URDF link replaced: ``mass`` [kg] ≥ 0, ``com`` [m] in the link
        frame, ``inertia`` [kg·m², 3×3 about the centre of mass, link axes], as a URDF ``<inertial>`` with zero
        rotation. Raises UnknownNameError (no such link), ConfigError (as ``with_payload``), ShapeError."""
        if link not in self.link_names:
            raise UnknownNameError("link", link, self.link_names)
        mass = _checks.nonnegative(mass, f"mass of link {link!r} [kg]")
        com_v = _checks.vector(com, 3, f"com of link {link!r} [m]")
        rot = _checks.inertia_matrix(inertia, f"inertia of link {link!r} [kg·m²]")
        return self.copy(payloads.replace_link_inertia(self.model, link, pin.Inertia(mass, com_v, rot)))

    def frame_index(self, name: str) -> int:
        """Index of a frame; a link (BODY) frame wins where a joint and a link share the name; else UnknownNameError."""
        matches = [i for i, f in enumerate(self.model.frames) if f.name == name]
        if not matches:
            raise UnknownNameError("frame", name, self.frame_names)
        bodies = [i for i in matches if self.model.frames[i].type == pin.FrameType.BODY]
        return (bodies or matches)[0]

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, n_parameters={self.n_parameters})"

