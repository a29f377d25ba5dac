"""read_log, write_log and match_joints: CSV, NPZ and ROS 2 bags (written here with rosbags, no ROS install)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

import piecewise_adaptive as pa
from piecewise_adaptive.errors import ConfigError, LogError
from piecewise_adaptive.identification.log import JointLog
from piecewise_adaptive.identification.log_files import match_joints, read_log, write_log

JOINTS = ("shoulder_pan_joint", "elbow_joint", "wrist_1_joint")  # underscores: the prefix ends at the first one
TYPESTORE = get_typestore(Stores.LATEST)
JointState = TYPESTORE.types["sensor_msgs/msg/JointState"]
Header = TYPESTORE.types["std_msgs/msg/Header"]
Time = TYPESTORE.types["builtin_interfaces/msg/Time"]


def a_log(rng: np.random.Generator, n: int = 12, velocity: bool = True) -> JointLog:
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, n))
    t[3] = t[2]  # equal consecutive stamps are allowed
    shape = (n, len(JOINTS))
    return JointLog(t, rng.normal(size=shape), rng.normal(size=shape) if velocity else None,
                    rng.normal(size=shape) * 10, JOINTS, "test")


def assert_same(a: JointLog, b: JointLog) -> None:
    assert a.joint_names == b.joint_names
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    assert (a.v is None) == (b.v is None)
    if a.v is not None and b.v is not None:
        np.testing.assert_array_equal(a.v, b.v)


# ---------------------------------------------------------------------------------------------------- CSV
@pytest.mark.parametrize("velocity", [True, False])
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_write_then_read_gives_the_same_log_bit_for_bit(tmp_path, rng, velocity, suffix):
    log = a_log(rng, velocity=velocity)
    path = write_log(log, tmp_path / f"log{suffix}")
    back = read_log(path, mode="payload_2kg")
    assert_same(back, log)
    assert back.mode == "payload_2kg"
    assert back.source == str(path)


def test_csv_columns_in_any_order_with_comments_and_underscored_joint_names(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("# recorded on the bench\n"
                    "tau_elbow_joint,q_shoulder_pan_joint, t ,q_elbow_joint,tau_shoulder_pan_joint\n"
                    "# a comment between rows\n"
                    "5.0,1.0,0.0,2.0,4.0\n"
                    "\n"
                    "5.5,1.5,0.001,2.5,4.5\n")
    log = read_log(path)
    assert log.joint_names == ("shoulder_pan_joint", "elbow_joint")  # the order of the q_ columns
    np.testing.assert_array_equal(log.t, [0.0, 0.001])
    np.testing.assert_array_equal(log.q, [[1.0, 2.0], [1.5, 2.5]])
    np.testing.assert_array_equal(log.tau, [[4.0, 5.0], [4.5, 5.5]])
    assert log.v is None


@pytest.mark.parametrize(("text", "expected"), [
    ("t,q_a_b,q_c\n0,1,2\n", r"column 'tau_a_b' missing.*\['a_b', 'c'\]"),
    ("t,q_a,tau_a,v_a,q_b,tau_b\n0,1,2,3,4,5\n", r"column 'v_b' missing: give v_ for every joint or for none"),
    ("t,q_a,tau_a\n0,1,2\n0.001,nan,2\n", r"row 1 \(line 3\), column 'q_a': 'nan' is not a finite number"),
    ("t,q_a,tau_a\n0,1,2\n0.001,1,x2\n", r"row 1 \(line 3\), column 'tau_a': 'x2' is not a finite number"),
    ("t,q_a,tau_a\n0,1,2\n0.001,1,inf\n", r"column 'tau_a': 'inf' is not a finite number"),
    ("t,q_a,tau_a\n0,1,2\n0.001,1\n", r"row 1 \(line 3\) has 2 cells: expected 3"),
    ("t,q_a,tau_a\n0,1,2\n0.002,1,2\n0.001,1,2\n", r"t steps back at row 2: 0.001 s after 0.002 s at row 1"),
    ("q_a,tau_a\n1,2\n", r"no column 't'"),
    ("t,q_a,tau_a,Q_b\n0,1,2,3\n", r"column 'Q_b': expected 't', 'q_<joint>', 'v_<joint>' or 'tau_<joint>'"),
    ("t,q_a,tau_a,q_a\n0,1,2,3\n", r"column 'q_a' appears twice"),
    ("t,q_a,tau_a,tau_b\n0,1,2,3\n", r"column tau_'b' has no q_b column"),
    ("t,tau_a\n0,1\n", r"no 'q_<joint>' column"),
    ("t,q_a,tau_a\n", r"no samples: only a header"),
    ("# only a comment\n", r"empty: no header line"),
])
def test_a_bad_csv_is_refused_naming_the_column_and_row(tmp_path, text, expected):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(LogError, match=expected):
        read_log(path)


# ---------------------------------------------------------------------------------------------------- NPZ
def npz(path: Path, **arrays: object) -> Path:
    np.savez(path, **arrays)  # type: ignore[arg-type]
    return path


def npz_arrays(n: int = 4) -> dict[str, object]:
    return {"t": np.arange(n) * 1e-3, "q": np.zeros((n, 2)), "tau": np.ones((n, 2)),
            "joint_names": np.array(["a", "b"])}


def test_npz_without_velocity_reads_v_none(tmp_path):
    log = read_log(npz(tmp_path / "log.npz", **npz_arrays()))
    assert log.v is None
    assert log.joint_names == ("a", "b")
    np.testing.assert_array_equal(log.tau, np.ones((4, 2)))


@pytest.mark.parametrize(("change", "expected"), [
    ({"q": np.array([[None, 1]] * 4, dtype=object)}, r"array 'q' holds pickled Python objects"),
    ({"q": np.zeros((4, 3))}, r"array 'q' has shape \(4, 3\): expected \(4, 2\)"),
    ({"v": np.zeros((3, 2))}, r"array 'v' has shape \(3, 2\): expected \(4, 2\)"),
    ({"t": np.zeros((4, 1))}, r"array 't' has shape \(4, 1\): expected \(N,\)"),
    ({"tau": np.array([[1, 1], [1, 1], [1, np.inf], [1, 1]])}, r"tau at row 2, joint 'b' is inf"),
    ({"q": np.array([[0, 0], [0, 0], [0, 0], [np.nan, 0]])}, r"q at row 3, joint 'a' is nan"),
    ({"t": np.array([0.0, 2e-3, 1e-3, 3e-3])}, r"t steps back at row 2"),
    ({"joint_names": np.array([1, 2])}, r"joint_names has dtype int64"),
    ({"joint_names": np.array(["a", "a"])}, r"joint names \['a', 'a'\]: expected distinct"),
    ({"q": np.array([["x", "y"]] * 4)}, r"array 'q' has dtype <U1: expected numbers"),
    ({"qd": np.zeros((4, 2))}, r"unknown array 'qd'"),
])
def test_a_bad_npz_is_refused_naming_the_array_row_and_joint(tmp_path, change, expected):
    with pytest.raises(LogError, match=expected):
        read_log(npz(tmp_path / "bad.npz", **{**npz_arrays(), **change}))


def test_an_npz_without_tau_is_refused(tmp_path):
    arrays = npz_arrays()
    del arrays["tau"]
    with pytest.raises(LogError, match=r"array 'tau' missing"):
        read_log(npz(tmp_path / "bad.npz", **arrays))


def test_a_file_that_is_not_an_npz_archive_is_refused(tmp_path):
    path = tmp_path / "bad.npz"
    path.write_bytes(b"not a zip archive")
    with pytest.raises(LogError, match="not an NPZ archive"):
        read_log(path)


# ---------------------------------------------------------------------------------------------------- paths
def test_read_log_names_what_it_reads(tmp_path):
    (tmp_path / "folder").mkdir()
    (tmp_path / "log.txt").write_text("t\n")
    (tmp_path / "log.csv").write_text("t,q_a,tau_a\n0,1,2\n")
    with pytest.raises(LogError, match="no such file or folder"):
        read_log(tmp_path / "missing.csv")
    with pytest.raises(LogError, match=r"without metadata\.yaml is not a ROS 2 bag"):
        read_log(tmp_path / "folder")
    with pytest.raises(LogError, match=r"unknown kind of log '.txt': expected a .csv file, an .npz archive"):
        read_log(tmp_path / "log.txt")
    with pytest.raises(LogError, match=r"topic='/joint_states' picks a topic of a ROS 2 bag"):
        read_log(tmp_path / "log.csv", topic="/joint_states")


def test_write_log_refuses_before_touching_the_file(tmp_path, rng):
    path = write_log(a_log(rng), tmp_path / "log.csv")
    before = path.read_bytes()
    bad = a_log(rng)
    bad.q[5, 1] = np.nan
    with pytest.raises(LogError, match=r"q at row 5, joint 'elbow_joint' is nan"):
        write_log(bad, path)
    with pytest.raises(LogError, match=r"writes .csv or .npz files, not '.txt'"):
        write_log(a_log(rng), tmp_path / "log.txt")
    with pytest.raises(ConfigError, match="does not exist"):
        write_log(a_log(rng), tmp_path / "no" / "log.csv")
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_a_crash_while_writing_keeps_the_previous_file(tmp_path, rng, monkeypatch):
    path = write_log(a_log(rng), tmp_path / "log.npz")
    before = path.read_bytes()

    def crash(src: object, dst: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        write_log(a_log(rng, n=30), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.npz"]  # no temporary file left


# ---------------------------------------------------------------------------------------------------- ROS 2 bags
def message(names, q, v, tau, sec=0, nanosec=0):
    return JointState(header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=""), name=list(names),
                      position=np.asarray(q, dtype=float), velocity=np.asarray(v, dtype=float),
                      effort=np.asarray(tau, dtype=float))


def write_bag(path: Path, topics: dict[str, list[tuple[int, object]]], plugin: StoragePlugin,
              msgtype: str = "sensor_msgs/msg/JointState") -> Path:
    """A bag at ``path`` holding, per topic, the (receive time [ns], message) pairs."""
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for topic, messages in topics.items():
            connection = writer.add_connection(topic, msgtype, typestore=TYPESTORE)
            for stamp, msg in messages:
                writer.write(connection, stamp, TYPESTORE.serialize_cdr(msg, msgtype))
    return path


def log_messages(log: JointLog, rng: np.random.Generator, start_ns: int = 1_700_000_000_123_456_789):
    """The log as JointState messages, each after the first naming the joints in its own shuffled order."""
    out = []
    for i in range(log.n_samples):
        order = rng.permutation(log.n_joints) if i else np.arange(log.n_joints)
        ns = start_ns + round(log.t[i] * 1e9)
        v = [] if log.v is None else log.v[i, order]
        out.append((ns + 250_000, message([log.joint_names[j] for j in order], log.q[i, order], v, log.tau[i, order],
                                          ns // 1_000_000_000, ns % 1_000_000_000)))
    return out


PLUGINS = [pytest.param(StoragePlugin.SQLITE3, id="sqlite3"), pytest.param(StoragePlugin.MCAP, id="mcap")]


@pytest.mark.parametrize("plugin", PLUGINS)
@pytest.mark.parametrize("velocity", [True, False])
def test_a_bag_reads_back_reordered_by_name_whatever_path_names_it(tmp_path, rng, plugin, velocity):
    log = a_log(rng, velocity=velocity)
    log = JointLog(np.round((log.t - log.t[0]) * 1e9) * 1e-9, log.q, log.v, log.tau, log.joint_names)
    bag = write_bag(tmp_path / "bag", {"/joint_states": log_messages(log, rng)}, plugin)
    storage = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    for path in (bag, storage):  # the bag's folder, or its one storage file
        back = read_log(path)
        assert_same(back, log)
        assert back.source == f"{path}:/joint_states"
        assert any("counts from 1700000000.123456789 s" in note for note in back.notes)


@pytest.mark.parametrize("plugin", PLUGINS)
def test_a_bag_with_zero_header_stamps_falls_back_on_the_receive_time(tmp_path, plugin):
    msgs = [(5_000_000_000 + k * 2_000_000, message(["a"], [k], [], [0.5])) for k in range(3)]
    back = read_log(write_bag(tmp_path / "bag", {"/joint_states": msgs}, plugin))
    np.testing.assert_allclose(back.t, [0.0, 2e-3, 4e-3], rtol=0, atol=1e-15)
    assert any("every header stamp is zero: t is the bag's receive time" in n for n in back.notes)
    assert back.v is None


def test_a_bag_picks_its_only_joint_state_topic_and_refuses_to_guess_between_two(tmp_path):
    one = [(1, message(["a"], [1.0], [0.0], [2.0], sec=1))]
    two = [(1, message(["b"], [3.0], [0.0], [4.0], sec=1))]
    bag = write_bag(tmp_path / "bag", {"/arm/joint_states": one, "/gripper/joint_states": two}, StoragePlugin.MCAP)
    with pytest.raises(LogError, match=r"2 JointState topics \['/arm/joint_states', '/gripper/joint_states'\]: "
                                       r"pass topic= one of them"):
        read_log(bag)
    assert read_log(bag, topic="/gripper/joint_states").joint_names == ("b",)
    with pytest.raises(LogError, match=r"topic '/tf' is not a JointState topic of the bag: expected one of"):
        read_log(bag, topic="/tf")


def test_a_bag_without_joint_states_says_which_topics_it_has(tmp_path):
    string = TYPESTORE.types["std_msgs/msg/String"]
    bag = write_bag(tmp_path / "bag", {"/chatter": [(1, string(data="hi"))]}, StoragePlugin.SQLITE3,
                    msgtype="std_msgs/msg/String")
    with pytest.raises(LogError, match=r"no sensor_msgs/msg/JointState topic \(topics: \['/chatter'\]\)"):
        read_log(bag)


@pytest.mark.parametrize(("messages", "expected"), [
    ([message(["a", "b"], [1, 2], [0, 0], [3, 4], sec=1), message(["b"], [2], [0], [4], sec=2)],
     r"message 1 has no joint 'a' \(it names \['b'\]; message 0 named \['a', 'b'\]\)"),
    ([message(["a"], [1], [0], [3], sec=1), message(["a"], [1], [0], [], sec=2)],
     r"message 1 carries 0 effort values for 1 joints: every message needs its effort"),
    ([message(["a"], [1], [0], [3], sec=1), message(["a"], [1], [], [3], sec=2)],
     r"message 1 carries 0 velocity values for 1 joints: give velocity in every message or in none"),
    ([message(["a"], [1], [0], [3], sec=2), message(["a"], [1], [0], [3], sec=1)],
     r"t steps back at message 1: -1.0 s after 0.0 s at message 0"),
    ([message(["a"], [1], [0], [3], sec=1), message(["a"], [np.nan], [0], [3], sec=2)],
     r"q at message 1, joint 'a' is nan"),
])
def test_a_bad_bag_is_refused_naming_the_message(tmp_path, messages, expected):
    bag = write_bag(tmp_path / "bag", {"/joint_states": list(enumerate(messages))}, StoragePlugin.SQLITE3)
    with pytest.raises(LogError, match=expected):
        read_log(bag)


def test_joints_named_only_in_later_messages_are_dropped_with_a_note(tmp_path):
    msgs = [message(["a"], [1], [0], [3], sec=1), message(["finger", "a"], [0.01, 2], [0, 0], [5, 4], sec=2)]
    back = read_log(write_bag(tmp_path / "bag", {"/joint_states": list(enumerate(msgs))}, StoragePlugin.SQLITE3))
    np.testing.assert_array_equal(back.q, [[1.0], [2.0]])
    assert "joints named only after message 0, dropped: ['finger']" in back.notes


def test_a_damaged_bag_is_a_log_error(tmp_path):
    bag = write_bag(tmp_path / "bag", {"/joint_states": [(1, message(["a"], [1], [0], [3], sec=1))]},
                    StoragePlugin.SQLITE3)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(LogError, match="cannot be read as a ROS 2 bag"):
        read_log(bag)


# ---------------------------------------------------------------------------------------------------- the model
def test_match_joints_orders_the_columns_like_the_model_and_drops_the_rest(rng):
    log = a_log(rng)
    matched = match_joints(log, ["wrist_1_joint", "shoulder_pan_joint"])
    assert matched.joint_names == ("wrist_1_joint", "shoulder_pan_joint")
    np.testing.assert_array_equal(matched.q, log.q[:, [2, 0]])
    np.testing.assert_array_equal(matched.tau, log.tau[:, [2, 0]])
    assert matched.v is not None
    assert log.v is not None
    np.testing.assert_array_equal(matched.v, log.v[:, [2, 0]])
    assert matched.notes[-1] == "joints not in the model, dropped: ['elbow_joint']"
    assert match_joints(log, list(JOINTS)).notes == ()


def test_match_joints_names_the_missing_joints_and_the_logs(rng):
    with pytest.raises(LogError, match=r"model joints \['a', 'b'\] not in the log \(the log's joints: "
                                       r"\['shoulder_pan_joint', 'elbow_joint', 'wrist_1_joint'\]\)"):
        match_joints(a_log(rng), ["a", "elbow_joint", "b"])
    with pytest.raises(LogError, match=r"not the string 'elbow_joint'"):
        match_joints(a_log(rng), "elbow_joint")


def test_match_joints_takes_a_robot(ur5: pa.Robot, rng):
    names = ur5.joint_names
    extra = (*reversed(names), "robotiq_finger_joint")
    n = 5
    log = JointLog(np.arange(n) * 1e-3, rng.normal(size=(n, len(extra))), None, rng.normal(size=(n, len(extra))),
                   extra)
    matched = match_joints(log, ur5)
    assert list(matched.joint_names) == names
    np.testing.assert_array_equal(matched.q[:, 0], log.q[:, len(names) - 1])
    assert "robotiq_finger_joint" in matched.notes[-1]
