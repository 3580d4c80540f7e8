"""Speed of the Flow predictor (issues 3 and 10): next-step time for 64 states and the 5-s
64 x 300 ensemble per sampling setting, on three paths, for every checkpoint named, in one run:
``reference`` (the issue's starting point: torch throughout, the torch physics reference with
its dense Cholesky), ``torch`` (torch with the compiled O(n) physics kernel; a checkpoint with
``model.history_encoder: stream`` also advances its GRU by one step per transition) and
``compiled`` (the whole rollout in one compiled call, models/compiled_flow.py: the same draws,
the same ensemble to float32 rounding). With ``--es-data`` (one test split for every checkpoint,
or one per checkpoint in their order), the 5-s Energy Score of each setting through the
evaluation protocol (on the compiled path, and on the other paths at the
checkpoint's default setting to show they agree). The compiled ensemble's matmul work (GFLOP,
counted from the model's layers) and the rate it ran at, to set beside the yardstick. Then the
cost of one transition by part on each path, and the yardstick: one-thread 64x512x512 matmul GFLOP/s in fp32 and bf16, measured at
the start and the end of the run, with the CPU model and the load average (machines differ and
this one is shared; goals scale with the fp32 figure against 159 GFLOP/s). The paper (Apple M4
Max): 21.6 ms next step, 4.94 s for 64 x 300.

    .venv/bin/python bench/bench_predictor_speed.py [--checkpoints C ...] [--es-data bags/<dataset>/test ...]
        [--settings euler:40 euler:2 ...] [--paths reference torch compiled] [--threads 1 2] [--bf16]
        [--data bags/<dataset> --config C.yaml] [--quick]

Without --checkpoints the two shipped checkpoints are timed. --data adds training seconds per
epoch of --config (stage 1 extrapolated from timed steps; stage 2 per window). The compiled path
runs in float32 ("compiled") whatever the checkpoint's sampling.bf16; --bf16 adds it with its
hidden-layer matmuls in bf16 ("compiled bf16", SamplingConfig.bf16, at every setting, with its
cost by part) and the torch path under bf16 autocast at the default setting and at 40 Euler steps
(issue 10: kept as a default only if its 5-s ES moves by less than 1 %).
"""
from __future__ import annotations

import argparse
import contextlib
import functools
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # no ROS is started; house rule

import numpy as np  # noqa: E402
import torch  # noqa: E402

from spirob_description import forward_kinematics  # noqa: E402
from spirob_predictor.config import ExperimentConfig  # noqa: E402
from spirob_predictor.forecaster import GenerativeForecaster  # noqa: E402
from spirob_predictor.models.compiled_flow import PARTS as COMPILED_PARTS, compiled_rollout  # noqa: E402
from spirob_predictor.models.transition import count_parameters  # noqa: E402
from spirob_predictor.physics import fast  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from yardstick import cpu, matmul_gflops  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "spirob_predictor" / "spirob_predictor" / "data"
SHIPPED = (DATA / "flow_online_friction_variation.pt", DATA / "flow_friction_variation.pt")
SETTINGS = [("euler", 40)] + [(solver, n) for solver in ("euler", "midpoint") for n in (1, 2, 4, 8, 16)]
PATHS = ("reference", "torch", "compiled")


def machine() -> str:
    return f"{cpu()}, {os.cpu_count()} CPUs, {platform.machine()}"


def yardstick() -> str:
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return (f"fp32 {matmul_gflops(torch.float32):.0f} GFLOP/s, bf16 {matmul_gflops(torch.bfloat16):.0f} GFLOP/s "
            f"(1 thread, 64x512x512); load average {load}")


@contextlib.contextmanager
def path_of(fc: GenerativeForecaster, path: str, bf16: bool = False):
    """Run ``fc`` on one of PATHS, optionally in bf16: the compiled path's hidden-layer matmuls
    (``GenerativeForecaster.bf16``), the torch paths' matmuls under autocast (everything else
    fp32)."""
    models = getattr(fc, "members", [fc])  # a seed ensemble: every member
    saved = [m.bf16 for m in models]
    for m in models:
        m.physics.fast, m.compiled, m.bf16 = path != "reference", path == "compiled", bf16 and path == "compiled"
    try:
        with torch.autocast("cpu", dtype=torch.bfloat16) if bf16 and path != "compiled" else contextlib.nullcontext():
            yield
    finally:
        for m, b in zip(models, saved):
            m.physics.fast, m.compiled, m.bf16 = True, True, b


NEXT_STEP_REPEATS = 100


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


def time_setting(fc: GenerativeForecaster, horizon: int, repeats: int, solver: str, steps: int) -> tuple[float, float]:
    """(next step for 64 states in ms, 64 x horizon ensemble in s), both including FK (the paper's figure does)."""
    q_hist, u_hist, u_future = bench_inputs(fc, horizon)

    def next_step():
        out = fc.one_step(q_hist[None], u_hist[None], u_future[:1], 64, steps=steps, solver=solver)
        forward_kinematics(out, fc.robot)

    def ensemble(h=horizon):
        out = fc.rollout(q_hist, u_hist, u_future[:h], 64, steps=steps, solver=solver)
        forward_kinematics(out, fc.robot)

    # A next step takes about 1 ms: the best of 5 (until 2026-12-20) was mostly this host's noise
    # (0.6-0.9 ms for the same call); the best of 100 costs 0.1 s.
    return timed(next_step, NEXT_STEP_REPEATS) * 1e3, timed(ensemble, repeats, warm_up=lambda: ensemble(5))


def gru_part(fc: GenerativeForecaster) -> str:
    """The history encoder's row label: what one transition runs of it."""
    return f"history GRU ({'one streamed step' if fc.model.streams_history else f'window, L = {fc.history_length}'})"


def compiled_work(fc: GenerativeForecaster, solver: str, steps: int) -> dict[str, int]:
    """Multiply-adds per sample and transition of the compiled rollout, by part: the windowed GRU's
    L recurrent steps (a streamed one: one) and the entering sample's input projection, the
    condition MLP with its output layer folded into the head's c_in, and the velocity field at
    every ODE evaluation (time features are precomputed per evaluation)."""
    members = getattr(fc, "members", [fc])
    work = {"history GRU": 0, "condition encoder": 0, "head": 0}
    for m in members:
        gru, head = m.model.history_encoder.gru, m.model.head
        recurrent = 1 if m.model.streams_history else m.history_length
        work["history GRU"] += recurrent * gru.weight_hh_l0.numel() + gru.weight_ih_l0.numel()
        *hidden, output = [x for x in m.model.condition_encoder.mlp if isinstance(x, torch.nn.Linear)]
        work["condition encoder"] += sum(x.weight.numel() for x in hidden) + output.in_features * head.c_in.out_features
        per_evaluation = head.z_in.weight.numel() + sum(b.linear.weight.numel() for b in head.blocks) + head.out.weight.numel()
        work["head"] += steps * (2 if solver == "midpoint" else 1) * per_evaluation
    return {part: mac // len(members) for part, mac in work.items()}  # members share the K samples


def transition_parts(fc: GenerativeForecaster, solver: str, steps: int, path: str,
                     bf16: bool = False) -> list[tuple[str, float]]:
    """Milliseconds of one transition for K = 64 rows by part (torch paths: each part alone, best
    of 20; compiled: the kernel's own clock over a 64 x 300 rollout, per transition, its
    hidden-layer matmuls in bf16 with ``bf16``)."""
    if path == "compiled":
        runner = compiled_rollout(fc.model)
        if runner is None:
            return []
        q_hist, u_hist, u_future = bench_inputs(fc, 300)
        seconds = np.zeros(len(COMPILED_PARTS))
        runner.rollout(fc.physics, fc.dt, q_hist[None], u_hist[None], u_future[None], 64, None, steps, solver,
                       parts=seconds, bf16=bf16)
        names = {"history GRU": gru_part(fc), "head ODE steps": f"head, {solver} {steps}"}
        return [(names.get(name, name), 1e3 * sec / 300) for name, sec in zip(COMPILED_PARTS, seconds)
                if fc.model.uses_physics or "physics" not in name]
    q_hist, u_hist, u_future = bench_inputs(fc, 1)
    k, model, norm = 64, fc.model, fc.model.normalizer
    qh = (q_hist + 0.01 * torch.randn(k, *q_hist.shape)).contiguous()
    uh, u_now = u_hist.expand(k, -1, -1).contiguous(), u_future[:1].expand(k, -1).contiguous()
    with torch.inference_mode(), path_of(fc, path):
        q_phys = fc.physics.next_configuration(qh[:, -1], qh[:, -2], u_now, fc.dt) if model.uses_physics else None
        state = model.history_encoder.initial_state(qh, uh, norm)
        history = state[-1]
        c = model.condition_encoder(history, qh[:, -1], u_now, q_phys, norm)
        if model.streams_history:
            gru = (gru_part(fc), lambda: model.history_encoder.step(state, qh[:, -1], qh[:, -2], u_now, norm))
        else:
            gru = (gru_part(fc), lambda: model.history_encoder(qh, uh, norm))
        parts = [(f"physics reference ({'torch' if path == 'reference' else 'kernel'})",
                  lambda: fc.physics.next_configuration(qh[:, -1], qh[:, -2], u_now, fc.dt)), gru,
                 ("condition encoder", lambda: model.condition_encoder(history, qh[:, -1], u_now, q_phys, norm)),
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
    """5-s ES (mm) per (path, bf16, solver, steps) through the evaluation protocol (K = 64, one seed)."""
    from spirob_predictor.evaluation.protocol import (ProtocolConfig, evaluate_forecaster, group_by_command,
                                                      load_executions)
    groups = group_by_command(load_executions(split, fc.robot, progress=False))
    config = ProtocolConfig(prefix_horizons_s=(), n_queries=1)

    @functools.lru_cache(maxsize=None)  # the ES does not depend on the thread count
    def hook(path: str, bf16: bool, solver: str, steps: int) -> float:
        saved = fc.solver, fc.steps
        fc.solver, fc.steps = solver, steps
        try:
            with path_of(fc, path, bf16):
                _, mean = evaluate_forecaster(fc, groups, config, progress=False)
        finally:
            fc.solver, fc.steps = saved
        return float(mean["5s"].es_mm)

    return hook


def parse_setting(text: str) -> tuple[str, int]:
    solver, _, steps = text.partition(":")
    if solver not in ("euler", "midpoint") or not steps.isdigit() or int(steps) < 1:
        raise argparse.ArgumentTypeError(f"a setting is solver:steps (euler|midpoint, steps >= 1), got {text!r}")
    return solver, int(steps)


def bench_checkpoint(path: Path, args, horizon: int, es_data: Path | None) -> None:
    from spirob_predictor.checkpoint import load_forecaster

    fc = load_forecaster(path)
    default = (fc.solver, fc.steps)
    settings = list(dict.fromkeys([default] + (args.settings or SETTINGS)))
    members = getattr(fc, "members", [fc])  # a seed ensemble: parts are timed on its first member
    enc = getattr(members[0].model.cfg, "history_encoder", "window")
    size = (f"a seed ensemble of {len(members)} x {count_parameters(members[0].model):,} parameters"
            if len(members) > 1 else f"{count_parameters(fc.model):,} parameters")
    print(f"\n## {path.name}: {size}, L = {fc.history_length}, "
          f"{fc.physics.substeps} physics substep(s), history encoder {enc}, default {default[0]} {default[1]}"
          f"{' (bf16 matmuls)' if fc.bf16 else ''}",
          flush=True)
    es = es_hook_for(fc, es_data) if es_data else None
    # (path, bf16) timed at every setting and split by part: each path, and with --bf16 the compiled one in bf16
    path_variants = [(p, False) for p in args.paths] + ([("compiled", True)] if args.bf16 and "compiled" in args.paths
                                                        else [])
    rows = []
    for threads in args.threads:
        torch.set_num_threads(threads)
        for solver, steps in settings:
            variants = list(path_variants)
            if args.bf16 and "torch" in args.paths and (solver, steps) in (default, ("euler", 40)):
                variants.append(("torch", True))
            for p, bf16 in variants:
                with path_of(fc, p, bf16):
                    ms, sec = time_setting(fc, horizon, 1 if args.quick else args.repeats, solver, steps)
                score = None
                if es is not None and not args.quick and (p == "compiled" or bf16 or (solver, steps) == default):
                    score = es(p, bf16, solver, steps)
                rows.append((threads, solver, steps, p + (" bf16" if bf16 else ""), ms, sec, score))
                print(f"  {threads} thread(s) {solver:8s} {steps:3d} steps {rows[-1][3]:13s}: next step {ms:8.2f} ms, "
                      f"64 x {horizon}: {sec:7.3f} s" + ("" if score is None else f", 5-s ES {score:.3f} mm"),
                      flush=True)
    torch.set_num_threads(args.threads[0])
    gflop = {s: 2 * 64 * horizon * sum(compiled_work(fc, *s).values()) / 1e9 for s in settings}
    work = compiled_work(fc, *default)
    print(f"\nMatmul work of the compiled 64 x {horizon} ensemble at {default[0]} {default[1]}: "
          f"{gflop[default]:.3g} GFLOP (" + ", ".join(f"{part} {2 * 64 * horizon * mac / 1e9:.3g}"
                                                  for part, mac in work.items()) +
          f"); in the paper's 4.94 s that is {gflop[default] / 4.94:.3g} GFLOP/s")
    print(f"\n| threads | solver | steps | path | next step, 64 states (ms) | 64 x {horizon} ensemble (s) | "
          "GFLOP/s, compiled | 5-s ES (mm) |")
    print("|---:|---|---:|---|---:|---:|---:|---:|")
    for threads, solver, steps, p, ms, sec, score in rows:
        mark = "**" if (solver, steps) == default else ""
        rate = f"{gflop[(solver, steps)] / sec:.0f}" if p.startswith("compiled") else ""
        print(f"| {threads} | {mark}{solver}{mark} | {mark}{steps}{mark} | {p} | {ms:.2f} | {sec:.3f} | {rate} | "
              f"{'' if score is None else f'{score:.2f}'} |")
    for p, bf16 in path_variants:
        parts = transition_parts(members[0], *default, p, bf16)
        total = sum(ms for _, ms in parts)
        whose = " (its first member alone)" if len(members) > 1 else ""
        print(f"\nOne transition{whose}, K = 64, {args.threads[0]} thread(s), {p}{' bf16' if bf16 else ''} path, "
              f"{default[0]} {default[1]}, by part (ms):")
        print("| part | ms | x 300 (s) |\n|---|---:|---:|")
        for name, ms in parts:
            print(f"| {name} | {ms:.3f} | {ms * 0.3:.3f} |")
        print(f"| sum of parts | {total:.3f} | {total * 0.3:.3f} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoints", "--checkpoint", type=Path, nargs="+", default=list(SHIPPED))
    parser.add_argument("--es-data", type=Path, nargs="+",
                        help="test split for the 5-s ES column: one for all checkpoints, or one per checkpoint")
    parser.add_argument("--settings", type=parse_setting, nargs="+", help="solver:steps (default: 11 settings)")
    parser.add_argument("--paths", nargs="+", choices=PATHS, default=list(PATHS),
                        help="reference: torch throughout; torch: with the physics kernel; compiled: one compiled "
                             "call per rollout")
    parser.add_argument("--reference", action="store_true", help="today's path only (same as --paths reference)")
    parser.add_argument("--bf16", action="store_true",
                        help="also the compiled path with bf16 matmuls, and the torch path under bf16 autocast")
    parser.add_argument("--config", type=Path, default=ROOT / "config" / "train" / "flow_online.yaml",
                        help="training config whose epoch times --data measures")
    parser.add_argument("--data", type=Path, help="dataset folder for training time per epoch")
    parser.add_argument("--threads", type=int, nargs="+", default=[1], help="intra-op thread counts to time")
    parser.add_argument("--repeats", type=int, default=2, help="timed 64 x 300 ensembles per setting (best of)")
    parser.add_argument("--quick", action="store_true", help="30 instead of 300 transitions, one repeat, no ES")
    args = parser.parse_args(argv)
    if args.reference:
        args.paths = ["reference"]
    if any(t < 1 for t in args.threads):
        parser.error(f"--threads must be >= 1, got {args.threads}")
    if args.es_data and len(args.es_data) not in (1, len(args.checkpoints)):
        parser.error(f"--es-data takes one split or one per checkpoint ({len(args.checkpoints)}), got {len(args.es_data)}")
    for path in [*args.checkpoints, args.data, *(args.es_data or [])]:
        if path is not None and not path.exists():
            parser.error(f"{path} does not exist")
    torch.set_num_threads(args.threads[0])
    kernel = "compiled" if fast.chain_kernel() is not None else f"UNAVAILABLE ({fast.kernel_error()})"
    print(f"Flow predictor speed: {machine()}; torch {torch.__version__}; kernels {kernel}", flush=True)
    print(f"Yardstick at the start: {yardstick()}", flush=True)
    horizon = 30 if args.quick else 300
    splits = args.es_data * len(args.checkpoints) if args.es_data and len(args.es_data) == 1 else args.es_data
    for i, path in enumerate(args.checkpoints):
        bench_checkpoint(path, args, horizon, splits[i] if splits else None)
    if args.data:
        cfg = ExperimentConfig.load(args.config)
        print(f"\nTraining {args.config.name} on {args.data}:\n| quantity | s |\n|---|---:|")
        for name, value in training_rows(cfg, args.data):
            print(f"| {name} | {value:.1f} |")
    print(f"\nYardstick at the end: {yardstick()}", flush=True)
    print("Paper (Apple M4 Max), paper-size Flow, Euler 40: next step 21.6 ms, 64 x 300 in 4.94 s.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
