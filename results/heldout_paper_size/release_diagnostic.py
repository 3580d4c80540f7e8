"""Does a model start moving with the command or on its own draws' jitter? Its 5-s ensemble from each
command's mean history (K = 64, the test protocol's start, evaluation seed 0, its own solver and steps),
sampled at several source scales: when the samples' mean summed joint angle (rad; how far the arm is
curled) first moves RELEASE_RAD from its start, and that angle at a few times (the samples' mean and
5th percentile), beside the repeats' (mean and minimum). A model whose motion the command sets off
starts at the same time at any scale; one that moves on its own jitter starts earlier the larger its
draws (projection_limits_rule.md: the paper-size actuation Flow).

    .venv/bin/python results/heldout_paper_size/release_diagnostic.py \
        bags/checkpoints/seeds/flow_ema_from_reference_select64_datalimits_s0_actuation_disturbance.pt \
        bags/actuation_disturbance/dev --scales 1,0.5 --out release_actuation_flow_s0.md

(``--out``: a table in this folder; without it, printed only.)
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.evaluation.protocol import group_by_command, load_executions, rollout_window

TIMES_S = (0.25, 0.5, 1.0, 2.0, 5.0)  # after the rollout start
RELEASE_RAD = 0.3


def onset_s(summed: np.ndarray, dt: float) -> str:
    """The first time (s after the start) the mean of summed [.., H] is RELEASE_RAD from its start."""
    mean = summed.mean(0)
    moved = np.abs(mean - mean[0]) > RELEASE_RAD
    return f"{(np.argmax(moved) + 1) * dt:.2f}" if moved.any() else "never"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("split", type=Path)
    ap.add_argument("--scales", default="1,0.5", help="source scales, comma-separated")
    ap.add_argument("--steps", type=int, default=None, help="solver steps per transition (default: the checkpoint's)")
    ap.add_argument("--out", help="write the table as this folder's OUT too")
    args = ap.parse_args()
    torch.set_num_threads(1)
    scales = [float(s) for s in args.scales.split(",")]
    probe = load_forecaster(args.checkpoint)
    groups = group_by_command(load_executions(args.split, probe.robot, progress=False))
    horizon = int(round(TIMES_S[-1] / probe.dt))
    steps = [int(round(t / probe.dt)) - 1 for t in TIMES_S]
    solver = f", {args.steps} solver steps" if args.steps else ""
    lines = [f"# Summed joint angle (rad) of {args.checkpoint.name} on {args.split}{solver}", "",
             f"Onset: when the mean summed angle first moves {RELEASE_RAD} rad from its start (s after the rollout "
             "start). Then the samples' mean / 5th percentile at each time, beside the repeats' mean / minimum (K = 64, "
             "mean history, evaluation seed 0; release_diagnostic.py).", "",
             "| command | source scale | onset (s) | " + " | ".join(f"{t:g} s" for t in TIMES_S) + " |",
             "|---|---|---:|" + "---|" * len(TIMES_S)]
    for g in groups:
        w = rollout_window(g, probe.history_length, probe.history_length, horizon)
        measured = w.measured_q.sum(-1)  # [N, H]
        lines.append(f"| {g.label} | repeats | {onset_s(measured, probe.dt)} | " + " | ".join(
            f"{measured[:, s].mean():.2f} / {measured[:, s].min():.2f}" for s in steps) + " |")
        for scale in scales:
            fc = load_forecaster(args.checkpoint)
            fc.source_scale = scale
            with torch.no_grad():
                out = fc.rollout(*(torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32)
                                   for a in (w.q_hist, w.u_hist, w.u_future)), 64,
                                 generator=torch.Generator().manual_seed(0), steps=args.steps).numpy().sum(-1)  # [K, H]
            lines.append(f"| {g.label} | {scale:g} | {onset_s(out, probe.dt)} | " + " | ".join(
                f"{out[:, s].mean():.2f} / {np.percentile(out[:, s], 5):.2f}" for s in steps) + " |")
    text = "\n".join(lines)
    if args.out:
        (Path(__file__).resolve().parent / args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
