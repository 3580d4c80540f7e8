"""projection_limits_rule.md: copies of the comparison's trained paper-size checkpoints whose eq.-12
projection covers the joint range of their own training split (model.projection_limits "data",
the limits the trainer would have stored; ``spirob_predictor.checkpoint.with_data_limits``), nothing else changed.

    .venv/bin/python results/heldout_paper_size/projection_limits.py actuation_disturbance \
        flow_ema_from_reference_select64 diffusion_v_ema_from_reference cvae_from_reference

reads bags/checkpoints/seeds/<model>_s<seed>_<scenario>.pt (seeds 0-2) and bags/<scenario>/train,
writes bags/checkpoints/seeds/<model>_datalimits_s<seed>_<scenario>.pt, which solver_scores.sh
scores as the model <model>_datalimits. A bundle (a shipped online file) gets them from
`spirob-ensemble --data-limits` (projection_limits_online.sh).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch

from spirob_description import RobotDescription
from spirob_predictor.checkpoint import read_checkpoint, training_configurations, with_data_limits, write_checkpoint

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", choices=("friction_variation", "actuation_disturbance"))
    ap.add_argument("models", nargs="+")
    ap.add_argument("--seeds", default="0,1,2")
    args = ap.parse_args()
    q_train = None  # the scenario's training configurations, read with the first checkpoint's robot
    for model in args.models:
        for seed in (int(s) for s in args.seeds.split(",")):
            src = ROOT / "bags/checkpoints/seeds" / f"{model}_s{seed}_{args.scenario}.pt"
            dst = src.with_name(f"{model}_datalimits_s{seed}_{args.scenario}.pt")
            ckpt = read_checkpoint(src)
            if q_train is None:
                q_train = training_configurations(ROOT / "bags" / args.scenario, RobotDescription.from_dict(ckpt["robot"]))
            ckpt = with_data_limits(ckpt, q_train)
            write_checkpoint(ckpt, dst)
            moved = ckpt["state_dict"]["upper"] - torch.as_tensor(RobotDescription.from_dict(ckpt["robot"]).upper)
            print(f"{dst.relative_to(ROOT)}: upper limits raised by up to {moved.max() * 1e3:.2f} mrad")


if __name__ == "__main__":
    main()
