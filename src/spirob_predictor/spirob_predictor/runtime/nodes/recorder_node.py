"""`ros2 run spirob_predictor recorder_node`: records topics into a rosbag2 (mcap) folder.

Subscribes with `raw=True` (callbacks get the serialized bytes, nothing is deserialized) to the
listed topics, or to every topic in the graph, as their publishers appear (a discovery timer),
and hands each message to `BagRecorder`, whose thread writes it; log time = receive time on the
node's clock. QoS follows the publishers: reliable and keep-all when every publisher is
reliable (so a 1 kHz burst is not thinned), best-effort otherwise, transient-local when every
publisher latches. SIGINT writes what is queued and closes a complete bag.
A bag of `/spirob/joint_states` and `/spirob/tendon_command` reads with
`spirob_msgs_py.bags.read_bag_arrays`, like a simulated execution.
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "recorder_node")  # clean SIGINT/SIGTERM also while the imports below load

import functools
import sys
import time
from dataclasses import dataclass

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from spirob_msgs_py.bags import BagError
from spirob_msgs_py.codecs import RCLPY
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import NodeParameters, diagnostic_array, diagnostics_publisher, param

from ..recording import BagRecorder, default_bag_folder, offered_qos

DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]


@dataclass(frozen=True)
class RecorderConfig:
    """The recorder's parameters (config/recorder_node.yaml), read once at start."""

    output: str = param("", "new bag folder; '' = bags/recordings/spirob_<date>_<time>")
    topics: list = param([], "topics to record (relative names resolve in the node's namespace); [] = all",
                         item=str)
    exclude: list = param(list(DEFAULT_EXCLUDE), "topics never recorded when recording all", item=str)
    best_effort_depth: int = param(1000, "queue depth of best-effort subscriptions", range=(1, 1_000_000))
    discovery_period_s: float = param(0.2, "how often to look for new topics (s)", range=(0.01, 60.0))
    diagnostics_period_s: float = param(1.0, "diagnostics period (s)", range=(0.01, 3600.0))
    drain_s: float = param(10.0, "on Ctrl-C, take the messages DDS still holds, at most this long (s)",
                           range=(0.0, 3600.0))
    min_free_mb: float = param(100.0, "stop recording (closing the bag) this far before the disk is full (MB)",
                               range=(0.0, None))


class RecorderNode(Node):
    """Discovery timer -> raw subscriptions -> BagRecorder; diagnostics with counts and backlog.

    It records the absolute names it sees (`/joint_states` when started in `/`, `/spirob/...`
    from the launch files); the bag readers find topics by relative name either way."""

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder_node", **kwargs)
        cfg = NodeParameters(self, RecorderConfig).config
        self.exclude = set(cfg.exclude)
        self.best_effort_depth = cfg.best_effort_depth
        discovery_s, diagnostics_s, self.drain_s = cfg.discovery_period_s, cfg.diagnostics_period_s, cfg.drain_s
        self.wanted = {self.resolve_topic_name(t) for t in cfg.topics}
        self.recorder = BagRecorder(cfg.output or default_bag_folder(), min_free_mb=cfg.min_free_mb)
        self.subscribed: dict[str, int] = {}
        self.skipped: dict[str, str] = {}
        self.reliable: dict[str, bool] = {}
        self.unmatched: dict[str, str] = {}
        self.diag_pub = diagnostics_publisher(self)
        self.create_timer(discovery_s, self.on_discovery)
        self.create_timer(diagnostics_s, self.on_diagnostics)
        self.on_discovery()
        what = sorted(self.wanted) if self.wanted else "all topics"
        self.get_logger().info(f"recording {what} into {self.recorder.folder}")

    def on_discovery(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed:
                self._check_late_publishers(topic)
                continue
            if topic in self.skipped:
                continue
            if self.wanted and topic not in self.wanted or not self.wanted and topic in self.exclude:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: the QoS to match is not known yet
            if len(types) != 1:
                self._skip(topic, f"has several types {types}")
                continue
            self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic: str, msgtype: str, publishers) -> None:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL if reliable else HistoryPolicy.KEEP_LAST,
            depth=self.best_effort_depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        try:
            msg_class = RCLPY.message_class(msgtype)
            topic_id = self.recorder.add_topic(topic, msgtype, offered_qos(reliable, latched, self.best_effort_depth))
        except (BagError, ImportError, AttributeError, ValueError) as err:
            self._skip(topic, str(err))
            return
        self.create_subscription(msg_class, topic, functools.partial(self.on_message, topic_id), qos, raw=True)
        self.subscribed[topic] = topic_id
        self.reliable[topic] = reliable
        self.get_logger().info(f"recording {topic} [{msgtype}] ({'reliable' if reliable else 'best effort'}"
                               f"{', latched' if latched else ''})")

    def _check_late_publishers(self, topic: str) -> None:
        """A best-effort publisher that appears after a reliable subscription never matches it: say so."""
        if not self.reliable[topic] or topic in self.unmatched:
            return
        if any(p.qos_profile.reliability != ReliabilityPolicy.RELIABLE for p in self.get_publishers_info_by_topic(topic)):
            self.unmatched[topic] = "a best-effort publisher joined after the reliable subscription: not recorded"
            self.get_logger().warning(f"{topic}: {self.unmatched[topic]}")

    def _skip(self, topic: str, reason: str) -> None:
        self.skipped[topic] = reason
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def on_message(self, topic_id: int, data: bytes) -> None:
        self.recorder.write(topic_id, self.get_clock().now().nanoseconds, data)

    def on_diagnostics(self) -> None:
        for level, line in self.recorder.report():  # data rate, disk running out, disk full
            {"info": self.get_logger().info, "warn": self.get_logger().warning, "error": self.get_logger().error}[level](line)
        stats = self.recorder.stats()
        missing = sorted(self.wanted - set(self.subscribed) - set(self.skipped))
        if stats.error:
            level, message = DiagnosticStatus.ERROR, f"writing failed: {stats.error}"
        elif stats.disk_full:
            level, message = DiagnosticStatus.ERROR, f"{stats.disk_full} ({stats.dropped} so far)"
        elif stats.minutes_left < self.recorder.warn_minutes:
            level, message = DiagnosticStatus.WARN, f"free disk lasts {stats.minutes_left:.1f} min at this rate"
        elif self.skipped or missing or self.unmatched:
            level, message = DiagnosticStatus.WARN, (f"skipped {sorted(self.skipped)}, not yet seen {missing}, "
                                                     f"publishers not matched on {sorted(self.unmatched)}")
        else:
            level, message = DiagnosticStatus.OK, f"recording {len(self.subscribed)} topics"
        values = {"bag": self.recorder.folder, "backlog": stats.backlog, "bytes_written": stats.bytes_written,
                  "data_rate_mb_s": f"{stats.data_rate_mb_s:.3f}", "disk_free_mb": f"{stats.disk_free_mb:.0f}",
                  "disk_minutes_left": f"{stats.minutes_left:.1f}", "dropped_disk_full": stats.dropped}
        values.update({f"messages {t.topic}": t.written for t in stats.topics})
        values.update({f"skipped {t}": reason for t, reason in self.skipped.items()})
        values.update({f"unmatched {t}": reason for t, reason in self.unmatched.items()})
        self.diag_pub.publish(diagnostic_array(self, "recording", level, message, values))

    def drain(self, executor) -> None:
        """After Ctrl-C: take what DDS still holds, until two polls in a row find nothing waiting.

        The timers go first, so a poll that runs no callback means the queues are empty (a live
        60 Hz stream leaves gaps, a backlog does not). `drain_s` caps it."""
        for timer in list(self.timers):
            self.destroy_timer(timer)
        end = time.monotonic() + self.drain_s
        empty_polls = 0
        while empty_polls < 2 and rclpy.ok() and time.monotonic() < end:
            before = self.recorder.received
            executor.spin_once(timeout_sec=0.005)
            empty_polls = empty_polls + 1 if self.recorder.received == before else 0

    def close(self) -> None:
        """Write what is queued and close the bag (after the subscriptions are gone)."""
        stats = self.recorder.close()
        total = sum(t.written for t in stats.topics)
        self.get_logger().info(f"closed {self.recorder.folder}: {total} messages on {len(stats.topics)} topics")
        if stats.disk_full:
            self.get_logger().error(f"{stats.disk_full}: {stats.dropped} messages not recorded")


def finish(node: RecorderNode, executor) -> int | None:
    """After SIGINT/SIGTERM (node_main's stop: the loop ended between callbacks): drain what
    DDS still holds, then close a complete bag; a second signal cuts the drain short and the
    bag closes with what is there. 1 if the bag could not be closed."""
    try:
        node.drain(executor)
    except KeyboardInterrupt:
        pass
    try:
        node.close()
    except BagError as err:
        print(f"recorder_node: {err}", file=sys.stderr)
        return 1
    return None


def main(args=None) -> int:
    return spin_node("recorder_node", RecorderNode, args, cleanup=finish)


if __name__ == "__main__":
    sys.exit(main())
