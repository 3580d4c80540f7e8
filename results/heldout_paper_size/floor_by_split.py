"""How much a split's floor moves with which repeats it holds: per scenario and command, the 5-s
floor (evaluation.floor's leave-one-out ES) of the training, dev and own test splits (generator
seed 0) and the held-out test split (seed 7919), and for the 32-repeat training split the range and
sd of the floor over random 16-repeat subsets (a test split's size). Why: a model's D and its ratio
to the floor on a 16-repeat split carry that noise, and a floor far from the training split's says
the split's repeats spread less (or more) than the ones the model was trained on.
Writes floor_by_split.md.

    .venv/bin/python results/heldout_paper_size/floor_by_split.py
"""
from __future__ import annotations

import statistics
from pathlib import Path

import numpy as np
from spirob_description import RobotDescription, forward_kinematics
from spirob_predictor.evaluation.floor import leave_one_out_es_mm
from spirob_predictor.evaluation.protocol import group_by_command, load_executions
from scored import write_summary
from tqdm import tqdm

BAGS = Path(__file__).resolve().parents[2] / "bags"
SCENARIOS = ("friction_variation", "actuation_disturbance")
SPLITS = (("", "train"), ("", "dev"), ("", "test"), ("heldout_", "test"))  # (folder prefix, split)
ROLLOUT_START_S, HORIZON = 0.5, {"5s": 300}  # the protocol's common history and 5-s window
SUBSET, N_SUBSETS = 16, 20


def windows(folder: Path) -> dict[str, np.ndarray]:
    """Per command, the 5-s window's positions [N, 300, J, 2] (m) of its repeats."""
    robot = RobotDescription.load_yaml(folder.parent / "robot.yaml")
    out = {}
    for group in group_by_command(load_executions(folder, robot, progress=False)):
        start = int(round(ROLLOUT_START_S / group.dt))
        out[group.label] = forward_kinematics(group.q[:, start + 1:start + 1 + HORIZON["5s"]], robot)
    return out


def main() -> None:
    rng = np.random.default_rng(0)
    lines = ["# The 5-s floor per split and command (floor_by_split.py)", "",
             f"Leave-one-out 5-s ES (mm) of each command's repeats after the common {ROLLOUT_START_S}-s history "
             f"(evaluation.floor). For splits of more than {SUBSET} repeats: the floor's range and sd over "
             f"{N_SUBSETS} random {SUBSET}-repeat subsets (numpy seed 0), what a {SUBSET}-repeat test split "
             "drawn from the same executions could read.", "",
             "| scenario | split | command | repeats | floor (mm) | 16-repeat subsets: range (sd) |",
             "|---|---|---|---:|---:|---:|"]
    jobs = [(sc, prefix, split) for sc in SCENARIOS for prefix, split in SPLITS]
    for sc, prefix, split in tqdm(jobs, desc="splits"):
        folder = BAGS / f"{prefix}{sc}" / split
        if not folder.is_dir():
            raise SystemExit(f"floor_by_split.py: {folder} is missing (generate the datasets first)")
        name = f"{split} (seed {'7919' if prefix else '0'})"
        for label, window in windows(folder).items():
            floor = leave_one_out_es_mm(window, HORIZON)["5s"]
            cell = ""
            if len(window) > SUBSET:
                subs = [leave_one_out_es_mm(window[rng.choice(len(window), SUBSET, replace=False)], HORIZON)["5s"]
                        for _ in range(N_SUBSETS)]
                cell = f"{min(subs):.2f}-{max(subs):.2f} ({statistics.pstdev(subs):.2f})"
            lines.append(f"| {sc} | {name} | {label} | {len(window)} | {floor:.2f} | {cell} |")
    write_summary("floor_by_split.md", lines)


if __name__ == "__main__":
    main()
