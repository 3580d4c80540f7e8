"""J60 driver loop speed against the emulator: achieved loop rate, exchange latency, misses.

Part 1 runs the ROS-free driver core (spirob_hardware.j60.driver) in this process at each
requested loop rate, against two emulated motors on a python-can virtual bus, while a tendon
command changes every 10 ms. Part 2 (unless --no-node) runs `j60_driver_node` with
`emulate: true` in a subprocess and measures tendon_command -> tendon_command_applied latency
over DDS (the applied stamp is taken when the frames go on the bus) and the loop rate the node
reports in diagnostics.

    .venv/bin/python bench/bench_j60_loop.py [--seconds 3] [--rates 500 1000] [--no-node]
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
import time
import uuid
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "47")

import numpy as np  # noqa: E402

from spirob_hardware.j60.config import J60DriverConfig  # noqa: E402
from spirob_hardware.j60.driver import J60Driver  # noqa: E402
from spirob_hardware.j60.emulator import J60Emulator  # noqa: E402


def bench_core(rate_hz: float, seconds: float) -> dict[str, float]:
    channel = f"bench-{uuid.uuid4().hex[:6]}"
    with J60Emulator(channel) as emulator:
        driver = J60Driver(J60DriverConfig.from_mechanics(channel=channel, loop_rate_hz=rate_hz))
        driver.open()
        driver.activate()
        driver.stats.exchange_s = collections.deque(maxlen=10**7)  # keep every exchange time
        driver.start_loop()
        start = time.monotonic()
        cycles0 = driver.stats.cycles
        while (t := time.monotonic() - start) < seconds:
            driver.set_command([10.0 + 5.0 * np.sin(2 * np.pi * t), 10.0], time.time())
            time.sleep(0.01)
        exchange = list(driver.stats.exchange_s)
        elapsed = time.monotonic() - start
        cycles = driver.stats.cycles - cycles0
        overruns, misses = driver.stats.overruns, sum(m.missed_total for m in driver.motors)
        driver.close()
        assert emulator.error is None, emulator.error
    lat = np.array(exchange) * 1e3
    return {"target_hz": rate_hz, "achieved_hz": cycles / elapsed, "exchange_ms_p50": float(np.percentile(lat, 50)),
            "exchange_ms_p99": float(np.percentile(lat, 99)), "exchange_ms_max": float(lat.max()),
            "overruns": overruns, "missed": misses, "cycles": cycles}


def bench_node(rate_hz: float, seconds: float) -> dict[str, float]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
    from diagnostic_msgs.msg import DiagnosticArray
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from ros_helpers import NodeProcess, TestNode
    from sensor_msgs.msg import JointState

    from spirob_msgs_py import codecs, qos

    params = dict(emulate=True, channel=f"bench-{uuid.uuid4().hex[:6]}", loop_rate_hz=rate_hz, diagnostics_rate_hz=2.0)
    with NodeProcess("j60_driver_node", params) as proc, TestNode("j60_bench") as test:
        client = test.node.create_client(ChangeState, "/spirob/j60_driver/change_state")
        test.spin_until(client.service_is_ready, 10.0, "change_state", proc)
        for transition in (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE):
            future = client.call_async(ChangeState.Request(transition=Transition(id=transition)))
            test.spin_until(future.done, 10.0, "transition", proc)
            assert future.result().success, proc.output()
        pub = test.node.create_publisher(JointState, "/spirob/tendon_command", qos.command_qos())
        applied = test.collect(JointState, "/spirob/tendon_command_applied", qos.sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", qos.sensor_qos(10))
        test.spin_until(lambda: pub.get_subscription_count() > 0 and applied, 10.0, "driver up", proc)
        sent: list[tuple[float, float]] = []  # (time sent, tension); consecutive values differ by 1 N
        start, k = time.monotonic(), 0
        while time.monotonic() - start < seconds:
            k += 1
            tension = 5.0 + (k % 30)
            sent.append((time.time(), tension))
            pub.publish(codecs.encode_tendon_command(sent[-1][0], [tension, 1.0]))
            test.spin_for(0.01)
        test.spin_for(0.3)
        latency, matched, i = [], set(), 0
        for msg in applied:  # the first applied message carrying each command
            stamp = codecs.stamp_to_seconds(msg.header.stamp)
            while i + 1 < len(sent) and sent[i + 1][0] <= stamp:
                i += 1
            if sent and sent[i][0] <= stamp and abs(msg.effort[0] - sent[i][1]) < 0.05 and i not in matched:
                matched.add(i)
                latency.append(stamp - sent[i][0])
        rates = [float(kv.value) for d in diagnostics for s in d.status if s.name.endswith("j60_driver")
                 for kv in s.values if kv.key == "loop_rate_hz"]
        proc.stop()
    lat = np.array(latency) * 1e3
    return {"target_hz": rate_hz, "reported_hz": rates[-1] if rates else float("nan"),
            "cmd_to_bus_ms_p50": float(np.percentile(lat, 50)), "cmd_to_bus_ms_p99": float(np.percentile(lat, 99)),
            "commands_matched": len(latency)}


def table(rows: list[dict], title: str) -> None:
    keys = list(rows[0])
    print(f"\n{title}\n| " + " | ".join(keys) + " |\n|" + "---|" * len(keys))
    for row in rows:
        print("| " + " | ".join(f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()) + " |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="duration per rate (s)")
    parser.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0], help="loop rates (Hz), 500..1000")
    parser.add_argument("--no-node", action="store_true", help="skip the node-over-DDS part")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or any(not 500 <= r <= 1000 for r in args.rates):
        parser.error(f"need --seconds > 0 and rates in 500..1000, got {args.seconds}, {args.rates}")
    table([bench_core(r, args.seconds) for r in args.rates], "driver core vs emulator (one process, virtual CAN)")
    if not args.no_node:
        table([bench_node(r, args.seconds) for r in args.rates], "j60_driver_node (emulate) over DDS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
