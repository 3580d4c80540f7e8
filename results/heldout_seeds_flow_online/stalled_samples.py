"""How many of a checkpoint's 5-s rollout samples end far from every record: per ensemble member
(or the one model), one command group of a split, K samples from the repeats' mean history at the
test protocol's common start (evaluation seed 0, the checkpoint's own sampling, float32), or with
``--initial-history own`` sample k from repeat k mod N's own history (as the node starts).

A sample counts as far when its total bend (the sum of the 23 joint angles, rad) at the last
transition lies more than 5 measured standard deviations + 0.2 rad from the measured repeats' mean
there. It also prints the far samples' mean total bend at 0.5, 1, 2, 3, 4 and 5 s against the
record's and the near samples': where the far ones part. The friction file's stalled samples
(data/README.md, "The rollout term weighted up once more") were counted by

    .venv/bin/python results/heldout_seeds_flow_online/stalled_samples.py \\
        src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt \\
        bags/select_friction_variation/test curl --samples 256

``--figure PATH`` also draws, per member, the bend of the distal five joints and of the middle
ten (joints 6-15) over the horizon: the recorded repeats, the near samples and the far ones
(where the far samples part from the record, and in which joints)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.evaluation import protocol

TIMES_S = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0)


def far_samples(total_bend: np.ndarray, measured_bend: np.ndarray, n_sd: float = 5.0, margin: float = 0.2) -> np.ndarray:
    """[K] bool: samples whose last total bend is beyond n_sd measured sd + margin of the measured mean."""
    mean, sd = measured_bend[:, -1].mean(), measured_bend[:, -1].std()
    return np.abs(total_bend[:, -1] - mean) > n_sd * sd + margin


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("split", help="a split folder, e.g. bags/select_friction_variation/test")
    p.add_argument("command", help="the command group's label, e.g. curl")
    p.add_argument("--samples", type=int, default=256)
    p.add_argument("--horizon-s", type=float, default=5.0)
    p.add_argument("--figure", default=None, metavar="PNG", help="also plot the joint groups' bend over time")
    p.add_argument("--initial-history", choices=protocol.INITIAL_HISTORIES, default="mean",
                   help="the repeats' mean history (the test protocol) or each repeat's own")
    args = p.parse_args(argv)
    fc = load_forecaster(args.checkpoint)
    fc.bf16 = False
    groups = {g.label: g for g in protocol.group_by_command(protocol.load_executions(args.split, fc.robot,
                                                                                     progress=False))}
    if args.command not in groups:
        print(f"no command {args.command!r} in {args.split}; it has {', '.join(groups)}", file=sys.stderr)
        return 2
    group, steps = groups[args.command], protocol.horizon_steps(fc.dt, args.horizon_s)
    start = protocol.ProtocolConfig().common_start(fc.history_length, fc.dt)
    idx = [min(steps, round(t / fc.dt)) - 1 for t in TIMES_S if t <= args.horizon_s]
    models = getattr(fc, "members", [fc])
    panels = []
    for i, model in enumerate(models):
        r = protocol.recursive_forecast(model, group, steps, args.samples, start_index=start,
                                        generator=torch.Generator().manual_seed(0),
                                        initial_history=args.initial_history)
        bend, measured = r.predicted_q.sum(-1), r.measured_q.sum(-1)
        far = far_samples(bend, measured)
        panels.append((r, far))
        print(f"member {i}: {far.sum()} of {args.samples} samples far ({100 * far.mean():.1f} %)")
        row = lambda a: " ".join(f"{v:6.2f}" for v in a[:, idx].mean(0))  # noqa: E731
        print(f"  total bend (rad) at {', '.join(f'{t:g}' for t in TIMES_S if t <= args.horizon_s)} s: "
              f"record {row(measured)}; near {row(bend[~far])}" + (f"; far {row(bend[far])}" if far.any() else ""))
        u_future = protocol.rollout_window(group, start, fc.history_length, steps).u_future.reshape(steps, -1)
        for t in RATE_TIMES_S:
            j = round(t / fc.dt)
            if j + 1 >= steps:
                continue
            rates = [f"{name} reference {ref:.2f}, model {own:.2f}" for name, sel in (("near", ~far), ("far", far))
                     if sel.any() for ref, own in [bend_rates(model, r.predicted_q[sel], u_future, j)]]
            print(f"  total-bend rate (rad/s) at {t:g} s: " + "; ".join(rates))
    if args.figure:
        plot_joint_groups(panels, f"{Path(args.checkpoint).name} on {args.split}, {args.command} "
                                  f"(K = {args.samples}, evaluation seed 0)", args.figure)
        print(f"figure: {args.figure}")
    return 0


RATE_TIMES_S = (1.0, 1.5, 2.0)


def bend_rates(model, predicted_q: np.ndarray, u_future: np.ndarray, j: int) -> tuple[float, float]:
    """Mean total-bend rate (rad/s) of samples [S, H, n] from transition j to j + 1: the physics
    reference's one step from the sampled states (what the model is conditioned on) and the model's
    own step (whether the model follows its reference there)."""
    q = torch.as_tensor(predicted_q[:, j - 1:j + 2], dtype=torch.float32)
    u = torch.as_tensor(u_future[j + 1], dtype=torch.float32).expand(q.shape[0], -1)
    q_ref = model.physics.next_configuration(q[:, 1], q[:, 0], u, model.dt)
    return ((q_ref - q[:, 1]).sum(-1).mean().item() / model.dt, (q[:, 2] - q[:, 1]).sum(-1).mean().item() / model.dt)


JOINT_GROUPS = {"distal five joints (18-22)": slice(18, 23), "middle joints (6-15)": slice(6, 16)}


def plot_joint_groups(panels: list, title: str, path: str, n_drawn: int = 40) -> None:
    """One row per member: each joint group's bend (rad) over the horizon, recorded repeats in
    black, the first ``n_drawn`` near samples in blue, every far sample in red."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(panels), len(JOINT_GROUPS), figsize=(10, 3.2 * len(panels)), squeeze=False)
    for i, (r, far) in enumerate(panels):
        t = r.t_s - r.t_s[0] + (r.t_s[1] - r.t_s[0])
        for ax, (name, joints) in zip(axes[i], JOINT_GROUPS.items()):
            pred, rec = r.predicted_q[..., joints].sum(-1), r.measured_q[..., joints].sum(-1)
            ax.plot(t, pred[~far][:n_drawn].T, color="tab:blue", lw=0.5, alpha=0.4)
            if far.any():
                ax.plot(t, pred[far].T, color="tab:red", lw=0.6, alpha=0.6)
            ax.plot(t, rec.T, color="black", lw=0.8, alpha=0.7)
            ax.set_title(f"member {i}: {name}; far {far.sum()} of {len(far)}", fontsize=9)
            ax.set_xlabel("time into the horizon (s)")
            ax.set_ylabel("bend (rad)")
    handles = [plt.Line2D([], [], color=c, label=lab) for c, lab in
               (("black", "recorded repeats"), ("tab:blue", f"near samples (first {n_drawn})"), ("tab:red", "far samples"))]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
