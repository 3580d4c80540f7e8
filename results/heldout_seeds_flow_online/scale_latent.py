"""A copy of a checkpoint whose per-rollout latent is scaled: A -> s A (model.rollout_latent_dim),
the same as drawing w ~ N(0, s^2 I) at sampling. Its train record gains `latent_scale`.

    .venv/bin/python results/heldout_seeds_flow_online/scale_latent.py CKPT S OUT

The scaled latent trial (config/train/flow_online_reach_w32_geo1_latent.yaml) scored such copies."""
from __future__ import annotations

import argparse
import math
import sys

import torch

from spirob_predictor.checkpoint import CheckpointError, read_checkpoint, write_checkpoint

KEY = "latent_in.weight"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint")
    p.add_argument("scale", type=float)
    p.add_argument("out")
    args = p.parse_args(argv)
    if not (math.isfinite(args.scale) and args.scale >= 0):
        sys.exit(f"scale must be a finite number >= 0, got {args.scale}")
    try:
        data = read_checkpoint(args.checkpoint)
    except CheckpointError as err:
        sys.exit(str(err))
    if data["model_type"] == "ensemble" or KEY not in data["state_dict"]:
        sys.exit(f"{args.checkpoint}: not one model with a per-rollout latent (model.rollout_latent_dim)")
    data["state_dict"][KEY] = data["state_dict"][KEY] * args.scale
    data["train"] = {**data["train"], "latent_scale": args.scale * data["train"].get("latent_scale", 1.0)}
    write_checkpoint(data, args.out)
    print(f"{args.out}: latent scaled by {args.scale}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
