"""ROS-free core of the recorder and player nodes: serialized messages <-> rosbag2 (mcap).

`BagRecorder` takes serialized (CDR) messages from a subscription callback and writes them in
a thread of its own, so the callback only enqueues (nothing is lost at 1 kHz and the executor
is never blocked by the disk). `BagPlayback` reads a bag back in log-time order and says when
each message is due at a given speed, so the player node only sleeps and publishes.
Writing goes through `spirob_msgs_py.bags.BagWriter` (msgdefs and RIHS01 hashes from the rosbags
ROS2_JAZZY typestore, equal to rclpy's), so `ros2 bag`, rosbags and `read_bag_arrays` read the
result alike. Every problem is a `BagError` that names the folder.
"""
from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader

from spirob_msgs_py.bags import BagError, BagWriter, message_definition


def offered_qos(reliable: bool, transient_local: bool, depth: int) -> Qos:
    """The QoS a recorded topic was offered with, as rosbag2 metadata stores it (players reuse it)."""
    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


@dataclass
class TopicStats:
    """What the recorder knows of one topic."""

    topic: str
    msgtype: str
    received: int = 0
    written: int = 0


@dataclass
class RecorderStats:
    """Snapshot for diagnostics: per-topic counts, messages waiting, bytes written, last error."""

    topics: list[TopicStats] = field(default_factory=list)
    backlog: int = 0
    bytes_written: int = 0
    error: str = ""


_CLOSE = object()


class BagRecorder:
    """Threaded mcap bag writer fed with serialized messages.

    Args:
        folder: new bag folder (must not exist; its parent is created).

    `add_topic` and `write` are called from one thread (the executor's); the recorder's own
    thread writes in call order, so every topic keeps its order and nothing is dropped (the
    queue is unbounded: `stats().backlog` shows how far the disk is behind).
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.folder.parent.mkdir(parents=True, exist_ok=True)
        self._bag = BagWriter(self.folder).open()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._topics: list[TopicStats] = []
        self._bytes = 0
        self._error = ""
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> int:
        """Register a topic; returns the id to pass to `write`. BagError for types rosbags lacks."""
        message_definition(msgtype)  # fail here, in the caller, not later in the writer thread
        topic_id = len(self._topics)
        self._topics.append(TopicStats(topic, msgtype))
        self._queue.put(("topic", topic, msgtype, () if qos is None else (qos,)))
        return topic_id

    def write(self, topic_id: int, timestamp_ns: int, data: bytes) -> None:
        """Enqueue one serialized message (cheap: the callback's only work)."""
        if self._closed:
            raise BagError(f"recorder of {self.folder} is closed")
        self._topics[topic_id].received += 1
        self._queue.put((topic_id, timestamp_ns, data))

    @property
    def received(self) -> int:
        """Messages handed to `write` so far (all topics)."""
        return sum(t.received for t in self._topics)

    def stats(self) -> RecorderStats:
        topics = [TopicStats(**vars(t)) for t in self._topics]
        backlog = sum(t.received for t in topics) - sum(t.written for t in topics)
        return RecorderStats(topics, backlog, self._bytes, self._error)

    def close(self, timeout_s: float = 60.0) -> RecorderStats:
        """Write everything queued, close the bag (metadata.yaml) and return the final stats."""
        if not self._closed:
            self._closed = True
            self._queue.put(_CLOSE)
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                self._error = self._error or f"writer did not finish within {timeout_s} s"
        stats = self.stats()
        if stats.error:
            raise BagError(f"recording {self.folder} failed: {stats.error}")
        return stats

    def _run(self) -> None:
        names: list[str] = []
        try:
            while (item := self._queue.get()) is not _CLOSE:
                if item[0] == "topic":
                    _, topic, msgtype, qos = item
                    self._bag.add_topic(topic, msgtype, offered_qos_profiles=qos)
                    names.append(topic)
                    continue
                topic_id, stamp, data = item
                self._bag.write_raw(names[topic_id], stamp, data)
                self._topics[topic_id].written += 1
                self._bytes += len(data)
        except Exception as exc:  # disk full, bad data: report it (close() raises it)
            self._error = f"{type(exc).__name__}: {exc}"
        finally:
            self._bag.close()


@dataclass(frozen=True)
class BagTopic:
    """A topic of a bag to replay, with the QoS it was recorded with."""

    topic: str
    msgtype: str
    count: int
    transient_local: bool = False


class BagPlayback:
    """Messages of a bag in log-time order, each with the wall time it is due at.

    Args:
        folder: rosbag2 folder (mcap or sqlite3).
        topics: topics to replay (absolute names); empty = all.
        rate: speed factor (1 = recorded speed, 2 = twice as fast).
    """

    def __init__(self, folder: str | Path, topics: Sequence[str] = (), rate: float = 1.0) -> None:
        if not rate > 0:
            raise BagError(f"rate must be > 0, got {rate}")
        self.folder, self.rate = Path(folder), float(rate)
        if not (self.folder / "metadata.yaml").is_file():
            raise BagError(f"{str(self.folder)!r} is not a rosbag2 folder (no metadata.yaml)")
        try:
            with Reader(self.folder) as reader:
                conns = list(reader.connections)
                self.start_ns, self.end_ns = reader.start_time, reader.end_time
        except Exception as exc:
            raise BagError(f"cannot open bag {self.folder}: {type(exc).__name__}: {exc}") from None
        known = {c.topic for c in conns}
        missing = sorted(set(topics) - known)
        if missing:
            raise BagError(f"bag {self.folder} has no topic(s) {missing}; it has {sorted(known)}")
        chosen = [c for c in conns if not topics or c.topic in topics]
        if not chosen or sum(c.msgcount for c in chosen) == 0:
            raise BagError(f"bag {self.folder} has no messages on {list(topics) or 'any topic'}")
        self.topics = [BagTopic(c.topic, c.msgtype, c.msgcount, _is_transient_local(c)) for c in chosen]
        self._topic_names = {c.topic for c in chosen}

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9

    def messages(self) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time ns, serialized data) in log-time order.

        BagError if the storage fails, or if fewer messages come out than metadata.yaml counts
        (rosbags skips zeroed or damaged chunks silently; a replay must not)."""
        expected = sum(t.count for t in self.topics)
        count = 0
        try:
            with Reader(self.folder) as reader:
                conns = [c for c in reader.connections if c.topic in self._topic_names]
                for conn, stamp, data in reader.messages(connections=conns):
                    count += 1
                    yield conn.topic, stamp, bytes(data)
        except Exception as exc:
            raise BagError(f"bag {self.folder} is unreadable (truncated or corrupt?) after {count} messages: "
                           f"{type(exc).__name__}: {exc}") from None
        if count != expected:
            raise BagError(f"bag {self.folder} is damaged: metadata counts {expected} messages on "
                           f"{sorted(self._topic_names)}, only {count} could be read")

    def due_s(self, stamp_ns: int) -> float:
        """Seconds after the playback start at which the message logged at `stamp_ns` is due."""
        return (stamp_ns - self.start_ns) * 1e-9 / self.rate


def _is_transient_local(conn) -> bool:
    profiles = getattr(conn.ext, "offered_qos_profiles", None) or []
    return bool(profiles) and all(getattr(p, "durability", None) == QosDurability.TRANSIENT_LOCAL for p in profiles)
