"""Execution bags: rosbag2 (mcap) folders written and read with rosbags only (no rclpy, no ROS).

A bag holds `/spirob/joint_states` (sensor_msgs/JointState, stamp = measurement time) and a
command topic (sensor_msgs/JointState, effort = tension applied from the stamp on). The same
reader takes simulated executions and live recordings (any rates, extra topics): commands are
aligned to joint-state stamps by zero-order hold. Everything wrong with a bag is a BagError
that names the folder and the problem, never a traceback from inside the storage plugin.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from spirob_description import joint_names as default_joint_names

from .codecs import (ROSBAGS, CodecError, decode_joint_state, decode_markers, decode_tendon_command,
                     encode_joint_state, encode_tendon_command, seconds_to_nanoseconds, stamp_to_nanoseconds)
from .topics import (BAG_JOINT_STATES, BAG_TENDON_COMMAND, BAG_TENDON_COMMAND_APPLIED, JOINT_STATE_TYPE, MARKERS,
                     absolute, find_bag_topic)

BAG_VERSION = 9


class BagError(ValueError):
    """A bag folder that cannot be written or read as an execution; the message says which and why."""


def message_definition(type_name: str) -> tuple[str, str]:
    """(msgdef text, RIHS01 hash) of a ROS 2 Jazzy type, as a rosbags Writer connection needs.

    rosbags' ROS2_JAZZY typestore carries the same hashes rclpy publishes, so a recorder can
    register the types it sees with `get_topic_names_and_types()` names."""
    typestore = ROSBAGS.typestore
    if type_name not in typestore.types:
        raise BagError(f"message type {type_name!r} is unknown to the rosbags ROS2_JAZZY typestore")
    msgdef, _ = typestore.generate_msgdef(type_name, ros_version=2)
    return msgdef, typestore.hash_rihs01(type_name)


class BagWriter:
    """A rosbag2 mcap folder being written: register topics, then write serialized messages.

    Use as a context manager (`bag_writer(folder)`): a clean exit closes the bag (metadata.yaml,
    mcap summary); an exception aborts it."""

    def __init__(self, folder: str | Path) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

        self.folder = Path(folder)
        if self.folder.exists():
            raise BagError(f"bag folder {self.folder} exists already; not overwriting")
        try:
            self._writer = Writer(self.folder, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        except WriterError as err:
            raise BagError(f"cannot write bag {self.folder}: {err}") from None
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}

    def open(self) -> "BagWriter":
        self._writer.open()
        return self

    def add_topic(self, topic: str, type_name: str, offered_qos_profiles: Sequence[Any] = ()) -> None:
        """Register `topic` with its type (msgdef and hash from the typestore)."""
        if topic in self._connections:
            if self._types[topic] != type_name:
                raise BagError(f"bag {self.folder}: topic {topic} registered as {self._types[topic]}, "
                               f"not {type_name}")
            return
        msgdef, rihs01 = message_definition(type_name)
        self._connections[topic] = self._writer.add_connection(
            topic, type_name, msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=offered_qos_profiles)
        self._types[topic] = type_name

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Write CDR bytes (e.g. from an rclpy `raw=True` subscription) at log time `timestamp_ns`."""
        connection = self._connections.get(topic)
        if connection is None:
            raise BagError(f"bag {self.folder}: topic {topic} was not registered with add_topic")
        self._writer.write(connection, int(timestamp_ns), data)

    def write_message(self, topic: str, timestamp_ns: int, msg: Any) -> None:
        """Write a rosbags message (codec `factory=ROSBAGS`), registering its topic on first use."""
        self.add_topic(topic, msg.__msgtype__)
        self.write_raw(topic, timestamp_ns, ROSBAGS.serialize(msg))

    def close(self) -> None:
        self._writer.close()

    def abort(self) -> None:
        self._writer.abort()

    def __enter__(self) -> "BagWriter":
        return self.open()

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def bag_writer(folder: str | Path) -> BagWriter:
    """`with bag_writer(folder) as bag: bag.add_topic(...); bag.write_raw(...)`."""
    return BagWriter(folder)


def write_execution_bag(folder: str | Path, t: Any, q: Any, u: Any, qdot: Any = None,
                        names: Sequence[str] | None = None) -> Path:
    """One execution as a bag: joint state (t_k, q_k, qdot_k) and tendon command (t_k, u_k) per step."""
    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    if t.ndim != 1 or t.size == 0 or q.ndim != 2 or q.shape[0] != t.size or u.shape != (t.size, 2):
        raise BagError(f"execution needs t [T>0], q [T, n], u [T, 2], got {t.shape}, {q.shape}, {u.shape}")
    if qdot is not None:
        qdot = np.asarray(qdot, dtype=np.float64)
        if qdot.shape != q.shape:
            raise BagError(f"qdot must have the shape of q {q.shape}, got {qdot.shape}")
    names = default_joint_names(q.shape[1]) if names is None else list(names)
    if len(names) != q.shape[1]:
        raise BagError(f"{len(names)} joint names for {q.shape[1]} joints")
    for values, what in ((t, "t"), (q, "q"), (u, "u"), (qdot, "qdot")):
        if values is not None and not np.isfinite(values).all():
            raise BagError(f"bag {folder}: {what} holds non-finite values at rows "
                           f"{np.flatnonzero(~np.isfinite(values.reshape(t.size, -1)).all(axis=1))[:5].tolist()}")
    stamps_ns = np.array([seconds_to_nanoseconds(s) for s in t.tolist()])
    _check_strictly_increasing(stamps_ns, f"bag {folder}: execution stamps")
    try:
        with bag_writer(folder) as bag:
            bag.add_topic(BAG_JOINT_STATES, JOINT_STATE_TYPE)
            bag.add_topic(BAG_TENDON_COMMAND, JOINT_STATE_TYPE)
            for k, stamp_ns in enumerate(stamps_ns.tolist()):
                # The command of step k applies from t_k, so it is logged before the state at t_k.
                bag.write_message(BAG_TENDON_COMMAND, stamp_ns,
                                  encode_tendon_command(t[k], u[k], factory=ROSBAGS))
                bag.write_message(BAG_JOINT_STATES, stamp_ns, encode_joint_state(
                    t[k], names, q[k], None if qdot is None else qdot[k], factory=ROSBAGS))
    except CodecError as err:
        raise BagError(f"bag {folder}: {err}") from None
    return Path(folder)


@dataclass(frozen=True)
class BagArrays:
    """One bag as arrays on the joint-state stamps."""

    t: np.ndarray  # [T] s
    q: np.ndarray  # [T, n] rad
    u: np.ndarray  # [T, 2] N, the command in force at t[k] (zero-order hold)
    qdot: np.ndarray | None  # [T, n] rad/s, None when the joint states carry no velocity
    names: list[str]
    command_topic: str = BAG_TENDON_COMMAND


def read_bag_arrays(folder: str | Path, joint_names: Sequence[str] | None = None,
                    joint_topic: str = BAG_JOINT_STATES, command_topic: str | None = None,
                    drop_before_first_command: bool = False) -> BagArrays:
    """Read joint states and commands of a bag folder into arrays (rosbags only).

    Joint names default to those of the first joint state. The command topic defaults to
    `tendon_command_applied` if the bag has it, else `tendon_command`; topics are found by their
    relative name (`/spirob/joint_states` or `/joint_states`: topics.find_bag_topic).
    Joint states stamped before the first command are an error unless
    `drop_before_first_command` (useful for live recordings that start before the commander)."""
    folder = Path(folder)
    messages = _read_topics(folder, joint_topic, command_topic)
    joint_topic, command_topic = messages["joint_topic"], messages["command_topic"]
    joint_msgs, command_msgs = messages[joint_topic], messages[command_topic]
    if not joint_msgs:
        raise BagError(f"bag {folder}: topic {joint_topic} has no messages")
    if not command_msgs:
        raise BagError(f"bag {folder}: topic {command_topic} has no messages")
    names = list(joint_msgs[0].name) if joint_names is None else list(joint_names)
    samples = []
    for k, msg in enumerate(joint_msgs):
        try:
            samples.append(decode_joint_state(msg, names))
        except CodecError as err:
            raise BagError(f"bag {folder}: {joint_topic} message {k}: {err}") from None
    commands = []
    for k, msg in enumerate(command_msgs):
        try:
            commands.append(decode_tendon_command(msg)[1])
        except CodecError as err:
            raise BagError(f"bag {folder}: {command_topic} message {k}: {err}") from None
    joint_ns = np.array([stamp_to_nanoseconds(m.header.stamp) for m in joint_msgs], dtype=np.int64)
    command_ns = np.array([stamp_to_nanoseconds(m.header.stamp) for m in command_msgs], dtype=np.int64)
    _check_strictly_increasing(joint_ns, f"bag {folder}: {joint_topic} header stamps")
    _check_strictly_increasing(command_ns, f"bag {folder}: {command_topic} header stamps")
    with_velocity = [s.velocity is not None for s in samples]
    if any(with_velocity) and not all(with_velocity):
        raise BagError(f"bag {folder}: {joint_topic} message {with_velocity.index(not with_velocity[0])} "
                       f"{'lacks' if with_velocity[0] else 'has'} velocities unlike message 0")
    # Zero-order hold: u[k] = the latest command whose stamp is <= t[k] (integer ns, exact).
    held = np.searchsorted(command_ns, joint_ns, side="right") - 1
    keep = held >= 0
    if not keep.all() and not drop_before_first_command:
        raise BagError(f"bag {folder}: no command on {command_topic} before the first joint state "
                       f"(first joint state {joint_ns[0] * 1e-9:.9f} s, first command {command_ns[0] * 1e-9:.9f} s)")
    if not keep.any():
        raise BagError(f"bag {folder}: every joint state precedes the first command on {command_topic}")
    q = np.stack([s.position for s in samples])[keep]
    qdot = np.stack([s.velocity for s in samples])[keep] if with_velocity[0] else None
    u = np.stack(commands)[held[keep]]
    return BagArrays(joint_ns[keep] * 1e-9, q, u, qdot, names, command_topic)


@dataclass(frozen=True)
class BagMarkers:
    """The camera's marker observations of one bag, by marker id (columns sorted by id)."""

    t: np.ndarray  # [T] s, the image stamps
    ids: np.ndarray  # [M]
    xy: np.ndarray  # [T, M, 2] m, base frame; 0 where not seen
    valid: np.ndarray  # [T, M] bool: False for occluded or unmatched markers


def read_bag_markers(folder: str | Path, topic: str = absolute(MARKERS)) -> BagMarkers:
    """camera_node's `markers` (PointCloud2) of a bag folder as arrays (rosbags only); a BagError
    names the folder and the problem (no such topic, ids changing between frames, bad clouds)."""
    from rosbags.rosbag2 import Reader

    folder = Path(folder)
    if not (folder / "metadata.yaml").is_file():
        raise BagError(f"bag folder {folder} has no metadata.yaml (not a rosbag2 bag, or not closed)")
    try:
        with Reader(folder) as reader:
            connections = {c.topic: c for c in reader.connections}
            found = find_bag_topic(connections, topic)
            if found is None:
                raise BagError(f"bag {folder}: no markers topic {topic}; it has {sorted(connections)} "
                               "(record camera_node's markers beside the joint states)")
            msgs = [ROSBAGS.deserialize(data, connections[found].msgtype)
                    for _, _, data in reader.messages(connections=[connections[found]])]
    except BagError:
        raise
    except Exception as err:  # the storage plugins raise many kinds on damaged files
        raise BagError(f"bag {folder} is truncated or corrupt: {type(err).__name__}: {err}") from None
    if not msgs:
        raise BagError(f"bag {folder}: topic {found} has no messages")
    frames = []
    for k, msg in enumerate(msgs):
        try:
            frames.append(decode_markers(msg))
        except CodecError as err:
            raise BagError(f"bag {folder}: {found} message {k}: {err}") from None
    order = np.argsort(frames[0].ids)
    ids = frames[0].ids[order]
    for k, f in enumerate(frames):
        if not np.array_equal(np.sort(f.ids), ids):
            raise BagError(f"bag {folder}: {found} message {k} holds marker ids {sorted(f.ids.tolist())}, "
                           f"message 0 {ids.tolist()}")
    sort = [np.argsort(f.ids) for f in frames]
    valid = np.stack([f.valid[s] for f, s in zip(frames, sort)])
    xy = np.where(valid[..., None], np.stack([f.xy[s] for f, s in zip(frames, sort)]), 0.0)
    stamps = np.array([seconds_to_nanoseconds(f.stamp_s) for f in frames], dtype=np.int64)
    _check_strictly_increasing(stamps, f"bag {folder}: {found} header stamps")
    return BagMarkers(stamps * 1e-9, ids, xy, valid)


def _check_strictly_increasing(stamps_ns: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(np.diff(stamps_ns) <= 0)
    if bad.size:
        i = int(bad[0])
        kind = "repeated" if stamps_ns[i + 1] == stamps_ns[i] else "out of order"
        raise BagError(f"{what} {kind}: message {i} at {stamps_ns[i] * 1e-9:.9f} s, "
                       f"message {i + 1} at {stamps_ns[i + 1] * 1e-9:.9f} s")


def _read_topics(folder: Path, joint_topic: str, command_topic: str | None) -> dict[str, Any]:
    """Deserialized messages of the joint and command topics; all storage trouble -> BagError."""
    from rosbags.rosbag2 import Reader

    if not folder.is_dir():
        raise BagError(f"bag folder {folder} does not exist" if not folder.exists()
                       else f"bag path {folder} is not a folder")
    if not (folder / "metadata.yaml").is_file():
        raise BagError(f"bag folder {folder} has no metadata.yaml (not a rosbag2 bag, or not closed)")
    files = ", ".join(sorted(p.name for p in folder.iterdir() if p.suffix in (".mcap", ".db3")))
    if not files:
        raise BagError(f"bag folder {folder} has metadata.yaml but no storage file (.mcap or .db3)")
    try:
        with Reader(folder) as reader:
            topics = {c.topic: c for c in reader.connections}
            try:  # by relative name: bags recorded in /spirob and in / read alike
                joint_topic = find_bag_topic(topics, joint_topic) or joint_topic
                if command_topic is None:
                    command_topic = (find_bag_topic(topics, BAG_TENDON_COMMAND_APPLIED)
                                     or find_bag_topic(topics, BAG_TENDON_COMMAND) or BAG_TENDON_COMMAND)
                else:
                    command_topic = find_bag_topic(topics, command_topic) or command_topic
            except ValueError as err:
                raise BagError(f"bag {folder}: {err}") from None
            for topic in (joint_topic, command_topic):
                if topic not in topics:
                    raise BagError(f"bag {folder}: topic {topic} missing; it has {sorted(topics)}")
                if topics[topic].msgtype != JOINT_STATE_TYPE:
                    raise BagError(f"bag {folder}: topic {topic} has type {topics[topic].msgtype}, "
                                   f"expected {JOINT_STATE_TYPE}")
            wanted = [topics[joint_topic], topics[command_topic]]
            out: dict[str, Any] = {joint_topic: [], command_topic: [], "command_topic": command_topic,
                                   "joint_topic": joint_topic}
            for connection, _, data in reader.messages(connections=wanted):
                out[connection.topic].append(ROSBAGS.deserialize(data, connection.msgtype))
    except BagError:
        raise
    except Exception as err:  # the storage plugins raise many kinds on damaged files
        raise BagError(f"bag {folder} ({files}) is truncated or corrupt: {type(err).__name__}: {err}") from None
    for connection in wanted:  # a damaged file can also yield fewer messages without complaint
        got = len(out[connection.topic])
        if connection.msgcount and got != connection.msgcount:
            raise BagError(f"bag {folder} ({files}) is truncated or corrupt: {connection.topic} has {got} "
                           f"messages, metadata.yaml says {connection.msgcount}")
    return out
