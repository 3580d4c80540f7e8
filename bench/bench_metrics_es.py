"""Benchmark: energy_score_mm and spread_ratio of this tree beside another version of
evaluation/metrics.py, in one run (same process, same load).

    git show <commit>:src/spirob_predictor/spirob_predictor/evaluation/metrics.py > /tmp/metrics_old.py
    .venv/bin/python bench/bench_metrics_es.py --before /tmp/metrics_old.py [--k 16 --n 8 --steps 300]
"""
from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from yardstick import machine_line  # noqa: E402

from spirob_predictor.evaluation import metrics as current  # noqa: E402


def load(path: Path):
    spec = importlib.util.spec_from_file_location("metrics_before", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["metrics_before"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def best_ms(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - tic)
    return 1e3 * best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True, help="another version of evaluation/metrics.py")
    parser.add_argument("--k", type=int, default=16)
    parser.add_argument("--n", type=int, default=8)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    p = 0.01 * rng.standard_normal((args.k, args.steps, 23, 2))
    m = 0.01 * rng.standard_normal((args.n, args.steps, 23, 2))
    valid = rng.random((args.n, args.steps, 23)) > 0.1  # 10 % of the points unobserved
    print(machine_line())
    print(f"K = {args.k}, N = {args.n}, H = {args.steps}, 23 links; best of {args.repeats}")
    print("| version | ES (ms) | D (ms) | ES with a mask (ms) | ES (mm) | D | masked ES (mm) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for label, mod in (("before", load(args.before)), ("this tree", current)):
        times = [best_ms(lambda: mod.energy_score_mm(p, m), args.repeats),
                 best_ms(lambda: mod.spread_ratio(p, m), args.repeats),
                 best_ms(lambda: mod.energy_score_mm(p, m, valid), args.repeats)]
        values = [mod.energy_score_mm(p, m), mod.spread_ratio(p, m), mod.energy_score_mm(p, m, valid)]
        print(f"| {label} | " + " | ".join(f"{t:.1f}" for t in times) + " | "
              + " | ".join(f"{v:.12g}" for v in values) + " |")


if __name__ == "__main__":
    main()
