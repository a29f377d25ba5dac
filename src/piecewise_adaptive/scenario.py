"""Scenario: robot, modes, schedule, reference, controller and simulation settings, from TOML or Python.

Every key is checked before any work starts; an unknown key or a bad value raises ScenarioError or
one of our value errors, naming the key, the value and what is valid. The format is in the README.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from piecewise_adaptive import _checks
from piecewise_adaptive.controllers import (
    Adaptation,
    AdaptiveComputedTorque,
    Controller,
    ModeGains,
    NominalComputedTorque,
    PassivityGains,
    PassivityNominal,
    SlotineLi,
)
from piecewise_adaptive.controllers.bank_law import CONSISTENCY, SIGMA_TARGETS
from piecewise_adaptive.errors import (
    BankFileError,
    ConfigError,
    PiecewiseAdaptiveError,
    ScenarioError,
    UnknownNameError,
)
from piecewise_adaptive.estimators import ModeBank
from piecewise_adaptive.modes import Mode, PeriodicSchedule, Schedule, SwitchTable
from piecewise_adaptive.reference import Reference, Sinusoid
from piecewise_adaptive.result import Result
from piecewise_adaptive.robot import Robot
from piecewise_adaptive.sampled import simulate_sampled
from piecewise_adaptive.simulate import SimulationSettings, simulate

FloatArray = NDArray[np.float64]
_T = TypeVar("_T")

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
FREEZE_GROUPS = ("armature", "friction")
GAMMA_CONVENTIONS = ("multiply", "inverse")
ESTIMATE_SOURCES = ("true", "robot")


@dataclass(frozen=True)
class ModeSettings:
    """Per-mode controller settings; None means the controller-wide value."""

    k0: Any = None
    k1: Any = None
    gamma: Any = None
    lam: Any = None
    kd: Any = None


@dataclass(frozen=True)
class ControllerSettings:
    """Which law and its gains. ``gamma`` multiplies in θ̂̇ = −Γ(D̂⁻¹W)ᵀBᵀPe (or divides, see convention).

    K0, K1 and Q are the computed-torque laws' gains, Λ (``lam``) and K_D (``kd``) the Slotine–Li ones.
    """

    kind: str = "mode_bank"
    k0: Any = 100.0
    k1: Any = 20.0
    q_weight: Any = 1.0
    lam: Any = 10.0
    kd: Any = 10.0
    gamma: Any = 1.0
    gamma_convention: str = "multiply"
    freeze: tuple[str, ...] = ()
    estimate_source: str = "true"
    estimate_scale: float = 0.8
    modes: Mapping[str, ModeSettings] = field(default_factory=dict)
    consistency: str = "logdet"
    gamma_scale: float = 1.0
    gamma_floor: float = 0.1
    sigma: float = 0.0
    sigma_target: str = "entry"
    dead_zone: float = 0.0
    bounds: Mapping[str, Sequence[float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise UnknownNameError("controller kind", self.kind, CONTROLLER_KINDS)
        if self.gamma_convention not in GAMMA_CONVENTIONS:
            raise UnknownNameError("gamma_convention", self.gamma_convention, GAMMA_CONVENTIONS)
        if self.estimate_source not in ESTIMATE_SOURCES:
            raise UnknownNameError("initial_estimate source", self.estimate_source, ESTIMATE_SOURCES)
        _checks.scalar(self.estimate_scale, "initial_estimate scale")
        if self.consistency not in CONSISTENCY:
            raise UnknownNameError("consistency", self.consistency, CONSISTENCY)
        if self.sigma_target not in SIGMA_TARGETS:
            raise UnknownNameError("sigma_target", self.sigma_target, SIGMA_TARGETS)
        _checks.positive(self.gamma_scale, "gamma_scale")
        _checks.nonnegative(self.gamma_floor, "gamma_floor")
        _checks.nonnegative(self.sigma, "sigma [1/s]")
        _checks.nonnegative(self.dead_zone, "dead_zone [rad]")


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs. ``run()`` builds a fresh controller and returns a Result."""

    robot: Robot
    modes: Sequence[Mode]
    schedule: Schedule
    reference: Reference
    controller: ControllerSettings
    simulation: SimulationSettings
    q0: FloatArray
    v0: FloatArray
    name: str = "scenario"
    description: str = ""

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
        for key in self.controller.modes:
            if key not in names:
                raise UnknownNameError("mode in [controller.modes]", key, names)
        if self.reference.n != self.robot.nv:
            raise ConfigError("reference", f"{self.reference.n} joints", f"{self.robot.nv} joints")
        object.__setattr__(self, "q0", _checks.vector(self.q0, self.robot.nv, "initial q [rad]"))
        object.__setattr__(self, "v0", _checks.vector(self.v0, self.robot.nv, "initial v [rad/s]"))
        self.build_controller()  # every gain checked now, before any run

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | Path = ".") -> Scenario:
        """Build from the nested dict a TOML file gives (paths relative to ``base_dir``)."""
        return _parse(data, Path(base_dir))

    @property
    def mode_names(self) -> list[str]:
        return [m.name for m in self.modes]

    def replace(
        self,
        *,
        duration: float | None = None,
        dt: float | None = None,
        controller: ControllerSettings | None = None,
        name: str | None = None,
    ) -> Scenario:
        """A copy with the duration [s], step [s], controller settings or name replaced."""
        sim = dataclasses.replace(
            self.simulation,
            duration=self.simulation.duration if duration is None else duration,
            dt=self.simulation.dt if dt is None else dt,
        )
        return dataclasses.replace(
            self, simulation=sim, controller=controller or self.controller, name=name or self.name
        )

    def build_controller(self, bank: ModeBank | None = None) -> Controller:
        """The controller this scenario describes (a fresh bank unless one is given)."""
        return CONTROLLER_KINDS[self.controller.kind](self, bank)

    def run(
        self, progress: bool = False, bank: ModeBank | None = None, controller: Controller | None = None
    ) -> Result:
        """Simulate the scenario. ``bank`` (optional) is used and updated in place; or pass a built controller."""
        if controller is None:
            controller = self.build_controller(bank)
        if self.simulation.control == "sampled":
            return simulate_sampled(
                self.modes, self.schedule, self.reference, controller, self.q0, self.v0, self.simulation,
                progress=progress, name=self.name,
            )
        return simulate(
            self.modes, self.schedule, self.reference, controller, self.q0, self.v0, self.simulation,
            progress=progress, name=self.name,
        )

    # ------------------------------------------------------------------ controller construction
    def mode_gains(self) -> list[ModeGains]:
        """K0, K1 and P of every mode (computed torque)."""
        c, n = self.controller, self.robot.nv
        return self._per_mode(
            lambda ms: ModeGains.make(c.k0 if ms.k0 is None else ms.k0, c.k1 if ms.k1 is None else ms.k1, c.q_weight, n)
        )

    def passivity_gains(self) -> list[PassivityGains]:
        """Λ and K_D of every mode (Slotine–Li)."""
        c, n = self.controller, self.robot.nv
        return self._per_mode(
            lambda ms: PassivityGains.make(c.lam if ms.lam is None else ms.lam, c.kd if ms.kd is None else ms.kd, n)
        )

    def _per_mode(self, make: Callable[[ModeSettings], _T]) -> list[_T]:
        """``make`` applied to each mode's settings; a bad value's error names the mode."""
        out = []
        for m in self.modes:
            try:
                out.append(make(self.controller.modes.get(m.name, ModeSettings())))
            except ConfigError as error:
                error.add_note(f"in the gains of mode {m.name!r}")
                raise
        return out

    def initial_estimate(self, mode: Mode) -> FloatArray:
        source = mode.robot if self.controller.estimate_source == "true" else self.robot
        return self.controller.estimate_scale * source.parameters()

    def gamma_matrix(self, slot_modes: Sequence[Mode]) -> FloatArray:
        """Per-slot diagonal gains [n_slots × n_parameters] with the convention and frozen entries applied.

        ``gamma = "relative"``: Γ_k = gamma_scale · max(|θ̂_k(0)|, gamma_floor · max_group |θ̂(0)|)², the
        group being the parameter's kind (masses, first moments, inertias, armatures, frictions).
        """
        c, p = self.controller, self.robot.n_parameters
        rows = []
        for m in slot_modes:
            ms = c.modes.get(m.name, ModeSettings())
            value = c.gamma if ms.gamma is None else ms.gamma
            if isinstance(value, str):
                if value != "relative":
                    raise UnknownNameError(f"gamma of mode {m.name!r}", value, ["relative", "a number", "a vector"])
                if c.gamma_convention != "multiply":
                    raise ConfigError("gamma_convention", c.gamma_convention, "'multiply' with gamma = 'relative'")
                rows.append(self._relative_gamma(m))
                continue
            g = _checks.array(value, f"gamma of mode {m.name!r}")
            g = np.full(p, float(g)) if g.ndim == 0 else _checks.vector(g, p, f"gamma of mode {m.name!r}")
            if np.any(g <= 0.0):
                raise ConfigError(f"gamma of mode {m.name!r}", value, "positive entries (use freeze to fix one)")
            rows.append(1.0 / g if c.gamma_convention == "inverse" else g)
        gam = np.array(rows)
        gam[:, self.frozen_mask()] = 0.0
        return gam

    def _relative_gamma(self, mode: Mode) -> FloatArray:
        c = self.controller
        theta = np.abs(self.initial_estimate(mode))
        floor = np.empty_like(theta)
        for idx in self._groups():
            floor[idx] = c.gamma_floor * theta[idx].max()
        scale = np.maximum(theta, floor)
        scale[scale == 0.0] = 1.0  # a group that is zero everywhere (e.g. no armature): unit scale
        out: FloatArray = _checks.positive(c.gamma_scale, "gamma_scale") * scale**2
        return out

    def _groups(self) -> list[NDArray[np.intp]]:
        lay = self.robot.layout
        body = np.arange(lay.inertial.stop).reshape(-1, 10)
        groups = [body[:, 0].ravel(), body[:, 1:4].ravel(), body[:, 4:].ravel(), np.arange(lay.armature.start,
                  lay.armature.stop)]
        if lay.viscous is not None and lay.coulomb is not None:
            groups += [np.arange(lay.viscous.start, lay.viscous.stop), np.arange(lay.coulomb.start, lay.coulomb.stop)]
        return groups

    def adaptation(self, slot_modes: Sequence[Mode]) -> Adaptation:
        """The modifications of the adaptive law (consistency, leakage, dead zone, bounds) for these slots."""
        c = self.controller
        body_gain = None
        if c.consistency == "logdet":
            names = self.robot.parameter_names()
            if any(names.index(f) < self.robot.layout.inertial.stop for f in c.freeze if f in names):
                raise ConfigError("freeze", list(c.freeze), "no inertial parameter with consistency = 'logdet'")
            rows = []
            for m in slot_modes:
                ms = c.modes.get(m.name, ModeSettings())
                value = c.gamma if ms.gamma is None else ms.gamma
                if isinstance(value, str):
                    rows.append(float(c.gamma_scale))
                    continue
                g = _checks.array(value, f"gamma of mode {m.name!r}")
                if g.ndim != 0:
                    raise ConfigError(f"gamma of mode {m.name!r}", value,
                                      "a number or 'relative' with consistency = 'logdet' (its metric sets the scales)")
                rows.append(1.0 / float(g) if c.gamma_convention == "inverse" else float(g))
            body_gain = np.repeat(np.array(rows)[:, None], self.robot.model.njoints - 1, axis=1)
        lower = upper = None
        if c.bounds:
            names = self.robot.parameter_names()
            lower = np.full(self.robot.n_parameters, -np.inf)
            upper = np.full(self.robot.n_parameters, np.inf)
            for name, pair in c.bounds.items():
                if name not in names:
                    raise UnknownNameError("bounds entry", name, names)
                lo, hi = (_checks.scalar(x, f"bounds of {name!r}") for x in pair)
                if lo > hi:
                    raise ConfigError(f"bounds of {name!r}", list(pair), "[lower, upper] with lower <= upper")
                lower[names.index(name)], upper[names.index(name)] = lo, hi
        return Adaptation(
            consistency=c.consistency, body_gain=body_gain, sigma=c.sigma, sigma_target=c.sigma_target,
            dead_zone=c.dead_zone, lower=lower, upper=upper,
        )

    def frozen_mask(self) -> NDArray[np.bool_]:
        lay, names = self.robot.layout, self.robot.parameter_names()
        mask = np.zeros(self.robot.n_parameters, dtype=bool)
        for item in self.controller.freeze:
            if item == "armature":
                mask[lay.armature] = True
            elif item == "friction":
                if lay.viscous is None or lay.coulomb is None:
                    raise ConfigError("freeze", item, "'friction' only for a robot with friction = true")
                mask[lay.viscous] = True
                mask[lay.coulomb] = True
            elif item in names:
                mask[names.index(item)] = True
            else:
                raise UnknownNameError("freeze entry", item, [*FREEZE_GROUPS, *names])
        return mask


def _nominal(s: Scenario, bank: ModeBank | None) -> Controller:
    return NominalComputedTorque([m.robot for m in s.modes], s.mode_gains())


def _passivity_nominal(s: Scenario, bank: ModeBank | None) -> Controller:
    return PassivityNominal([m.robot for m in s.modes], s.passivity_gains())


_Bank = tuple[ModeBank, FloatArray, Adaptation]


def _single_bank(s: Scenario, bank: ModeBank | None) -> _Bank:
    """The shared-estimate bank (initial estimate from the first active mode), its gains and modifications."""
    first = s.modes[s.mode_names.index(s.schedule.segments(s.simulation.duration)[0].mode)]
    if bank is None:
        bank = ModeBank.single(s.mode_names, s.initial_estimate(first), robot=s.robot)
    _check_bank(bank, s, 1)
    return bank, s.gamma_matrix([first]), s.adaptation([first])


def _per_mode_bank(s: Scenario, bank: ModeBank | None) -> _Bank:
    """One slot per mode, the per-mode gains and the modifications."""
    if bank is None:
        bank = ModeBank.per_mode({m.name: s.initial_estimate(m) for m in s.modes}, robot=s.robot)
    _check_bank(bank, s, len(s.modes))
    return bank, s.gamma_matrix(list(s.modes)), s.adaptation(list(s.modes))


def _adaptive(s: Scenario, bank: ModeBank | None) -> Controller:
    b, gamma, ad = _single_bank(s, bank)
    return AdaptiveComputedTorque(s.robot, b, s.mode_gains(), gamma, kind="adaptive", adaptation=ad)


def _mode_bank(s: Scenario, bank: ModeBank | None) -> Controller:
    b, gamma, ad = _per_mode_bank(s, bank)
    return AdaptiveComputedTorque(s.robot, b, s.mode_gains(), gamma, kind="mode_bank", adaptation=ad)


def _slotine_li(s: Scenario, bank: ModeBank | None) -> Controller:
    b, gamma, ad = _single_bank(s, bank)
    return SlotineLi(s.robot, b, s.passivity_gains(), gamma, kind="slotine_li", adaptation=ad)


def _slotine_li_bank(s: Scenario, bank: ModeBank | None) -> Controller:
    b, gamma, ad = _per_mode_bank(s, bank)
    return SlotineLi(s.robot, b, s.passivity_gains(), gamma, kind="slotine_li_bank", adaptation=ad)


def _check_bank(bank: ModeBank, s: Scenario, slots: int) -> None:
    bank.check_compatible(s.robot, s.mode_names)
    if bank.n_slots != slots:
        raise BankFileError(
            f"the bank has {bank.n_slots} slot(s); controller kind {s.controller.kind!r} needs {slots}"
        )


CONTROLLER_KINDS: dict[str, Callable[[Scenario, ModeBank | None], Controller]] = {
    "adaptive": _adaptive,
    "mode_bank": _mode_bank,
    "nominal": _nominal,
    "passivity_nominal": _passivity_nominal,
    "slotine_li": _slotine_li,
    "slotine_li_bank": _slotine_li_bank,
}


# ---------------------------------------------------------------------- TOML / dict parsing
def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file, or a bundled scenario by name (see ``bundled_scenarios()``)."""
    p = Path(path)
    if not p.is_file() and (SCENARIO_DIR / f"{path}.toml").is_file():
        p = SCENARIO_DIR / f"{path}.toml"
    if not p.is_file():
        raise UnknownNameError("scenario file", str(path), [str(x) for x in bundled_scenarios()])
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(str(p), f"not valid TOML: {error}") from error
    data.setdefault("name", p.stem)
    try:
        return _parse(data, p.parent)
    except PiecewiseAdaptiveError as error:
        error.add_note(f"in scenario file {p}")
        raise


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(f.stem for f in SCENARIO_DIR.glob("*.toml"))


_TOP = ("name", "description", "robot", "modes", "schedule", "reference", "initial", "controller", "simulation")
_ROBOT = ("example", "urdf", "package_dirs", "gravity", "friction")
_MODE = ("name", "links", "payloads")
_LINK = ("link", "mass", "com", "inertia")
_PAYLOAD = ("mass", "com", "inertia", "frame")
_SCHEDULE = ("kind", "sequence", "period", "switches")
_REFERENCE = ("kind", "amplitude", "frequency", "phase", "offset")
_INITIAL = ("q", "v")
_CONTROLLER = (
    "kind", "K0", "K1", "Q", "Lambda", "KD", "gamma", "gamma_convention", "gamma_scale", "gamma_floor", "freeze",
    "initial_estimate", "modes", "consistency", "sigma", "sigma_target", "dead_zone", "bounds",
)
_MODE_GAINS = ("K0", "K1", "Lambda", "KD", "gamma")
_ESTIMATE = ("source", "scale")
_SIMULATION = (
    "dt", "duration", "log_every", "max_speed", "viscous", "coulomb", "acceleration_noise", "seed", "control",
    "control_rate", "acceleration", "position_noise", "velocity_noise", "delay", "torque_limit",
)


def _table(data: object, where: str, keys: Sequence[str], required: Sequence[str] = ()) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise ScenarioError(where, f"expected a table, got {data!r}")
    for k in data:
        if k not in keys:
            raise ScenarioError(where, f"unknown key {k!r}; valid keys: {', '.join(keys)}")
    for k in required:
        if k not in data:
            raise ScenarioError(where, f"missing key {k!r}")
    return data


def _parse(data: Mapping[str, Any], base: Path) -> Scenario:
    top = _table(data, "top level", _TOP, ("robot", "modes", "schedule", "reference", "simulation"))
    robot = _parse_robot(top["robot"], base)
    modes = _parse_modes(top["modes"], robot)
    schedule = _parse_schedule(top["schedule"])
    reference = _parse_reference(top["reference"], robot.nv)
    sim = _table(top["simulation"], "[simulation]", _SIMULATION, ("dt", "duration"))
    settings = SimulationSettings(
        dt=_checks.positive(sim["dt"], "simulation dt [s]"),
        duration=_checks.positive(sim["duration"], "simulation duration [s]"),
        log_every=sim.get("log_every", 1),
        max_speed=sim.get("max_speed", 1e4),
        viscous=_number_or_tuple(sim.get("viscous", 0.0)),
        coulomb=_number_or_tuple(sim.get("coulomb", 0.0)),
        acceleration_noise=sim.get("acceleration_noise", 0.0),
        seed=sim.get("seed", 0),
        control=str(sim.get("control", "continuous")),
        control_rate=sim.get("control_rate", 1000.0),
        acceleration=str(sim.get("acceleration", "exact")),
        position_noise=sim.get("position_noise", 0.0),
        velocity_noise=sim.get("velocity_noise", 0.0),
        delay=sim.get("delay", 0),
        torque_limit=_number_or_tuple(sim["torque_limit"]) if not isinstance(sim.get("torque_limit", "urdf"), str)
        else str(sim.get("torque_limit", "urdf")),
    )
    q0, v0 = _parse_initial(top.get("initial", {}), reference)
    controller = _parse_controller(top.get("controller", {}))
    return Scenario(
        robot=robot, modes=modes, schedule=schedule, reference=reference, controller=controller,
        simulation=settings, q0=q0, v0=v0, name=str(top.get("name", "scenario")),
        description=str(top.get("description", "")),
    )


def _number_or_tuple(value: object) -> float | tuple[float, ...]:
    if isinstance(value, list):
        return tuple(float(_checks.scalar(v, "friction coefficient")) for v in value)
    return _checks.scalar(value, "friction coefficient")


def _parse_robot(data: object, base: Path) -> Robot:
    r = _table(data, "[robot]", _ROBOT)
    friction = r.get("friction", False)
    if not isinstance(friction, bool):
        raise ScenarioError("[robot] friction", f"expected true or false, got {friction!r}")
    gravity = r.get("gravity")
    if ("example" in r) == ("urdf" in r):
        raise ScenarioError("[robot]", "give exactly one of 'example' (a bundled arm) or 'urdf' (a file)")
    if "example" in r:
        return Robot.from_example(str(r["example"]), gravity=gravity, friction=friction)
    dirs = [str(base / d) for d in r.get("package_dirs", [])]
    return Robot.from_urdf(base / str(r["urdf"]), package_dirs=dirs, gravity=gravity, friction=friction)


def _parse_modes(data: object, robot: Robot) -> list[Mode]:
    if not isinstance(data, list) or not data:
        raise ScenarioError("[[modes]]", "expected at least one [[modes]] table")
    modes = []
    for i, entry in enumerate(data):
        m = _table(entry, f"[[modes]] #{i + 1}", _MODE, ("name",))
        variant = robot
        for j, link in enumerate(m.get("links", [])):
            lk = _table(link, f"mode {m['name']!r} link #{j + 1}", _LINK, ("link", "mass", "com", "inertia"))
            variant = variant.with_link_inertia(str(lk["link"]), lk["mass"], lk["com"], lk["inertia"])
        for j, pay in enumerate(m.get("payloads", [])):
            pl = _table(pay, f"mode {m['name']!r} payload #{j + 1}", _PAYLOAD, ("mass", "com"))
            variant = variant.with_payload(pl["mass"], pl["com"], pl.get("inertia"), pl.get("frame"))
        modes.append(Mode(str(m["name"]), variant))
    return modes


def _parse_schedule(data: object) -> Schedule:
    s = _table(data, "[schedule]", _SCHEDULE, ("kind",))
    kind = s["kind"]
    if kind == "periodic":
        if "sequence" not in s or "period" not in s:
            raise ScenarioError("[schedule]", "kind = 'periodic' needs 'sequence' and 'period'")
        return PeriodicSchedule(list(s["sequence"]), s["period"])
    if kind == "table":
        if "switches" not in s:
            raise ScenarioError("[schedule]", "kind = 'table' needs 'switches' = [[t0, mode0], ...]")
        pairs = s["switches"]
        if not isinstance(pairs, list) or any(not isinstance(p, list) or len(p) != 2 for p in pairs):
            raise ScenarioError("[schedule] switches", f"expected [[time, mode], ...], got {pairs!r}")
        return SwitchTable([(p[0], p[1]) for p in pairs])
    raise UnknownNameError("schedule kind", kind, ("periodic", "table"))


def _parse_reference(data: object, n: int) -> Reference:
    r = _table(data, "[reference]", _REFERENCE, ("kind",))
    if r["kind"] != "sinusoid":
        raise UnknownNameError("reference kind", r["kind"], ("sinusoid",))
    return Sinusoid(
        n, r.get("amplitude", 1.0), r.get("frequency", 0.5), r.get("phase", 0.0), r.get("offset", 0.0)
    )


def _parse_initial(data: object, reference: Reference) -> tuple[FloatArray, FloatArray]:
    i = _table(data, "[initial]", _INITIAL)
    qd, vd, _ = reference.evaluate(0.0)
    q = i.get("q", "reference")
    v = i.get("v", "reference")
    q0 = qd if q == "reference" else _checks.vector(q, reference.n, "initial q [rad]")
    v0 = vd if v == "reference" else _checks.vector(v, reference.n, "initial v [rad/s]")
    return q0, v0


def _parse_controller(data: object) -> ControllerSettings:
    c = _table(data, "[controller]", _CONTROLLER)
    estimate = c.get("initial_estimate", {})
    if isinstance(estimate, (int, float)):
        estimate = {"scale": estimate}
    est = _table(estimate, "[controller] initial_estimate", _ESTIMATE)
    freeze = c.get("freeze", [])
    if not isinstance(freeze, list):
        raise ScenarioError("[controller] freeze", f"expected a list of names, got {freeze!r}")
    per_mode = {}
    for name, table in _table(c.get("modes", {}), "[controller.modes]", tuple(c.get("modes", {}))).items():
        g = _table(table, f"[controller.modes.{name}]", _MODE_GAINS)
        per_mode[str(name)] = ModeSettings(g.get("K0"), g.get("K1"), g.get("gamma"), g.get("Lambda"), g.get("KD"))
    defaults = ControllerSettings()
    return ControllerSettings(
        kind=str(c.get("kind", defaults.kind)),
        k0=c.get("K0", defaults.k0),
        k1=c.get("K1", defaults.k1),
        q_weight=c.get("Q", defaults.q_weight),
        lam=c.get("Lambda", defaults.lam),
        kd=c.get("KD", defaults.kd),
        gamma=c.get("gamma", defaults.gamma),
        gamma_convention=str(c.get("gamma_convention", defaults.gamma_convention)),
        freeze=tuple(str(f) for f in freeze),
        estimate_source=str(est.get("source", defaults.estimate_source)),
        estimate_scale=est.get("scale", defaults.estimate_scale),
        modes=per_mode,
        consistency=str(c.get("consistency", defaults.consistency)),
        gamma_scale=c.get("gamma_scale", defaults.gamma_scale),
        gamma_floor=c.get("gamma_floor", defaults.gamma_floor),
        sigma=c.get("sigma", defaults.sigma),
        sigma_target=str(c.get("sigma_target", defaults.sigma_target)),
        dead_zone=c.get("dead_zone", defaults.dead_zone),
        bounds=dict(_table(c.get("bounds", {}), "[controller] bounds", tuple(c.get("bounds", {})))),
    )
