"""Benchmark: simulator step (one 1/60 s sample) and top-down camera render (640x480, EGL).
Usage: .venv/bin/python bench/bench_render.py"""
from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from spirob_sim.scenarios import load_scenario  # noqa: E402
from spirob_sim.simulator import Simulator  # noqa: E402


def main(frames: int = 100) -> None:
    sim = Simulator(load_scenario("friction_variation"), seed=0)
    step_s, render_s = [], []
    sim.render()  # context creation and first upload are one-off costs
    for k in range(frames):
        tensions = [0.5 + 3.5 * min(1.0, k / 60), 0.5]
        t0 = time.perf_counter()
        sim.step(tensions)
        t1 = time.perf_counter()
        sim.render()
        render_s.append(time.perf_counter() - t1)
        step_s.append(t1 - t0)
    sim.close()
    print(f"load average: {os.getloadavg()[0]:.1f}, MUJOCO_GL={os.environ['MUJOCO_GL']}")
    print("| what | median ms | p90 ms | real-time budget ms |")
    print("|---|---|---|---|")
    for name, values, budget in (("step (1/60 s, 16 substeps)", step_s, 1000 / 60),
                                 ("render 640x480", render_s, 1000 / sim.camera.rate_hz)):
        v = np.array(values) * 1e3
        print(f"| {name} | {np.median(v):.1f} | {np.percentile(v, 90):.1f} | {budget:.1f} |")


if __name__ == "__main__":
    main()
