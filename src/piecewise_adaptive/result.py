"""Result of a run: logged arrays, a typed record of what ran (RunInfo), per-visit metrics, save and load."""

from __future__ import annotations

import dataclasses
import io
import itertools
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from piecewise_adaptive import _files
from piecewise_adaptive._typing import FloatArray, IntArray
from piecewise_adaptive.errors import ConfigError, ResultFileError
from piecewise_adaptive.model.payloads import Payload
from piecewise_adaptive.validation import ValidationVisits, validation_errors

if TYPE_CHECKING:
    from piecewise_adaptive.model.robot import Robot
    from piecewise_adaptive.reference import Reference

_ARRAYS = (
    "t", "q", "v", "q_des", "v_des", "tau", "mode", "theta_hat", "theta_true", "V", "slot_of_mode", "saturations",
)
#: arrays written since a later release: a file without them loads with their default
_OPTIONAL = ("mode_used", "found_as")
FORMAT = "piecewise_adaptive.result"
VERSION = 2


@dataclass(frozen=True)
class RobotRecord:
    """Enough of the arm to draw it again: name, URDF text, mesh folders, locked joints [rad or m], and the URDF or
    MJCF file the controller's model was read from ("" for URDF text or a model built in code)."""

    name: str = ""
    urdf_xml: str | None = None
    package_dirs: tuple[str, ...] = ()
    locked_joints: tuple[tuple[str, float], ...] = ()
    file: str = ""


@dataclass(frozen=True)
class HealthEvent:
    """A failure the health monitor saw: ``kind`` ("tracking", "clipping", "estimate", "range", "step", "gravity") on
    ``joint``, judged at t [s] (its first failing window's end) in ``mode``, ``value`` beyond ``bound`` (units in
    ``message``); it lasted ``windows`` windows, from ``start`` to ``end`` [s]."""

    kind: str
    t: float
    mode: str
    joint: str
    value: float
    bound: float
    message: str = ""
    start: float = 0.0
    end: float = 0.0
    windows: int = 1


@dataclass(frozen=True)
class RunInfo:
    """What ran: the scenario's name, the law, the loop, step and duration [s], the arm and each mode's payloads,
    and the plant: "model" (the modes' Pinocchio models) or "mujoco", with the file MuJoCo's arm was built from."""

    name: str = "run"
    controller: str = ""
    control: str = "continuous"
    dt: float = 0.0
    duration: float = 0.0
    robot: RobotRecord = field(default_factory=RobotRecord)
    payloads: tuple[tuple[str, tuple[Payload, ...]], ...] = ()  # (mode name, its payloads)
    health: tuple[HealthEvent, ...] = ()  # every failure's onset, in time order (older files: none)
    plant: str = "model"
    plant_file: str = ""

    def payloads_of(self, mode: str) -> tuple[Payload, ...]:
        """The payloads a mode carries (empty if none)."""
        return dict(self.payloads).get(mode, ())

    def to_dict(self) -> dict[str, Any]:
        """The record as nested dicts and lists (what ``Result.save`` writes, as JSON)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunInfo:
        """The record ``to_dict`` gave; a key an older file lacks takes its default."""
        robot = dict(data.get("robot", {}))
        record = RobotRecord(
            name=str(robot.get("name", "")), urdf_xml=robot.get("urdf_xml"),
            package_dirs=tuple(robot.get("package_dirs", ())),
            locked_joints=tuple((str(j), float(x)) for j, x in robot.get("locked_joints", ())),
            file=str(robot.get("file", "")),
        )
        payloads = tuple(
            (str(mode), tuple(Payload(str(p["frame"]), float(p["mass"]), tuple(p["com"]),
                                      tuple(p.get("inertia", (0.0,) * 9))) for p in items))
            for mode, items in data.get("payloads", ())
        )
        health = tuple(HealthEvent(str(e["kind"]), float(e["t"]), str(e["mode"]), str(e["joint"]), float(e["value"]),
                                   float(e["bound"]), str(e.get("message", "")), float(e.get("start", e["t"])),
                                   float(e.get("end", e["t"])), int(e.get("windows", 1)))
                       for e in data.get("health", ()))
        return cls(
            name=str(data.get("name", "run")), controller=str(data.get("controller", "")),
            control=str(data.get("control", "continuous")), dt=float(data.get("dt", 0.0)),
            duration=float(data.get("duration", 0.0)), robot=record, payloads=payloads, health=health,
            plant=str(data.get("plant", "model")), plant_file=str(data.get("plant_file", "")),
        )


@dataclass(frozen=True)
class Visit:
    """One stay in a mode: error metrics over [start, end] [s]."""

    mode: str  #: the mode's name
    number: int  #: 1 for the mode's first visit, 2 for its second...
    start: float  #: [s] the time of the visit's first sample
    end: float  #: [s] the time of the next visit's first sample (of the run's last sample for the last visit)
    peak_error: float  #: max ‖q − q_d‖ over the visit [rad] (the norm over joints)
    rms_error: float  #: RMS of ‖q − q_d‖ over the visit's samples [rad]
    peak_torque: float  #: the largest torque magnitude over joints and samples [N·m]
    parameter_error: float  #: ‖θ̂ − θ*‖ / ‖θ*‖ [-] at the end of the visit (NaN without an estimate)
    saturations: int = 0  #: control samples with a torque at its limit
    detection_delay: float = 0.0  #: [s] from the visit's start until the controller used its mode (0: told; inf: never)
    wrong_time: float = 0.0  #: [s] of the visit the controller spent on another mode
    health: int = 0  #: failures the health monitor saw during the visit (``RunInfo.health``)


class Visits(list[Visit]):
    """The visits of a run, printed as a table."""

    def rms_by_mode(self) -> dict[str, list[float]]:
        """Each mode's RMS ‖q − q_d‖ [rad], visit after visit."""
        out: dict[str, list[float]] = {}
        for v in self:
            out.setdefault(v.mode, []).append(v.rms_error)
        return out

    def __str__(self) -> str:
        detected = any(v.detection_delay != 0.0 or v.wrong_time != 0.0 for v in self)
        unhealthy = any(v.health for v in self)
        head = (f"{'mode':<14}{'visit':>6}{'start':>9}{'end':>9}{'peak|e|':>11}{'rms|e|':>11}{'peak|u|':>10}"
                f"{'θ err':>9}{'sat':>7}" + (f"{'delay':>9}{'wrong':>9}" if detected else "")
                + (f"{'health':>8}" if unhealthy else ""))
        rows = [head, "-" * len(head)]
        for v in self:
            rows.append(
                f"{v.mode:<14}{v.number:>6}{v.start:>9.2f}{v.end:>9.2f}{v.peak_error:>11.3e}"
                f"{v.rms_error:>11.3e}{v.peak_torque:>10.1f}{v.parameter_error:>9.3f}{v.saturations:>7d}"
                + (f"{v.detection_delay:>9.3f}{v.wrong_time:>9.3f}" if detected else "")
                + (f"{v.health:>8d}" if unhealthy else "")
            )
        return "\n".join(rows)


@dataclass
class Result:
    """Logged run. Arrays have one row per logged sample; ``theta_hat`` is [sample, slot, parameter].

    Joint quantities are [sample, joint], in [rad], [rad/s], [N·m] ([m], [m/s], [N] for a prismatic joint); θ's
    entries have the units of ``Robot.parameters``.
    """

    t: FloatArray  #: the sample times [s]
    q: FloatArray  #: the arm's positions q [rad]
    v: FloatArray  #: its velocities q̇ [rad/s]
    q_des: FloatArray  #: the desired positions q_d [rad]
    v_des: FloatArray  #: the desired velocities q̇_d [rad/s]
    tau: FloatArray  #: the joint torques u [N·m]
    mode: IntArray  #: the plant's (true) mode at each sample: an index into ``mode_names``
    theta_hat: FloatArray  #: every slot's estimate θ̂ [sample, slot, parameter] (no slots: a nominal law)
    theta_true: FloatArray  #: each mode's true θ* [mode, parameter]
    V: FloatArray  #: the law's Lyapunov function at each sample (analysis only; in the law's own units)
    slot_of_mode: IntArray  #: the slot each mode of ``mode_names`` uses
    mode_names: list[str]  #: the plant's modes, then the slots the controller created for modes it was not told
    parameter_names: list[str]  #: one name per entry of θ (``Robot.parameter_names``)
    info: RunInfo = field(default_factory=RunInfo)  #: what ran
    #: per sample, the control samples whose torque was clipped since the previous logged one
    saturations: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: the mode the controller used at each sample: the true ``mode`` unless it detected modes itself
    mode_used: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: per mode, the mode that is right for it: itself, or for a mode the controller was not told the slot it created
    #: for it (-1: none); a run's ``mode_names`` are the plant's modes, then the slots the controller created
    found_as: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __post_init__(self) -> None:
        if self.found_as.shape != (len(self.mode_names),):
            self.found_as = np.arange(len(self.mode_names), dtype=np.int64)
        if self.saturations.shape != self.t.shape:
            self.saturations = np.zeros(len(self.t), dtype=np.int64)
        if self.mode_used.shape != self.t.shape:
            self.mode_used = self.mode.copy()

    def __getattr__(self, name: str) -> object:
        if name == "animate":
            raise AttributeError("Result.animate moved: use piecewise_adaptive.viz.animate(result, html=..., live=...)")
        raise AttributeError(f"'Result' object has no attribute {name!r}")

    def __repr__(self) -> str:
        return (f"Result({self.info.name!r}, {self.info.controller}, {self.t[-1] - self.t[0]:.3g} s, "
                f"{len(self.t)} samples, modes {self.mode_names})")

    def _repr_html_(self) -> str:
        """A short summary for Jupyter: what ran, and each mode's first and last visit."""
        from html import escape  # noqa: PLC0415 (only in notebooks)

        rows = []
        for mode, rms in self.visits().rms_by_mode().items():
            rows.append(f"<tr><td>{escape(mode)}</td><td>{len(rms)}</td><td>{rms[0]:.3g}</td><td>{rms[-1]:.3g}</td></tr>")
        head = (f"<b>{escape(self.info.name)}</b>: {escape(self.info.controller or 'controller')}, "
                f"{self.t[-1] - self.t[0]:.3g} s, {len(self.t)} samples")
        table = ("<table><tr><th>mode</th><th>visits</th><th>RMS ‖q − q_d‖ [rad], first visit</th>"
                 "<th>last visit</th></tr>" + "".join(rows) + "</table>")
        return f"<div>{head}{table}</div>"

    @property
    def error(self) -> FloatArray:
        """q − q_d [rad], [sample, joint]."""
        return self.q - self.q_des

    @property
    def velocity_error(self) -> FloatArray:
        """q̇ − q̇_d [rad/s], [sample, joint]."""
        return self.v - self.v_des

    def segments(self) -> list[tuple[int, int]]:
        """[i0, i1) sample ranges of the visits, in time order (the last one holds the final sample)."""
        change = np.flatnonzero(np.diff(self.mode) != 0) + 1
        bounds = np.concatenate([[0], change, [len(self.t)]])
        return [(int(a), int(b)) for a, b in itertools.pairwise(bounds)]

    def validation_errors(
        self, robot: Robot, reference: Reference | None = None, *, duration: float | None = None, samples: int = 500,
    ) -> ValidationVisits:
        """Per visit, what the visited slot knows of its mode's dynamics: ‖W(θ̂_i − θ*_i)‖/‖Wθ*_i‖ [-] at the visit's
        end on a motion the run never tracked (``pa.validation_errors``, whose arguments and errors these are; ``robot``
        the run's model)."""
        return validation_errors(self, robot, reference, duration=duration, samples=samples)

    def visits(self) -> Visits:
        """One row per visit of a mode, in time order."""
        out = Visits()
        counts: dict[str, int] = {}
        enorm = np.linalg.norm(self.error, axis=1)
        spans = np.array([(e.start, e.end) for e in self.info.health]).reshape(-1, 2)
        for i0, i1 in self.segments():
            m = int(self.mode[i0])
            name = self.mode_names[m]
            counts[name] = counts.get(name, 0) + 1
            out.append(
                Visit(
                    mode=name,
                    number=counts[name],
                    start=float(self.t[i0]),
                    end=float(self.t[i1] if i1 < len(self.t) else self.t[-1]),
                    peak_error=float(enorm[i0:i1].max()),
                    rms_error=float(np.sqrt(np.mean(enorm[i0:i1] ** 2))),
                    peak_torque=float(np.abs(self.tau[i0:i1]).max()),
                    parameter_error=self._parameter_error(i1 - 1, m),
                    saturations=int(self.saturations[i0:i1].sum()),
                    health=self._health(spans, i0, i1),
                    **self._detection(i0, i1, m),
                )
            )
        return out

    def _health(self, spans: FloatArray, i0: int, i1: int) -> int:
        """The health events [start, end] [s] that overlap the visit of samples [i0, i1)."""
        if not spans.size:
            return 0
        before = spans[:, 0] < self.t[i1] if i1 < len(self.t) else np.ones(len(spans), dtype=bool)
        return int(np.count_nonzero(before & (spans[:, 1] > self.t[i0])))

    def _detection(self, i0: int, i1: int, mode: int) -> dict[str, float]:
        """The visit's detection delay [s] (until the controller first used the true mode; inf if never) and the
        time [s] it spent on another mode; both 0 where the mode was told."""
        used = self.mode_used[i0:i1]
        if np.array_equal(used, self.mode[i0:i1]):
            return {"detection_delay": 0.0, "wrong_time": 0.0}
        t = self.t[i0:i1]
        mode = int(self.found_as[mode])  # a mode the controller was not told: the slot it created for it is right
        right = np.flatnonzero(used == mode)
        delay = float(t[right[0]] - t[0]) if right.size else float("inf")
        dt = np.diff(np.append(t, self.t[i1] if i1 < len(self.t) else t[-1]))
        return {"detection_delay": delay, "wrong_time": float(np.sum(dt[used != mode]))}

    def _parameter_error(self, index: int, mode: int) -> float:
        if self.theta_hat.shape[1] == 0:
            return float("nan")
        est = self.theta_hat[index, self.slot_of_mode[mode]]
        true = self.theta_true[mode]
        return float(np.linalg.norm(est - true) / np.linalg.norm(true))

    def active_estimate(self) -> FloatArray:
        """θ̂ of the active mode's slot at each sample [sample, parameter]; ConfigError for a run without estimates."""
        if self.theta_hat.shape[1] == 0:
            raise ConfigError("active_estimate", self.info.controller, "a run with an adaptive controller")
        slots = self.slot_of_mode[self.mode]
        out: FloatArray = self.theta_hat[np.arange(len(self.t)), slots]
        return out

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write the run to a compressed ``.npz`` file, atomically (a failed save leaves the old file whole); returns
        the path. ConfigError for a path that cannot be written (a folder, a missing or read-only folder or file)."""
        head = {"format": FORMAT, "version": VERSION, "mode_names": self.mode_names,
                "parameter_names": self.parameter_names, "info": self.info.to_dict()}
        arrays = {name: getattr(self, name) for name in (*_ARRAYS, *_OPTIONAL)}

        def write(handle: IO[bytes]) -> None:
            np.savez_compressed(handle, header=np.array(json.dumps(head)), **arrays)

        return _files.atomic_write(path, write, "result path")

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a run written by ``save``; ResultFileError for a missing, truncated, garbage or foreign file."""
        path = Path(path)
        if not path.is_file():
            raise ResultFileError(f"no result file at {path}")
        try:
            with np.load(path, allow_pickle=False) as data:
                if "header" not in data:
                    raise ResultFileError(f"{path} is not a {FORMAT} file (no header)")
                head = json.loads(str(data["header"]))
                if not isinstance(head, dict) or head.get("format") != FORMAT:
                    raise ResultFileError(f"{path} is not a {FORMAT} file")
                if head.get("version") != VERSION:
                    raise ResultFileError(f"{path} has result format version {head.get('version')!r}; "
                                          f"this library reads {VERSION}")
                missing = [k for k in _ARRAYS if k not in data]
                if missing:
                    raise ResultFileError(f"{path} is missing the arrays {missing}")
                arrays = {name: np.array(data[name]) for name in _ARRAYS}
                arrays |= {name: np.array(data[name]) for name in _OPTIONAL if name in data}
            return cls(**arrays, mode_names=list(head["mode_names"]), parameter_names=list(head["parameter_names"]),
                       info=RunInfo.from_dict(head["info"]))
        except ResultFileError:
            raise
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, io.UnsupportedOperation,
                json.JSONDecodeError) as error:
            raise ResultFileError(f"{path} is not a readable result file ({type(error).__name__}: {error})") from error
