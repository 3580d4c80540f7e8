"""Speed of the Flow predictor (issue 3, section 8): parameters, training time per epoch,
next-step time for 64 states and the 5-s 64 x 300 ensemble, at 40 Euler steps and at 1, 2,
4, 8, 16 steps with Euler and midpoint. The paper (Apple M4 Max): 21.6 ms next step, 4.94 s
for 64 x 300.

    .venv/bin/python bench/bench_predictor_speed.py [--checkpoint C] [--data bags/<dataset>]
        [--es-data bags/<dataset>/test] [--config config/train/flow.yaml] [--threads 1 2] [--quick]

Without --checkpoint the first of checkpoints/*.pt and spirob_predictor/data/*.pt is used, else
an untrained model of --config is timed (sampling cost does not depend on the weights; the
header says which). --data adds training seconds per epoch (stage 1, extrapolated from timed
steps; stage 2 per window). --es-data adds the 5-s Energy Score per setting through the
evaluation protocol (spirob_predictor.evaluation), for a trained checkpoint. Timings are the
best of the repeats; the header prints the load average, since this machine's 2 cores are
shared (under load, 2 intra-op threads are several times slower than 1). Last, the cost of one
transition by part at the fastest setting (the floor) and the setting proposed as the
predictor node's default: the fastest whose 5-s ES is within --es-tolerance of 40 Euler steps.
"""
from __future__ import annotations

import argparse
import functools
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
CHECKPOINT_GLOBS = ("checkpoints/*.pt", "src/spirob_predictor/spirob_predictor/data/*.pt")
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


def timed(fn, repeats: int, warm_up=None) -> float:
    (warm_up or fn)()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_inputs(fc: GenerativeForecaster, horizon: int):
    L = fc.history_length
    q_hist = torch.zeros(L, fc.robot.n_joints)
    u_hist = torch.full((L, 2), 0.5)
    u_future = torch.linspace(0.5, 6.0, horizon)[:, None].repeat(1, 2)
    return q_hist, u_hist, u_future


def sampling_rows(fc: GenerativeForecaster, horizon: int, repeats: int, threads: int, es_hook=None) -> list[tuple]:
    q_hist, u_hist, u_future = bench_inputs(fc, horizon)
    rows = []
    for solver, steps in SETTINGS:
        def next_step():
            out = fc.one_step(q_hist[None], u_hist[None], u_future[:1], 64, steps=steps, solver=solver)
            forward_kinematics(out, fc.robot)  # the paper's figure includes FK

        def five_seconds(h=horizon):
            out = fc.rollout(q_hist, u_hist, u_future[:h], 64, steps=steps, solver=solver)
            forward_kinematics(out, fc.robot)

        ms = timed(next_step, 5) * 1e3
        sec = timed(five_seconds, repeats, warm_up=lambda: five_seconds(5))
        es = es_hook(solver, steps) if es_hook else None
        rows.append((threads, solver, steps, ms, sec, es))
        print(f"  {threads} thread(s) {solver:8s} {steps:3d} steps: next step {ms:8.2f} ms, 64 x {horizon}: "
              f"{sec:7.2f} s" + ("" if es is None else f", 5-s ES {es:.3f} mm"), flush=True)
    return rows


def transition_parts(fc: GenerativeForecaster, solver: str, steps: int) -> list[tuple[str, float]]:
    """Milliseconds of one transition for K = 64 rows by part (best of 20)."""
    q_hist, u_hist, u_future = bench_inputs(fc, 1)
    k, model = 64, fc.model
    qh = (q_hist + 0.01 * torch.randn(k, *q_hist.shape)).contiguous()
    uh, u_now = u_hist.expand(k, -1, -1).contiguous(), u_future[:1].expand(k, -1).contiguous()
    with torch.inference_mode():
        q_phys = fc.physics.next_configuration(qh[:, -1], qh[:, -2], u_now, fc.dt) if model.uses_physics else None
        history = model.history_encoder(qh, uh, model.normalizer)
        c = model.condition_encoder(history, qh[:, -1], u_now, q_phys, model.normalizer)
        parts = [("physics reference", lambda: fc.physics.next_configuration(qh[:, -1], qh[:, -2], u_now, fc.dt)),
                 (f"history GRU (L = {fc.history_length})", lambda: model.history_encoder(qh, uh, model.normalizer)),
                 ("condition encoder", lambda: model.condition_encoder(history, qh[:, -1], u_now, q_phys,
                                                                       model.normalizer)),
                 (f"head, {solver} {steps}", lambda: model.head.sample(c, None, steps, solver))]
        return [(name, timed(fn, 20) * 1e3) for name, fn in parts if model.uses_physics or "physics" not in name]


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

    @functools.lru_cache(maxsize=None)  # the ES does not depend on the thread count
    def hook(solver: str, steps: int) -> float:
        fc.solver, fc.steps = solver, steps
        _, mean = evaluate_forecaster(fc, groups, config, progress=False)
        return float(mean["5s"].es_mm)

    return hook


def find_checkpoint() -> Path | None:
    for pattern in CHECKPOINT_GLOBS:
        found = sorted(ROOT.glob(pattern))
        if found:
            return found[0]
    return None


def node_default(rows: list[tuple], tolerance: float) -> tuple | None:
    """The fastest setting whose 5-s ES is within ``tolerance`` (relative) of 40 Euler steps,
    or the fastest overall when there is no ES column."""
    reference = {t: r[5] for r in rows if (r[1], r[2]) == ("euler", 40) for t in [r[0]]}
    ok = [r for r in rows if r[5] is None or reference.get(r[0]) is None
          or r[5] <= (1 + tolerance) * reference[r[0]]]
    return min(ok, key=lambda r: r[4]) if ok else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "train" / "flow.yaml")
    parser.add_argument("--checkpoint", type=Path)
    parser.add_argument("--untrained", action="store_true", help="time an untrained --config model even if a "
                        "checkpoint is found")
    parser.add_argument("--data", type=Path, help="dataset folder for training time per epoch")
    parser.add_argument("--es-data", type=Path, help="test split for the 5-s ES column (needs a trained model)")
    parser.add_argument("--es-tolerance", type=float, default=0.05,
                        help="relative 5-s ES increase over 40 Euler steps allowed for the node default")
    parser.add_argument("--threads", type=int, nargs="+", default=[1], help="intra-op thread counts to time")
    parser.add_argument("--quick", action="store_true", help="30 instead of 300 transitions, one repeat")
    args = parser.parse_args(argv)
    if any(t < 1 for t in args.threads):
        parser.error(f"--threads must be >= 1, got {args.threads}")
    for name in ("checkpoint", "data", "es_data"):
        path = getattr(args, name)
        if path is not None and not path.exists():
            parser.error(f"--{name.replace('_', '-')} {path} does not exist")
    cfg = ExperimentConfig.load(args.config)
    checkpoint = None if args.untrained else (args.checkpoint or find_checkpoint())
    if checkpoint:
        from spirob_predictor.checkpoint import load_forecaster

        fc = load_forecaster(checkpoint)
        what = f"trained checkpoint {checkpoint}"
    else:
        fc = untrained_forecaster(cfg)
        what = f"UNTRAINED {args.config.name} (no checkpoint; no ES column)"
    horizon = 30 if args.quick else int(round(5.0 / fc.dt))
    n_params = count_parameters(fc.model)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"Flow predictor speed, torch {torch.__version__}, {os.cpu_count()} CPUs, load average {load}; "
          f"{what}; {n_params:,} parameters; L = {fc.history_length}", flush=True)
    es_hook = es_hook_for(fc, args.es_data) if (args.es_data and checkpoint) else None
    rows = []
    for threads in args.threads:
        torch.set_num_threads(threads)
        rows += sampling_rows(fc, horizon, 1 if args.quick else 2, threads, es_hook)
    fastest = min(rows, key=lambda r: r[4])
    torch.set_num_threads(fastest[0])
    parts = transition_parts(fc, fastest[1], fastest[2])
    train = training_rows(cfg, args.data) if args.data else []
    print()
    print(f"| threads | solver | steps | next step, 64 states (ms) | 64 x {horizon} ensemble (s) | 5-s ES (mm) |")
    print("|---:|---|---:|---:|---:|---:|")
    for threads, solver, steps, ms, sec, es in rows:
        print(f"| {threads} | {solver} | {steps} | {ms:.1f} | {sec:.2f} | {'' if es is None else f'{es:.3f}'} |")
    print("| paper (M4 Max) | euler | 40 | 21.6 | 4.94 | 12.05 / 9.29 |")
    print()
    print(f"One transition, K = 64, {fastest[0]} thread(s), by part (ms):")
    print("| part | ms | x 300 (s) |\n|---|---:|---:|")
    for name, ms in parts:
        print(f"| {name} | {ms:.2f} | {ms * 0.3:.2f} |")
    print(f"| sum | {sum(ms for _, ms in parts):.2f} | {sum(ms for _, ms in parts) * 0.3:.2f} |")
    print()
    print(f"| quantity | value |\n|---|---:|\n| parameters | {n_params:,} |")
    for name, value in train:
        print(f"| {name} | {value:.1f} |")
    choice = node_default(rows, args.es_tolerance)
    if choice and not args.quick:
        threads, solver, steps, _, sec, es = choice
        verdict = "meets" if sec <= 1.0 else "misses"
        basis = "fastest" if es is None else f"fastest with 5-s ES within {args.es_tolerance:.0%} of 40 Euler steps"
        print(f"\nNode default ({basis}): {solver} {steps} steps, {threads} thread(s): a fresh 64 x {horizon} "
              f"ensemble in {sec:.2f} s, {verdict} the 1-s goal.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
