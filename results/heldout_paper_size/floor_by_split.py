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
from spirob_predictor.evaluation.cli import test_split_record
from spirob_predictor.evaluation.floor import leave_one_out_es_mm
from spirob_predictor.evaluation.protocol import (ProtocolConfig, group_by_command, horizon_name, horizon_steps,
                                                  load_executions)
from scored import write_summary
from tqdm import tqdm

BAGS = Path(__file__).resolve().parents[2] / "bags"
SCENARIOS = ("friction_variation", "actuation_disturbance")
SPLITS = (("", "train"), ("", "dev"), ("", "test"), ("heldout_", "test"))  # (folder prefix, split)
PROTOCOL = ProtocolConfig()  # the test protocol's common history and horizon
HORIZON = horizon_name(PROTOCOL.horizon_s)
SUBSET, N_SUBSETS = 16, 20


def windows(folder: Path) -> dict[str, np.ndarray]:
    """Per command, the scored window's positions [N, H, J, 2] (m) of its repeats: the H steps of the
    protocol's horizon after its common history (the window floors_from_result scores). Exits with a
    message when the split is not on disk."""
    if not folder.is_dir():
        raise SystemExit(f"{folder} is missing (generate the datasets first)")
    robot = RobotDescription.load_yaml(folder.parent / "robot.yaml")
    out = {}
    for group in group_by_command(load_executions(folder, robot, progress=False)):
        start = int(round(PROTOCOL.common_history_s / group.dt))
        steps = horizon_steps(group.dt, PROTOCOL.horizon_s)
        out[group.label] = forward_kinematics(group.q[:, start + 1:start + 1 + steps], robot)
    return out


def floor_mm(window: np.ndarray) -> float:
    """The leave-one-out floor over the whole window (mm)."""
    return leave_one_out_es_mm(window, {HORIZON: window.shape[1]})[HORIZON]


def main() -> None:
    rng = np.random.default_rng(0)
    lines = ["# The 5-s floor per split and command (floor_by_split.py)", "",
             f"Leave-one-out {PROTOCOL.horizon_s:g}-s ES (mm) of each command's repeats after the common "
             f"{PROTOCOL.common_history_s:g}-s history "
             f"(evaluation.floor). For splits of more than {SUBSET} repeats: the floor's range and sd over "
             f"{N_SUBSETS} random {SUBSET}-repeat subsets (numpy seed 0), what a {SUBSET}-repeat test split "
             "drawn from the same executions could read.", "",
             f"| scenario | split | command | repeats | floor (mm) | {SUBSET}-repeat subsets: range (sd) |",
             "|---|---|---|---:|---:|---:|"]
    jobs = [(sc, prefix, split) for sc in SCENARIOS for prefix, split in SPLITS]
    for sc, prefix, split in tqdm(jobs, desc="splits"):
        folder = BAGS / f"{prefix}{sc}" / split
        name = f"{split} (seed {test_split_record(folder)['generator_seed']})"
        for label, window in windows(folder).items():
            floor = floor_mm(window)
            cell = ""
            if len(window) > SUBSET:
                subs = [floor_mm(window[rng.choice(len(window), SUBSET, replace=False)]) for _ in range(N_SUBSETS)]
                cell = f"{min(subs):.2f}-{max(subs):.2f} ({statistics.pstdev(subs):.2f})"
            lines.append(f"| {sc} | {name} | {label} | {len(window)} | {floor:.2f} | {cell} |")
    write_summary("floor_by_split.md", lines)


if __name__ == "__main__":
    main()
