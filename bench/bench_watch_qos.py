"""What a lab user's `ros2 topic hz` sees of the predictor's topics.

    .venv/bin/python bench/bench_watch_qos.py [--seconds 20] [--domain 93]

`ros2 topic hz` (and `bw`) subscribe with the sensor-data QoS: best effort, depth 5
(../shared/reference/ros2-python-stack.md). Best effort drops a fragmented message whenever
one fragment is lost, so a multi-MB message can show a fraction of its real rate. This starts
the README's live chain as `ros2 run` does (sim_node, command_player, predictor_node with the
shipped checkpoint, all in `/`), and counts over `--seconds`, after the first ensemble, what
a reliable subscriber and a best-effort one (rclpy's qos_profile_sensor_data, what hz uses)
receive of `/prediction/ensemble` and `/prediction/markers`, with each message's serialized size.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "bench"))

ARGS = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ARGS.add_argument("--seconds", type=float, default=20.0, help="counting time after the first ensemble (s)")
ARGS.add_argument("--domain", type=int, default=93, help="ROS_DOMAIN_ID of the run")


def main() -> int:
    args = ARGS.parse_args()
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float32MultiArray
    from visualization_msgs.msg import MarkerArray

    from ros_helpers import NodeProcess, TestNode
    from spirob_msgs_py.qos import ensemble_qos
    from yardstick import machine_line

    print(machine_line(), flush=True)
    topics = {"/prediction/ensemble": Float32MultiArray, "/prediction/markers": MarkerArray}
    with TestNode("watch_qos", namespace="/") as test:
        got = {(topic, qos): test.collect(kind, topic, profile) for topic, kind in topics.items()
               for qos, profile in (("reliable", ensemble_qos()), ("best effort", qos_profile_sensor_data))}
        nodes = [NodeProcess("sim_node", {}, namespace="/"),
                 NodeProcess("command_player", {"profile": "hw_test_1"}, namespace="/"),
                 NodeProcess("predictor_node", {}, namespace="/")]
        try:
            first = got[("/prediction/ensemble", "reliable")]
            test.spin_until(lambda: len(first) >= 1, 120.0, "the first ensemble", nodes[2])
            before = {key: len(messages) for key, messages in got.items()}
            start = time.monotonic()
            test.spin_for(args.seconds)
            elapsed = time.monotonic() - start
        finally:
            codes = [node.stop(20.0) for node in reversed(nodes)]
            for node in nodes:
                node.close()
    print(f"live chain in /, shipped checkpoint, {elapsed:.1f} s after the first ensemble; exit codes {codes}")
    print("| topic | message size (bytes) | reliable: received (Hz) | best effort (ros2 topic hz's QoS): received (Hz) |")
    print("|---|---:|---:|---:|")
    for topic in topics:
        counts = {qos: len(got[(topic, qos)]) - before[(topic, qos)] for qos in ("reliable", "best effort")}
        size = len(serialize_message(got[(topic, "reliable")][-1]))
        print(f"| {topic} | {size:,} | " + " | ".join(f"{n} ({n / elapsed:.2f})" for n in counts.values()) + " |")
    print(machine_line(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
