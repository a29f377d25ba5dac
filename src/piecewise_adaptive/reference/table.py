"""The ``[reference]`` table of a scenario file: every kind, its keys, and the schedule tied to it.

Shown for a two-joint arm; positions are [rad] ([m] for prismatic joints), times [s]. A key
with a default may be left out; any other key is refused with the list of valid ones. Paths
are relative to the scenario file's folder.

    [reference]
    kind = "sinusoid"              # q_d = offset + amplitude sin(2π frequency t + phase), per joint
    amplitude = [0.5, 0.3]         # [rad], a number or one per joint (default 1)
    frequency = 0.25               # [Hz] (default 0.5)
    phase = 0.0                    # [rad] (default 0)
    offset = [0.0, 0.2]            # [rad] (default 0)

    [reference]
    kind = "waypoints"             # a spline through the points, at rest at the first and last
    times = [0.0, 1.5, 3.0, 5.0]   # [s], strictly increasing
    positions = [[0.0, 0.0], [0.6, -0.4], [0.2, 0.5], [0.0, 0.0]]  # [rad], one row per time
    spline = "quintic"             # "quintic" (q̇ = q̈ = 0 at the ends, default) or "cubic" (q̇ = 0)

    [reference]
    kind = "samples"               # a logged or planned trajectory: columns t, q1..qn[, v1..vn[, a1..an]]
    file = "logged.csv"            # .csv (optional header t,q1,q2,...) or .npz (arrays t, q[, v[, a]])
    smoothing = "auto"             # positions only: "auto" (λ by cross-validation, default), "none"
                                   #   (interpolate) or λ [s³]; with velocities "auto"/"none" (exact)

    [reference]
    kind = "fourier"               # identification excitation (Swevers): q0 + Σ_k a/(ωk) sin − b/(ωk) cos
    base_frequency = 0.1           # [Hz], ω = 2π f (default 0.1: period 10 s)
    a = [[0.3, -0.1, 0.05], [0.2, 0.1, -0.05]]   # [rad/s], one row per joint, one column per harmonic
    b = [[0.1, 0.2, 0.0], [-0.2, 0.0, 0.1]]      # [rad/s], the same shape
    offset = [0.0, 0.3]            # q0 [rad] (default 0)

    [reference]
    kind = "fourier"               # the same, random within the robot's limits (needs the robot)
    base_frequency = 0.1           # [Hz] (default 0.1)
    harmonics = 5                  # H (default 5)
    fraction = 0.8                 # of each joint's half range and velocity limit (default 0.8)
    seed = 0                       # (default 0)

    [reference]
    kind = "segments"              # point to point moves in joint space
    start = [0.0, 0.0]             # [rad] q_d(0)
    initial_mode = "empty"         # the mode from t = 0 (needed when a move names a mode)
    moves = [
      { target = [0.8, -0.4], duration = 2.0, dwell = 0.5, mode = "carrying" },
      { target = [0.0, 0.0], duration = 2.0, profile = "quintic", mode = "empty" },
    ]                              # each: target [rad], duration [s], profile "minimum_jerk" (default)
                                   #   or "quintic", dwell [s] at rest after (default 0), mode (active
                                   #   from the arrival, optional); or one [[reference.moves]] table each

    [reference]
    kind = "pick_and_place"        # home → pick (carrying) → place (empty) → home, cycles times
    home = [0.0, 0.0]              # [rad]
    pick = [0.8, -0.4]             # [rad]; carrying_mode becomes active on arrival
    place = [-0.6, 0.3]            # [rad]; empty_mode becomes active on arrival
    move_time = 2.0                # [s], one number or three (to pick, to place, to home) (default 2)
    dwell = 0.5                    # [s] at the pick and place poses (default 0.5)
    home_dwell = 0.0               # [s] at home after each cycle (default 0)
    cycles = 10                    # (default 3)
    empty_mode = "empty"           # (default "empty"), active at t = 0
    carrying_mode = "carrying"     # (default "carrying")
    profile = "minimum_jerk"       # or "quintic" (default "minimum_jerk")
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from piecewise_adaptive import _checks
from piecewise_adaptive.errors import ScenarioError, ShapeError, UnknownNameError
from piecewise_adaptive.model.robot import Robot
from piecewise_adaptive.modes import Schedule
from piecewise_adaptive.reference.base import Reference
from piecewise_adaptive.reference.fourier import Fourier
from piecewise_adaptive.reference.pick_and_place import PickAndPlace
from piecewise_adaptive.reference.samples import Samples
from piecewise_adaptive.reference.segments import Move, Segments
from piecewise_adaptive.reference.sinusoid import Sinusoid
from piecewise_adaptive.reference.waypoints import Waypoints

KEYS: dict[str, tuple[str, ...]] = {
    "sinusoid": ("kind", "amplitude", "frequency", "phase", "offset"),
    "waypoints": ("kind", "times", "positions", "spline"),
    "samples": ("kind", "file", "smoothing"),
    "fourier": ("kind", "base_frequency", "a", "b", "offset", "harmonics", "fraction", "seed"),
    "segments": ("kind", "start", "initial_mode", "moves"),
    "pick_and_place": (
        "kind", "home", "pick", "place", "move_time", "dwell", "home_dwell", "cycles", "empty_mode",
        "carrying_mode", "profile",
    ),
}
MOVE_KEYS = ("target", "duration", "profile", "dwell", "mode")
_WHERE = "[reference]"


def from_table(table: Mapping[str, Any], n: int, base_dir: Path, *, robot: Robot | None = None) -> Reference:
    """The Reference a ``[reference]`` table describes, for n joints (see the module docstring).

    ``base_dir``: the folder relative paths are taken from. ``robot``: needed only by a random
    ``fourier`` (keys ``harmonics``, ``fraction``, ``seed``), whose amplitudes follow its limits.
    """
    if not isinstance(table, Mapping):
        raise ScenarioError(_WHERE, f"expected a table, got {table!r}")
    if "kind" not in table:
        raise ScenarioError(_WHERE, f"missing key 'kind' (one of {', '.join(KEYS)})")
    kind = table["kind"]
    if not isinstance(kind, str) or kind not in KEYS:  # a list would not hash
        raise UnknownNameError("reference kind", kind, KEYS)
    t = _table(table, _WHERE, KEYS[kind])
    if kind == "sinusoid":
        return Sinusoid(n, t.get("amplitude", 1.0), t.get("frequency", 0.5), t.get("phase", 0.0), t.get("offset", 0.0))
    if kind == "waypoints":
        _required(t, ("times", "positions"), kind)
        _width(t["positions"], n, "waypoints positions [rad]", rows=True)
        return Waypoints(t["times"], t["positions"], t.get("spline", "quintic"))
    if kind == "samples":
        _required(t, ("file",), kind)
        if not isinstance(t["file"], str):
            raise ScenarioError(f"{_WHERE} file", f"expected a path string, got {t['file']!r}")
        return Samples.from_file(Path(base_dir) / t["file"], n, smoothing=t.get("smoothing", "auto"))
    if kind == "fourier":
        return _fourier(t, n, robot)
    if kind == "segments":
        return _segments(t, n)
    _required(t, ("home", "pick", "place"), kind)
    for key in ("home", "pick", "place"):
        _checks.vector(t[key], n, f"{_WHERE} {key} [rad]")
    move_time = t.get("move_time", 2.0)
    return PickAndPlace(
        t["home"], t["pick"], t["place"],
        tuple(move_time) if isinstance(move_time, list) else move_time,
        t.get("dwell", 0.5), t.get("cycles", 3), t.get("empty_mode", "empty"), t.get("carrying_mode", "carrying"),
        home_dwell=t.get("home_dwell", 0.0), profile=t.get("profile", "minimum_jerk"),
    )


def schedule_of(reference: Reference) -> Schedule | None:
    """The mode schedule tied to the motion: for segments with modes and pick-and-place, else None.

    ``Segments`` give one when they have an initial mode (or any move names a mode, which then
    needs it: ConfigError otherwise); ``PickAndPlace`` always; every other kind None.
    """
    if isinstance(reference, Segments):
        if reference.initial_mode is None and not reference.mode_switches():
            return None
        return reference.schedule()
    return None


def _table(data: Mapping[str, Any], where: str, keys: Sequence[str]) -> Mapping[str, Any]:
    for k in data:
        if k not in keys:
            raise ScenarioError(where, f"unknown key {k!r}; valid keys: {', '.join(keys)}")
    return data


def _required(t: Mapping[str, Any], keys: Sequence[str], kind: str, where: str = _WHERE) -> None:
    for k in keys:
        if k not in t:
            raise ScenarioError(where, f"kind = {kind!r} needs key {k!r}")


def _width(value: object, n: int, what: str, *, rows: bool) -> None:
    """ShapeError unless value is a list of rows of n numbers (rows) or has n rows (not rows)."""
    shape = _checks.array(value, what).shape  # type: ignore[arg-type]
    if len(shape) != 2 or (shape[1] if rows else shape[0]) != n:
        raise ShapeError(what, shape, f"({'m, ' if rows else ''}{n}{'' if rows else ', H'}) for {n} joints")


def _fourier(t: Mapping[str, Any], n: int, robot: Robot | None) -> Fourier:
    explicit = [k for k in ("a", "b") if k in t]
    random = [k for k in ("harmonics", "fraction", "seed") if k in t]
    if explicit and random:
        reason = f"kind = 'fourier' takes either 'a' and 'b' or the random keys, not {explicit + random}"
        raise ScenarioError(_WHERE, reason)
    if explicit:
        _required(t, ("a", "b"), "fourier")
        _width(t["a"], n, "fourier a [rad/s]", rows=False)
        _width(t["b"], n, "fourier b [rad/s]", rows=False)
        return Fourier(t.get("base_frequency", 0.1), t["a"], t["b"], t.get("offset", 0.0))
    if "offset" in t:
        raise ScenarioError(_WHERE, "a random 'fourier' centres each joint in its range: no 'offset' (or give a, b)")
    if robot is None:
        raise ScenarioError(_WHERE, "kind = 'fourier' without 'a' and 'b' draws within a robot's limits: none given")
    if robot.nv != n:
        raise ScenarioError(_WHERE, f"robot {robot.name!r} has {robot.nv} joints, the reference {n}")
    return Fourier.within_limits(
        robot, t.get("base_frequency", 0.1), t.get("harmonics", 5), t.get("fraction", 0.8), t.get("seed", 0)
    )


def _segments(t: Mapping[str, Any], n: int) -> Segments:
    _required(t, ("start", "moves"), "segments")
    _checks.vector(t["start"], n, f"{_WHERE} start [rad]")
    entries = t["moves"]
    if not isinstance(entries, list) or not entries:
        raise ScenarioError(f"{_WHERE} moves", f"expected a list of move tables, got {entries!r}")
    moves = []
    for i, entry in enumerate(entries):
        where = f"[[reference.moves]] #{i + 1}"
        if not isinstance(entry, Mapping):
            raise ScenarioError(where, f"expected a table, got {entry!r}")
        m = _table(entry, where, MOVE_KEYS)
        _required(m, ("target", "duration"), "segments", where)
        _checks.vector(m["target"], n, f"{where} target [rad]")
        moves.append(
            Move(
                tuple(m["target"]), m["duration"], m.get("profile", "minimum_jerk"), m.get("dwell", 0.0),
                m.get("mode"),
            )
        )
    if "initial_mode" not in t and any(m.mode is not None for m in moves):
        raise ScenarioError(_WHERE, "a move names a mode: give 'initial_mode', the mode active from t = 0")
    return Segments(t["start"], moves, initial_mode=t.get("initial_mode"))
