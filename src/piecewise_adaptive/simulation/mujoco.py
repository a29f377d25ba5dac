"""A plant we did not write: MuJoCo, built from the robot's URDF or MJCF file, stepped by its own integrator.

Everything else in the library is tested against Pinocchio's ABA, the library the controller uses too.
Here the arm is MuJoCo's. From a URDF: the file without its meshes (MuJoCo cannot resolve ``package://`` paths and
does not need them for dynamics), bodies kept apart (``fusestatic="false"``) so that a payload can be put on its
own link, joint armature and damping as MuJoCo reads them from the URDF (both are 0 on the bundled arms). From an
MJCF file (``Robot.from_mjcf``, or ``mjcf=`` for a plant of its own): the file as MuJoCo reads it, with its
armature, damping, frictionloss, contacts, gravity and integrator, the robot's locked joints welded into their
bodies at their positions (with the equalities, tendons and actuators on them), sensors and keyframes dropped, and
every actuator made a torque motor within its own force ranges (τ reaches a joint through its first actuator,
through ``qfrc_applied`` where it has none). The controller drives it only through ``RealtimeController.step``, at
the control rate, with MuJoCo's timestep equal to the control period; a switch adds the mode's inertia to the
MuJoCo body of each joint (the tool frame's parent body for a payload at the tool).

Needs the optional extra: ``pip install 'piecewise_adaptive[mujoco]'``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError
from piecewise_adaptive.loop.realtime import RealtimeController
from piecewise_adaptive.model import mjcf_parts
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, SwitchTable
from piecewise_adaptive.result import Result
from piecewise_adaptive.simulation import torque_budget
from piecewise_adaptive.simulation.recording import Log, Progress, StateNames, check_state, run_info
from piecewise_adaptive.simulation.settings import HealthSettings, SimulationSettings
from piecewise_adaptive.simulation.step_check import check_step

if TYPE_CHECKING:
    from mujoco import MjModel, MjsActuator, MjSpec


def _mujoco() -> ModuleType:
    return mjcf_parts.import_mujoco("MuJoCo plant")  # an optional extra


class MujocoPlant:
    """The arm of ``robot`` (as loaded) as a MuJoCo model; ``set_mode`` gives it a mode's inertias.

    A mode differs from the arm by the inertia its payloads or link overrides add to each joint's body;
    that difference, in the joint's frame (a URDF link's frame is MuJoCo's body frame; an MJCF joint's anchor may
    sit off its body's origin), is added to MuJoCo's body of that joint. ``mjcf``: the file the plant is built
    from (default: the robot's own ``mjcf_path``, else its URDF); its joints must be the robot's, in order.
    """

    def __init__(self, robot: Robot, modes: Sequence[Mode], timestep: float, mjcf: str | Path | None = None) -> None:
        mujoco = _mujoco()
        source = mjcf if mjcf is not None else robot.mjcf_path
        if source is None and robot.urdf_xml is None:
            raise ConfigError("MuJoCo plant", robot.name, "a robot loaded from a URDF or an MJCF file (or mjcf=...)")
        self._mj = mujoco
        self.robot = robot
        #: the file MuJoCo's arm was built from (a URDF: the robot's own, its text if it has no file)
        self.source = str(Path(source).resolve()) if source is not None else (robot.urdf_path or
                                                                              f"URDF text of {robot.name!r}")
        if source is not None:
            self.model = mjcf_plant(mujoco, Path(source), robot.locked_joints)
        else:
            self.model = mujoco.MjModel.from_xml_string(_bare_urdf(str(robot.urdf_xml)))
        self.model.opt.timestep = timestep
        self.data = mujoco.MjData(self.model)
        self.modes = list(modes)
        joints = [self.model.joint(i).name for i in range(self.model.njnt)]
        if joints != robot.joint_names:
            raise ConfigError("MuJoCo plant joints", joints, f"the robot's joints in its order {robot.joint_names}")
        bodies = [self.model.body(i).name for i in range(self.model.nbody)]
        self._bodies = [bodies.index(robot.body_name(j)) for j in range(1, robot.model.njoints)]
        self._placements = [_body_placement(robot, j) for j in range(1, robot.model.njoints)]
        self._original = [self._inertia(b) for b in self._bodies]
        self._motor: NDArray[np.int64] = np.full(robot.nv, -1)  # per joint, the actuator τ goes through (-1: none)
        self._gear: FloatArray = np.ones(robot.nv)
        if source is not None:
            self._motor, self._gear = _motors(mujoco, self.model)
        self._direct = self._motor < 0
        self.mode: int | None = None

    @property
    def q(self) -> FloatArray:
        """Joint positions [rad or m] (a copy)."""
        return np.array(self.data.qpos)

    @property
    def v(self) -> FloatArray:
        """Joint velocities [rad/s or m/s] (a copy)."""
        return np.array(self.data.qvel)

    def reset(self, q: FloatArray, v: FloatArray) -> None:
        """Put the arm at q, q̇."""
        self.data.qpos[:], self.data.qvel[:] = q, v
        self._mj.mj_forward(self.model, self.data)

    def set_mode(self, mode: int) -> None:
        """Give MuJoCo's bodies the inertias of ``mode`` (the arm's plus what the mode adds to each link)."""
        loaded, variant = self.robot.model, self.modes[mode].robot.model
        for j, (body, original, placed) in enumerate(zip(self._bodies, self._original, self._placements,
                                                         strict=True), start=1):
            delta = variant.inertias[j].toDynamicParameters() - loaded.inertias[j].toDynamicParameters()
            total = pin.Inertia.FromDynamicParameters((original if placed is None else placed.act(original))
                                                      .toDynamicParameters() + delta)  # in the joint's frame
            self._write(body, total if placed is None else placed.actInv(total))
        q, v = self.q, self.v
        self._mj.mj_setConst(self.model, self.data)  # uses data as its workspace (qpos0): put the state back
        self.reset(q, v)
        self.mode = mode

    def step(self, tau: FloatArray) -> None:
        """One MuJoCo step of the control period with the joint torques τ [N·m] held."""
        if self._direct.all():
            self.data.qfrc_applied[:] = tau
        else:
            self.data.ctrl[self._motor[~self._direct]] = tau[~self._direct] / self._gear[~self._direct]
            self.data.qfrc_applied[:] = np.where(self._direct, tau, 0.0)
        self._mj.mj_step(self.model, self.data)

    def _inertia(self, body: int) -> pin.Inertia:
        m = self.model
        rotation = pin.Quaternion(*m.body_iquat[body]).toRotationMatrix()  # MuJoCo quaternions are (w, x, y, z)
        return pin.Inertia(float(m.body_mass[body]), np.array(m.body_ipos[body]),
                           rotation @ np.diag(m.body_inertia[body]) @ rotation.T)

    def _write(self, body: int, inertia: pin.Inertia) -> None:
        m = self.model
        moments, axes = np.linalg.eigh(inertia.inertia)
        if np.linalg.det(axes) < 0.0:
            axes[:, 0] *= -1.0
        quat = pin.Quaternion(axes)
        m.body_mass[body] = inertia.mass
        m.body_ipos[body] = inertia.lever
        m.body_inertia[body] = np.maximum(moments, 0.0)
        m.body_iquat[body] = [quat.w, quat.x, quat.y, quat.z]


def mjcf_plant(mujoco: ModuleType, path: Path, locked: Mapping[str, float]) -> MjModel:
    """MuJoCo's model of an MJCF file with the ``locked`` joints [rad or m] welded in place and every actuator a
    torque motor (see the module docstring)."""
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        compiled = spec.compile()
    except ValueError as error:
        raise ConfigError("MuJoCo plant file", str(path), f"an MJCF file MuJoCo compiles ({error})") from error
    tree = mjcf_parts.Tree(compiled)
    gone = {name for name in locked if name in tree.joints}
    couplings = mjcf_parts.couplings_of(mujoco, compiled, tree)
    tendons = {c.index for c in couplings if c.kind == "tendon" and c.joints & gone}
    trn = mujoco.mjtTrn
    doomed = [spec.tendons[t] for t in sorted(tendons)] + list(spec.sensors) + list(spec.keys)
    doomed += [spec.equalities[c.index] for c in couplings if c.kind == "equality" and c.joints & gone]
    for a, actuator in enumerate(list(spec.actuators)):
        kind, target = int(compiled.actuator_trntype[a]), int(compiled.actuator_trnid[a, 0])
        on_joint = kind in (trn.mjTRN_JOINT, trn.mjTRN_JOINTINPARENT) and tree.joints[target] in gone
        if on_joint or (kind == trn.mjTRN_TENDON and target in tendons):
            doomed.append(actuator)
        else:
            _as_motor(mujoco, actuator, compiled, a)
    for name in gone:
        _weld(mujoco, spec, compiled, name, locked[name])
    for element in doomed:
        spec.delete(element)
    return spec.compile()


def _as_motor(mujoco: ModuleType, actuator: MjsActuator, compiled: MjModel, a: int) -> None:
    """Actuator ``a`` made a torque motor, force = ctrl [N·m or N before its gear], within the bounds it had: its
    forcerange, and a motor's |gain| × ctrlrange (a servo's ctrlrange is a position or speed: dropped)."""
    motor = (int(compiled.actuator_gaintype[a]) == mujoco.mjtGain.mjGAIN_FIXED
             and int(compiled.actuator_biastype[a]) == mujoco.mjtBias.mjBIAS_NONE)
    limited = motor and bool(compiled.actuator_ctrllimited[a])
    span = np.sort(float(compiled.actuator_gainprm[a, 0]) * np.array(compiled.actuator_ctrlrange[a]))
    actuator.gaintype, actuator.biastype = mujoco.mjtGain.mjGAIN_FIXED, mujoco.mjtBias.mjBIAS_NONE
    actuator.dyntype, actuator.inheritrange = mujoco.mjtDyn.mjDYN_NONE, 0.0
    actuator.gainprm, actuator.biasprm = np.r_[1.0, np.zeros(9)], np.zeros(10)
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE if limited else mujoco.mjtLimited.mjLIMITED_FALSE
    if limited:
        actuator.ctrlrange = span


def _weld(mujoco: ModuleType, spec: MjSpec, compiled: MjModel, name: str, value: float) -> None:
    """Remove joint ``name`` from ``spec``, its body moved where the joint at ``value`` [rad or m] puts it."""
    j = compiled.joint(name).id
    body = int(compiled.jnt_bodyid[j])
    axis, anchor = np.array(compiled.jnt_axis[j]), np.array(compiled.jnt_pos[j])
    angle = value - float(compiled.qpos0[int(compiled.jnt_qposadr[j])])  # MuJoCo's body pose is at q = ref
    rotation = pin.Quaternion(*compiled.body_quat[body]).toRotationMatrix()
    position = np.array(compiled.body_pos[body])
    if int(compiled.jnt_type[j]) == mujoco.mjtJoint.mjJNT_HINGE:
        turn = pin.AngleAxis(angle, axis).matrix()
        position, rotation = position + rotation @ (anchor - turn @ anchor), rotation @ turn
    else:
        position = position + rotation @ (axis * angle)
    element = spec.body(compiled.body(body).name)
    quat = pin.Quaternion(rotation)
    element.pos, element.quat = position, [quat.w, quat.x, quat.y, quat.z]
    element.alt.type = mujoco.mjtOrientation.mjORIENTATION_QUAT
    spec.delete(spec.joint(name))


def _motors(mujoco: ModuleType, model: MjModel) -> tuple[NDArray[np.int64], FloatArray]:
    """Per joint, its first actuator acting on it alone (-1: none) and that actuator's gear."""
    motor, gear = np.full(model.njnt, -1), np.ones(model.njnt)
    for a in reversed(range(model.nu)):
        if int(model.actuator_trntype[a]) == mujoco.mjtTrn.mjTRN_JOINT and float(model.actuator_gear[a, 0]):
            j = int(model.actuator_trnid[a, 0])
            motor[j], gear[j] = a, float(model.actuator_gear[a, 0])
    return motor, gear


def _body_placement(robot: Robot, joint: int) -> pin.SE3 | None:
    """Where the body of ``joint`` (MuJoCo's body frame) sits in the joint's frame; None where it is the joint's
    frame (a URDF's links, an MJCF joint at its body's origin)."""
    for frame in robot.model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == joint:
            placed: pin.SE3 = frame.placement
            return None if np.array_equal(placed.homogeneous, np.eye(4)) else placed
    return None


def _bare_urdf(xml: str) -> str:
    """The URDF without visual and collision elements, bodies not fused (see the module docstring)."""
    root = ET.fromstring(xml)  # noqa: S314 (our own checked URDF)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for old in root.findall("mujoco"):
        root.remove(old)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false")
    return ET.tostring(root, encoding="unicode")


def simulate_on_mujoco(
    robot: Robot, modes: Sequence[Mode], schedule_modes: Sequence[str], switch_times: Sequence[float],
    controller: RealtimeController, q0: FloatArray, v0: FloatArray, duration: float, control_rate: float = 1000.0,
    *, log_every: int = 5,
    max_speed: float = 1e4, name: str = "mujoco", progress: bool = False, mjcf: str | Path | None = None,
    health: HealthSettings | None = None,
) -> Result:
    """The closed loop on MuJoCo's plant: at each sample the controller's ``step`` reads MuJoCo's q, q̇ and the
    active mode (``schedule_modes[k]`` from ``switch_times[k]`` on, the first at 0), MuJoCo steps once. The plant
    is built from ``mjcf`` if given, else from the robot's own file (see ``MujocoPlant``). Before the run, the
    step check (``step_check``: ConfigError where the rate cannot follow the law); during it, the controller's
    health monitor, started afresh with ``health`` (None: the controller's thresholds), its events in the record."""
    names = [m.name for m in modes]
    period = 1.0 / control_rate
    if controller.reference is None:
        raise ConfigError("simulate_on_mujoco", "a controller without a reference", "a scenario's controller")
    schedule = SwitchTable(list(zip(switch_times, schedule_modes, strict=True)))
    check_step(modes, schedule, controller.reference, controller.law, _settings(duration, period, log_every))
    controller.set_health(health)
    controller.health.before_run(torque_budget.of_schedule(modes, schedule.segments(duration), controller.reference,
                                                           duration, controller.limit), 3)
    plant = MujocoPlant(robot, modes, period, mjcf)
    plant.reset(q0, v0)
    samples = math.floor(duration * control_rate + 1e-9)
    law = controller.law
    n = robot.nv
    log = Log(samples // log_every + 2, n, law)
    state_names = StateNames(robot.joint_names, robot.parameter_names() if law.n_state else [])
    bar = Progress(samples, name, progress)
    switches = np.asarray(switch_times, dtype=float)
    saturated = 0
    for k in range(samples + 1):
        t = k * period
        mode = names.index(schedule_modes[int(np.searchsorted(switches, t + 1e-12, side="right")) - 1])
        if mode != plant.mode:
            plant.set_mode(mode)
        q, v = plant.q, plant.v
        tau = controller.step(t, q, v, mode)
        saturated += int(controller.saturated)
        if k % log_every == 0 or k == samples:
            log.record(t, np.concatenate([q, v, controller.estimate]), mode, tau, saturated)
            saturated = 0
        if k == samples:
            break
        plant.step(tau)
        x = np.concatenate([plant.q, plant.v, controller.estimate])
        check_state(x, n, t + period, names[mode], max_speed, state_names)
        bar.update(k + 1)
    bar.close()
    info = run_info(modes, law, _settings(duration, period, log_every), name, controller.health.events,
                    plant="mujoco", plant_file=plant.source)
    return log.result(names, robot.parameter_names(), np.array([m.robot.parameters() for m in modes]), info,
                      controller.reference)


def _settings(duration: float, period: float, log_every: int) -> SimulationSettings:
    return SimulationSettings(duration=duration, dt=period, log_every=log_every, control="sampled",
                              control_rate=1.0 / period)
