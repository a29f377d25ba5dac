"""Reading a robot's log from a CSV file, an NPZ archive or a ROS 2 bag; writing CSV and NPZ; matching a model.

CSV: a header line, then one line per sample; lines starting with ``#`` are comments. Columns: ``t`` [s], and for
each joint ``q_<joint>``, optionally ``v_<joint>`` (all joints or none), and ``tau_<joint>``; the prefix ends at
the first underscore (``q_shoulder_pan_joint`` is joint ``shoulder_pan_joint``). NPZ: arrays ``t`` (N,), ``q``,
``tau`` and optionally ``v`` (N, n), ``joint_names`` (n,) strings; no pickled objects. A ROS 2 bag (a folder with
``metadata.yaml``, or one ``.mcap`` or ``.db3`` file): the ``sensor_msgs/msg/JointState`` messages of one topic,
read with ``rosbags`` (no ROS install). Every reader refuses a non-finite value and a time that steps back.
"""

from __future__ import annotations

import csv
import io
import zipfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import Reader, ReaderError
from rosbags.typesys import Stores, get_typestore

from piecewise_adaptive._files import atomic_write_bytes
from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.model.robot import Robot

JOINT_STATE = "sensor_msgs/msg/JointState"
_PREFIXES = ("q", "v", "tau")
_NPZ_ARRAYS = ("t", "q", "v", "tau", "joint_names")
_BAG_SUFFIXES = (".mcap", ".db3")
_FORMATS = "a .csv file, an .npz archive, a ROS 2 bag folder (with metadata.yaml), or a .mcap or .db3 bag file"


# ---------------------------------------------------------------------------------------------------- checks
def check_time(t: FloatArray, source: object, row: str = "row") -> None:
    """LogError unless every stamp ``t`` [s] is finite and none is earlier than the one before (equal is allowed).

    ``row`` is what one sample is called in the message (a bag's samples are messages).
    """
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise LogError(source, f"t at {row} {int(bad[0])} is {float(t[bad[0]])}: time must be finite")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise LogError(source, f"t steps back at {row} {i}: {float(t[i])!r} s after {float(t[i - 1])!r} s at {row} "
                               f"{i - 1} (a log that steps back in time is broken; it is not sorted for you)")


def check_log(log: JointLog, row: str = "row") -> None:
    """LogError unless ``log``'s arrays have matching shapes and finite values, and its times never step back."""
    n, names = log.n_samples, log.joint_names
    if log.t.ndim != 1 or n == 0:
        raise LogError(log.source, f"t has shape {log.t.shape}: expected (N,) with N ≥ 1, one stamp per sample")
    if not names or len(set(names)) != len(names) or not all(names):
        raise LogError(log.source, f"joint names {list(names)}: expected distinct, non-empty names")
    arrays = {"q": log.q, "tau": log.tau} if log.v is None else {"q": log.q, "v": log.v, "tau": log.tau}
    for key, array in arrays.items():
        if array.shape != (n, len(names)):
            raise LogError(log.source, f"{key} has shape {array.shape}: expected ({n}, {len(names)}), one {row} per "
                                       f"sample and one column per joint {list(names)}")
        bad = np.argwhere(~np.isfinite(array))
        if bad.size:
            i, j = (int(x) for x in bad[0])
            raise LogError(log.source, f"{key} at {row} {i}, joint {names[j]!r} is {array[i, j]}: values must be "
                                       f"finite ({len(bad)} such value{'s' if len(bad) > 1 else ''} in {key})")
    check_time(log.t, log.source, row)


# ---------------------------------------------------------------------------------------------------- reading
def read_log(path: str | Path, *, topic: str | None = None, mode: str | None = None) -> JointLog:
    """The log at ``path``: a CSV file, an NPZ archive or a ROS 2 bag (see the module's docstring).

    ``topic`` picks the JointState topic of a bag (needed only where it holds several); ``mode`` is the working mode
    the recording belongs to, kept in the log for the identification's record. Raises LogError (no such file, an
    unknown kind of file, a malformed or unreadable log, a bag with several JointState topics and no ``topic``).
    """
    path = Path(path)
    if not path.exists():
        raise LogError(path, "no such file or folder")
    is_bag = path.is_dir() or path.suffix.lower() in _BAG_SUFFIXES
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise LogError(path, f"a folder without metadata.yaml is not a ROS 2 bag; expected {_FORMATS}")
    if topic is not None and not is_bag:
        raise LogError(path, f"topic={topic!r} picks a topic of a ROS 2 bag; this is not one")
    suffix = path.suffix.lower()
    if is_bag:
        return _read_bag(path, topic, mode)
    if suffix == ".csv":
        return _read_csv(path, mode)
    if suffix == ".npz":
        return _read_npz(path, mode)
    raise LogError(path, f"unknown kind of log {suffix!r}: expected {_FORMATS}")


def _lines(path: Path) -> Iterator[tuple[int, str]]:
    """The (line number, text) of each line that is neither a comment (``#``) nor blank."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(path, f"cannot be read as UTF-8 text ({exc})") from exc
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            yield number, line


def _csv_columns(path: Path, header: list[str]) -> tuple[list[str], dict[str, dict[str, int]]]:
    """The joints in the order of their ``q_`` columns, and each quantity's column index by joint (``t``: ``""``)."""
    seen: dict[str, int] = {}
    for i, name in enumerate(header):
        if name in seen:
            raise LogError(path, f"column {name!r} appears twice (columns {seen[name]} and {i})")
        seen[name] = i
    if "t" not in seen:
        raise LogError(path, f"no column 't' [s] in the header {header}")
    columns: dict[str, dict[str, int]] = {p: {} for p in _PREFIXES}
    columns["t"] = {"": seen["t"]}
    for i, name in enumerate(header):
        if name == "t":
            continue
        prefix, _, joint = name.partition("_")
        if prefix not in columns or not joint:
            raise LogError(path, f"column {name!r}: expected 't', 'q_<joint>', 'v_<joint>' or 'tau_<joint>'")
        columns[prefix][joint] = i
    joints = list(columns["q"])
    if not joints:
        raise LogError(path, "no 'q_<joint>' column: a log needs at least one joint's position")
    for prefix in ("v", "tau"):
        if stray := [j for j in columns[prefix] if j not in columns["q"]]:
            raise LogError(path, f"column {prefix}_{stray[0]!r} has no q_{stray[0]} column (joints with q: {joints})")
    if missing := [j for j in joints if j not in columns["tau"]]:
        raise LogError(path, f"column 'tau_{missing[0]}' missing: every joint with q_ needs its torque"
                             f" (missing for {missing})")
    if columns["v"] and (missing := [j for j in joints if j not in columns["v"]]):
        raise LogError(path, f"column 'v_{missing[0]}' missing: give v_ for every joint or for none"
                             f" (missing for {missing})")
    return joints, columns


def _read_csv(path: Path, mode: str | None) -> JointLog:
    lines = _lines(path)
    first = next(lines, None)
    if first is None:
        raise LogError(path, "empty: no header line")
    header = [h.strip() for h in next(csv.reader([first[1]]))]
    joints, columns = _csv_columns(path, header)
    rows: list[list[float]] = []
    for number, line in lines:
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            raise LogError(path, f"row {len(rows)} (line {number}) has {len(cells)} cells: expected {len(header)}, "
                                 "one per column of the header")
        values = []
        for i, cell in enumerate(cells):
            try:
                value = float(cell)
            except ValueError:
                value = float("nan")
            if not np.isfinite(value):
                raise LogError(path, f"row {len(rows)} (line {number}), column {header[i]!r}: {cell.strip()!r} is "
                                     "not a finite number")
            values.append(value)
        rows.append(values)
    if not rows:
        raise LogError(path, "no samples: only a header")
    table = np.array(rows, dtype=float)

    def block(prefix: str) -> FloatArray:
        return table[:, [columns[prefix][j] for j in joints]]

    t = table[:, columns["t"][""]]
    check_time(t, path)
    return JointLog(t, block("q"), block("v") if columns["v"] else None, block("tau"), tuple(joints), str(path), mode)


def _read_npz(path: Path, mode: str | None) -> JointLog:
    try:
        archive = np.load(path, allow_pickle=False)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise LogError(path, f"not an NPZ archive ({exc})") from exc
    with archive:
        if unknown := [k for k in archive.files if k not in _NPZ_ARRAYS]:
            raise LogError(path, f"unknown array {unknown[0]!r}: expected {list(_NPZ_ARRAYS)} (v optional)")
        if missing := [k for k in _NPZ_ARRAYS if k != "v" and k not in archive.files]:
            raise LogError(path, f"array {missing[0]!r} missing: expected {list(_NPZ_ARRAYS)} (v optional)")
        arrays: dict[str, np.ndarray[Any, Any]] = {}
        for key in archive.files:
            try:
                arrays[key] = archive[key]
            except ValueError as exc:  # an object array, refused by allow_pickle=False
                raise LogError(path, f"array {key!r} holds pickled Python objects, which are not read (numbers and "
                                     "strings only)") from exc
    names = arrays["joint_names"]
    if names.dtype.kind != "U" or names.ndim != 1 or names.size == 0:
        raise LogError(path, f"joint_names has dtype {names.dtype} and shape {names.shape}: expected (n,) strings")
    joints = tuple(str(n) for n in names)
    t = arrays["t"]
    if t.ndim != 1 or t.size == 0:
        raise LogError(path, f"array 't' has shape {t.shape}: expected (N,) with N ≥ 1, one stamp per sample")
    for key, array in arrays.items():
        if key != "joint_names" and array.dtype.kind not in "fiu":
            raise LogError(path, f"array {key!r} has dtype {array.dtype}: expected numbers")
        if key not in ("t", "joint_names") and array.shape != (t.size, len(joints)):
            raise LogError(path, f"array {key!r} has shape {array.shape}: expected ({t.size}, {len(joints)}), "
                                 f"{t.size} samples of the joints {list(joints)}")
    floats = {k: np.asarray(a, dtype=float) for k, a in arrays.items() if k != "joint_names"}
    log = JointLog(floats["t"], floats["q"], floats.get("v"), floats["tau"], joints, str(path), mode)
    check_log(log)
    return log


# ---------------------------------------------------------------------------------------------------- ROS 2 bags
def _read_bag(path: Path, topic: str | None, mode: str | None) -> JointLog:
    typestore = get_typestore(Stores.LATEST)
    try:
        with Reader(path) as reader:
            states = sorted({c.topic for c in reader.connections if c.msgtype == JOINT_STATE})
            if topic is None:
                if len(states) != 1:
                    raise LogError(path, f"{len(states)} JointState topics {states}: pass topic= one of them"
                                   if states else f"no {JOINT_STATE} topic (topics: {sorted(reader.topics)})")
                topic = states[0]
            elif topic not in states:
                raise LogError(path, f"topic {topic!r} is not a JointState topic of the bag: expected one of {states}")
            connections = [c for c in reader.connections if c.topic == topic and c.msgtype == JOINT_STATE]
            messages = [(stamp, typestore.deserialize_cdr(raw, JOINT_STATE))
                        for _, stamp, raw in reader.messages(connections=connections)]
    except ReaderError as exc:
        raise LogError(path, f"cannot be read as a ROS 2 bag ({exc})") from exc
    return _joint_states(f"{path}:{topic}", messages, mode)


def _joint_states(source: str, messages: list[tuple[int, Any]], mode: str | None) -> JointLog:
    """The log of JointState ``messages`` (receive time [ns], message), each reordered to the first one's joints."""
    if not messages:
        raise LogError(source, "no messages")
    names = tuple(str(n) for n in messages[0][1].name)
    if not names or len(set(names)) != len(names):
        raise LogError(source, f"message 0 names joints {list(names)}: expected distinct names, at least one")
    n, m = len(names), len(messages)
    q, tau = np.empty((m, n)), np.empty((m, n))
    v: FloatArray | None = np.empty((m, n))
    header_ns = np.empty(m, dtype=np.int64)
    receive_ns = np.empty(m, dtype=np.int64)
    with_velocity = [len(msg.velocity) > 0 for _, msg in messages]
    if not any(with_velocity):
        v = None
    extra: set[str] = set()
    for k, (received, msg) in enumerate(messages):
        index = {str(name): i for i, name in enumerate(msg.name)}
        if missing := [j for j in names if j not in index]:
            raise LogError(source, f"message {k} has no joint {missing[0]!r} (it names {list(index)}; message 0 "
                                   f"named {list(names)})")
        extra.update(set(index) - set(names))
        columns = [index[j] for j in names]
        for field, size in (("position", len(msg.position)), ("effort", len(msg.effort))):
            if size != len(msg.name):
                raise LogError(source, f"message {k} carries {size} {field} values for {len(msg.name)} joints: "
                                       f"every message needs its {field}")
        if v is not None and len(msg.velocity) != len(msg.name):
            raise LogError(source, f"message {k} carries {len(msg.velocity)} velocity values for {len(msg.name)} "
                                   "joints: give velocity in every message or in none")
        q[k], tau[k] = np.asarray(msg.position)[columns], np.asarray(msg.effort)[columns]
        if v is not None:
            v[k] = np.asarray(msg.velocity)[columns]
        header_ns[k] = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        receive_ns[k] = received
    notes: list[str] = []
    stamps = header_ns
    if not header_ns.any():
        stamps = receive_ns
        notes.append("every header stamp is zero: t is the bag's receive time")
    t = (stamps - stamps[0]).astype(float) * 1e-9
    notes.append(f"t [s] counts from {int(stamps[0]) // 1_000_000_000}.{int(stamps[0]) % 1_000_000_000:09d} s "
                 "(the first message's stamp)")
    if extra:
        notes.append(f"joints named only after message 0, dropped: {sorted(extra)}")
    log = JointLog(t, q, v, tau, names, source, mode, tuple(notes))
    check_log(log, "message")
    return log


# ---------------------------------------------------------------------------------------------------- writing
def write_log(log: JointLog, path: str | Path) -> Path:
    """Save ``log`` as CSV or NPZ (by ``path``'s suffix), atomically; its source, mode and notes are not stored.

    Returns the path written. Raises LogError (another suffix, a malformed log, a joint name with a line break in a
    CSV), ConfigError (a path that cannot be written).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise LogError(path, f"write_log writes .csv or .npz files, not {suffix or 'a name without suffix'!r}")
    check_log(log)
    if suffix == ".csv":
        if bad := [j for j in log.joint_names if any(c in j for c in "\r\n")]:
            raise LogError(path, f"joint name {bad[0]!r} holds a line break, which a CSV header cannot")
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        blocks = [("q", log.q), ("v", log.v), ("tau", log.tau)]
        writer.writerow(["t"] + [f"{p}_{j}" for p, b in blocks if b is not None for j in log.joint_names])
        table = np.column_stack([log.t] + [b for _, b in blocks if b is not None])
        writer.writerows([repr(float(x)) for x in row] for row in table)
        return atomic_write_bytes(path, text.getvalue().encode("utf-8"), "log file")
    arrays: dict[str, np.ndarray[Any, Any]] = {"t": log.t, "q": log.q, "tau": log.tau,
                                                "joint_names": np.array(log.joint_names, dtype=str)}
    if log.v is not None:
        arrays["v"] = log.v
    data = io.BytesIO()
    np.savez(data, allow_pickle=False, **arrays)
    return atomic_write_bytes(path, data.getvalue(), "log file")


# ---------------------------------------------------------------------------------------------------- the model
def match_joints(log: JointLog, robot_or_names: Robot | Sequence[str]) -> JointLog:
    """``log`` with its columns in the model's joint order; joints the model lacks (a gripper's fingers) dropped.

    A model joint missing from the log is a LogError naming it and listing the log's joints.
    """
    if isinstance(robot_or_names, str):
        raise LogError(log.source, f"match_joints takes a Robot or a list of joint names, not the string "
                                   f"{robot_or_names!r}")
    names = list(robot_or_names.joint_names if isinstance(robot_or_names, Robot) else robot_or_names)
    if len(set(names)) != len(names):
        raise LogError(log.source, f"the model's joint names {names} repeat a name")
    if missing := [n for n in names if n not in log.joint_names]:
        raise LogError(log.source, f"model joint{'s' if len(missing) > 1 else ''} {missing} not in the log "
                                   f"(the log's joints: {list(log.joint_names)})")
    matched = log.reordered(names)
    if dropped := [n for n in log.joint_names if n not in names]:
        return JointLog(matched.t, matched.q, matched.v, matched.tau, matched.joint_names, matched.source,
                        matched.mode, (*matched.notes, f"joints not in the model, dropped: {dropped}"))
    return matched
