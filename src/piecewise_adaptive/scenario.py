"""Scenario: robot, modes, schedule, reference, controller and simulation settings, from TOML or Python.

``load_scenario`` reads a TOML file (format: ``scenario_format``, the site's scenario reference); ``Scenario.run``
simulates it; ``make_controller`` turns it into a ``RealtimeController`` for a robot's own loop.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive import _checks, scenario_format
from piecewise_adaptive._typing import FloatArray, MeasuredTorque
from piecewise_adaptive.controllers.base import Controller
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.factory import ControllerBuilder
from piecewise_adaptive.controllers.settings import CONTROL_RATE, ControllerSettings
from piecewise_adaptive.errors import ConfigError, PiecewiseAdaptiveError, ScenarioError, UnknownNameError
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.loop.realtime import RealtimeController
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, Schedule
from piecewise_adaptive.reference import Reference, check_configuration, check_limits
from piecewise_adaptive.result import Result
from piecewise_adaptive.simulation import SimulationSettings, simulate, simulate_sampled, torque_limits
from piecewise_adaptive.simulation.mujoco import simulate_on_mujoco  # MuJoCo itself is imported when a plant is built
from piecewise_adaptive.simulation.settings import HealthSettings

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs. ``run()`` builds a fresh controller and returns a Result.

    In Python, ``Scenario.from_dict`` takes the TOML keys as they are; the constructor takes objects, and checks them
    all (the controller is built once): ConfigError (no mode, repeated mode names, a mode's arm of another layout, a
    reference for another number of joints or beyond the joint limits, a bad gain), UnknownNameError (a mode the
    schedule names is not defined), ShapeError.
    """

    robot: Robot  #: the controller's model of the arm
    modes: Sequence[Mode]  #: the working modes: each one's name and true dynamics
    schedule: Schedule  #: which mode is active when
    reference: Reference  #: the desired motion q_d(t)
    controller: ControllerSettings  #: the law and its gains
    simulation: SimulationSettings  #: duration [s], step [s], loop and plant
    q0: FloatArray  #: the initial positions [rad] ([m] for a slide)
    v0: FloatArray  #: the initial velocities [rad/s] ([m/s] for a slide)
    name: str = "scenario"  #: the run's name (a TOML file's stem)
    description: str = ""  #: free text

    def __post_init__(self) -> None:
        names = [m.name for m in self.modes]
        if not names:
            raise ConfigError("modes", [], "at least one mode")
        if len(set(names)) != len(names):
            raise ConfigError("mode names", names, "distinct names")
        for m in self.modes:
            if m.robot.n_parameters != self.robot.n_parameters or m.robot.nv != self.robot.nv:
                raise ConfigError(f"mode {m.name!r}", m.robot, f"a variant of {self.robot}")
        self.schedule.check_modes(names)
        if self.reference.n != self.robot.nv:
            raise ConfigError("reference", f"{self.reference.n} joints", f"{self.robot.nv} joints")
        check_limits(self.reference, self.robot, self.simulation.duration)
        object.__setattr__(self, "q0", _checks.vector(self.q0, self.robot.nv, "initial q [rad]"))
        object.__setattr__(self, "v0", _checks.vector(self.v0, self.robot.nv, "initial v [rad/s]"))
        check_configuration(self.q0, self.robot, "initial q")
        self.build_controller()  # every gain checked now, before any run

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | Path = ".") -> Scenario:
        """Build from the nested dict a TOML file gives (the TOML keys; paths relative to ``base_dir``).

        Raises ScenarioError (an unknown or missing key, a value of the wrong type), the value errors of the
        constructor and of the objects it builds (ConfigError, UnknownNameError, ShapeError), RobotLoadError."""
        return cls(**scenario_format.parse(data, Path(base_dir)))

    @property
    def mode_names(self) -> list[str]:
        """The modes' names, in order."""
        return [m.name for m in self.modes]

    @property
    def controller_modes(self) -> list[str]:
        """The modes of this scenario's controller, and of its bank: the declared ones, then the slots detection may
        create (``auto-1``, ...); a mode with ``declared = false`` is the plant's only."""
        return self.builder.mode_names

    @cached_property
    def builder(self) -> ControllerBuilder:
        """Builds this scenario's law: per-mode gains, Γ, modifications (see ControllerBuilder), for the sampled loop's
        ``control_rate`` (a continuous run: the 1 kHz of a real arm's loop)."""
        first = self.schedule.segments(self.simulation.duration)[0].mode
        sim = self.simulation
        rate = sim.control_rate if sim.control == "sampled" else CONTROL_RATE
        return ControllerBuilder(self.controller, self.robot, self.modes, first_mode=first, q0=self.q0,
                                 control_rate=rate)

    def replace(
        self,
        *,
        duration: float | None = None,
        dt: float | None = None,
        controller: ControllerSettings | None = None,
        name: str | None = None,
    ) -> Scenario:
        """A copy with the duration [s], step [s], controller settings or name replaced (checked again: ConfigError)."""
        sim = dataclasses.replace(
            self.simulation,
            duration=self.simulation.duration if duration is None else duration,
            dt=self.simulation.dt if dt is None else dt,
        )
        return dataclasses.replace(
            self, simulation=sim, controller=controller or self.controller, name=name or self.name
        )

    def build_controller(self, bank: ModeBank | None = None) -> Controller:
        """The controller this scenario describes (a fresh bank unless one is given). BankFileError for a bank of
        another robot, parameter layout, mode list or number of slots; ConfigError for one outside the bounds."""
        return self.builder.build(bank)

    def run(
        self, progress: bool = False, bank: ModeBank | None = None, controller: Controller | None = None
    ) -> Result:
        """Simulate the scenario. ``bank`` (optional) is used and updated in place; or pass a built controller.
        With ``[simulation] plant = "mujoco"`` the plant is MuJoCo's. Raises a SimulationError when the run has to stop
        (SingularInertiaError, DivergenceError, InconsistentEstimateError, HealthError), BankFileError as
        ``build_controller``, ConfigError (a step or control period too coarse for the gains, MuJoCo's plant with
        detection or an undeclared mode)."""
        if controller is None:
            controller = self.build_controller(bank)
        if self.simulation.plant == "mujoco":
            return self._run_on_mujoco(controller, progress)
        run = simulate_sampled if self.simulation.control == "sampled" else simulate
        return run(
            self.modes, self.schedule, self.reference, controller, self.q0, self.v0, self.simulation,
            progress=progress, name=self.name,
        )

    def _run_on_mujoco(self, controller: Controller, progress: bool) -> Result:
        """The sampled loop on MuJoCo's arm, through the RealtimeController a robot's own loop would use."""
        hidden = [m.name for m in self.modes if not m.declared]
        if hidden or getattr(controller, "detector", None) is not None:
            what = f"modes {hidden} the controller is not told of" if hidden else "detection"
            raise ConfigError("[simulation] plant", "mujoco", f"a told bank: MuJoCo's loop tells the controller each "
                                                               f"mode, so {what} cannot run on it yet")
        sim = self.simulation
        segments = self.schedule.segments(sim.duration)
        loop = RealtimeController(controller, self.reference, self.mode_names,  # MuJoCo's state is the truth here
                                  torque_limit=torque_limits(self.robot, sim.torque_limit), health=sim.health,
                                  max_speed=np.inf, range_slack=np.inf)
        return simulate_on_mujoco(self.robot, self.modes, [s.mode for s in segments], [s.start for s in segments],
                                  loop, self.q0, self.v0, sim.duration, sim.control_rate, log_every=sim.log_every,
                                  max_speed=sim.max_speed, name=self.name, progress=progress, mjcf=sim.plant_file,
                                  health=sim.health)


def make_controller(
    scenario: Scenario | str | Path | None = None,
    bank: ModeBank | None = None,
    *,
    robot: Robot | None = None,
    modes: Sequence[Mode] | Mapping[str, Robot] | None = None,
    settings: ControllerSettings | None = None,
    reference: Reference | None = None,
    q0: ArrayLike | None = None,
    torque_limit: str | ArrayLike | None = None,
    measured_torque: MeasuredTorque = "sampled",
    max_speed: ArrayLike | None = None,
    detection: Detection | None = None,
    health: HealthSettings | None = None,
) -> RealtimeController:
    """A law for your own loop: ``tau = ctrl.step(t, q, v, mode, q_des=..., v_des=..., a_des=...)``.

    Either from a scenario (a Scenario, a TOML path or a bundled name: its law, reference and torque
    limits), or from ``robot`` and ``modes`` (Mode objects, or a mapping mode name -> the arm in that
    mode, e.g. ``{"empty": arm, "part": arm.with_payload(1.5, [0, 0, 0.05])}``) with ``settings``
    (default: ``ControllerSettings()``, the mode bank of computed torque) and optionally a ``reference``
    (without one, every ``step`` is given the desired state). ``q0`` [rad] is where K_D's bandwidth is set
    (default: where the reference starts, else q = 0); ``torque_limit``: "urdf" (effort limits), "none",
    or [N·m] per joint (default: the scenario's ``[simulation] torque_limit``, else "urdf"); ``measured_torque``:
    what ``step``'s ``tau_meas`` is ("sampled" by a sensor at t, or "held" over the last period: RealtimeController);
    ``max_speed`` [rad/s or m/s]: a measured speed beyond it is refused (default: ten times the velocity limits);
    ``detection``: the modes detected, not told (``Detection(enabled=True, ...)``: then ``step(..., mode=None)``),
    as ``settings.detection`` or a scenario's ``[detection]``; ``health``: the health monitor's thresholds (default:
    the scenario's ``[simulation.health]``, else ``HealthSettings()``; with ``on_failure="stop"`` a limit below a
    reference pose's gravity torque raises HealthError here).

    Raises ConfigError (a scenario and ``robot``/``modes``/... together, neither, no mode, a mode's arm of another
    size, ``detection`` and a different ``settings.detection``, a reference for another number of joints, a bad
    limit or gain), UnknownNameError and ScenarioError (as ``load_scenario``), BankFileError
    (a bank of another robot or mode list), HealthError (above).
    """
    if scenario is not None:
        given = [name for name, value in (("robot", robot), ("modes", modes), ("settings", settings),
                                          ("reference", reference), ("q0", q0), ("detection", detection))
                 if value is not None]
        if given:
            raise ConfigError("make_controller", f"a scenario and {'/'.join(given)}",
                              "one or the other (a scenario brings its own; torque_limit may override its limits)")
        scenario = load_scenario(scenario) if isinstance(scenario, (str, Path)) else scenario
        limits = torque_limits(scenario.robot, scenario.simulation.torque_limit if torque_limit is None else
                               torque_limit)
        law = scenario.build_controller(bank)
        declared = [m.name for m in scenario.modes if m.declared]  # the loop adds the slots detection may create
        return RealtimeController(law, scenario.reference, declared, torque_limit=limits,
                                  health=health or scenario.simulation.health, measured_torque=measured_torque,
                                  max_speed=max_speed)
    if robot is None or modes is None:
        raise ConfigError("make_controller", "neither a scenario nor robot and modes",
                          "a scenario, or robot= and modes=")
    mode_list = [Mode(str(k), v) for k, v in modes.items()] if isinstance(modes, Mapping) else list(modes)
    if not mode_list:
        raise ConfigError("modes", [], "at least one mode")
    for mode in mode_list:  # (a mode given another arm failed deep inside NumPy, naming no mode)
        arm = mode.robot if isinstance(mode, Mode) else None
        if not isinstance(arm, Robot) or (arm.nv, arm.n_parameters) != (robot.nv, robot.n_parameters):
            got = f"{arm.nv} joints, {arm.n_parameters} parameters" if isinstance(arm, Robot) else arm
            raise ConfigError(f"mode {getattr(mode, 'name', mode)!r}'s arm", got,
                              f"robot's {robot.nv} joints and {robot.n_parameters} parameters ({robot.name}), "
                              "with a payload or other parameters (Robot.with_payload)")
    if reference is not None and reference.n != robot.nv:
        raise ConfigError("reference", f"{reference.n} joints", f"{robot.nv} joints")
    start: FloatArray | None = None  # q = 0
    if q0 is not None:
        start = _checks.vector(q0, robot.nv, "q0 [rad]")
    elif reference is not None:  # where the reference starts
        start = np.asarray(reference.evaluate(0.0)[0], dtype=float)
    chosen = settings or ControllerSettings()
    if detection is not None:
        if not isinstance(detection, Detection):
            raise ConfigError("detection", detection, "a Detection (pa.Detection(enabled=True, ...))")
        if chosen.detection != Detection() and chosen.detection != detection:  # (the argument won, silently)
            raise ConfigError("make_controller", "detection= and settings.detection, different",
                              "one of them (or the same Detection in both)")
        chosen = dataclasses.replace(chosen, detection=detection)
    builder = ControllerBuilder(chosen, robot, mode_list, q0=start)
    return RealtimeController(builder.build(bank), reference, [m.name for m in mode_list if m.declared], n=robot.nv,
                              torque_limit=torque_limits(robot, "urdf" if torque_limit is None else torque_limit),
                              measured_torque=measured_torque, max_speed=max_speed, health=health)


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file, or a bundled scenario by name (see ``bundled_scenarios()``).

    Raises UnknownNameError (neither a file nor a bundled name), ScenarioError (not TOML, or a bad key), and the
    errors of ``Scenario.from_dict``, each with a note naming the file."""
    p = Path(path)
    if not p.is_file() and (SCENARIO_DIR / f"{path}.toml").is_file():
        p = SCENARIO_DIR / f"{path}.toml"
    if not p.is_file():
        raise UnknownNameError("scenario file", str(path), [str(x) for x in bundled_scenarios()])
    try:
        data = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(str(p), f"not valid TOML: {error}") from error
    data.setdefault("name", p.stem)
    try:
        return Scenario.from_dict(data, p.parent)
    except PiecewiseAdaptiveError as error:
        error.add_note(f"in scenario file {p}")
        raise


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(f.stem for f in SCENARIO_DIR.glob("*.toml"))
