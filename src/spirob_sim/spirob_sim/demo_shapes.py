"""Demo, first version: a small dataset of both scenarios, and PNGs of the body shapes over
time with several repeats overlaid, so one sees the curl and the spread (like the paper's
Fig. 5). Usage: ``python -m spirob_sim.demo_shapes --out demo_out [--repeats 8]``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from spirob_description import joint_positions  # noqa: E402
from spirob_msgs_py.bags import read_bag_arrays  # noqa: E402

from .dataset import generate_dataset  # noqa: E402
from .scenarios import load_scenario  # noqa: E402

SCENARIOS = ("friction_variation", "actuation_disturbance")
SHAPE_TIMES_S = (0.5, 1.0, 2.0, 3.0, 4.0, 5.5)


def load_test_repeats(folder: Path) -> dict[str, np.ndarray]:
    """Joint angles of the test repeats per command: profile -> q [R, T, n]."""
    out: dict[str, list[np.ndarray]] = {}
    for bag in sorted((folder / "test").iterdir()):
        out.setdefault(bag.name.split("_", 1)[1], []).append(read_bag_arrays(bag).q)
    return {profile: np.stack(qs) for profile, qs in out.items()}


def plot_shapes(q: np.ndarray, dt_s: float, title: str, path: Path) -> float:
    """Body outlines (joints to tip) at SHAPE_TIMES_S, one colour per time, repeats overlaid;
    tip paths faint. Returns the RMS tip spread (mm) at the last time shown."""
    points = joint_positions(q) * 1e3  # [R, T, n + 1, 2] mm
    fig, ax = plt.subplots(figsize=(7, 6))
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(SHAPE_TIMES_S)))
    for r in range(points.shape[0]):
        ax.plot(points[r, :, -1, 1], points[r, :, -1, 0], color="0.75", lw=0.6, zorder=1)
    for t, colour in zip(SHAPE_TIMES_S, colours):
        k = min(int(round(t / dt_s)), points.shape[1] - 1)
        for r in range(points.shape[0]):
            ax.plot(points[r, k, :, 1], points[r, k, :, 0], color=colour, lw=1.2, alpha=0.7,
                    label=f"t = {t:.1f} s" if r == 0 else None, zorder=2)
    k_last = min(int(round(SHAPE_TIMES_S[-1] / dt_s)), points.shape[1] - 1)
    tips = points[:, k_last, -1]
    spread = float(np.sqrt(((tips - tips.mean(0)) ** 2).sum(-1).mean()))
    ax.set_title(f"{title}\n{points.shape[0]} repeats; RMS tip spread at {SHAPE_TIMES_S[-1]} s: {spread:.1f} mm")
    ax.set_xlabel("base y (mm)")
    ax.set_ylabel("base x (mm)")
    ax.set_aspect("equal")
    ax.invert_yaxis()  # as the top-down camera sees it: base at the top, +y to the right
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return spread


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="spirob-demo-shapes", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("demo_out"))
    parser.add_argument("--repeats", type=int, default=8, help="test repeats per command")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.repeats < 2:
        parser.error(f"--repeats must be >= 2 to show a spread, got {args.repeats}")
    args.out.mkdir(parents=True, exist_ok=True)
    for name in SCENARIOS:
        scenario = load_scenario(name)
        folder = args.out / "bags" / name
        if not (folder / "dataset.yaml").is_file():
            start = time.perf_counter()
            generate_dataset(scenario, folder, 2, 1, args.repeats * len(scenario.profiles), args.seed,
                             workers=args.workers)
            print(f"{name}: simulated in {time.perf_counter() - start:.1f} s -> {folder}")
        for profile, q in load_test_repeats(folder).items():
            png = args.out / f"shapes_{name}_{profile}.png"
            spread = plot_shapes(q, scenario.dt_s, f"{name}: command {profile}", png)
            print(f"{png}: RMS tip spread {spread:.1f} mm at {SHAPE_TIMES_S[-1]} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
