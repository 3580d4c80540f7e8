"""How far a checkpoint's ensemble mean lies from the recorded repeats' mean, per member too: one command of
the calibration split (the mean history, the test protocol's start, evaluation seed 0, float32), beside the
training split's and the held-out split's repeats (how far other splits' means lie) and the physics reference.
Prints, at 0.5, 1, 2, 3, 4 and 5 s, the tip's mean offset (x, y; mm) and the RMS over the links of the mean
body's offset (mm), then the repeats' tip sd.

    .venv/bin/python results/wider_bundles/command_offsets.py curl_chirp \\
        [--checkpoint src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt]
"""
from __future__ import annotations

import argparse

import numpy as np
import torch

from spirob_description.kinematics import forward_kinematics
from spirob_predictor.checkpoint import load_forecaster
from spirob_predictor.evaluation import protocol
from spirob_predictor.forecaster import PhysicsForecaster

TIMES_S = (0.5, 1, 2, 3, 4, 5)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("command", help="curl or curl_chirp")
    p.add_argument("--checkpoint", default="src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt")
    p.add_argument("--samples", type=int, default=256)
    args = p.parse_args()
    fc = load_forecaster(args.checkpoint)
    fc.bf16 = False

    def group(split: str) -> protocol.CommandGroup:
        groups = protocol.group_by_command(protocol.load_executions(split, fc.robot, progress=False))
        return {g.label: g for g in groups}[args.command]

    steps = protocol.horizon_steps(fc.dt, 5.0)
    start = protocol.ProtocolConfig().common_start(fc.history_length, fc.dt)
    idx = [round(t / fc.dt) - 1 for t in TIMES_S]
    body = lambda q: forward_kinematics(np.asarray(q, np.float64), fc.robot) * 1e3  # noqa: E731  [.., H, n, 2] mm
    window = protocol.rollout_window(group("bags/calibration_friction_variation/test"), start, fc.history_length, steps)
    measured = body(window.measured_q).mean(0)

    def report(name: str, q) -> None:
        mean = body(q).mean(0)
        tip = mean[:, -1] - measured[:, -1]
        rms = np.sqrt(((mean - measured) ** 2).sum(-1).mean(-1))
        print(f"{name:>22}: tip mean offset (mm) " + " ".join(f"({tip[i, 0]:+6.1f},{tip[i, 1]:+6.1f})" for i in idx)
              + " | body RMS " + " ".join(f"{rms[i]:5.1f}" for i in idx))

    for label, split in (("train split repeats", "bags/friction_variation/train"),
                         ("held-out repeats", "bags/heldout_friction_variation/test")):
        report(label, protocol.rollout_window(group(split), start, fc.history_length, steps).measured_q)
    cal = group("bags/calibration_friction_variation/test")
    forecast = lambda model, k: protocol.recursive_forecast(  # noqa: E731
        model, cal, steps, k, start_index=start, generator=torch.Generator().manual_seed(0)).predicted_q
    report(f"checkpoint (K={args.samples})", forecast(fc, args.samples))
    members = getattr(fc, "members", [])
    for i, member in enumerate(members):
        report(f"member {i}", forecast(member, args.samples // 2))
    model = members[0] if members else fc
    report("physics reference", forecast(PhysicsForecaster(model.physics, fc.dt, fc.history_length, fc.robot), 2))
    sd = body(window.measured_q)[:, :, -1].std(0)
    print("repeats' tip sd (mm)", " ".join(f"({sd[i, 0]:5.1f},{sd[i, 1]:5.1f})" for i in idx))


if __name__ == "__main__":
    main()
