"""The scenario format: a nested dict (what a TOML file gives) turned into checked objects.

Every key is checked before any work starts; an unknown key or a bad value raises ScenarioError or
one of our value errors, naming the key, the value and what is valid. The format: the site's scenario reference.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from piecewise_adaptive import _checks
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.controllers.detection import Detection
from piecewise_adaptive.controllers.settings import ControllerSettings, ModeSettings
from piecewise_adaptive.errors import ScenarioError, UnknownNameError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Mode, PeriodicSchedule, Schedule, SwitchTable
from piecewise_adaptive.reference import Reference, from_table, schedule_of
from piecewise_adaptive.simulation.settings import HealthSettings, SimulationSettings

TOP = ("name", "description", "robot", "modes", "schedule", "reference", "initial", "controller", "simulation",
       "detection")
DETECTION = tuple(f.name for f in dataclasses.fields(Detection))
ROBOT = ("example", "urdf", "mjcf", "package_dirs", "gravity", "friction", "locked_joints", "tool_frame", "check")
MODE = ("name", "links", "payloads", "declared")
LINK = ("link", "mass", "com", "inertia")
PAYLOAD = ("mass", "com", "inertia", "frame")
SCHEDULE = ("kind", "sequence", "period", "switches")
INITIAL = ("q", "v")
#: TOML key of [controller] -> field of ControllerSettings (keys not listed have the field's name)
CONTROLLER_FIELDS = {"K0": "k0", "K1": "k1", "Q": "q_weight", "Lambda": "lam", "KD": "kd",
                     "KD_bandwidth": "kd_bandwidth"}
CONTROLLER = (
    "kind", "K0", "K1", "Q", "Lambda", "KD", "KD_bandwidth", "gamma", "gamma_convention", "gamma_scale", "gamma_floor",
    "freeze", "initial_estimate", "modes", "consistency", "sigma", "sigma_target", "dead_zone", "bounds",
    "learning", "filter_bandwidth", "prediction_rate", "stack_rate", "stick_speed",
)
MODE_GAINS = {"K0": "k0", "K1": "k1", "Lambda": "lam", "KD": "kd", "KD_bandwidth": "kd_bandwidth", "gamma": "gamma"}
ESTIMATE = ("source", "scale")
SIMULATION = tuple(f.name for f in dataclasses.fields(SimulationSettings))
HEALTH = tuple(f.name for f in dataclasses.fields(HealthSettings))


def table(data: object, where: str, keys: Sequence[str], required: Sequence[str] = ()) -> Mapping[str, Any]:
    """``data`` as a table with only ``keys`` and every ``required`` one, or ScenarioError naming the culprit."""
    if not isinstance(data, Mapping):
        raise ScenarioError(where, f"expected a table, got {data!r}")
    for k in data:
        if k not in keys:
            raise ScenarioError(where, f"unknown key {k!r}; valid keys: {', '.join(keys)}")
    for k in required:
        if k not in data:
            raise ScenarioError(where, f"missing key {k!r}")
    return data


def parse(data: Mapping[str, Any], base: Path) -> dict[str, Any]:
    """The keyword arguments of ``Scenario`` from a scenario dict (paths relative to ``base``)."""
    top = table(data, "top level", TOP, ("robot", "modes", "reference", "simulation"))
    robot = parse_robot(top["robot"], base)
    modes = parse_modes(top["modes"], robot)
    reference = from_table(top["reference"], robot.nv, base, robot=robot)
    tied = schedule_of(reference)
    if tied is not None and "schedule" in top:
        raise ScenarioError("[schedule]", f"the {top['reference'].get('kind')!r} reference sets the mode switches "
                                          "itself (at the pick and place poses): leave [schedule] out")
    if tied is None and "schedule" not in top:
        raise ScenarioError("top level", "missing key 'schedule' (only segments with modes and pick_and_place "
                                         "references set the mode switches themselves)")
    q0, v0 = parse_initial(top.get("initial", {}), reference)
    return {
        "robot": robot, "modes": modes, "schedule": tied or parse_schedule(top["schedule"]), "reference": reference,
        "controller": dataclasses.replace(parse_controller(top.get("controller", {})),
                                          detection=parse_detection(top.get("detection", {}))),
        "simulation": parse_simulation(top["simulation"], base),
        "q0": q0, "v0": v0, "name": str(top.get("name", "scenario")), "description": str(top.get("description", "")),
    }


def parse_simulation(data: object, base: Path = Path()) -> SimulationSettings:
    """[simulation]: the keys are the fields of SimulationSettings; lists become tuples; ``[simulation.health]``
    the fields of HealthSettings; ``plant_file`` relative to ``base``."""
    sim = table(data, "[simulation]", SIMULATION, ("duration",))
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in sim.items()}
    if isinstance(values.get("plant_file"), str):
        values["plant_file"] = str(base / values["plant_file"])
    if "health" in sim:
        values["health"] = HealthSettings(**table(sim["health"], "[simulation.health]", HEALTH))
    return SimulationSettings(**values)


def parse_robot(data: object, base: Path) -> Robot:
    """[robot]: a bundled example, a URDF file or an MJCF file (paths relative to ``base``)."""
    r = table(data, "[robot]", ROBOT)
    friction = r.get("friction", False)
    if not isinstance(friction, bool):
        raise ScenarioError("[robot] friction", f"expected true or false, got {friction!r}")
    gravity = r.get("gravity")
    if sum(key in r for key in ("example", "urdf", "mjcf")) != 1:
        raise ScenarioError("[robot]", "give exactly one of 'example' (a bundled arm), 'urdf' (a URDF file) or "
                                       "'mjcf' (an MJCF file)")
    if "mjcf" in r and "package_dirs" in r:
        raise ScenarioError("[robot] package_dirs", "only for a URDF file (an MJCF file finds its own meshes)")
    locked = r.get("locked_joints")
    if locked is not None:
        locked = dict(table(locked, "[robot] locked_joints", tuple(locked) if isinstance(locked, Mapping) else ()))
    check = r.get("check", True)
    if not isinstance(check, bool):
        raise ScenarioError("[robot] check", f"expected true or false, got {check!r}")
    if "example" in r:
        if "check" in r:
            raise ScenarioError("[robot] check", "only for a URDF or MJCF file (the bundled arms are checked)")
        robot = Robot.from_example(str(r["example"]), gravity=gravity, friction=friction, locked_joints=locked)
    elif "mjcf" in r:
        robot = Robot.from_mjcf(base / str(r["mjcf"]), gravity=gravity, friction=friction, locked_joints=locked,
                                tool_frame=r.get("tool_frame"), check=check)
    else:
        dirs = [str(base / d) for d in r.get("package_dirs", [])]
        robot = Robot.from_urdf(base / str(r["urdf"]), package_dirs=dirs, gravity=gravity, friction=friction,
                                locked_joints=locked, check=check)
    if "tool_frame" in r:
        robot.tool_frame = str(r["tool_frame"])
    return robot


def parse_modes(data: object, robot: Robot) -> list[Mode]:
    """[[modes]]: each a name, link overrides and payloads applied to the arm as loaded."""
    if not isinstance(data, list) or not data:
        raise ScenarioError("[[modes]]", "expected at least one [[modes]] table")
    modes = []
    for i, entry in enumerate(data):
        m = table(entry, f"[[modes]] #{i + 1}", MODE, ("name",))
        variant = robot
        if not isinstance(m.get("links", []), list) or not isinstance(m.get("payloads", []), list):
            raise ScenarioError(f"mode {m['name']!r}", "'links' and 'payloads' must be lists of tables")
        for j, link in enumerate(m.get("links", [])):
            lk = table(link, f"mode {m['name']!r} link #{j + 1}", LINK, ("link", "mass", "com", "inertia"))
            variant = variant.with_link_inertia(str(lk["link"]), lk["mass"], lk["com"], lk["inertia"])
        for j, pay in enumerate(m.get("payloads", [])):
            pl = table(pay, f"mode {m['name']!r} payload #{j + 1}", PAYLOAD, ("mass", "com"))
            variant = variant.with_payload(pl["mass"], pl["com"], pl.get("inertia"), pl.get("frame"))
        declared = m.get("declared", True)
        if not isinstance(declared, bool):
            raise ScenarioError(f"mode {m['name']!r} declared", f"expected true or false, got {declared!r}")
        modes.append(Mode(str(m["name"]), variant, declared))
    return modes


def parse_schedule(data: object) -> Schedule:
    """[schedule]: periodic or an explicit switch table."""
    s = table(data, "[schedule]", SCHEDULE, ("kind",))
    kind = s["kind"]
    if kind == "periodic":
        if "sequence" not in s or "period" not in s:
            raise ScenarioError("[schedule]", "kind = 'periodic' needs 'sequence' and 'period'")
        if not isinstance(s["sequence"], list):
            raise ScenarioError("[schedule]", f"'sequence' must be a list of mode names, got {s['sequence']!r}")
        return PeriodicSchedule(list(s["sequence"]), s["period"])
    if kind == "table":
        if "switches" not in s:
            raise ScenarioError("[schedule]", "kind = 'table' needs 'switches' = [[t0, mode0], ...]")
        pairs = s["switches"]
        if not isinstance(pairs, list) or any(not isinstance(p, list) or len(p) != 2 for p in pairs):
            raise ScenarioError("[schedule] switches", f"expected [[time, mode], ...], got {pairs!r}")
        return SwitchTable([(p[0], p[1]) for p in pairs])
    raise UnknownNameError("schedule kind", kind, ("periodic", "table"))


def parse_initial(data: object, reference: Reference) -> tuple[FloatArray, FloatArray]:
    """[initial]: q(0), q̇(0), numbers or "reference" (the desired state at t = 0)."""
    i = table(data, "[initial]", INITIAL)
    qd, vd, _ = reference.evaluate(0.0)
    q = i.get("q", "reference")
    v = i.get("v", "reference")
    q0 = qd if q == "reference" else _checks.vector(q, reference.n, "initial q [rad]")
    v0 = vd if v == "reference" else _checks.vector(v, reference.n, "initial v [rad/s]")
    return q0, v0


def parse_detection(data: object) -> Detection:
    """[detection]: the keys are the fields of Detection; ``hints`` a table of lists of mode names."""
    d = dict(table(data, "[detection]", DETECTION))
    if "hints" in d:
        hints = table(d["hints"], "[detection] hints", _keys(d["hints"]))
        for name, modes in hints.items():
            if not isinstance(modes, list) or not all(isinstance(m, str) for m in modes):
                raise ScenarioError(f"[detection] hints.{name}", f"expected a list of mode names, got {modes!r}")
        d["hints"] = {str(k): tuple(v) for k, v in hints.items()}
    return Detection(**d)


def parse_controller(data: object) -> ControllerSettings:
    """[controller]: only the keys given are passed, so the defaults live in ControllerSettings alone."""
    c = table(data, "[controller]", CONTROLLER)
    _one_kd(c, "[controller]")
    values: dict[str, Any] = {CONTROLLER_FIELDS.get(k, k): v for k, v in c.items()
                              if k not in ("initial_estimate", "modes", "freeze", "bounds")}
    if "initial_estimate" in c:
        estimate = c["initial_estimate"]
        if isinstance(estimate, (int, float)) and not isinstance(estimate, bool):
            estimate = {"scale": estimate}
        est = table(estimate, "[controller] initial_estimate", ESTIMATE)
        if "source" in est:
            values["estimate_source"] = est["source"]
        if "scale" in est:
            values["estimate_scale"] = est["scale"]
    if "freeze" in c:
        freeze = c["freeze"]
        if not isinstance(freeze, list) or not all(isinstance(f, str) for f in freeze):
            raise ScenarioError("[controller] freeze", f"expected a list of names, got {freeze!r}")
        values["freeze"] = tuple(freeze)
    if "bounds" in c:
        values["bounds"] = dict(table(c["bounds"], "[controller] bounds", _keys(c["bounds"])))
    if "modes" in c:
        per_mode = {}
        for name, gains in table(c["modes"], "[controller.modes]", _keys(c["modes"])).items():
            g = table(gains, f"[controller.modes.{name}]", tuple(MODE_GAINS))
            _one_kd(g, f"[controller.modes.{name}]")
            per_mode[str(name)] = ModeSettings(**{MODE_GAINS[k]: v for k, v in g.items()})
        values["modes"] = per_mode
    return ControllerSettings(**values)


def _one_kd(gains: Mapping[str, Any], where: str) -> None:
    if "KD" in gains and "KD_bandwidth" in gains:
        raise ScenarioError(where, "give KD (absolute, N·m·s/rad) or KD_bandwidth (1/s, K_D = KD_bandwidth · D(q0)), "
                                   "not both")


def _keys(data: object) -> tuple[str, ...]:
    """The keys of a table whose keys are free (mode names, parameter names); none if it is not a table."""
    return tuple(data) if isinstance(data, Mapping) else ()
