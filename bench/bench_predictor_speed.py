"""Speed of the Flow predictor (issue 3, section 8): parameters, training time per epoch,
next-step time for 64 states and the 5-s 64 x 300 ensemble, at 40 Euler steps and at 1, 2,
4, 8, 16 steps with Euler and midpoint. The paper (Apple M4 Max): 21.6 ms next step, 4.94 s
for 64 x 300.

    .venv/bin/python bench/bench_predictor_speed.py [--checkpoint C] [--data bags/<dataset>]
        [--es-data bags/<dataset>/test] [--config config/train/flow.yaml] [--quick]

Without --checkpoint an untrained model of --config is timed (sampling cost does not depend
on the weights). --data adds training seconds per epoch (stage 1, extrapolated from timed
steps; stage 2 per window). --es-data adds the 5-s Energy Score per setting through the
evaluation protocol (spirob_predictor.evaluation), when a trained --checkpoint is given.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no ROS is started; house rule

import torch  # noqa: E402

from spirob_description import default_robot, forward_kinematics  # noqa: E402
from spirob_predictor.config import ExperimentConfig  # noqa: E402
from spirob_predictor.data.normalizer import Normalizer  # noqa: E402
from spirob_predictor.forecaster import GenerativeForecaster  # noqa: E402
from spirob_predictor.models.transition import TransitionModel, count_parameters  # noqa: E402
from spirob_predictor.physics.reference import PhysicsReference  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = [("euler", 40)] + [(solver, n) for solver in ("euler", "midpoint") for n in (1, 2, 4, 8, 16)]


def untrained_forecaster(cfg: ExperimentConfig) -> GenerativeForecaster:
    robot = default_robot()
    torch.manual_seed(0)
    norm = Normalizer(robot.n_joints)
    norm.delta_std.fill_(1e-3)
    norm.q_std.fill_(0.2)
    model = TransitionModel(cfg.model, norm, torch.as_tensor(robot.lower), torch.as_tensor(robot.upper))
    physics = PhysicsReference(robot, substeps=cfg.physics.substeps, armature_kgm2=cfg.physics.armature_kgm2)
    dt = 1 / 60
    return GenerativeForecaster(model, physics, dt, cfg.data.history_length(dt), robot, cfg.sampling)


def timed(fn, repeats: int) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def sampling_rows(fc: GenerativeForecaster, horizon: int, repeats: int, es_hook=None) -> list[tuple]:
    L = fc.history_length
    q_hist = torch.zeros(L, fc.robot.n_joints)
    u_hist = torch.full((L, 2), 0.5)
    u_future = torch.linspace(0.5, 6.0, horizon)[:, None].repeat(1, 2)
    rows = []
    for solver, steps in SETTINGS:
        def next_step():
            out = fc.one_step(q_hist[None], u_hist[None], u_future[:1], 64, steps=steps, solver=solver)
            forward_kinematics(out, fc.robot)  # the paper's figure includes FK

        def five_seconds():
            out = fc.rollout(q_hist, u_hist, u_future, 64, steps=steps, solver=solver)
            forward_kinematics(out, fc.robot)

        ms = timed(next_step, 5) * 1e3
        sec = timed(five_seconds, repeats)
        es = es_hook(solver, steps) if es_hook else None
        rows.append((solver, steps, ms, sec, es))
        print(f"  {solver:8s} {steps:3d} steps: next step {ms:8.2f} ms, 64 x {horizon}: {sec:7.2f} s"
              + ("" if es is None else f", 5-s ES {es:.3f} mm"), flush=True)
    return rows


def training_rows(cfg: ExperimentConfig, data: Path) -> list[tuple[str, float]]:
    from spirob_predictor.training.trainer import Trainer

    trainer = Trainer(cfg, data, Path("/tmp/bench_predictor_unused.pt"), progress=False, log=lambda m: None)
    tc = cfg.train
    gen = torch.Generator().manual_seed(0)
    samples = trainer.train_set.samples
    steps_per_epoch = max(1, len(samples) // tc.batch_size)

    def one_step():
        rows = samples[torch.randint(len(samples), (tc.batch_size,), generator=gen)]
        trainer._optimizer_step(trainer._fm_loss(rows, gen), tc.lr)

    out = [("stage 1 epoch (s)", timed(one_step, 5) * steps_per_epoch)]
    trainer.lambda_geo = 1.0
    for horizon in tc.rollout_windows:
        starts = trainer.train_set.window_starts(horizon)

        def rollout_step():
            rows = samples[torch.randint(len(samples), (tc.batch_size,), generator=gen)]
            srows = starts[torch.randint(len(starts), (tc.rollout_batch,), generator=gen)]
            loss = trainer._fm_loss(rows, gen) + trainer._geo_loss(srows, horizon, gen)[0]
            trainer._optimizer_step(loss, tc.lr)

        out.append((f"stage 2 epoch H={horizon} (s)", timed(rollout_step, 2) * tc.rollout_steps_per_epoch))
    trainer.model.eval()
    out.append(("dev validation (s)", timed(trainer.validate, 1)))
    return out


def es_hook_for(fc, split: Path):
    """5-s ES (mm) per sampling setting through the evaluation protocol, if it is there."""
    try:
        from spirob_predictor.evaluation.protocol import (ProtocolConfig, evaluate_forecaster, group_by_command,
                                                          load_executions)
    except ImportError:
        print("  (no spirob_predictor.evaluation.protocol: ES column left empty)")
        return None
    groups = group_by_command(load_executions(split, fc.robot, progress=False))
    config = ProtocolConfig(prefix_horizons_s=(), n_queries=1)

    def hook(solver: str, steps: int) -> float:
        fc.solver, fc.steps = solver, steps
        _, mean = evaluate_forecaster(fc, groups, config, progress=False)
        return float(mean["5s"].es_mm)

    return hook


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "train" / "flow.yaml")
    parser.add_argument("--checkpoint", type=Path)
    parser.add_argument("--data", type=Path, help="dataset folder for training time per epoch")
    parser.add_argument("--es-data", type=Path, help="test split for the 5-s ES column (needs --checkpoint)")
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--quick", action="store_true", help="30 instead of 300 transitions, one repeat")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    cfg = ExperimentConfig.load(args.config)
    if args.checkpoint:
        from spirob_predictor.checkpoint import load_forecaster

        fc = load_forecaster(args.checkpoint)
    else:
        fc = untrained_forecaster(cfg)
    horizon = 30 if args.quick else int(round(5.0 / fc.dt))
    n_params = count_parameters(fc.model)
    print(f"Flow predictor speed, torch {torch.__version__}, {torch.get_num_threads()} threads, "
          f"{os.cpu_count()} CPUs; {n_params:,} parameters; L = {fc.history_length}", flush=True)
    es_hook = es_hook_for(fc, args.es_data) if (args.es_data and args.checkpoint) else None
    rows = sampling_rows(fc, horizon, 1 if args.quick else 2, es_hook)
    train = training_rows(cfg, args.data) if args.data else []
    print()
    print(f"| solver | steps | next step, 64 states (ms) | 64 x {horizon} ensemble (s) | 5-s ES (mm) |")
    print("|---|---:|---:|---:|---:|")
    for solver, steps, ms, sec, es in rows:
        print(f"| {solver} | {steps} | {ms:.1f} | {sec:.2f} | {'' if es is None else f'{es:.3f}'} |")
    print("| paper (M4 Max), Euler | 40 | 21.6 | 4.94 | 12.05 / 9.29 |")
    print()
    print(f"| quantity | value |\n|---|---:|\n| parameters | {n_params:,} |")
    for name, value in train:
        print(f"| {name} | {value:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
