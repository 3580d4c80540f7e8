"""Soak and fault runs of the online chain, each bounded in time.

    .venv/bin/python bench/bench_soak.py [a b c d e] [--minutes 10] [--seconds 30] [--domain 131] [--hogs 1]
        [--period S] [--threads N] [--checkpoint C]

Real nodes over DDS (subprocesses of the installed executables, one ROS domain on loopback),
an observer node here that times what arrives (wall clock), and a CPU hog beside them
(`--hogs`, default 1 busy process on this 2-core machine):
- a: sim_node (real time) + command_player (looped curl) + predictor_node + recorder_node for
  `--minutes`: gaps between ensembles (in periods), latency (receipt - stamp of the newest
  joint state it was conditioned on) p50/p99, joint-state stamp lag behind the wall clock,
  predictor RSS growth over the second half, recorder received vs written vs what sim_node sent.
- b: sim_node killed (SIGKILL) and restarted mid-run: time from its first new joint state to
  the first ensemble conditioned on the new run, against 1 s + one history length; the
  predictor's state-change lines timed from the observer's first new joint state (each
  subscriber matches the new publisher at its own moment), the new stream's regularity.
- c: predictor_node killed and restarted: sim_node and command_player carry on (their streams
  keep their rate while it is down), and the new predictor publishes.
- d: joint states fed here at 2x and 0.5x the checkpoint's rate with +/-30 % timing jitter
  (values interpolated from a recorded execution): ensembles keep coming and diagnostics say
  the input is resampled.
- e: `--seconds` of a 1 kHz flood of garbage on each of joint_states, tendon_command and
  tendon_command_plan (another process) while the real chain runs: no crash, predictor RSS
  bounded, rejections counted by reason, ensembles resume after the flood.
Prints the machine and its yardstick first, and one Markdown table per scenario.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = "abcde"


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", default=list(SCENARIOS), help="any of a b c d e (default all)")
    parser.add_argument("--minutes", type=float, default=10.0, help="length of soak a (min)")
    parser.add_argument("--seconds", type=float, default=30.0, help="length of flood e, and of each phase of b-d (s)")
    parser.add_argument("--domain", type=int, default=131, help="ROS_DOMAIN_ID of the run")
    parser.add_argument("--hogs", type=int, default=1, help="busy CPU-hog processes beside the nodes")
    parser.add_argument("--period", type=float, default=0.0, help="predictor period (s); 0 = its default")
    parser.add_argument("--threads", type=int, default=0, help="predictor sampling threads; 0 = its default")
    parser.add_argument("--checkpoint", default="", help="predictor checkpoint (a shipped name or a path); '' = its default")
    parser.add_argument("--out", default="", help="folder for the recorder's bag (default: a temporary one, deleted)")
    parser.add_argument("--json", default="", help="also write the tables here as {scenario: {figure: value}}")
    parser.add_argument("--flood-child", type=float, default=0.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    bad = [s for s in args.scenarios if s not in SCENARIOS]
    if bad:
        parser.error(f"unknown scenario(s) {bad}; choose from {list(SCENARIOS)}")
    return args


ARGS = parse_args()
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(ARGS.domain)
os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "bench"))

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from ros_helpers import NodeProcess, TestNode, status_values  # noqa: E402
from spirob_msgs_py import codecs, topics  # noqa: E402
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos  # noqa: E402

BAG = ROOT / "bags/samples/friction_variation/test/001_curl_chirp"


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


class Observer:
    """The bench's own node: times ensembles and joint states, keeps the newest diagnostics per node."""

    def __init__(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState

        self.test = TestNode("soak_observer")
        self.node = self.test.node
        self.ensembles: list[tuple[float, float]] = []  # (arrival wall s, stamp s)
        self.joint_states: deque[tuple[float, float]] = deque(maxlen=200_000)  # (arrival wall s, stamp s)
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.messages: dict[str, str] = {}
        self.since = 0.0  # wall time the scenario started: what is stamped earlier is not its own
        self._ensemble_sub = None
        self.node.create_subscription(JointState, topics.JOINT_STATES, self.on_joint_state, sensor_qos())
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics, 50)

    def start_scenario(self) -> None:
        """Forget the last scenario. Its nodes' last messages can still wait in this node's
        queues (nothing spins while they stop) and would count as the next chain's: an ensemble
        of the stopped predictor let a scenario start before its own predictor had loaded. Every
        stamp here is wall time, so anything stamped before now is dropped as it arrives."""
        self.since = time.time()
        self.spin(0.5)
        self.ensembles.clear()
        self.joint_states.clear()
        self.diagnostics.clear()
        self.messages.clear()

    def fresh(self, stamp_s: float) -> bool:
        return stamp_s >= self.since

    def on_joint_state(self, msg) -> None:
        if self.fresh(stamp := codecs.stamp_to_seconds(msg.header.stamp)):
            self.joint_states.append((time.time(), stamp))

    def on_ensemble(self, msg) -> None:
        if self.fresh(stamp := codecs.ensemble_stamp_s(msg)):
            self.ensembles.append((time.time(), stamp))

    def on_diagnostics(self, msg) -> None:
        if not self.fresh(codecs.stamp_to_seconds(msg.header.stamp)):
            return
        for status in msg.status:
            node = status.name.split(":")[0].strip().lstrip("/").split("/")[-1]
            self.diagnostics[node] = status_values(status)
            self.messages[node] = status.message

    def subscribe_ensemble(self, timeout_s: float = 60.0, process: NodeProcess | None = None) -> str:
        """Subscribe to prediction/ensemble with whatever type its publisher has (reliable)."""
        if self._ensemble_sub is None:
            name = self.node.resolve_topic_name(topics.PREDICTION_ENSEMBLE)
            type_name = self.test.wait_for_topic(name, timeout_s, process)
            self._ensemble_sub = self.node.create_subscription(codecs.RCLPY.message_class(type_name), name,
                                                               self.on_ensemble, ensemble_qos())
        return self._ensemble_sub.msg_type.__name__

    def spin(self, seconds: float) -> None:
        self.test.spin_for(seconds)

    def spin_until(self, predicate, timeout_s: float, what: str, process: NodeProcess | None = None) -> bool:
        try:
            self.test.spin_until(predicate, timeout_s, what, process)
            return True
        except AssertionError as err:
            print(f"  ! {str(err).splitlines()[0]}", file=sys.stderr)
            return False

    def close(self) -> None:
        self.test.close()


def hogs(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def stop_all(processes) -> dict[str, int | None]:
    codes = {}
    for name, proc in processes.items():
        if isinstance(proc, NodeProcess):
            try:
                codes[name] = proc.stop(20.0) if proc.running() else proc.proc.returncode
            except AssertionError:
                codes[name] = None
            proc.close()
        else:
            proc.kill()
            proc.wait()
    return codes


def predictor_params() -> dict:
    given = {"period": ARGS.period, "threads": ARGS.threads}
    params = {name: value for name, value in given.items() if value > 0}
    return {**params, "checkpoint": ARGS.checkpoint} if ARGS.checkpoint else params


def start_chain(with_recorder: bool = False, bag: Path | None = None) -> dict:
    nodes = {"sim_node": NodeProcess("sim_node", {}),
             "command_player": NodeProcess("command_player", {"loop": True}),
             "predictor_node": NodeProcess("predictor_node", predictor_params())}
    if with_recorder:
        nodes["recorder_node"] = NodeProcess("recorder_node", {
            "output": str(bag), "topics": [topics.JOINT_STATES, topics.TENDON_COMMAND, topics.TENDON_COMMAND_PLAN,
                                           topics.PREDICTION_ENSEMBLE]})
    return nodes


def gaps_in_periods(arrivals: np.ndarray, period: float) -> float:
    return float(np.max(np.diff(arrivals)) / period) if arrivals.size > 1 else float("nan")


def pct(values, q) -> str:
    return f"{np.percentile(values, q) * 1e3:.0f}" if len(values) else "-"


TABLES: dict[str, dict[str, str]] = {}


def table(title: str, rows: list[tuple[str, str]]) -> str:
    width = max(len(r[0]) for r in rows)
    lines = [f"\n{title}", f"| {'figure':<{width}} | value |", f"|{'-' * (width + 2)}|-------|"]
    lines += [f"| {name:<{width}} | {value} |" for name, value in rows]
    print("\n".join(lines), flush=True)
    TABLES[title.split(":")[0]] = {name: str(value) for name, value in rows}
    return "\n".join(lines)


def predictor_period(obs: Observer) -> float:
    d = obs.diagnostics.get("predictor_node", {})
    try:
        return float(d.get("period_s", ARGS.period or 1.0))
    except ValueError:
        return ARGS.period or 1.0


def progress(obs: Observer, seconds: float, desc: str, every=None) -> None:
    """Spin `seconds` with a tqdm bar; `every(t)` once a second."""
    start = time.monotonic()
    with tqdm(total=int(seconds), desc=desc, unit="s", leave=False) as bar:
        while (elapsed := time.monotonic() - start) < seconds:
            obs.spin(min(1.0, seconds - elapsed))
            bar.update(1)
            if every is not None:
                every(time.monotonic() - start)


# ---------------------------------------------------------------------- scenarios
def scenario_a(obs: Observer) -> str:
    seconds = ARGS.minutes * 60
    folder = Path(ARGS.out) if ARGS.out else Path(tempfile.mkdtemp(prefix="soak_a_")) / "bag"
    hog_procs = hogs(ARGS.hogs)
    nodes = start_chain(True, folder)
    rss: list[tuple[float, float]] = []
    try:
        kind = obs.subscribe_ensemble(90.0, nodes["predictor_node"])
        obs.spin_until(lambda: len(obs.ensembles) >= 1, 90.0, "the first ensemble", nodes["predictor_node"])
        first = len(obs.ensembles)
        pid = nodes["predictor_node"].proc.pid
        progress(obs, seconds, "soak a", lambda t: rss.append((t, rss_mb(pid))))
        period = predictor_period(obs)
        sim_diag = dict(obs.diagnostics.get("sim_node", {}))
        pred_diag = dict(obs.diagnostics.get("predictor_node", {}))
        pred_message = obs.messages.get("predictor_node", "")
        alive = {name: proc.running() for name, proc in nodes.items()}
    finally:
        for h in hog_procs:
            h.kill()
        codes = stop_all(nodes)
    arrivals = np.array([a for a, _ in obs.ensembles[first:]])
    latency = [a - s for a, s in obs.ensembles[first:]]
    lag = [a - s for a, s in list(obs.joint_states)[-6000:]]
    half = [m for t, m in rss if t >= seconds / 2]
    counts = recorded_counts(folder)
    rows = [("run", f"{seconds / 60:g} min, {ARGS.hogs} CPU hog(s), ensemble type {kind}, period {period:g} s"),
            ("ensembles received", f"{arrivals.size} ({arrivals.size / seconds:.2f} Hz)"),
            ("longest gap between ensembles", f"{gaps_in_periods(arrivals, period):.2f} periods "
                                              f"({np.max(np.diff(arrivals)) if arrivals.size > 1 else float('nan'):.2f} s)"),
            ("latency p50 / p99 / max (ms)", f"{pct(latency, 50)} / {pct(latency, 99)} / "
                                             f"{max(latency) * 1e3 if latency else float('nan'):.0f}"),
            ("joint_states stamp lag behind wall p50 / max (ms)", f"{pct(lag, 50)} / {pct(lag, 100)}"),
            ("predictor RSS at half / end, growth over 2nd half (MB)",
             f"{half[0]:.0f} / {half[-1]:.0f}, {half[-1] - half[0]:+.1f}" if half else "-"),
            ("predictor state at the end", pred_message),
            ("predictor resets / gaps bridged", f"{pred_diag.get('resets', '-')} / {pred_diag.get('gaps_bridged', '-')}"),
            ("predictor clock (diag)", pred_diag.get("clock", "-")),
            ("predictor rejected", str({k: v for k, v in pred_diag.items() if k.startswith("rejected_")})),
            ("predictor's own latency p50 / max, compute p50 (ms, diag)",
             f"{pred_diag.get('latency_ms_p50')} / {pred_diag.get('latency_ms_max')}, {pred_diag.get('compute_ms_p50')}"),
            ("sim steps / dropped / skipped s / stamp lag behind wall s (diag)",
             f"{sim_diag.get('steps')} / {sim_diag.get('steps_dropped')} / {sim_diag.get('skipped_s', '-')} / "
             f"{sim_diag.get('stamp_lag_behind_wall_s', '-')}"),
            ("sim step ms mean / real-time factor (diag)",
             f"{sim_diag.get('step_ms_mean')} / {sim_diag.get('real_time_factor')}"),
            ("recorder: messages in bag by topic", ", ".join(f"{t.rsplit('/', 1)[-1]} {n}" for t, n in counts.items())),
            ("recorder: backlog, status, data rate (diag)", recorder_lost(obs)),
            ("all nodes alive at the end", str(all(alive.values()))),
            ("exit codes (SIGINT)", str(codes))]
    if not ARGS.out:
        subprocess.run(["rm", "-rf", str(folder.parent)], check=False)
    return table("a: soak", rows)


def recorded_counts(folder: Path) -> dict[str, int]:
    try:
        from rosbags.rosbag2 import Reader

        with Reader(folder) as reader:
            return {c.topic: c.msgcount for c in reader.connections}
    except Exception as err:  # noqa: BLE001 - a bag that does not open is a figure of its own
        return {"unreadable": str(err)}


def recorder_lost(obs: Observer) -> str:
    d = obs.diagnostics.get("recorder_node", {})
    return (f"backlog {d.get('backlog', '-')}, status {obs.messages.get('recorder_node', '-')!r}, "
            f"rate {d.get('data_rate_mb_s', '-')} MB/s")


def scenario_b(obs: Observer) -> str:
    hog_procs = hogs(ARGS.hogs)
    nodes = start_chain()
    try:
        obs.subscribe_ensemble(90.0, nodes["predictor_node"])
        obs.spin_until(lambda: len(obs.ensembles) >= 2, 90.0, "ensembles", nodes["predictor_node"])
        history_s = float(obs.diagnostics.get("predictor_node", {}).get("history_length_s", "nan"))
        resets_before = obs.diagnostics.get("predictor_node", {}).get("resets", "0")
        nodes["sim_node"].proc.kill()
        nodes["sim_node"].proc.wait()
        killed = time.time()
        obs.spin(2.0)
        nodes["sim_node"].close()
        nodes["sim_node"] = NodeProcess("sim_node", {})
        obs.spin_until(lambda: obs.joint_states and obs.joint_states[-1][0] > killed + 2.0, 60.0,
                       "joint states from the restarted sim", nodes["sim_node"])
        first_js = next(a for a, _ in obs.joint_states if a > killed + 2.0)
        first_stamp = next(s for a, s in obs.joint_states if a > killed + 2.0)
        resumed = obs.spin_until(lambda: any(s >= first_stamp for _, s in obs.ensembles), 30.0,
                                 "an ensemble conditioned on the restarted sim")
        first_ens = next((a for a, s in obs.ensembles if s >= first_stamp), float("nan"))
        obs.spin(2.0)
        # The predictor's diagnostics come on its own timer: under load the last one can predate
        # the reset its ensembles already show, so wait (10 s at most) for one that reports it.
        obs.spin_until(lambda: obs.diagnostics.get("predictor_node", {}).get("resets", "0") != resets_before, 10.0,
                       "the predictor's diagnostics to report the reset")
        # Its state-change lines are throttled (StateLog): "predicting" after the reset can come
        # a diagnostics period after the ensembles above, so wait for it too (10 s at most).
        obs.spin_until(lambda: predicting_after_reset(nodes["predictor_node"].output(), killed), 10.0,
                       "the predictor's log line that it predicts again after the reset")
        d = obs.diagnostics.get("predictor_node", {})
        out = nodes["predictor_node"].output()
    finally:
        for h in hog_procs:
            h.kill()
        codes = stop_all(nodes)
    delay = first_ens - first_js
    new = [(a, st) for a, st in obs.joint_states if first_js <= a <= first_js + 3.0]
    arrivals, stamps = np.array([a for a, _ in new]), np.array([st for _, st in new])
    logged = [f"{log_time(line) - first_js:+.2f} s {line.split(']: ', 1)[-1]}" for line in out.splitlines()
              if ("state:" in line or "history reset" in line) and log_time(line) > killed]
    rows = [("sim down for", "2 s (SIGKILL), then restarted"),
            ("first new joint state -> first ensemble on it (s)", f"{delay:.2f}"),
            ("bound: 1 s + one history length (s)", f"{1 + history_s:.2f} ({'met' if delay <= 1 + history_s else 'MISSED'})"),
            ("predictor resets before / after", f"{resets_before} / {d.get('resets', '-')} (last: {d.get('last_reset', '-')})"),
            ("predictor's state-change log lines after the kill", " / ".join(logged) or "-"),
            ("the new sim's first 3 s at the observer: samples, largest arrival / stamp interval (s)",
             f"{len(new)}, {np.diff(arrivals).max(initial=0):.3f} / {np.diff(stamps).max(initial=0):.3f}"),
            ("predictor rejected", str({k: v for k, v in d.items() if k.startswith("rejected_")})),
            ("resumed", str(resumed)), ("exit codes (SIGINT)", str(codes))]
    return table("b: sim_node killed and restarted", rows)


def predicting_after_reset(output: str, since: float) -> bool:
    """Whether the node's log since `since` has a history reset and then a "state: predicting" line."""
    lines = [line for line in output.splitlines() if log_time(line) > since]
    text = "\n".join(lines)
    return "history reset" in text and "state: predicting" in text.rsplit("history reset", 1)[1]


def log_time(line: str) -> float:
    """The wall time of a ROS console line '[LEVEL] [<sec.nsec>] [node]: ...' (0 if none)."""
    try:
        return float(line.split("] [", 1)[1].split("]", 1)[0])
    except (IndexError, ValueError):
        return 0.0


def scenario_c(obs: Observer) -> str:
    hog_procs = hogs(ARGS.hogs)
    nodes = start_chain()
    try:
        obs.subscribe_ensemble(90.0, nodes["predictor_node"])
        obs.spin_until(lambda: len(obs.ensembles) >= 2, 90.0, "ensembles", nodes["predictor_node"])
        nodes["predictor_node"].proc.kill()
        nodes["predictor_node"].proc.wait()
        killed = time.time()
        obs.spin(3.0)
        js_rate = sum(1 for a, _ in obs.joint_states if a > killed) / 3.0
        others_alive = nodes["sim_node"].running() and nodes["command_player"].running()
        nodes["predictor_node"].close()
        nodes["predictor_node"] = NodeProcess("predictor_node", predictor_params())
        restarted = time.time()
        resumed = obs.spin_until(lambda: any(a > restarted for a, _ in obs.ensembles), 90.0,
                                 "an ensemble from the restarted predictor", nodes["predictor_node"])
        first = next((a for a, _ in obs.ensembles if a > restarted), float("nan"))
        player = obs.messages.get("command_player", "-")
    finally:
        for h in hog_procs:
            h.kill()
        codes = stop_all(nodes)
    rows = [("joint_states while the predictor was down (Hz)", f"{js_rate:.1f}"),
            ("sim_node and command_player alive", str(others_alive)),
            ("command_player diagnostics", player),
            ("restart -> first ensemble (s, includes loading torch and the checkpoint)", f"{first - restarted:.1f}"),
            ("resumed", str(resumed)), ("exit codes (SIGINT)", str(codes))]
    return table("c: predictor_node killed and restarted", rows)


def scenario_d(obs: Observer) -> str:
    from sensor_msgs.msg import JointState

    from spirob_msgs_py.bags import read_bag_arrays

    data = read_bag_arrays(BAG)
    dt = float(np.median(np.diff(data.t)))
    hog_procs = hogs(ARGS.hogs)
    node = NodeProcess("predictor_node", predictor_params())
    joint_pub = obs.node.create_publisher(JointState, topics.JOINT_STATES, sensor_qos())
    command_pub = obs.node.create_publisher(JointState, topics.TENDON_COMMAND, command_qos())
    rng = np.random.default_rng(0)
    rows = []
    try:
        obs.subscribe_ensemble(90.0, node)
        for factor in (2.0, 0.5):
            interval = dt / factor
            start_wall, start = time.time(), time.monotonic()
            count, next_js, next_cmd, phase_start = 0, 0.0, 0.0, len(obs.ensembles)
            while (elapsed := time.monotonic() - start) < ARGS.seconds:
                if elapsed >= next_cmd:  # commands at 60 Hz on the wall clock
                    u = data.u[min(int((elapsed % data.t[-1]) / dt), len(data.t) - 1)]
                    command_pub.publish(codecs.encode_tendon_command(start_wall + elapsed, u))
                    next_cmd += dt
                if elapsed >= next_js:
                    t_bag = elapsed % data.t[-1]
                    q = np.array([np.interp(t_bag, data.t, data.q[:, j]) for j in range(data.q.shape[1])])
                    joint_pub.publish(codecs.encode_joint_state(start_wall + elapsed, data.names, q))
                    next_js += interval * (1 + rng.uniform(-0.3, 0.3))
                    count += 1
                obs.test.executor.spin_once(timeout_sec=max(0.0, min(next_js, next_cmd) - (time.monotonic() - start)))
            got = len(obs.ensembles) - phase_start
            d = obs.diagnostics.get("predictor_node", {})
            rows += [(f"{factor:g}x ({1 / interval:.0f} Hz +/-30 %): joint states sent / ensembles",
                      f"{count} / {got}"),
                     (f"{factor:g}x: predictor says", d.get("resampling", "-")),
                     (f"{factor:g}x: resets / gaps bridged / state", f"{d.get('resets', '-')} / "
                                                                     f"{d.get('gaps_bridged', '-')} / "
                                                                     f"{obs.messages.get('predictor_node', '-')}"),
                     (f"{factor:g}x: predictor latency p50 / compute p50 (ms, diag)",
                      f"{d.get('latency_ms_p50', '-')} / {d.get('compute_ms_p50', '-')}")]
            obs.spin(1.0)
    finally:
        for h in hog_procs:
            h.kill()
        codes = stop_all({"predictor_node": node})
        obs.node.destroy_publisher(joint_pub)
        obs.node.destroy_publisher(command_pub)
    rows.append(("exit code (SIGINT)", str(codes)))
    return table("d: joint states at 2x and 0.5x the checkpoint's rate, +/-30 % jitter", rows)


def scenario_e(obs: Observer) -> str:
    hog_procs = hogs(ARGS.hogs)
    nodes = start_chain()
    rss = []
    try:
        obs.subscribe_ensemble(90.0, nodes["predictor_node"])
        obs.spin_until(lambda: len(obs.ensembles) >= 2, 90.0, "ensembles", nodes["predictor_node"])
        pid = nodes["predictor_node"].proc.pid
        rss_before = rss_mb(pid)
        flood = subprocess.Popen([sys.executable, __file__, "--domain", str(ARGS.domain),
                                  "--flood-child", str(ARGS.seconds)], stdout=subprocess.PIPE, text=True)
        progress(obs, ARGS.seconds, "flood e", lambda t: rss.append(rss_mb(pid)))
        sent = flood.communicate(timeout=90 + ARGS.seconds)[0].strip()
        ended = time.time()
        resumed = obs.spin_until(lambda: any(a > ended for a, _ in obs.ensembles), 30.0,
                                 "an ensemble after the flood", nodes["predictor_node"])
        first_after = next((a for a, _ in obs.ensembles if a > ended), float("nan"))
        obs.spin(2.0)
        d = obs.diagnostics.get("predictor_node", {})
        alive = {name: proc.running() for name, proc in nodes.items()}
    finally:
        for h in hog_procs:
            h.kill()
        codes = stop_all(nodes)
    rejected = {k.removeprefix("rejected_"): v for k, v in d.items() if k.startswith("rejected_")}
    rows = [("flood", f"{ARGS.seconds:g} s; {sent}"),
            ("predictor RSS before / max during / after (MB)", f"{rss_before:.0f} / {max(rss):.0f} / {rss[-1]:.0f}"),
            ("buffers at the end (history points, commands kept)",
             f"{d.get('history_points', '-')}, {d.get('commands_kept', '-')}"),
            ("rejected by reason", str(rejected)),
            ("flood end -> next ensemble (s)", f"{first_after - ended:.2f}"),
            ("all nodes alive", str(all(alive.values()))), ("resumed", str(resumed)),
            ("exit codes (SIGINT)", str(codes))]
    return table("e: 1 kHz garbage flood on every subscribed topic", rows)


def flood_child(seconds: float) -> None:
    """Publish garbage at 1 kHz on each subscribed topic of the predictor for `seconds`."""
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from spirob_description import joint_names

    test = TestNode("soak_flood")
    node = test.node
    pubs = {"js": node.create_publisher(JointState, topics.JOINT_STATES, sensor_qos()),
            "cmd": node.create_publisher(JointState, topics.TENDON_COMMAND, command_qos()),
            "plan": node.create_publisher(JointTrajectory, topics.TENDON_COMMAND_PLAN, command_qos())}
    names = joint_names(23)
    rng = np.random.default_rng(1)
    now = time.time()
    js = [JointState(name=names, position=[math.nan] * 23),
          JointState(name=names[:5], position=[0.0] * 5),
          JointState(name=[f"x{i}" for i in range(23)], position=[0.0] * 23),
          JointState(name=names, position=[0.0] * 22),
          codecs.encode_joint_state(now - 1e6, names, rng.normal(size=23))]  # valid form, absurd stamp
    cmd = [codecs.encode_tendon_command(now, [-5.0, 1.0]), codecs.encode_tendon_command(now, [100.0, 1.0]),
           JointState(name=["tendon_1", "tendon_2"], effort=[math.nan, 1.0]),
           JointState(name=["a"], effort=[1.0])]
    plan = [JointTrajectory(joint_names=["tendon_1", "tendon_2"]),
            JointTrajectory(joint_names=["x", "y"]),
            codecs.encode_command_plan(now, [0.1, 0.2], [[1.0, 200.0], [1.0, 1.0]])]
    # Discovery takes a while on a loaded host: flood only once the predictor is matched on every
    # topic, or the garbage goes nowhere and the scenario measures nothing.
    waited = time.monotonic()
    while not all("predictor_node" in {i.node_name for i in node.get_subscriptions_info_by_topic(pub.topic_name)}
                  and pub.get_subscription_count() > 0 for pub in pubs.values()):
        if time.monotonic() - waited > 60.0:
            print("the predictor never subscribed to every flooded topic within 60 s")
            test.close()
            return
        test.spin_for(0.05)
    start, k = time.monotonic(), 0
    while time.monotonic() - start < seconds:
        due = start + k * 1e-3
        while time.monotonic() < due:
            pass
        pubs["js"].publish(js[k % len(js)])
        pubs["cmd"].publish(cmd[k % len(cmd)])
        pubs["plan"].publish(plan[k % len(plan)])
        k += 1
    print(f"{k} garbage messages on each of 3 topics ({k / seconds:.0f} Hz each)")
    test.close()


def main() -> int:
    if ARGS.flood_child:
        flood_child(ARGS.flood_child)
        return 0
    from yardstick import machine_line

    print(machine_line(), flush=True)
    print(f"bench_soak {' '.join(sys.argv[1:])} (ROS_DOMAIN_ID {ARGS.domain}, loopback)", flush=True)
    obs = Observer()
    try:
        for name in ARGS.scenarios:
            obs.start_scenario()
            globals()[f"scenario_{name}"](obs)
    finally:
        obs.close()
    print(machine_line(), flush=True)
    if ARGS.json:
        import json

        Path(ARGS.json).write_text(json.dumps(TABLES, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
