"""The online demo (`make demo`): the predictor node forecasting the simulated SpiRob live.

    python -m spirob_predictor.demo --out demo_out

Brings up, as subprocesses in a ROS domain of its own on loopback (no ROS CLI needed),
recorder_node, predictor_node (the shipped checkpoint), sim_node (friction_variation scenario,
real time) and command_player (a profile the checkpoint was trained on, looped), lets the
robot run for `--duration` s of robot time, and shuts every node down (SIGINT, recorder
last, so the bag is complete), also on error or Ctrl-C. Then, from the recorded bag, for
every ensemble whose 5-s horizon the recording covers: one PNG with the predicted fan (tip
paths and bodies at a few times) against what the simulated robot then did, and the online
5-s Energy Score (eq. 13, mm) and tip coverage (fraction of the actual tip positions inside
the predicted Gaussian 90 % ellipse) per instant and averaged (also in metrics.json).
The predictor's own latency and publish rate come from its diagnostics.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

#: (console script, module) of each node the demo starts; run as `python -m module`.
NODES = {"sim_node": "spirob_sim.sim_node", "command_player": "spirob_hardware.command_player",
         "predictor_node": "spirob_predictor.nodes.predictor_node",
         "recorder_node": "spirob_predictor.nodes.recorder_node"}
RECORDED = ["joint_states", "tendon_command", "tendon_command_plan", "prediction/ensemble"]
ENSEMBLE_TOPIC = "/spirob/prediction/ensemble"


class DemoError(RuntimeError):
    """Something the user can fix (missing checkpoint, a node that failed to start)."""


class NodeGroup:
    """Node subprocesses with their logs; `stop()` ends them in reverse start order."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir, self.env = log_dir, env
        self.procs: list[tuple[str, subprocess.Popen, object]] = []
        self._params = tempfile.TemporaryDirectory(prefix="spirob_demo_")

    def start(self, name: str, params: dict, extra: Sequence[str] = ()) -> subprocess.Popen:
        param_file = Path(self._params.name) / f"{name}.yaml"
        param_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
        log = (self.log_dir / f"{name}.log").open("w")
        cmd = [sys.executable, "-m", NODES[name], "--ros-args", "--params-file", str(param_file),
               "-r", "__ns:=/spirob", *extra]
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=self.env)
        self.procs.append((name, proc, log))
        return proc

    def check_running(self) -> None:
        for name, proc, _ in self.procs:
            if proc.poll() is not None:
                tail = (self.log_dir / f"{name}.log").read_text()[-2000:]
                raise DemoError(f"{name} exited with code {proc.returncode}:\n{tail}")

    def stop(self, timeout_s: float = 20.0) -> dict[str, int]:
        codes = {}
        for name, proc, log in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout_s)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            codes[name] = proc.returncode
            log.close()
        self.procs.clear()
        self._params.cleanup()
        return codes


def demo_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    env.setdefault("MUJOCO_GL", "egl")
    return env


class Watcher:
    """The demo's own rclpy node: robot time from joint_states, predictor diagnostics."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        from spirob_msgs_py.codecs import stamp_to_seconds
        from spirob_msgs_py.qos import sensor_qos

        self._stamp = stamp_to_seconds
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("demo_watcher", namespace="/spirob", context=self.context)
        self.first_stamp: float | None = None
        self.last_stamp: float | None = None
        self.diagnostics: dict[str, str] = {}
        self.node.create_subscription(JointState, "joint_states", self.on_joint_state, sensor_qos())
        self.node.create_subscription(DiagnosticArray, "diagnostics", self.on_diagnostics, 10)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def on_joint_state(self, msg) -> None:
        self.last_stamp = self._stamp(msg.header.stamp)
        if self.first_stamp is None:
            self.first_stamp = self.last_stamp

    def on_diagnostics(self, msg) -> None:
        for status in msg.status:
            if status.name.startswith("predictor_node"):
                self.diagnostics = {"message": status.message, **{kv.key: kv.value for kv in status.values}}

    def robot_time_s(self) -> float:
        return 0.0 if self.first_stamp is None else self.last_stamp - self.first_stamp

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def run_nodes(args, out: Path) -> dict[str, str]:
    """Bring everything up, run `args.duration` s of robot time, bring it down; the
    predictor's last diagnostics."""
    from tqdm import tqdm

    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    group = NodeGroup(logs, demo_env(args.domain_id))
    watcher = None
    try:
        group.start("recorder_node", {"output": str(out / "bag"), "topics": RECORDED})
        group.start("predictor_node", {"checkpoint": args.checkpoint, "K": args.K, "period": args.period,
                                       "horizon_s": args.horizon})
        watcher = Watcher(args.domain_id)
        watcher.spin_for(2.0)  # recorder and predictor discover before the first joint state
        group.check_running()
        group.start("sim_node", {"scenario": "friction_variation", "seed": args.seed, "real_time_factor": 1.0})
        group.start("command_player", {"profile": args.profile, "loop": True, "start_delay_s": 1.0})
        bar = tqdm(total=round(args.duration), desc="robot time (s)", unit="s")
        deadline = time.monotonic() + 3 * args.duration + 60  # a stuck simulator must not hang the demo
        while watcher.robot_time_s() < args.duration:
            watcher.spin_for(0.5)
            group.check_running()
            bar.update(int(watcher.robot_time_s()) - bar.n)
            bar.set_postfix_str(f"ensembles {watcher.diagnostics.get('ensembles_published', 0)}")
            if time.monotonic() > deadline:
                raise DemoError(f"only {watcher.robot_time_s():.1f} s of robot time after {3 * args.duration + 60:.0f} "
                                f"s: is sim_node running? see {logs}")
        bar.close()
        watcher.spin_for(1.5)  # one more diagnostics report
        return dict(watcher.diagnostics)
    finally:
        if watcher is not None:
            watcher.close()
        codes = group.stop()
        bad = {name: code for name, code in codes.items() if code not in (0, -signal.SIGINT)}
        if bad:
            print(f"warning: nodes exited with {bad} (logs in {logs})", file=sys.stderr)


@dataclass
class InstantScore:
    stamp_s: float  # s after the first joint state
    es_mm: float
    tip_coverage: float  # fraction of the H actual tip positions inside the 90 % ellipse
    png: str


def read_ensembles(bag: Path):
    """Every recorded prediction/ensemble, decoded (rosbags only)."""
    from rosbags.rosbag2 import Reader

    from spirob_msgs_py.codecs import ROSBAGS, decode_ensemble

    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == ENSEMBLE_TOPIC]
        if not connections:
            raise DemoError(f"bag {bag} holds no {ENSEMBLE_TOPIC}: the predictor published nothing "
                            f"(see the predictor_node log)")
        for connection, _, data in reader.messages(connections=connections):
            yield decode_ensemble(ROSBAGS.deserialize(data, connection.msgtype))


def score(out: Path, robot=None) -> list[InstantScore]:
    """Fan PNG, ES and tip coverage for every ensemble whose horizon the bag covers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    from spirob_description import default_robot, forward_kinematics
    from spirob_msgs_py.bags import read_bag_arrays

    from .evaluation.metrics import S90_THRESHOLD, energy_score_mm, mahalanobis_sq
    from .evaluation.plots import MEASURED, draw_fan

    robot = robot or default_robot()
    actual = read_bag_arrays(out / "bag", drop_before_first_command=True)
    t0 = float(actual.t[0])
    scores = []
    for ensemble in tqdm(list(read_ensembles(out / "bag")), desc="scoring", unit="ensemble"):
        i = int(np.argmin(np.abs(actual.t - ensemble.stamp_s)))
        h = ensemble.times.size
        if abs(actual.t[i] - ensemble.stamp_s) > 1e-3 or i + h >= actual.t.size:
            continue  # conditioned on data before the recording, or the future is not recorded
        future_t = actual.t[i + 1:i + 1 + h] - actual.t[i]
        if not np.allclose(future_t, ensemble.times, atol=0.25 * (ensemble.times[0])):
            continue  # a gap in the recording
        measured = forward_kinematics(actual.q[i + 1:i + 1 + h], robot)[None]  # [1, H, n, 2]
        predicted = ensemble.positions.astype(np.float64)
        es = energy_score_mm(predicted, measured)
        d2 = mahalanobis_sq(predicted[:, :, -1:], measured[:, :, -1:])
        coverage = float((d2 <= S90_THRESHOLD).mean())
        rel = ensemble.stamp_s - t0
        png = out / f"fan_{len(scores):03d}_t{rel:05.1f}s.png"
        fig, ax = plt.subplots(figsize=(6, 5))
        draw_fan(ax, predicted, measured, ensemble.times, n_snapshots=4, legend=False)
        now = forward_kinematics(actual.q[i], robot) * 1e3
        ax.plot(now[:, 0], now[:, 1], color="tab:red", lw=1.2, ls=":", zorder=5, label="body at the prediction instant")
        ax.plot([], [], color=MEASURED, lw=1.0, label="actual bodies at the same times")
        ax.legend(loc="best", fontsize=7)
        ax.set_title(f"t = {rel:.1f} s: {ensemble.times[-1]:.0f}-s fan (K = {predicted.shape[0]}) vs the robot\n"
                     f"ES {es:.1f} mm, tip inside 90 % region {100 * coverage:.0f} %", fontsize=9)
        fig.tight_layout()
        fig.savefig(png, dpi=90)
        plt.close(fig)
        scores.append(InstantScore(rel, es, coverage, png.name))
    return scores


def build_parser() -> argparse.ArgumentParser:
    from .nodes.predictor_node import shipped_checkpoint

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder (bag, PNGs, logs)")
    parser.add_argument("--duration", type=float, default=30.0, help="robot time to run (s)")
    parser.add_argument("--checkpoint", default=shipped_checkpoint(), help="predictor checkpoint (default: shipped)")
    parser.add_argument("--profile", default="curl_chirp", help="command profile (one the checkpoint was trained on)")
    parser.add_argument("--K", type=int, default=64, help="samples per ensemble")
    parser.add_argument("--horizon", type=float, default=5.0, help="prediction horizon (s)")
    parser.add_argument("--period", type=float, default=1.0, help="a new ensemble every this many s")
    parser.add_argument("--seed", type=int, default=3, help="seed of the simulated robot's hidden friction")
    parser.add_argument("--domain-id", type=int, default=77, help="ROS_DOMAIN_ID of the demo's nodes")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.duration <= args.horizon or args.K < 2 or args.period <= 0 or not 0 <= args.domain_id <= 232:
        parser.error(f"need --duration > --horizon, --K >= 2, --period > 0, 0 <= --domain-id <= 232; got "
                     f"{args.duration}, {args.horizon}, {args.K}, {args.period}, {args.domain_id}")
    from .checkpoint import CheckpointError, read_checkpoint

    try:
        read_checkpoint(args.checkpoint)
    except CheckpointError as err:
        print(f"demo: {err}", file=sys.stderr)
        return 2
    if (args.out / "bag").exists():
        parser.error(f"{args.out / 'bag'} exists: remove it or choose another --out")
    args.out.mkdir(parents=True, exist_ok=True)
    os.environ.update(demo_env(args.domain_id))  # the demo's own watcher node, too
    start = time.monotonic()
    try:
        diagnostics = run_nodes(args, args.out)
        scores = score(args.out)
    except (DemoError, KeyboardInterrupt) as err:
        print(f"demo: {err or 'interrupted'}", file=sys.stderr)
        return 1
    if not scores:
        print("demo: no ensemble had its horizon inside the recording", file=sys.stderr)
        return 1
    print(f"\n{'t (s)':>7} {'ES 5 s (mm)':>12} {'tip coverage':>13}  figure")
    for s in scores:
        print(f"{s.stamp_s:7.1f} {s.es_mm:12.2f} {100 * s.tip_coverage:12.1f}%  {s.png}")
    mean_es = float(np.mean([s.es_mm for s in scores]))
    mean_cov = float(np.mean([s.tip_coverage for s in scores]))
    print(f"{'mean':>7} {mean_es:12.2f} {100 * mean_cov:12.1f}%  ({len(scores)} instants)")
    node_stats = {k: diagnostics.get(k) for k in ("latency_ms_p50", "latency_ms_max", "compute_ms_p50",
                                                   "publish_rate_hz", "ensembles_published", "sampling_steps",
                                                   "sampling_solver")}
    print(f"predictor node: latency p50 {node_stats['latency_ms_p50']} ms (max {node_stats['latency_ms_max']}), "
          f"publish rate {node_stats['publish_rate_hz']} Hz, {node_stats['ensembles_published']} ensembles")
    wall = time.monotonic() - start
    print(f"demo took {wall:.0f} s; figures, bag and logs in {args.out}")
    (args.out / "metrics.json").write_text(json.dumps(
        {"checkpoint": str(args.checkpoint), "profile": args.profile, "duration_s": args.duration,
         "mean_es_mm": mean_es, "mean_tip_coverage": mean_cov, "instants": [asdict(s) for s in scores],
         "predictor": node_stats, "wall_s": wall}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
