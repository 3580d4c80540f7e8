"""`ros2 run spirob_predictor player_node`: replays a bag onto its topics (what `ros2 bag play`
does on a lab machine; here it is the only way).

Messages go out as recorded, serialized bytes untouched (so header stamps are the original
ones), on the bag's topic names, in log-time order, each at its log time scaled by `rate`
after the start (`rate` 2 = twice as fast). With `publish_clock` the bag's log time goes out on
/clock before each message, for nodes running with use_sim_time. At the end the player waits
until every message is acknowledged and exits with code 0, or starts over with `loop`.

Topic names: a topic recorded under `bag_namespace` (default /spirob, as the launch files and
the sample bags have it) is replayed under the same relative name in the player's own
namespace, so `/spirob/joint_states` from a bag reaches a predictor started in `/` (plain
`ros2 run`) as `/joint_states`, and one in /spirob as before; other topics keep their
recorded names. Parameters: PlayerConfig, read once (`ros2 param describe`).
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "player_node")  # clean SIGINT/SIGTERM also while the imports below load

import sys
import time
from dataclasses import dataclass

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from spirob_msgs_py import topics as spirob_topics
from spirob_msgs_py.bags import BagError
from spirob_msgs_py.codecs import RCLPY
from spirob_msgs_py.node_main import build_node, ignore_late_signals, init
from spirob_msgs_py.node_support import NodeParameters, diagnostic_array, diagnostics_publisher, param

from ..recording import BagPlayback


@dataclass(frozen=True)
class PlayerConfig:
    """The player's parameters (config/player_node.yaml), read once at start."""

    bag: str = param("", "rosbag2 folder to replay (required)")
    topics: list = param([], "topics of the bag to replay (as recorded); [] = all", item=str)
    rate: float = param(1.0, "speed factor: 1 = recorded speed, 2 = twice as fast", range=(0.01, 1000.0))
    loop: bool = param(False, "start over at the end instead of exiting")
    publish_clock: bool = param(False, "publish the bag's log time on /clock")
    start_delay_s: float = param(1.0, "wait this long before the first message, so subscribers can connect (s)",
                                 range=(0.0, 3600.0))
    wait_for_subscribers: int = param(0, "before starting, wait until every replayed topic (and /clock) has this "
                                      "many subscribers", range=(0, 1000))
    qos_depth: int = param(1000, "publisher queue depth (reliable)", range=(1, 1_000_000))
    diagnostics_period_s: float = param(1.0, "diagnostics period (s)", range=(0.01, 3600.0))
    bag_namespace: str = param(spirob_topics.NAMESPACE, "topics recorded under this namespace are replayed "
                               "relative, in the player's namespace; '' = every topic as recorded")

    def __post_init__(self) -> None:
        if not self.bag:
            raise ValueError("parameter 'bag' is required: the rosbag2 folder to replay")

    def wire_name(self, recorded: str) -> str:
        """The name a recorded topic is replayed on (relative when under bag_namespace)."""
        if self.bag_namespace and recorded.startswith(spirob_topics.absolute("x", self.bag_namespace)[:-1]):
            return spirob_topics.relative(recorded, self.bag_namespace)
        return recorded


class PlayerNode(Node):
    """Bag -> publishers; `play(executor)` is the node's spin loop (sleeping in spin_once)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("player_node", **kwargs)
        cfg = self.config = NodeParameters(self, PlayerConfig).config
        self.loop, self.publish_clock = cfg.loop, cfg.publish_clock
        self.start_delay_s, self.wait_for_subscribers = cfg.start_delay_s, cfg.wait_for_subscribers
        bag, rate = cfg.bag, cfg.rate
        self.playback = BagPlayback(bag, cfg.topics or (), rate)
        self.publishers_by_topic = {}
        for topic in self.playback.topics:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=cfg.qos_depth,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.transient_local
                             else DurabilityPolicy.VOLATILE)
            self.publishers_by_topic[topic.topic] = self.create_publisher(
                RCLPY.message_class(topic.msgtype), cfg.wire_name(topic.topic), qos)
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if self.publish_clock else None
        self.diag_pub = diagnostics_publisher(self)
        self.create_timer(cfg.diagnostics_period_s, self.on_diagnostics)
        self.stop_requested = lambda: False  # main() sets the signal flag
        self.published = 0
        self.passes = 0
        self.bag_time_s = 0.0
        self.max_lag_s = 0.0
        self.get_logger().info(f"replaying {bag} ({self.playback.duration_s:.2f} s, "
                               f"{sum(t.count for t in self.playback.topics)} messages on "
                               f"{[self.publishers_by_topic[t.topic].topic_name for t in self.playback.topics]}) "
                               f"at rate {rate:g}")

    def play(self, executor) -> None:
        """Publish every message at its time (spinning in between); once, or forever with `loop`."""
        if self.wait_for_subscribers:
            # Name the topics still short of subscribers each time that set changes, so a topic
            # nobody subscribes to (a wrong name, a topic the consumer does not read) shows.
            publishers = [*self.publishers_by_topic.values(), *([self.clock_pub] if self.clock_pub else [])]
            logged = None
            while pending := [p.topic_name for p in publishers if p.get_subscription_count() < self.wait_for_subscribers]:
                if pending != logged:
                    self.get_logger().info(f"waiting for {self.wait_for_subscribers} subscriber(s) on {', '.join(pending)}")
                    logged = pending
                if self.stop_requested():
                    return
                executor.spin_once(timeout_sec=0.05)
            if logged:
                self.get_logger().info("every replayed topic has its subscriber(s): starting")
        start = time.monotonic() + self.start_delay_s
        while True:
            for topic, stamp_ns, data in self.playback.messages():
                due = start + self.playback.due_s(stamp_ns)
                while (wait := due - time.monotonic()) > 0:
                    if self.stop_requested():
                        return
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
    # node_main's stop handling (SIGINT/SIGTERM set a flag; play() returns between messages).
    stop = init(args)
    node = build_node("player_node", PlayerNode)
    if node is None:
        return 2
    node.stop_requested = stop.is_set
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    code = 0
    try:
        node.play(executor)
        if stop.is_set():
            return code
        if not node.wait_for_acknowledgements():
            node.get_logger().warning("not every message was acknowledged within 5 s")
        node.get_logger().info(f"done: {node.published} messages published")
    except BagError as err:
        print(f"player_node: {err}", file=sys.stderr)
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown()
        ignore_late_signals()
    return code


if __name__ == "__main__":
    sys.exit(main())
