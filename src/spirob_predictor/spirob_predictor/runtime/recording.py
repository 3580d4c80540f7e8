"""ROS-free core of the recorder and player nodes: serialized messages <-> rosbag2 (mcap).

`BagRecorder` takes serialized (CDR) messages from a subscription callback and writes them in
a thread of its own, so the callback only enqueues (nothing is lost at 1 kHz and the executor
is never blocked by the disk). `BagPlayback` reads a bag back in log-time order and says when
each message is due at a given speed, so the player node only sleeps and publishes.
Writing goes through `spirob_msgs_py.bags.BagWriter` (msgdefs and RIHS01 hashes from the rosbags
ROS2_JAZZY typestore, equal to rclpy's), so `ros2 bag`, rosbags and `read_bag_arrays` read the
result alike. Every problem is a `BagError` that names the folder.

A full disk is not a crash: the recorder measures its data rate, says (in `report()`, for the
node to log) when the free space would last less than `warn_minutes` at that rate, stops
writing before the free space falls below `min_free_mb` (or on ENOSPC from the disk) and
closes the bag cleanly with everything written so far; what arrives after that is counted as
dropped, never raised into the subscription callback.
"""
from __future__ import annotations

import datetime
import errno
import queue
import shutil
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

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
    """Snapshot for diagnostics: per-topic counts, messages waiting, bytes written, last error,
    data rate, free disk and how long it lasts, messages dropped after the disk filled."""

    topics: list[TopicStats] = field(default_factory=list)
    backlog: int = 0
    bytes_written: int = 0
    error: str = ""
    data_rate_mb_s: float = 0.0
    disk_free_mb: float = float("nan")
    minutes_left: float = float("inf")
    disk_full: str = ""  # why recording stopped for lack of space ('' = it did not)
    dropped: int = 0  # messages received after that


def default_bag_folder(root: str | Path = "bags") -> Path:
    """`<root>/recordings/spirob_<date>_<time>`: recordings go under bags/, never into the CWD itself."""
    return Path(root) / "recordings" / f"spirob_{datetime.datetime.now():%Y%m%d_%H%M%S}"


_CLOSE = object()


class BagRecorder:
    """Threaded mcap bag writer fed with serialized messages.

    Args:
        folder: new bag folder (must not exist; its parent is created).
        min_free_mb: stop writing (and close the bag) before the free space falls below this.
        warn_minutes: `report()` warns when the free space lasts less than this at the data rate.
        rate_window_s: the data rate is measured over this much recent time.
        clock, disk_usage: time source and `shutil.disk_usage` (injected in tests).

    `add_topic` and `write` are called from one thread (the executor's); the recorder's own
    thread writes in call order, so every topic keeps its order and nothing is dropped (the
    queue is unbounded: `stats().backlog` shows how far the disk is behind) until the disk is
    full (see the module docstring).
    """

    def __init__(self, folder: str | Path, min_free_mb: float = 100.0, warn_minutes: float = 10.0,
                 rate_window_s: float = 10.0, clock: Callable[[], float] = time.monotonic,
                 disk_usage: Callable = shutil.disk_usage) -> None:
        self.folder = Path(folder)
        self.folder.parent.mkdir(parents=True, exist_ok=True)
        self.min_free_bytes, self.warn_minutes = min_free_mb * 1e6, warn_minutes
        self.rate_window_s, self._clock, self._disk_usage = rate_window_s, clock, disk_usage
        self._bag = BagWriter(self.folder).open()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._topics: list[TopicStats] = []
        self._bytes = 0
        self._error = ""
        self._closed = False
        self._full = ""
        self._dropped = 0
        self._samples: deque[tuple[float, int]] = deque([(clock(), 0)])
        self._free_bytes = self._free()
        self._checked_at = clock()
        self._last_rate_log = -float("inf")
        self._last_warning = -float("inf")
        self._full_reported = False
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._thread.start()

    def _free(self) -> float:
        try:
            return float(self._disk_usage(self.folder.parent).free)
        except OSError:
            return float("nan")

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> int:
        """Register a topic; returns the id to pass to `write`. BagError for types rosbags lacks."""
        message_definition(msgtype)  # fail here, in the caller, not later in the writer thread
        topic_id = len(self._topics)
        self._topics.append(TopicStats(topic, msgtype))
        self._queue.put(("topic", topic, msgtype, () if qos is None else (qos,)))
        return topic_id

    def write(self, topic_id: int, timestamp_ns: int, data: bytes) -> None:
        """Enqueue one serialized message (cheap: the callback's only work); after the disk
        filled, count it as dropped."""
        if self._closed:
            raise BagError(f"recorder of {self.folder} is closed")
        self._topics[topic_id].received += 1
        if self._full:
            self._dropped += 1
            return
        self._queue.put((topic_id, timestamp_ns, data))

    @property
    def received(self) -> int:
        """Messages handed to `write` so far (all topics)."""
        return sum(t.received for t in self._topics)

    def stats(self) -> RecorderStats:
        """Counts, and the data rate over the last rate_window_s (each call adds a sample)."""
        now, written = self._clock(), self._bytes
        self._samples.append((now, written))
        while len(self._samples) > 2 and self._samples[1][0] <= now - self.rate_window_s:
            self._samples.popleft()
        t0, b0 = self._samples[0]
        rate = (written - b0) / (now - t0) if now > t0 else 0.0
        free = self._free_bytes
        left = (free - self.min_free_bytes) / rate / 60 if rate > 0 else float("inf")
        topics = [TopicStats(**vars(t)) for t in self._topics]
        backlog = sum(t.received for t in topics) - sum(t.written for t in topics) - self._dropped
        return RecorderStats(topics, backlog, written, self._error, rate / 1e6, free / 1e6, max(left, 0.0),
                             self._full, self._dropped)

    def report(self, log_every_s: float = 30.0) -> list[tuple[str, str]]:
        """(level 'info' | 'warn' | 'error', line) for the node to log: the data rate every
        `log_every_s`, a warning (at most that often) while the disk lasts < warn_minutes, and
        once the disk filled."""
        stats, now, lines = self.stats(), self._clock(), []
        if stats.disk_full:
            if not self._full_reported:
                self._full_reported = True
                lines.append(("error", f"{self.folder}: {stats.disk_full}"))
            return lines
        if now - self._last_rate_log >= log_every_s:
            self._last_rate_log = now
            lines.append(("info", f"recording {stats.data_rate_mb_s:.2f} MB/s into {self.folder} "
                                  f"({stats.bytes_written / 1e6:.0f} MB so far, {stats.disk_free_mb / 1e3:.1f} GB free)"))
        if stats.minutes_left < self.warn_minutes and now - self._last_warning >= log_every_s:
            self._last_warning = now
            lines.append(("warn", f"free disk lasts {stats.minutes_left:.1f} min at {stats.data_rate_mb_s:.2f} MB/s "
                                  f"({stats.disk_free_mb:.0f} MB free; recording stops {self.min_free_bytes / 1e6:.0f} MB "
                                  f"before full and closes the bag)"))
        return lines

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
        return stats  # (a disk that filled is no error: the bag is complete up to that point)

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
                if self._clock() - self._checked_at >= 0.5:  # free space, twice a second
                    self._free_bytes, self._checked_at = self._free(), self._clock()
                if self._free_bytes < self.min_free_bytes + len(data):
                    self._dropped += 1  # this one
                    self._stop_full(f"disk nearly full ({self._free_bytes / 1e6:.0f} MB free, limit "
                                    f"{self.min_free_bytes / 1e6:.0f} MB)")
                    break
                try:
                    self._bag.write_raw(names[topic_id], stamp, data)
                except OSError as exc:
                    if exc.errno not in (errno.ENOSPC, errno.EDQUOT):
                        raise
                    self._dropped += 1  # this one
                    self._stop_full(f"disk full ({exc.strerror or exc})")
                    break
                self._topics[topic_id].written += 1
                self._bytes += len(data)
        except Exception as exc:  # bad data, an I/O error other than a full disk: close() raises it
            self._error = f"{type(exc).__name__}: {exc}"
        finally:
            try:
                self._bag.close()
            except OSError as exc:  # not even the summary fits: say so (close() raises it)
                self._error = self._error or f"closing the bag failed: {type(exc).__name__}: {exc}"

    def _stop_full(self, why: str) -> None:
        """Stop writing: what is queued and what comes later is dropped (counted); the bag closes."""
        self._full = (f"{why}: recording stopped after {sum(t.written for t in self._topics)} messages, "
                      f"bag closed with them; later messages dropped")
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item is not _CLOSE and item[0] != "topic":
                self._dropped += 1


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
