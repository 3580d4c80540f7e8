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

import datetime
import functools
import signal
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from spirob_msgs_py import topics as spirob_topics
from spirob_msgs_py.bags import BagError
from spirob_msgs_py.codecs import RCLPY

from ..recording import BagRecorder, offered_qos
from . import diagnostic_array

DEFAULT_EXCLUDE = ["/rosout", "/parameter_events"]


class RecorderNode(Node):
    """Discovery timer -> raw subscriptions -> BagRecorder; diagnostics with counts and backlog."""

    def __init__(self) -> None:
        super().__init__("recorder_node")
        output = self._param("output", "", "new bag folder; '' = ./spirob_<date>_<time>")
        listed = self._param("topics", Parameter.Type.STRING_ARRAY,
                             "topics to record (relative names resolve in the node's namespace); unset = all")
        self.exclude = set(self._param("exclude", DEFAULT_EXCLUDE, "topics never recorded when recording all"))
        self.best_effort_depth = self._param("best_effort_depth", 1000, "queue depth of best-effort subscriptions")
        discovery_s = self._param("discovery_period_s", 0.2, "how often to look for new topics (s)")
        diagnostics_s = self._param("diagnostics_period_s", 1.0, "diagnostics period (s)")
        self.drain_s = self._param("drain_s", 2.0, "on Ctrl-C, keep taking queued messages at most this long (s)")
        self.drain_quiet_s = self._param("drain_quiet_s", 0.1, "... and stop once none came for this long (s)")
        if self.best_effort_depth < 1 or discovery_s <= 0 or diagnostics_s <= 0:
            raise ValueError(f"need best_effort_depth >= 1 and positive periods, got {self.best_effort_depth}, "
                             f"{discovery_s}, {diagnostics_s}")
        self.wanted = {self.resolve_topic_name(t) for t in (listed or [])}
        if not output:
            output = f"spirob_{datetime.datetime.now():%Y%m%d_%H%M%S}"
        self.recorder = BagRecorder(output)
        self.subscribed: dict[str, int] = {}
        self.skipped: dict[str, str] = {}
        self.diag_pub = self.create_publisher(DiagnosticArray, spirob_topics.DIAGNOSTICS, 10)
        self.create_timer(discovery_s, self.on_discovery)
        self.create_timer(diagnostics_s, self.on_diagnostics)
        self.on_discovery()
        what = sorted(self.wanted) if self.wanted else "all topics"
        self.get_logger().info(f"recording {what} into {self.recorder.folder}")

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    def on_discovery(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscribed or topic in self.skipped:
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
        self.get_logger().info(f"recording {topic} [{msgtype}] ({'reliable' if reliable else 'best effort'}"
                               f"{', latched' if latched else ''})")

    def _skip(self, topic: str, reason: str) -> None:
        self.skipped[topic] = reason
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def on_message(self, topic_id: int, data: bytes) -> None:
        self.recorder.write(topic_id, self.get_clock().now().nanoseconds, data)

    def on_diagnostics(self) -> None:
        stats = self.recorder.stats()
        missing = sorted(self.wanted - set(self.subscribed) - set(self.skipped))
        if stats.error:
            level, message = DiagnosticStatus.ERROR, f"writing failed: {stats.error}"
        elif self.skipped or missing:
            level, message = DiagnosticStatus.WARN, f"skipped {sorted(self.skipped)}, not yet seen {missing}"
        else:
            level, message = DiagnosticStatus.OK, f"recording {len(self.subscribed)} topics"
        values = {"bag": self.recorder.folder, "backlog": stats.backlog, "bytes_written": stats.bytes_written}
        values.update({f"messages {t.topic}": t.written for t in stats.topics})
        values.update({f"skipped {t}": reason for t, reason in self.skipped.items()})
        self.diag_pub.publish(diagnostic_array(self, "recording", level, message, values))

    def drain(self, executor) -> None:
        """After Ctrl-C: keep taking messages until none came for `drain_quiet_s`, at most `drain_s`."""
        end = time.monotonic() + self.drain_s
        last_count, quiet_since = -1, time.monotonic()
        while rclpy.ok() and time.monotonic() < end:
            count = sum(t.received for t in self.recorder.stats().topics)
            if count != last_count:
                last_count, quiet_since = count, time.monotonic()
            elif time.monotonic() - quiet_since > self.drain_quiet_s:
                return
            executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        """Write what is queued and close the bag (after the subscriptions are gone)."""
        stats = self.recorder.close()
        total = sum(t.written for t in stats.topics)
        self.get_logger().info(f"closed {self.recorder.folder}: {total} messages on {len(stats.topics)} topics")


def main(args=None) -> int:
    # rclpy's own SIGINT handler would shut the context down at once; handling KeyboardInterrupt
    # ourselves leaves it up, so the messages DDS already holds can still be taken and written.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        node = RecorderNode()
    except (ValueError, OSError, ParameterException) as err:  # BagError is a ValueError
        print(f"recorder_node: {err}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    try:
        node.drain(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a second Ctrl-C: close with what we have
    finally:
        try:
            node.close()
        except BagError as err:
            print(f"recorder_node: {err}", file=sys.stderr)
            code = 1
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
