"""Benchmark: one command's 5-s recursive forecast of the test protocol (evaluation.protocol.
recursive_forecast, K samples) from the repeats' mean history and from their own histories
(``--initial-history own``), on a real test split, wall time per command.

Own histories were N rollouts of K (one per repeat, K of the N * K kept) before
Forecaster.rollout_each, and are one rollout of K now. Times the installed packages, so the
same script measures an earlier commit's through bench/compare_revisions.sh (which runs this
working tree's script where REV has none).

    .venv/bin/python bench/bench_initial_history.py [CHECKPOINT [SPLIT]] [--samples 64 --repeats 3 --threads 2]

Defaults: the shipped friction file, and a held-out friction_variation test split (generator
seed 7919, 32 executions: 16 repeats of each command) simulated into a temporary folder first
(about 25 s on 2 workers), so ``make bench`` runs it as it stands.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from yardstick import machine_line  # noqa: E402

from spirob_predictor.checkpoint import load_forecaster  # noqa: E402
from spirob_predictor.evaluation import protocol  # noqa: E402
from spirob_sim.dataset import generate_dataset  # noqa: E402
from spirob_sim.scenarios import load_scenario  # noqa: E402

FRICTION_FILE = Path(__file__).resolve().parents[1] / "src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", default=str(FRICTION_FILE))
    p.add_argument("split", nargs="?", help="a test split folder (robot.yaml in its parent); default: simulated")
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--repeats", type=int, default=3, help="best of this many per start and command")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--horizon-s", type=float, default=5.0)
    args = p.parse_args()
    if args.split is not None:
        run(args, args.split)
        return
    with tempfile.TemporaryDirectory(prefix="bench_initial_history_") as tmp:
        generate_dataset(load_scenario("friction_variation"), Path(tmp), 1, 1, 32, 7919, workers=2)
        run(args, str(Path(tmp) / "test"))


def run(args: argparse.Namespace, split: str) -> None:
    torch.set_num_threads(args.threads)
    fc = load_forecaster(args.checkpoint)
    groups = protocol.group_by_command(protocol.load_executions(split, fc.robot, progress=False))
    config = protocol.ProtocolConfig(n_samples=args.samples)
    start = config.common_start(fc.history_length, fc.dt)
    steps = protocol.horizon_steps(fc.dt, args.horizon_s)
    print(machine_line())
    print(f"{Path(args.checkpoint).name} on {split}: K = {args.samples}, {steps} transitions, "
          f"{args.threads} threads, best of {args.repeats}")
    print("| command | repeats N | mean history (s) | own histories (s) | own / mean |")
    print("|---|---:|---:|---:|---:|")
    for g in groups:
        best = {}
        for initial in ("mean", "own"):
            times = []
            for r in range(args.repeats):
                gen = torch.Generator().manual_seed(r)
                tic = time.perf_counter()
                protocol.recursive_forecast(fc, g, steps, args.samples, start, gen, initial)
                times.append(time.perf_counter() - tic)
            best[initial] = min(times)
        print(f"| {g.label} | {g.q.shape[0]} | {best['mean']:.2f} | {best['own']:.2f} | "
              f"{best['own'] / best['mean']:.2f} |")

if __name__ == "__main__":
    main()
