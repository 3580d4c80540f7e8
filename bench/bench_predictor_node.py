"""Speed of predictor_node online: end-to-end latency (newest joint state in
-> ensemble out) and publish rate for K = 64 over 5 s at 60 Hz with the checkpoint's solver
(or --steps / --solver), on this machine.

    .venv/bin/python bench/bench_predictor_node.py [--checkpoint C] [--seconds 20] [--steps N] [--solver S]
        [--period S] [--threads N] [--precision bf16|fp32]

Starts predictor_node (a subprocess, its own ROS domain on loopback) and feeds it a recorded
simulated execution (bags/samples, looped) at 60 Hz of joint states and commands in real time.
Reports the node's own diagnostics (latency = receipt of the newest joint state -> ensemble
published; compute = sampling + encoding) and, measured here, the latency to the ensemble's
arrival at a subscriber (publish time of the joint state it is stamped with -> reception of the
ensemble, which includes moving the 1.77 MB Float32MultiArray), its p50/p99, the publish rate
and the node's RSS, with the machine's yardstick (bench/yardstick.py) before and after.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "91")
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float32MultiArray  # noqa: E402

from ros_helpers import NodeProcess, TestNode, status_values  # noqa: E402
from spirob_msgs_py.bags import read_bag_arrays  # noqa: E402
from spirob_msgs_py.codecs import encode_joint_state, encode_tendon_command, ensemble_stamp_s  # noqa: E402
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos  # noqa: E402
from spirob_predictor.runtime.nodes.predictor_node import shipped_checkpoint  # noqa: E402
from yardstick import machine_line  # noqa: E402

BAG = ROOT / "bags/samples/friction_variation/test/001_curl_chirp"


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--checkpoint", default=shipped_checkpoint())
    parser.add_argument("--seconds", type=float, default=20.0, help="feeding time (s)")
    parser.add_argument("--K", type=int, default=64)
    parser.add_argument("--horizon", type=float, default=5.0)
    parser.add_argument("--period", type=float, default=0.0, help="0 = the node's default")
    parser.add_argument("--steps", type=int, default=0, help="0 = the checkpoint's")
    parser.add_argument("--threads", type=int, default=0, help="sampling threads; 0 = the node's default")
    parser.add_argument("--solver", default="", help="'' = the checkpoint's")
    parser.add_argument("--precision", default="", choices=("", "fp32", "bf16"),
                        help="the compiled rollout's hidden-layer matmuls; '' = the checkpoint's")
    args = parser.parse_args()
    if not Path(args.checkpoint).is_file():
        parser.error(f"checkpoint not found: {args.checkpoint}")
    print(machine_line(), flush=True)
    data = read_bag_arrays(BAG)
    names = data.names
    params = {"checkpoint": args.checkpoint, "K": args.K, "horizon_s": args.horizon,
              "steps": args.steps, "solver": args.solver, "precision": args.precision, "diagnostics_period_s": 1.0}
    params.update({name: value for name, value in (("period", args.period), ("threads", args.threads)) if value > 0})
    sent_at: dict[int, float] = {}  # stamp (ns) -> wall time the joint state was published
    arrivals: list[tuple[float, float]] = []  # (stamp s, wall time the ensemble arrived)
    with NodeProcess("predictor_node", params) as node, TestNode("bench_predictor_node") as test:
        joint_pub = test.node.create_publisher(JointState, "joint_states", sensor_qos())
        command_pub = test.node.create_publisher(JointState, "tendon_command", command_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        test.node.create_subscription(Float32MultiArray, "prediction/ensemble",
                                      lambda m: arrivals.append((ensemble_stamp_s(m), time.monotonic())),
                                      ensemble_qos())
        test.spin_until(lambda: joint_pub.get_subscription_count() > 0, 60.0, "predictor_node", node)
        dt = float(np.median(np.diff(data.t)))
        start, k, rss = time.monotonic(), 0, []
        while time.monotonic() - start < args.seconds:
            due = start + k * dt
            while time.monotonic() < due:
                test.executor.spin_once(timeout_sec=max(0.0, min(0.005, due - time.monotonic())))
            i = k % len(data.t)
            stamp = 100.0 + k * dt
            command_pub.publish(encode_tendon_command(stamp, data.u[i]))
            joint_pub.publish(encode_joint_state(stamp, names, data.q[i]))
            sent_at[round(stamp * 1e9)] = time.monotonic()
            if k % 60 == 0:
                rss.append(rss_mb(node.proc.pid))
            k += 1
        test.spin_for(1.5)
        status = {}
        for msg in diagnostics:
            for s in msg.status:
                if "predictor_node" in s.name:
                    status = status_values(s)
        node.stop()
    e2e = [wall - sent_at[round(stamp * 1e9)] for stamp, wall in arrivals if round(stamp * 1e9) in sent_at]
    rate = (len(arrivals) - 1) / (arrivals[-1][1] - arrivals[0][1]) if len(arrivals) > 1 else float("nan")
    rows = [("checkpoint", Path(args.checkpoint).name),
            ("K x H", f"{args.K} x {status.get('H')} ({args.horizon:g} s at {1 / dt:.0f} Hz)"),
            ("solver, steps, precision, threads", f"{status.get('sampling_solver', '-')}, "
             f"{status.get('sampling_steps', '-')}, {status.get('sampling_precision', '-')}, {args.threads or 'default'}"),
            ("ensembles received", f"{len(arrivals)} in {args.seconds:g} s (period {status.get('period_s')} s)"),
            ("node: latency p50 / max (ms)", f"{status.get('latency_ms_p50')} / {status.get('latency_ms_max')}"),
            ("node: compute p50 (ms)", status.get("compute_ms_p50")),
            ("node: publish rate (Hz)", status.get("publish_rate_hz")),
            ("subscriber: latency p50 / p99 / max (ms)",
             f"{np.median(e2e) * 1e3:.0f} / {np.percentile(e2e, 99) * 1e3:.0f} / {np.max(e2e) * 1e3:.0f}" if e2e else "-"),
            ("subscriber: longest gap between ensembles (s)",
             f"{np.max(np.diff([a for _, a in arrivals])):.3f}" if len(arrivals) > 1 else "-"),
            ("subscriber: rate (Hz)", f"{rate:.3f}"),
            ("node RSS first / last (MB)", f"{rss[0]:.0f} / {rss[-1]:.0f}" if rss else "-")]
    width = max(len(r[0]) for r in rows)
    print(f"\npredictor_node online ({os.cpu_count()} CPU cores)")
    for name, value in rows:
        print(f"| {name:<{width}} | {value} |")
    print(machine_line())
    return 0


if __name__ == "__main__":
    sys.exit(main())
