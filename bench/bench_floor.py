"""Benchmark: the split's floor (leave-one-out Energy Score, evaluation/floor.py) of this tree beside
another version of floor.py, in one run (same process, same load), at several repeat counts N.

    git show <commit>:src/spirob_predictor/spirob_predictor/evaluation/floor.py > /tmp/floor_old.py
    .venv/bin/python bench/bench_floor.py --before /tmp/floor_old.py [--n 16 64 128 --steps 300]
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

from spirob_predictor.evaluation import floor as current  # noqa: E402


def load(path: Path):
    """floor.py from another revision, its package-relative import made absolute."""
    source = path.read_text().replace("from .metrics import", "from spirob_predictor.evaluation.metrics import")
    spec = importlib.util.spec_from_loader("floor_before", loader=None)
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, str(path), "exec"), module.__dict__)
    return module


def timed(fn) -> tuple[float, dict]:
    tic = time.perf_counter()
    out = fn()
    return time.perf_counter() - tic, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True, help="another version of evaluation/floor.py")
    parser.add_argument("--n", type=int, nargs="+", default=[16, 64, 128], help="repeats of one command")
    parser.add_argument("--steps", type=int, default=300, help="the scored window (300: 5 s at 60 Hz)")
    args = parser.parse_args()
    before = load(args.before)
    rng = np.random.default_rng(0)
    horizons = {"1s": args.steps // 5, "2s": 2 * args.steps // 5, "5s": args.steps}
    print(machine_line())
    print(f"one command's repeats, H = {args.steps}, 23 links, horizons {horizons}; one call each")
    print("| N | before (s) | this tree (s) | 5-s floor before (mm) | this tree (mm) |")
    print("|---:|---:|---:|---:|---:|")
    for n in args.n:
        m = 0.2 + 0.01 * rng.standard_normal((n, args.steps, 23, 2))
        t_old, old = timed(lambda: before.leave_one_out_es_mm(m, horizons))
        t_new, new = timed(lambda: current.leave_one_out_es_mm(m, horizons))
        print(f"| {n} | {t_old:.3f} | {t_new:.4f} | {old['5s']:.9f} | {new['5s']:.9f} |")


if __name__ == "__main__":
    main()
