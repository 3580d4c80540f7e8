"""`ros2 run spirob_predictor player_node`: replays a bag onto its topics (what `ros2 bag play`
does on a lab machine; here it is the only way).

Messages go out as recorded, serialized bytes untouched (so header stamps are the original
ones), on the bag's topic names, in log-time order, each at its log time scaled by `rate`
after the start (`rate` 2 = twice as fast). With `publish_clock` the bag's log time goes out on
/clock before each message, for nodes running with use_sim_time. At the end the player waits
until every message is acknowledged and exits with code 0, or starts over with `loop`.
"""
from __future__ import annotations

import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from spirob_msgs_py import topics as spirob_topics
from spirob_msgs_py.bags import BagError
from spirob_msgs_py.codecs import RCLPY
from spirob_msgs_py.node_main import build_node

from ..recording import BagPlayback
from . import diagnostic_array


class PlayerNode(Node):
    """Bag -> publishers; `play(executor)` is the node's spin loop (sleeping in spin_once)."""

    def __init__(self) -> None:
        super().__init__("player_node")
        bag = self._param("bag", "", "rosbag2 folder to replay (required)")
        listed = self._param("topics", Parameter.Type.STRING_ARRAY, "topics of the bag to replay; unset = all")
        rate = self._param("rate", 1.0, "speed factor: 1 = recorded speed, 2 = twice as fast")
        self.loop = self._param("loop", False, "start over at the end instead of exiting")
        self.publish_clock = self._param("publish_clock", False, "publish the bag's log time on /clock")
        self.start_delay_s = self._param("start_delay_s", 1.0, "wait this long before the first message, so "
                                         "subscribers can connect (s)")
        self.wait_for_subscribers = self._param(
            "wait_for_subscribers", 0, "before starting, wait until every replayed topic (and /clock) has this many subscribers")
        depth = self._param("qos_depth", 1000, "publisher queue depth (reliable)")
        diagnostics_s = self._param("diagnostics_period_s", 1.0, "diagnostics period (s)")
        if not bag:
            raise ValueError("parameter 'bag' is required: the rosbag2 folder to replay")
        if depth < 1 or self.start_delay_s < 0 or diagnostics_s <= 0 or self.wait_for_subscribers < 0:
            raise ValueError(f"need qos_depth >= 1, start_delay_s >= 0, diagnostics_period_s > 0, "
                             f"wait_for_subscribers >= 0; got {depth}, {self.start_delay_s}, {diagnostics_s}, "
                             f"{self.wait_for_subscribers}")
        self.playback = BagPlayback(bag, listed or (), rate)
        self.publishers_by_topic = {}
        for topic in self.playback.topics:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local
                             else DurabilityPolicy.VOLATILE)
            self.publishers_by_topic[topic.topic] = self.create_publisher(
                RCLPY.message_class(topic.msgtype), topic.topic, qos)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self.publish_clock else None
        self.diag_pub = self.create_publisher(DiagnosticArray, spirob_topics.DIAGNOSTICS, 10)
        self.create_timer(diagnostics_s, self.on_diagnostics)
        self.published = 0
        self.passes = 0
        self.bag_time_s = 0.0
        self.max_lag_s = 0.0
        self.get_logger().info(f"replaying {bag} ({self.playback.duration_s:.2f} s, "
                               f"{sum(t.count for t in self.playback.topics)} messages on "
                               f"{[t.topic for t in self.playback.topics]}) at rate {rate:g}")

    def _param(self, name: str, default, description: str):
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    def play(self, executor) -> None:
        """Publish every message at its time (spinning in between); once, or forever with `loop`."""
        if self.wait_for_subscribers:
            self.get_logger().info(f"waiting for {self.wait_for_subscribers} subscriber(s) on every topic")
            publishers = [*self.publishers_by_topic.values(), *([self.clock_pub] if self.clock_pub else [])]
            while any(pub.get_subscription_count() < self.wait_for_subscribers for pub in publishers):
                executor.spin_once(timeout_sec=0.05)
        start = time.monotonic() + self.start_delay_s
        while True:
            for topic, stamp_ns, data in self.playback.messages():
                due = start + self.playback.due_s(stamp_ns)
                while (wait := due - time.monotonic()) > 0:
                    executor.spin_once(timeout_sec=min(wait, 0.1))
                self.max_lag_s = max(self.max_lag_s, -wait)
                if self.clock_pub is not None:
                    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
                    self.clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=nanosec)))
                self.publishers_by_topic[topic].publish(data)
                self.published += 1
                self.bag_time_s = (stamp_ns - self.playback.start_ns) * 1e-9
            self.passes += 1
            if not self.loop:
                return
            start = time.monotonic()

    def wait_for_acknowledgements(self, timeout_s: float = 5.0) -> bool:
        """True once every subscriber acknowledged every message (reliable QoS)."""
        return all(pub.wait_for_all_acked(Duration(seconds=timeout_s)) for pub in self.publishers_by_topic.values())

    def on_diagnostics(self) -> None:
        values = {"bag": self.playback.folder, "published": self.published, "passes": self.passes,
                  "bag_time_s": f"{self.bag_time_s:.3f}", "duration_s": f"{self.playback.duration_s:.3f}",
                  "max_lag_s": f"{self.max_lag_s:.4f}"}
        late = self.max_lag_s > 0.05
        level = DiagnosticStatus.WARN if late else DiagnosticStatus.OK
        message = "falling behind the schedule (see max_lag_s)" if late else "replaying"
        self.diag_pub.publish(diagnostic_array(self, "playback", level, message, values))


def main(args=None) -> int:
    rclpy.init(args=args)
    node = build_node("player_node", PlayerNode)
    if node is None:
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        node.play(executor)
        if not node.wait_for_acknowledgements():
            node.get_logger().warning("not every message was acknowledged within 5 s")
        node.get_logger().info(f"done: {node.published} messages published")
    except BagError as err:
        print(f"player_node: {err}", file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
