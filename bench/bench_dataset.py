"""Benchmark: simulate 64 + 16 + 32 executions of a scenario into bags (2 workers), then
report the across-repeat RMS spread of the tip per test command (the scenario's visible
randomness). Usage: .venv/bin/python bench/bench_dataset.py [--scenario NAME ...] [--workers 2]
"""
from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from spirob_description import default_robot, forward_kinematics  # noqa: E402
from spirob_predictor.evaluation.protocol import group_by_command, load_executions  # noqa: E402
from spirob_sim.dataset import generate_dataset  # noqa: E402
from spirob_sim.scenarios import load_scenario  # noqa: E402

SPREAD_TIMES_S = (1.0, 3.0, 5.0, 5.5)


def tip_spread_mm(folder: Path) -> dict[str, list[float]]:
    """RMS distance (mm) of the tip from its across-repeat mean, per test command and time
    (repeats grouped by the evaluation protocol's group_by_command, as everywhere)."""
    robot = default_robot()
    groups = group_by_command(load_executions(folder / "test", robot, progress=False))
    out = {}
    for group in groups:
        profile, tips = group.label, forward_kinematics(group.q, robot)[..., -1, :] * 1e3  # (R, T, 2)
        rms = np.sqrt(((tips - tips.mean(0)) ** 2).sum(-1).mean(0))
        out[profile] = [float(rms[int(round(t * 60))]) for t in SPREAD_TIMES_S] + [len(tips)]
    return out


def _cpu_s() -> float:
    """User + system CPU seconds of this process and its finished (worker) children."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenario", nargs="+", default=["friction_variation", "actuation_disturbance"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rows = []
    for name in args.scenario:
        with tempfile.TemporaryDirectory(prefix="bench_dataset_") as tmp:
            out = Path(tmp) / name
            cpu0 = _cpu_s()
            start = time.perf_counter()
            folders = generate_dataset(load_scenario(name), out, 64, 16, 32, args.seed, workers=args.workers)
            elapsed = time.perf_counter() - start
            rows.append((name, len(folders), elapsed, _cpu_s() - cpu0, tip_spread_mm(out)))
    print(f"\ncpu cores: {os.cpu_count()}, workers: {args.workers}, load average: {os.getloadavg()[0]:.1f}")
    print("CPU s = this process and its workers; CPU s / workers = the wall time on otherwise idle cores")
    print(f"| scenario | executions | wall s | CPU s | CPU s / {args.workers} workers | CPU s per execution |")
    print("|---|---|---|---|---|---|")
    for name, n, elapsed, cpu, _ in rows:
        print(f"| {name} | {n} | {elapsed:.1f} | {cpu:.1f} | {cpu / args.workers:.1f} | {cpu / n:.2f} |")
    print("\nacross-repeat RMS tip spread (mm) of the test repeats")
    print("| scenario | command | repeats | " + " | ".join(f"t = {t} s" for t in SPREAD_TIMES_S) + " |")
    print("|---|---|---|" + "---|" * len(SPREAD_TIMES_S))
    for name, _, _, _, spread in rows:
        for profile, values in spread.items():
            print(f"| {name} | {profile} | {values[-1]} | " + " | ".join(f"{v:.1f}" for v in values[:-1]) + " |")


if __name__ == "__main__":
    main()
