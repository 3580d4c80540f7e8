"""How many of a checkpoint's 5-s rollout samples end far from every record: per ensemble member
(or the one model), one command group of a split, K samples from the repeats' mean history at the
test protocol's common start (evaluation seed 0, the checkpoint's own sampling, float32).

A sample counts as far when its total bend (the sum of the 23 joint angles, rad) at the last
transition lies more than 5 measured standard deviations + 0.2 rad from the measured repeats' mean
there. It also prints the far samples' mean total bend at 0.5, 1, 2, 3, 4 and 5 s against the
record's and the near samples': where the far ones part. The friction file's stalled samples
(data/README.md, "The rollout term weighted up once more") were counted by

    .venv/bin/python results/heldout_seeds_flow_online/stalled_samples.py \\
        src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt \\
        bags/select_friction_variation/test curl --samples 256
"""
from __future__ import annotations

import argparse
import sys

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
    for i, model in enumerate(getattr(fc, "members", [fc])):
        r = protocol.recursive_forecast(model, group, steps, args.samples, start_index=start,
                                        generator=torch.Generator().manual_seed(0))
        bend, measured = r.predicted_q.sum(-1), r.measured_q.sum(-1)
        far = far_samples(bend, measured)
        print(f"member {i}: {far.sum()} of {args.samples} samples far ({100 * far.mean():.1f} %)")
        row = lambda a: " ".join(f"{v:6.2f}" for v in a[:, idx].mean(0))  # noqa: E731
        print(f"  total bend (rad) at {', '.join(f'{t:g}' for t in TIMES_S if t <= args.horizon_s)} s: "
              f"record {row(measured)}; near {row(bend[~far])}" + (f"; far {row(bend[far])}" if far.any() else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
