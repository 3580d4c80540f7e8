"""The online demo (`make demo`): the predictor node forecasting the simulated SpiRob live.

    python -m spirob_predictor.apps.demo --out demo_out

Brings up, as subprocesses in a ROS domain of its own on loopback (no ROS CLI needed),
recorder_node, predictor_node (by default the shipped checkpoint trained on looped commands,
since the demo loops its command), sim_node (friction_variation scenario, real time) and
command_player (a profile the checkpoint was trained on, looped), lets the
robot run for `--duration` s of robot time, and shuts every node down (SIGINT, recorder
last, so the bag is complete), also on error or Ctrl-C. Then, from the recorded bag, for
every ensemble whose 5-s horizon the recording covers: one PNG with the predicted fan (tip
paths and bodies at a few times) against what the simulated robot then did, and the online
5-s Energy Score (eq. 13, mm) and tip coverage (fraction of the actual tip positions inside
the predicted Gaussian 90 % ellipse) per instant and averaged (also in metrics.json), and
`es_over_time.png`: both against time, with the looped profile's restarts marked. A restart
drops the tensions of a curled arm back to the profile's start at once, which no training
execution (each one run of the profile from rest) holds, so the instants that see one (in
the checkpoint's history or in their horizon) are summarised apart from those inside one run.
The default checkpoint, `flow_online_friction_variation_looped`, was trained on executions that
play their profile twice, restart included; the node's own default
(`--checkpoint flow_online_friction_variation`) is better inside one run and fails across a
restart (src/spirob_predictor/spirob_predictor/data/README.md).
The predictor's own latency and publish rate come from its diagnostics.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .bringup import BringupError, NodeGroup, Watcher, bad_exit_codes, interrupt_on_sigterm, node_env

RECORDED = ["joint_states", "tendon_command", "tendon_command_plan", "prediction/ensemble"]
ENSEMBLE_TOPIC = "/spirob/prediction/ensemble"
LOOPED_CHECKPOINT = "flow_online_friction_variation_looped"  # the command player loops the profile
DemoError = BringupError  # something the user can fix (missing checkpoint, a node that failed to start)


def run_nodes(args, out: Path) -> dict[str, str]:
    """Bring everything up, run `args.duration` s of robot time, bring it down; the
    predictor's last diagnostics."""
    from tqdm import tqdm

    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    group = NodeGroup(logs, node_env(args.domain_id))
    watcher = None
    try:
        group.start("recorder_node", {"output": str(out / "bag"), "topics": RECORDED})
        group.start("predictor_node", {"checkpoint": args.checkpoint, "K": args.K, "period": args.period,
                                       "horizon_s": args.horizon})
        watcher = Watcher(args.domain_id, "demo_watcher")
        watcher.spin_for(2.0)  # recorder and predictor discover before the first joint state
        group.check_running()
        group.start("sim_node", {"scenario": "friction_variation", "seed": args.seed, "real_time_factor": 1.0})
        group.start("command_player", {"profile": args.profile, "loop": True, "start_delay_s": 1.0})
        bar = tqdm(total=round(args.duration), desc="robot time (s)", unit="s")

        def show_progress() -> None:
            bar.update(int(watcher.robot_time_s()) - bar.n)
            bar.set_postfix_str(f"ensembles {watcher.diagnostics('predictor_node').get('ensembles_published', 0)}")

        # A stuck simulator must not hang the demo.
        watcher.spin_until(lambda: watcher.robot_time_s() >= args.duration, group, 3 * args.duration + 60,
                           f"{args.duration:g} s of robot time (is sim_node running?)", show_progress)
        bar.close()
        watcher.spin_for(1.5)  # one more diagnostics report
        return watcher.diagnostics("predictor_node")
    finally:
        if watcher is not None:
            watcher.close()
        bad = bad_exit_codes(group.stop())
        if bad:
            print(f"warning: nodes exited with {bad} (logs in {logs})", file=sys.stderr)


@dataclass
class InstantScore:
    stamp_s: float  # s after the first joint state
    es_mm: float
    tip_coverage: float  # fraction of the H actual tip positions inside the 90 % ellipse
    png: str
    after_restart_s: float = 0.0  # how much of the horizon lies after a restart of the looped profile
    restart_in_history: bool = False  # a restart inside the history the prediction was conditioned on

    @property
    def sees_restart(self) -> bool:
        return self.restart_in_history or self.after_restart_s > 0


def command_restarts(t: np.ndarray, u: np.ndarray, profile) -> np.ndarray:
    """Times (the bag's clock) at which a looped profile starts again: the recorded command steps by
    more than twice the largest change the profile itself makes between two samples at the same
    rate, and lands within one such change of the profile's first value. (A command that arrived
    late steps too, but to where the profile was going.) ``u`` [T, 2] is the command held at the
    stamps ``t`` [T]."""
    dt = float(np.median(np.diff(t)))
    own = np.abs(np.diff(profile(np.arange(0.0, profile.duration_s + dt, dt)), axis=0)).max()
    steps = np.abs(np.diff(u, axis=0)).max(axis=1)
    at_start = np.abs(u[1:] - profile(np.zeros(1))[0]).max(axis=1) <= own
    return t[1:][(steps > 2.0 * own) & at_start]


def restart_summary(scores: Sequence[InstantScore]) -> dict[str, dict[str, float | int | None]]:
    """Mean ES and tip coverage of the instants that see a restart (``InstantScore.sees_restart``)
    and of the others."""
    out = {}
    for key, flag in (("sees_restart", True), ("no_restart", False)):
        group = [s for s in scores if s.sees_restart == flag]
        out[key] = {"instants": len(group),
                    "mean_es_mm": float(np.mean([s.es_mm for s in group])) if group else None,
                    "mean_tip_coverage": float(np.mean([s.tip_coverage for s in group])) if group else None}
    return out


def plot_over_time(scores: Sequence[InstantScore], restarts_s: Sequence[float], path: Path) -> None:
    """ES and tip coverage per instant against time, the restarts as dashed lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([s.stamp_s for s in scores])
    crossing = np.array([s.sees_restart for s in scores])
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, values, label in ((axes[0], [s.es_mm for s in scores], "5-s ES (mm)"),
                              (axes[1], [100 * s.tip_coverage for s in scores], "tip inside 90 % region (%)")):
        values = np.asarray(values)
        ax.plot(t, values, color="0.6", lw=0.8, zorder=1)
        ax.scatter(t[crossing], values[crossing], s=12, color="tab:red", zorder=2,
                   label="a restart in the history or the horizon")
        ax.scatter(t[~crossing], values[~crossing], s=12, color="tab:blue", zorder=2,
                   label="history and horizon inside one run of the profile")
        for r in restarts_s:
            ax.axvline(r, color="k", ls="--", lw=0.7)
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[1].set_xlabel("prediction instant (s after the first joint state; dashed: the profile restarts)")
    fig.suptitle("online demo: each ensemble against what the simulated robot then did", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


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


def score(out: Path, profile, history_s: float, robot=None) -> tuple[list[InstantScore], list[float]]:
    """Fan PNG, ES and tip coverage for every ensemble whose horizon the bag covers, and the
    restarts of the looped ``profile`` (s after the first joint state); ``history_s``: the
    checkpoint's history."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tqdm import tqdm

    from spirob_description import default_robot, forward_kinematics
    from spirob_msgs_py.bags import read_bag_arrays

    from ..evaluation.metrics import S90_THRESHOLD, energy_score_mm, mahalanobis_sq
    from ..evaluation.plots import MEASURED, draw_fan

    robot = robot or default_robot()
    actual = read_bag_arrays(out / "bag", drop_before_first_command=True)
    t0 = float(actual.t[0])
    restarts = command_restarts(actual.t, actual.u, profile)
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
        end = ensemble.stamp_s + ensemble.times[-1]
        ahead = restarts[(restarts > ensemble.stamp_s) & (restarts <= end)]
        after = float(end - ahead.min()) if ahead.size else 0.0
        before = bool(((restarts > ensemble.stamp_s - history_s) & (restarts <= ensemble.stamp_s)).any())
        scores.append(InstantScore(rel, es, coverage, png.name, after, before))
    return scores, [float(r - t0) for r in restarts]


def clear_bag(bag: Path, replace: bool) -> str | None:
    """Make room for the demo's bag: None when ``bag`` is free (an earlier demo's bag removed if
    ``replace``), else why not. Only a folder of bag files is ever removed."""
    if not bag.exists():
        return None
    if not replace:
        return f"{bag} exists: remove it, choose another --out, or pass --replace"
    if not bag.is_dir() or not all(f.is_file() and f.suffix in (".mcap", ".db3", ".yaml") for f in bag.iterdir()):
        return f"{bag} holds more than a bag's files: not replacing it"
    shutil.rmtree(bag)
    return None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder (bag, PNGs, logs)")
    parser.add_argument("--duration", type=float, default=30.0, help="robot time to run (s)")
    parser.add_argument("--checkpoint", default=LOOPED_CHECKPOINT,
                        help="predictor checkpoint: a file or a shipped name; default: the shipped one trained on "
                             "looped commands, as the demo plays its profile looped ('' is the node's default, "
                             "flow_online_friction_variation, trained on single runs)")
    parser.add_argument("--profile", default="curl_chirp", help="command profile (one the checkpoint was trained on)")
    parser.add_argument("--K", type=int, default=64, help="samples per ensemble")
    parser.add_argument("--horizon", type=float, default=5.0, help="prediction horizon (s)")
    parser.add_argument("--period", type=float, default=0.25, help="a new ensemble every this many s")
    parser.add_argument("--seed", type=int, default=3, help="seed of the simulated robot's hidden friction")
    parser.add_argument("--domain-id", type=int, default=77, help="ROS_DOMAIN_ID of the demo's nodes")
    parser.add_argument("--replace", action="store_true",
                        help="replace an earlier demo's bag in --out (make demo reruns this way)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.duration <= args.horizon or args.K < 2 or args.period <= 0 or not 0 <= args.domain_id <= 232:
        parser.error(f"need --duration > --horizon, --K >= 2, --period > 0, 0 <= --domain-id <= 232; got "
                     f"{args.duration}, {args.horizon}, {args.K}, {args.period}, {args.domain_id}")
    from spirob_description import get_profile

    from ..checkpoint import CheckpointError, read_checkpoint
    from ..runtime.nodes.predictor_node import resolve_checkpoint

    try:
        profile = get_profile(args.profile)
    except KeyError as err:
        parser.error(str(err.args[0]))
    try:
        args.checkpoint = resolve_checkpoint(args.checkpoint)  # a file or a shipped name, as the node takes
        checkpoint = read_checkpoint(args.checkpoint)
    except CheckpointError as err:
        print(f"demo: {err}", file=sys.stderr)
        return 2
    history_s = float(checkpoint["history_length"]) * float(checkpoint["dt"])  # what its instants condition on
    del checkpoint  # the node loads its own copy
    refusal = clear_bag(args.out / "bag", args.replace)
    if refusal:
        parser.error(refusal)
    for old in args.out.glob("fan_*.png"):  # an earlier run's figures: its instants are not this run's
        old.unlink()
    args.out.mkdir(parents=True, exist_ok=True)
    os.environ.update(node_env(args.domain_id))  # the demo's own watcher node, too
    interrupt_on_sigterm()
    start = time.monotonic()
    try:
        diagnostics = run_nodes(args, args.out)
        scores, restarts_s = score(args.out, profile, history_s)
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
    by_restart = restart_summary(scores)
    for key, text in (("no_restart", "that see no restart of the looped profile"),
                      ("sees_restart", "with one in their history or horizon; es_over_time.png")):
        group = by_restart[key]
        if group["instants"]:
            print(f"{'':>7} {group['mean_es_mm']:12.2f} {100 * group['mean_tip_coverage']:12.1f}%  "
                  f"({group['instants']} instants {text})")
    plot_over_time(scores, restarts_s, args.out / "es_over_time.png")
    node_stats = {k: diagnostics.get(k) for k in ("latency_ms_p50", "latency_ms_max", "compute_ms_p50",
                                                   "publish_rate_hz", "ensembles_published", "sampling_steps",
                                                   "sampling_solver")}
    print(f"predictor node: latency p50 {node_stats['latency_ms_p50']} ms (max {node_stats['latency_ms_max']}), "
          f"publish rate {node_stats['publish_rate_hz']} Hz, {node_stats['ensembles_published']} ensembles")
    wall = time.monotonic() - start
    print(f"demo took {wall:.0f} s; figures, bag and logs in {args.out}")
    (args.out / "metrics.json").write_text(json.dumps(
        {"checkpoint": str(args.checkpoint), "profile": args.profile, "duration_s": args.duration,
         "mean_es_mm": mean_es, "mean_tip_coverage": mean_cov, "restarts_s": restarts_s,
         "by_restart": by_restart, "instants": [asdict(s) for s in scores],
         "predictor": node_stats, "wall_s": wall}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
