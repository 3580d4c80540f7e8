"""projection_limits_rule.md: copies of the comparison's trained paper-size checkpoints whose eq.-12
projection covers the joint range of their own training split (model.projection_limits "data",
the limits the trainer would have stored; ``spirob_predictor.checkpoint.with_data_limits``), nothing else changed.

    .venv/bin/python results/heldout_paper_size/projection_limits.py actuation_disturbance \
        flow_ema_from_reference_select64 diffusion_v_ema_from_reference cvae_from_reference

reads bags/checkpoints/seeds/<model>_s<seed>_<scenario>.pt (seeds 0-2) and bags/<scenario>/train,
writes bags/checkpoints/seeds/<model>_datalimits_s<seed>_<scenario>.pt, which solver_scores.sh
scores as the model <model>_datalimits. One file (a shipped online bundle, its members alike):

    .venv/bin/python results/heldout_paper_size/projection_limits.py friction_variation \
        --checkpoint src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt \
        --out bags/checkpoints/datalimits/flow_online_friction_variation.pt
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch

from spirob_description import RobotDescription
from spirob_predictor.checkpoint import read_checkpoint, with_data_limits, write_checkpoint
from spirob_predictor.data.dataset import load_dataset

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", choices=("friction_variation", "actuation_disturbance"))
    ap.add_argument("models", nargs="*")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--checkpoint", type=Path, help="one checkpoint file instead of the models' seeds")
    ap.add_argument("--out", type=Path, help="where --checkpoint's copy goes")
    args = ap.parse_args()
    if bool(args.checkpoint) == bool(args.models) or bool(args.checkpoint) != bool(args.out):
        ap.error("give model names, or --checkpoint with --out")
    train = load_dataset(ROOT / "bags" / args.scenario, splits=("train",)).splits["train"]
    q_train = torch.cat([torch.as_tensor(e.q, dtype=torch.float32) for e in train])
    pairs = [(args.checkpoint, args.out)] if args.checkpoint else [
        (src, src.with_name(f"{model}_datalimits_s{seed}_{args.scenario}.pt"))
        for model in args.models for seed in (int(s) for s in args.seeds.split(","))
        for src in [ROOT / "bags/checkpoints/seeds" / f"{model}_s{seed}_{args.scenario}.pt"]]
    for src, dst in pairs:
        ckpt = with_data_limits(read_checkpoint(src), q_train)
        write_checkpoint(ckpt, dst)
        state = ckpt["state_dict"] or ckpt["members"][0]["state_dict"]
        moved = state["upper"] - torch.as_tensor(RobotDescription.from_dict(ckpt["robot"]).upper)
        print(f"{dst}: upper limits raised by up to {moved.max() * 1e3:.2f} mrad")


if __name__ == "__main__":
    main()
