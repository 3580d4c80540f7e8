"""Benchmark: the scoring part of Trainer.validate per dev start: the trainer's former scoring beside the
protocol's, which it now uses.

Before: the trainer's own torch Energy Score and D (float32, since removed from training/losses.py,
inlined here as it was). After: ``evaluation.protocol.score_rollout``, the scoring of
spirob-evaluate (float64 numpy, all Table I metrics) for the 1-s, 2-s and 5-s windows. The
rollouts themselves are unchanged and not timed. Random ensembles of the dev split's shapes
(K = val_samples, N repeats, 300 steps at 60 Hz, 23 joints).

    .venv/bin/python bench/bench_validation_scoring.py [--k 16 --n 8 --repeats 5]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from yardstick import machine_line  # noqa: E402

from spirob_description import default_robot, forward_kinematics  # noqa: E402
from spirob_predictor.evaluation.protocol import score_rollout  # noqa: E402

DT = 1.0 / 60.0


def _body(a, b):
    return torch.sqrt((a - b).pow(2).sum(-1).mean((-2, -1)) + 1e-12)


def _mean_pair(x):
    k = x.shape[0]
    pair = _body(x[:, None], x[None, :])
    off = (1.0 - torch.eye(k, dtype=pair.dtype)).reshape(k, k, *([1] * (pair.ndim - 2)))
    return (pair * off).sum((0, 1)) / (k * (k - 1))


def before(q_pred: torch.Tensor, q_obs: torch.Tensor, robot) -> list[float]:
    """The removed trainer scoring: FK in float32, ES of 1 s, 2 s, 5 s and D of 5 s (mm)."""
    pred, obs = forward_kinematics(q_pred, robot) * 1e3, forward_kinematics(q_obs, robot) * 1e3
    out = []
    for steps in (60, 120, 300):
        p, o = pred[:, :steps], obs[:, :steps]
        out.append(float((_body(p[:, None], o[None]).mean((0, 1)) - 0.5 * _mean_pair(p))))
    out.append(float(_mean_pair(pred) / _mean_pair(obs)))
    return out


def after(q_pred: np.ndarray, q_obs: np.ndarray, robot) -> list[float]:
    m = score_rollout(q_pred, q_obs, robot, DT, [1.0, 2.0, 5.0])
    return [m["1s"].es_mm, m["2s"].es_mm, m["5s"].es_mm, m["5s"].spread_ratio]


def best_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        times.append(time.perf_counter() - tic)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--k", type=int, default=16, help="val_samples")
    parser.add_argument("--n", type=int, default=8, help="dev repeats per command")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    robot = default_robot()
    rng = np.random.default_rng(0)
    q_obs = np.cumsum(0.003 * rng.standard_normal((args.n, 300, 23)), axis=1)
    q_pred = np.cumsum(0.003 * rng.standard_normal((args.k, 300, 23)), axis=1)
    t_pred, t_obs = torch.as_tensor(q_pred, dtype=torch.float32), torch.as_tensor(q_obs, dtype=torch.float32)
    old, new = before(t_pred, t_obs, robot), after(q_pred, q_obs, robot)
    t_old = best_seconds(lambda: before(t_pred, t_obs, robot), args.repeats)
    t_new = best_seconds(lambda: after(q_pred, q_obs, robot), args.repeats)
    print(machine_line())
    print(f"one dev start: K = {args.k}, N = {args.n}, 300 steps, 23 joints; best of {args.repeats}, 1 thread")
    print("| scoring | ms per start | ES 1 s | ES 2 s | ES 5 s (mm) | D 5 s |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, sec, vals in (("before: trainer's torch ES + D (float32)", t_old, old),
                             ("after: protocol.score_rollout (float64, all metrics)", t_new, new)):
        print(f"| {label} | {1e3 * sec:.1f} | " + " | ".join(f"{v:.6f}" for v in vals) + " |")
    print(f"largest difference of the scores: {max(abs(a - b) for a, b in zip(old, new)):.2e} "
          "(float32 FK before, float64 after)")


if __name__ == "__main__":
    main()
