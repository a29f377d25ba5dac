"""ModeBank: one parameter estimate θ̂_i per working mode; a single estimate is a bank of one slot.

A bank can be saved and loaded (``ModeBank.save`` / ``ModeBank.load``) so that the next shift starts from what the
last one learnt: versioned JSON (robot, modes, estimates, stacks, found modes, hints, provenance; every version
from 1 on still loads), written atomically. Its fields and versions: the site's "Bank file format" page.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg.lapack
from numpy.typing import ArrayLike, NDArray

from piecewise_adaptive import _checks, _files
from piecewise_adaptive.errors import BankFileError, ConfigError, ShapeError
from piecewise_adaptive.model.identity import check_kinematics, kinematics, same_kinematics

if TYPE_CHECKING:
    from piecewise_adaptive.identification.report import Identification
    from piecewise_adaptive.model.robot import Robot

FloatArray = NDArray[np.float64]

FORMAT = "piecewise_adaptive.mode_bank"
VERSION = 6
#: the versions ``load`` reads
READABLE = (1, 2, 3, 4, 5, 6)


@dataclass(frozen=True)
class Stack:
    """A slot's history stack: the rows φ_k θ* = y_k [N·m] of the filtered torque equation recorded while the slot's
    mode was active, kept in square-root form: ``phi`` [rows × p], ``y`` [rows] (at most p + 1 rows) have the same
    ΦᵀΦ, Φᵀy and yᵀy as all ``count`` rows they summarise (``count`` -1: as many as its rows)."""

    phi: FloatArray
    y: FloatArray
    count: int = -1  # -1: as many as its rows

    def __post_init__(self) -> None:
        if self.count < 0:
            object.__setattr__(self, "count", self.rows)

    @classmethod
    def empty(cls, n_parameters: int) -> Stack:
        """A stack of no rows for θ of ``n_parameters`` entries."""
        return cls(np.zeros((0, n_parameters)), np.zeros(0), 0)

    @property
    def rows(self) -> int:
        """The rows kept (at most p + 1; ``count`` says how many they summarise)."""
        return int(self.y.shape[0])

    def absorb(self, phi: FloatArray, y: FloatArray) -> Stack:
        """A new stack that also summarises the k rows ``phi`` [k × p], ``y`` [k]: the R of a QR of its rows and the
        new, by LAPACK's triangular-pentagonal update (dtpqrt, O(k p²)) once they outnumber p + 1 and its rows are
        triangular, else by a dense QR (at most p + 1 rows, and never more than ``count``)."""
        p, k, have = self.phi.shape[1], int(y.shape[0]), self.rows
        if k == 0:
            return self
        old, new = np.column_stack([self.phi, self.y]), np.column_stack([phi, y])
        if p + 1 < have + k and have <= p + 1 and not np.any(np.tril(old, -1)):
            top = np.zeros((p + 1, p + 1))
            top[:have] = old
            factor, _, _, info = scipy.linalg.lapack.dtpqrt(0, min(k, p + 1), top, new, overwrite_a=1, overwrite_b=1)
            if info != 0:  # an argument LAPACK refused: not reachable with the shapes above
                raise FloatingPointError(f"dtpqrt refused argument {-info}")
            r: FloatArray = np.triu(factor)
        else:  # a stack still short of p + 1 rows, or rows given by hand (not a QR's triangle)
            r = np.asarray(np.linalg.qr(np.vstack([old, new]), mode="r"))[: p + 1]
        return Stack(r[:, :p].copy(), r[:, p].copy(), self.count + k)


class ModeBank:
    """Estimates θ̂ [one row per slot] and the slot each mode reads and updates.

    ``ModeBank.per_mode(...)`` gives each mode its own slot (the thesis's eqs. 5.35–5.36);
    ``ModeBank.single(...)`` maps every mode to one shared slot (the "existing" law of sec. 5.5).
    ``robot_name``, ``nv``, ``parameter_names`` and ``kinematics`` (``kinematics(robot)``) identify the arm the
    estimates belong to. ``estimates`` [n_slots ×
    n_parameters] in the robot's θ layout (units: ``Robot.parameters``). Raises ConfigError (repeated mode names, a
    slot out of range, values not finite), ShapeError (``estimates`` not 2-D, a list of the wrong length).
    """

    def __init__(
        self,
        mode_names: Sequence[str],
        slot_of_mode: Sequence[int],
        estimates: ArrayLike,
        *,
        robot_name: str | None = None,
        nv: int | None = None,
        parameter_names: Sequence[str] | None = None,
        kinematics: Sequence[float] | None = None,
    ) -> None:
        self.mode_names = [str(m) for m in mode_names]
        if len(set(self.mode_names)) != len(self.mode_names):
            raise ConfigError("mode names", self.mode_names, "distinct names")
        self.slot_of_mode = np.array(slot_of_mode, dtype=int)
        est = _checks.array(estimates, "estimates")
        if est.ndim != 2:
            raise ShapeError("estimates", est.shape, "(n_slots, n_parameters)")
        if self.slot_of_mode.shape != (len(self.mode_names),):
            raise ShapeError("slot_of_mode", self.slot_of_mode.shape, (len(self.mode_names),))
        if self.slot_of_mode.min() < 0 or self.slot_of_mode.max() >= est.shape[0]:
            raise ConfigError("slot_of_mode", self.slot_of_mode.tolist(), f"slots in 0..{est.shape[0] - 1}")
        if parameter_names is not None and len(parameter_names) != est.shape[1]:
            raise ShapeError("parameter_names", (len(parameter_names),), (est.shape[1],))
        self.estimates: FloatArray = est
        #: one history stack per slot (concurrent learning); replaced, never changed in place
        self.stacks: list[Stack] = [Stack.empty(est.shape[1]) for _ in range(est.shape[0])]
        self.robot_name = robot_name
        self.nv = nv
        self.parameter_names = list(parameter_names) if parameter_names is not None else None
        #: each joint's placement in its parent and its axis (``model.identity.kinematics``; version 6; None: not known)
        self.kinematics = None if kinematics is None else check_kinematics(kinematics, nv)
        #: the modes whose slots detection created and took up for a payload no declared mode explained (version 3)
        self.found: tuple[str, ...] = ()
        #: found mode -> the detection hint it was found under (None: none), so that after a reload a slot belongs to
        #: its hint again (version 4)
        self.hints: dict[str, str | None] = {}
        #: mode -> where its slot's estimate came from (an identification's record), JSON values (version 4)
        self.provenance: dict[str, dict[str, object]] = {}

    @classmethod
    def per_mode(cls, initial: Mapping[str, ArrayLike], robot: Robot | None = None) -> ModeBank:
        """One slot per mode, starting from ``initial[mode]`` (θ, same length for all); raises as the constructor."""
        names = list(initial)
        est = np.array([np.asarray(initial[m], dtype=float) for m in names])
        return cls(names, range(len(names)), est, **_identity(robot))  # type: ignore[arg-type]

    @classmethod
    def from_identification(
        cls, identified: Mapping[str, Identification], robot: Robot | None = None,
        others: Mapping[str, ArrayLike] | None = None,
    ) -> ModeBank:
        """One slot per mode from its identification (``pa.identify`` on that mode's log), recorded in the bank's
        ``provenance``; ``others`` gives the modes without a log their starting estimates. ``robot`` (default: the
        first identification's) is the arm the bank belongs to: every θ must have its parameter layout. Raises
        ConfigError (no identification, another layout, a mode in both ``identified`` and ``others``)."""
        if not identified:
            raise ConfigError("from_identification", "no identification", "at least one mode's")
        first = next(iter(identified.values()))
        owner = robot if robot is not None else first.robot
        names = owner.parameter_names()
        initial: dict[str, ArrayLike] = {}
        for mode, ident in identified.items():
            if ident.robot.parameter_names() != names:
                raise ConfigError(f"identification of mode {mode!r}", f"{ident.robot.n_parameters} parameters",
                                  f"the {len(names)} of robot {owner.name!r} (identify it with the same friction)")
            initial[mode] = ident.theta
        for mode, theta in (others or {}).items():
            if mode in initial:
                raise ConfigError("others", mode, "modes without an identification")
            initial[mode] = theta
        bank = cls.per_mode(initial, owner)
        bank.provenance = {mode: ident.provenance() for mode, ident in identified.items()}
        return bank

    @classmethod
    def single(cls, mode_names: Sequence[str], initial: ArrayLike, robot: Robot | None = None) -> ModeBank:
        """One slot shared by every mode, starting from ``initial`` (θ); raises as the constructor."""
        est = np.atleast_2d(np.asarray(initial, dtype=float))
        return cls(mode_names, [0] * len(mode_names), est, **_identity(robot))  # type: ignore[arg-type]

    @property
    def n_slots(self) -> int:
        """Number of slots (rows of ``estimates``)."""
        return int(self.estimates.shape[0])

    @property
    def n_parameters(self) -> int:
        """Length of each θ̂."""
        return int(self.estimates.shape[1])

    def index(self, mode: str | int) -> int:
        """Index of a mode given by name or index; UnknownNameError for another (listing the valid ones)."""
        return _checks.mode_index(mode, self.mode_names)

    def slot(self, mode: str | int) -> int:
        """The slot a mode (name or index) reads and updates; UnknownNameError for an unknown mode."""
        return int(self.slot_of_mode[self.index(mode)])

    def estimate(self, mode: str | int) -> FloatArray:
        """A copy of the estimate θ̂ the mode (name or index) uses; UnknownNameError for an unknown mode."""
        out: FloatArray = self.estimates[self.slot(mode)].copy()
        return out

    def learnt(self) -> list[bool]:
        """Per mode, whether its slot's stack holds rows (what a saved bank learnt: a detector's candidate at once)."""
        return [self.stacks[int(slot)].rows > 0 for slot in self.slot_of_mode]

    def store(self, mode: str | int, theta: FloatArray) -> None:
        """Write θ (n_parameters entries, unchecked) into a mode's slot (only that slot changes; every mode sharing the
        slot sees it); UnknownNameError for an unknown mode."""
        self.estimates[self.slot(mode)] = theta

    def copy(self) -> ModeBank:
        """An independent copy: estimates, stacks, found modes, hints and provenance."""
        out = ModeBank(
            self.mode_names, self.slot_of_mode.tolist(), self.estimates.copy(), robot_name=self.robot_name,
            nv=self.nv, parameter_names=self.parameter_names, kinematics=self.kinematics,
        )
        out.stacks = list(self.stacks)  # stacks are immutable
        out.found = self.found
        out.hints = dict(self.hints)
        out.provenance = {mode: dict(record) for mode, record in self.provenance.items()}
        return out

    # ------------------------------------------------------------------ compatibility
    def check_compatible(self, robot: Robot, mode_names: Sequence[str]) -> None:
        """BankFileError unless this bank belongs to ``robot`` with exactly these modes: by its kinematics where the
        file has them (then the name may differ: the same arm loaded under another name), else by its name (an older
        file's bank, found the robot's by its name, then takes its kinematics: saved again, it has them)."""
        if self.nv is not None and self.nv != robot.nv:
            raise BankFileError(f"the bank was learnt on {self.robot_name!r}, an arm of {self.nv} joints; this one "
                                f"({robot.name!r}) has {robot.nv}")
        if self.parameter_names is not None and self.parameter_names != robot.parameter_names():
            theirs = set(self.parameter_names)
            other = next((n for n in robot.parameter_names() if n not in theirs), None)
            raise BankFileError("the bank's parameter layout differs from the robot's (other links or joints, or "
                                f"friction on one side only{f': {other!r} is not in the bank' if other else ''})")
        if self.n_parameters != robot.n_parameters:
            raise BankFileError(f"the bank has {self.n_parameters} parameters, the robot {robot.n_parameters}")
        if self.kinematics is not None:
            same_kinematics(self.kinematics, robot, self.robot_name)
        elif self.robot_name is not None and self.robot_name != robot.name:
            raise BankFileError(f"the bank was learnt on robot {self.robot_name!r}, not {robot.name!r} (a robot is "
                                "named after its file's stem unless given one: pa.Robot.from_urdf(path, name=...))")
        if list(mode_names) != self.mode_names:
            raise BankFileError(f"the bank's modes {self.mode_names} are not the controller's {list(mode_names)}: "
                                "the same names in the same order")
        if self.kinematics is None and self.robot_name is not None:
            self.kinematics = kinematics(robot)

    # ------------------------------------------------------------------ files
    def to_json(self) -> str:
        """The versioned JSON text of the bank (floats written exactly)."""
        return json.dumps(
            {
                "format": FORMAT,
                "version": VERSION,
                "robot": {"name": self.robot_name, "nv": self.nv, "parameter_names": self.parameter_names,
                          "kinematics": self.kinematics},
                "modes": self.mode_names,
                "slot_of_mode": self.slot_of_mode.tolist(),
                "estimates": self.estimates.tolist(),
                "stacks": [{"phi": st.phi.tolist(), "y": st.y.tolist(), "count": st.count} for st in self.stacks],
                "found": list(self.found),
                "hints": self.hints,
                "provenance": self.provenance,
            }
        )

    def save(self, path: str | Path) -> Path:
        """Write the bank atomically (readers see the old file or the new one, never part of one), with the
        permissions a new file gets under the user's umask; returns the path. ConfigError for a path that cannot be
        written (a folder, a missing or read-only folder, a read-only file), checked before writing."""
        return _files.atomic_write_bytes(path, self.to_json().encode(), "bank path")

    @classmethod
    def load(cls, path: str | Path, robot: Robot | None = None, mode_names: Sequence[str] | None = None) -> ModeBank:
        """Read a bank written by ``save``; with ``robot``/``mode_names``, refuse one that does not match.

        Raises BankFileError (no file, not JSON or not a bank, a version not read, a missing or malformed field, or
        another robot, parameter layout or mode list than those given)."""
        path = Path(path)
        if not path.is_file():
            raise BankFileError(f"no bank file at {path}")
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError, UnicodeDecodeError) as error:
            raise BankFileError(f"{path} is not a readable bank file: {error}") from error
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise BankFileError(f"{path} is not a {FORMAT} file")
        if data.get("version") not in READABLE:
            raise BankFileError(f"{path} has bank format version {data.get('version')!r}; this library reads "
                                f"{', '.join(map(str, READABLE))}")
        try:
            info = data["robot"]
            placements = info["kinematics"] if data["version"] >= 6 else None
            bank = cls(
                data["modes"], data["slot_of_mode"], data["estimates"], robot_name=info["name"], nv=info["nv"],
                parameter_names=info["parameter_names"], kinematics=placements,
            )
            if data["version"] >= 2:
                bank.stacks = _stacks(data["stacks"], bank.n_slots, bank.n_parameters, path, data["version"] >= 5)
            if data["version"] >= 3:
                bank.found = _found(data["found"], bank.mode_names, path)
            if data["version"] >= 4:
                bank.hints = _hints(data["hints"], bank.found, path)
                bank.provenance = _provenance(data["provenance"], bank.mode_names, path)
        except ConfigError as error:
            raise BankFileError(f"{path} holds a malformed bank: {error}") from error
        except (KeyError, TypeError) as error:
            raise BankFileError(f"{path} is missing a field of the bank format: {error}") from error
        except ValueError as error:  # a stack's rows of the wrong length
            raise BankFileError(f"{path} holds a malformed stack: {error}") from error
        if robot is not None:
            bank.check_compatible(robot, mode_names if mode_names is not None else bank.mode_names)
        return bank


def _stacks(entries: object, slots: int, p: int, path: Path, counted: bool) -> list[Stack]:
    """The stacks of a version-2 file, checked: one per slot, rows of p finite numbers and as many values, and from
    version 5 the count of rows summarised (a whole number, at least the rows)."""
    if not isinstance(entries, list) or len(entries) != slots:
        raise BankFileError(f"{path}: 'stacks' must hold one entry per slot ({slots})")
    out = []
    for slot, entry in enumerate(entries):
        phi = np.asarray(entry["phi"], dtype=float).reshape(-1, p) if entry["phi"] else np.zeros((0, p))
        y = np.asarray(entry["y"], dtype=float).reshape(-1)
        if phi.shape[0] != y.shape[0] or not (np.isfinite(phi).all() and np.isfinite(y).all()):
            raise BankFileError(f"{path}: the stack of slot {slot} is malformed (rows {phi.shape}, values {y.shape})")
        if counted and "count" not in entry:
            raise BankFileError(f"{path}: the stack of slot {slot} has no count (version 5 records how many rows "
                                "each stack summarises)")
        count = entry["count"] if counted else phi.shape[0]
        if isinstance(count, bool) or not isinstance(count, int) or count < phi.shape[0]:
            raise BankFileError(f"{path}: the stack of slot {slot} has count {count!r}; expected a whole number of "
                                f"rows, at least its {phi.shape[0]}")
        out.append(Stack(phi, y, count))
    return out


def _found(entry: object, modes: Sequence[str], path: Path) -> tuple[str, ...]:
    """The found modes of a version-3 file, checked: distinct names of the bank's modes."""
    if not isinstance(entry, list) or not all(isinstance(m, str) and m in modes for m in entry) or len(
            set(entry)) != len(entry):
        raise BankFileError(f"{path}: 'found' must list distinct modes of the bank ({', '.join(modes)}), "
                            f"got {entry!r}")
    return tuple(entry)


def _hints(entry: object, found: Sequence[str], path: Path) -> dict[str, str | None]:
    """The hints of a version-4 file, checked: a hint name (or null) per found mode, for found modes only."""
    if not isinstance(entry, dict) or not all(m in found and (h is None or isinstance(h, str))
                                              for m, h in entry.items()):
        raise BankFileError(f"{path}: 'hints' must map found modes ({', '.join(found) or 'none'}) to a hint or "
                            f"null, got {entry!r:.200}")
    return {str(m): h for m, h in entry.items()}


def _provenance(entry: object, modes: Sequence[str], path: Path) -> dict[str, dict[str, object]]:
    """The provenance of a version-4 file, checked: a record (a JSON object) per mode of the bank, or none."""
    if not isinstance(entry, dict) or not all(m in modes and isinstance(r, dict) for m, r in entry.items()):
        raise BankFileError(f"{path}: 'provenance' must map modes of the bank ({', '.join(modes)}) to records, "
                            f"got {entry!r:.200}")
    return {str(m): dict(r) for m, r in entry.items()}


def _identity(robot: Robot | None) -> dict[str, object]:
    if robot is None:
        return {}
    return {"robot_name": robot.name, "nv": robot.nv, "parameter_names": robot.parameter_names(),
            "kinematics": kinematics(robot)}
