"""The simulator's answer from a forecaster's own rollout states (DAgger; rule.md): a training
dataset of the recorded executions plus, per training execution, member and junction, the
farthest of K rollout samples at the junction continued by the simulator of that execution.

    .venv/bin/python results/own_states/own_states.py \\
        --data bags/friction_variation --out bags/friction_variation_own_states \\
        bags/checkpoints/heldout_seeds/flow_online_reach_w32_geo1_s{0,2,6}_friction_variation.pt

The new executions go to ``<out>/<--split>``: own_states (the default; trained with
``data.extra_train_split: own_states``, so they fit neither the reference nor the normalizer,
rule_fit_recorded.md), or train beside the recorded ones (rule.md's first trial, ``--split train``).
Each new execution is the sample's last L + 1 states up to the junction (its own history; the
trainer's first target is the transition after them, so no model step is a target), then the
simulator set to the junction state (`Simulator.set_joint_state`) and stepped ``--continue-steps``
transitions under the recorded command. The simulator is first replayed to the junction and must
reproduce the bag there (the hidden parameters are the execution's own). Writes
``<out>/train`` (the recorded executions linked), the new ones as bags with an execution.yaml
saying where each comes from, ``<out>/dev`` (linked), robot.yaml, dataset.yaml, and
``fig_own_states.png`` here (total bend of a few of them against the record)."""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np
import torch
import yaml
from tqdm import tqdm

from spirob_msgs_py.bags import write_execution_bag
from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.evaluation import protocol
from spirob_sim.scenarios import load_scenario
from spirob_sim.simulator import Simulator

HERE = Path(__file__).resolve().parent


def replay_to(sim: Simulator, u: np.ndarray, index: int) -> np.ndarray:
    """Step a freshly reset execution simulator through commands u[:index]; the joint angles there."""
    sim.reset(settle_tensions=u[0])
    for k in range(index):
        sim.step(u[k])
    return sim.state.q


def own_state_execution(sim: Simulator, sidecar: dict, traj: np.ndarray, u: np.ndarray, t: np.ndarray,
                        junction: int, history_length: int, continue_steps: int, recorded_q: np.ndarray):
    """(t, q, qdot, u) of one case: traj's L + 1 states up to ``junction``, then the simulator's answer."""
    q_there = replay_to(sim, u, junction)
    gap = np.abs(q_there - recorded_q[junction]).max()
    if gap > 1e-9:
        raise RuntimeError(f"the replayed simulator is {gap:.3g} rad from the bag at index {junction} "
                           f"(seed {sidecar['seed']}): not that execution's robot")
    dt = float(np.median(np.diff(t)))
    sim.set_joint_state(traj[junction], (traj[junction] - traj[junction - 1]) / dt)
    q_sim, qdot_sim = [], []
    for k in range(junction, junction + continue_steps):
        state = sim.step(u[k])
        q_sim.append(state.q)
        qdot_sim.append(state.qdot)
    rows = slice(junction - history_length, junction + continue_steps + 1)
    q_own = traj[junction - history_length:junction + 1]
    q = np.concatenate([q_own, np.stack(q_sim)])
    qdot = np.concatenate([np.gradient(q_own, dt, axis=0), np.stack(qdot_sim)])
    return t[rows], q, qdot, u[rows]


def link(src: Path, dst: Path) -> None:
    dst.symlink_to(src.resolve(), target_is_directory=src.is_dir())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("members", nargs="+", help="checkpoints whose rollouts give the states")
    p.add_argument("--data", type=Path, default=Path("bags/friction_variation"))
    p.add_argument("--out", type=Path, default=Path("bags/friction_variation_own_states"))
    p.add_argument("--samples", type=int, default=8)
    p.add_argument("--junctions-s", type=float, nargs="+", default=[1.0, 2.5], help="s into the rollout")
    p.add_argument("--continue-steps", type=int, default=45)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--split", default="own_states", help="the split folder of the new executions")
    args = p.parse_args(argv)
    if args.out.exists():
        print(f"{args.out} exists: remove it first", file=sys.stderr)
        return 2
    forecasters = [load_forecaster(m) for m in args.members]
    for fc in forecasters:
        fc.bf16 = False
    fc0 = forecasters[0]
    L, dt = fc0.history_length, fc0.dt
    start = protocol.ProtocolConfig().common_start(L, dt)
    junctions = [start + round(j / dt) for j in args.junctions_s]
    horizon = max(junctions) - start
    meta = yaml.safe_load((args.data / "dataset.yaml").read_text())
    scenario = load_scenario(meta["scenario"]["name"])
    executions = protocol.load_executions(args.data / "train", fc0.robot, progress=False)
    for e in executions:
        if len(e.t) < max(junctions) + args.continue_steps + 1:
            raise SystemExit(f"{e.name}: {len(e.t)} samples, too short for the last junction and its continuation")
    train = args.out / "train"
    train.mkdir(parents=True)
    for name in ("robot.yaml", "dataset.yaml"):
        shutil.copy(args.data / name, args.out / name)
    link(args.data / "dev", args.out / "dev")
    for e in executions:
        link(args.data / "train" / e.name, train / e.name)
    answers = args.out / args.split
    answers.mkdir(exist_ok=True)
    generator = torch.Generator().manual_seed(args.seed)
    cases, figure_cases = [], []
    for e in tqdm(executions, desc="own states", unit="execution"):
        sidecar = yaml.safe_load((args.data / "train" / e.name / "execution.yaml").read_text())
        sim = Simulator(scenario, int(sidecar["seed"]))
        q_hist = torch.as_tensor(e.q[start - L + 1:start + 1], dtype=torch.float32)
        u_hist = torch.as_tensor(e.u[start - L:start], dtype=torch.float32)
        u_future = torch.as_tensor(e.u[start:start + horizon], dtype=torch.float32)
        for m, fc in enumerate(forecasters):
            with torch.no_grad():
                pred = fc.rollout(q_hist, u_hist, u_future, args.samples, generator=generator).numpy()
            trajs = np.concatenate([np.broadcast_to(e.q[:start + 1], (args.samples, start + 1, e.q.shape[1])),
                                    pred.astype(np.float64)], axis=1)  # [K, T, n] on the execution's indices
            for j_s, junction in zip(args.junctions_s, junctions):
                dist = np.sqrt(((trajs[:, junction] - e.q[junction]) ** 2).mean(-1))
                k = int(np.argmax(dist))
                t, q, qdot, u = own_state_execution(sim, sidecar, trajs[k], e.u, e.t, junction, L,
                                                    args.continue_steps, e.q)
                name = f"own_{e.name}_m{m}_j{j_s:g}s"
                write_execution_bag(answers / name, t, q, u, qdot=qdot, names=fc0.robot.joint_names)
                (answers / name / "execution.yaml").write_text(yaml.safe_dump({
                    "own_state_of": e.name, "member": args.members[m], "sample": k, "junction_s": j_s,
                    "junction_index": junction, "rms_from_record_rad": float(dist[k]), "seed": sidecar["seed"],
                    "history_from_rollout": L + 1, "simulated_steps": args.continue_steps}, sort_keys=False))
                cases.append(float(dist[k]))
                figure_cases.append((float(dist[k]), name, e.t, e.q, t, q))
        sim.close()
    d = np.array(cases)
    print(f"{len(d)} own-state executions in {answers}; the kept sample's RMS joint distance from the record at its "
          f"junction: median {np.median(d) * 1e3:.1f} mrad, 90th percentile {np.quantile(d, 0.9) * 1e3:.1f}, "
          f"max {d.max() * 1e3:.1f}")
    draw(sorted(figure_cases, key=lambda c: -c[0])[:6], L, HERE / "fig_own_states.png")
    return 0


def draw(cases, history_length: int, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharey=True)
    for ax, (dist, name, t_rec, q_rec, t, q) in zip(axes.flat, cases):
        ax.plot(t_rec, q_rec.sum(-1), color="0.6", label="the record")
        ax.plot(t[:history_length + 1], q[:history_length + 1].sum(-1), color="tab:red", label="the model's own history")
        ax.plot(t[history_length:], q[history_length:].sum(-1), color="tab:blue", label="the simulator from there")
        ax.set_title(f"{name}\n{dist * 1e3:.0f} mrad RMS from the record", fontsize=9)
        ax.set_xlabel("t (s)")
    axes[0, 0].set_ylabel("total bend (rad)")
    axes[1, 0].set_ylabel("total bend (rad)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("The six own-state executions farthest from their record (rule.md)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
