#!/usr/bin/env python3
"""One-step draws of camera checkpoints from dev histories, at rest and moving: how wide each
head's samples are against the measured increments (results/README.md, "Why epsilon diffusion
fails"). In normalised increments z (eq. 9); 256 transitions of each kind, 16 draws each, each
checkpoint's own sampling settings (truncate included) at 40 solver steps.

  .venv/bin/python results/rest_spread.py bags/checkpoints/camera/camera_{flow,diffusion,diffusion_v,cvae}.pt
"""
from __future__ import annotations

import argparse

import torch

from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.data.dataset import TransitionSet, load_dataset
from spirob_predictor.training.losses import fair_energy_score

REST_RAD = 2e-3  # a transition is "at rest" when no joint moves more than this


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--data", default="bags/camera_20hz")
    p.add_argument("--rows", type=int, default=256)
    p.add_argument("--draws", type=int, default=16)
    args = p.parse_args()
    torch.set_num_threads(1)
    dataset = load_dataset(args.data, ("dev",))
    print("checkpoint | transitions | measured z std | draws' spread (mean per-dim std) | ES in z")
    for path in args.checkpoints:
        f = load_forecaster(path)
        ts = TransitionSet(dataset.splits["dev"], f.history_length)
        starts = ts.window_starts(1)
        q_hist, _, _, q_next = ts.one_step(starts)
        rest = (q_next - q_hist[:, -1]).abs().max(-1).values < REST_RAD
        for kind, pick in (("at rest", rest), ("moving", ~rest)):
            gen = torch.Generator().manual_seed(0)
            rows = starts[pick][torch.randperm(int(pick.sum()), generator=gen)[:args.rows]]
            qh, uh, un, qn = ts.one_step(rows)
            draws = f.one_step(qh, uh, un, args.draws, gen, steps=40)  # [K, B, n]
            z = f.model.normalizer.delta_to_z(draws - qh[:, -1])
            z1 = f.model.normalizer.delta_to_z(qn - qh[:, -1])
            es = fair_energy_score(z, z1, lambda a, b: (a - b).norm(dim=-1)).mean()  # Euclidean in z
            print(f"{path} | {kind} | {float(z1.std()):.3f} | {float(z.std(0).mean()):.3f} | {float(es):.3f}")


if __name__ == "__main__":
    main()
