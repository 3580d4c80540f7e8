"""What a forecaster that samples the generator's own distribution reaches on each test split: every
command's repeats of a training split taken as the ensemble and scored against that command's
repeats of a test split with the test protocol's metrics (5-s ES, D, S90 over the window after the
common history), beside the split's floor (leave one out) and own S90.

Why: the floor scores each repeat against the other repeats of its own split, so it knows that
split's spread. A model trained on the training split learns the generator's spread, and a
16-repeat test split may spread less or more than that (floor_by_split.md). Two references: the
training split the models learn from (generator seed 0, 32 or 64 repeats a command) and a larger
one from a generator seed used for nothing else (``REFERENCE_SEED``, 128 or 256 a command), so the
reference's own sampling noise shows. Scored as forecasts, they say how far the goals' D in
[0.9, 1.1], S90 >= 87 % and ratio to the floor are within reach on each split of a forecaster that
samples the true distribution from the recorded starts. Writes training_split_as_ensemble.md.

    .venv/bin/spirob-dataset --scenario <scenario> --out bags/reference_<scenario> --train 256 --dev 2 --test 32 \
        --seed 49979687 --workers 2   # the larger reference, per scenario (90 s each here)
    .venv/bin/python results/heldout_paper_size/training_split_as_ensemble.py
"""
from __future__ import annotations

import numpy as np
from spirob_predictor.evaluation.cli import test_split_record
from spirob_predictor.evaluation.floor import leave_one_out_floors
from spirob_predictor.evaluation.metrics import energy_score_mm, s90_pct, spread_ratio
from floor_by_split import BAGS, HORIZON, PROTOCOL, floor_mm, windows
from scored import write_summary
from tqdm import tqdm

REFERENCE_SEED = 49979687  # the larger reference's generator seed (bags/reference_<scenario>/train)
# Per scenario, its test-split folders under bags/ (select_: the third friction selection split).
SPLITS = {"friction_variation": ("friction_variation/dev", "friction_variation/test",
                                 "select_friction_variation/test", "heldout_friction_variation/test"),
          "actuation_disturbance": ("actuation_disturbance/dev", "actuation_disturbance/test",
                                    "heldout_actuation_disturbance/test")}


def scores(ensemble: np.ndarray, repeats: np.ndarray) -> tuple[float, float, float]:
    """(ES, D, S90) of ``ensemble`` [K, H, J, 2] against one command's ``repeats`` [N, H, J, 2]."""
    return energy_score_mm(ensemble, repeats), spread_ratio(ensemble, repeats), s90_pct(ensemble, repeats)


def cells(es: float, d: float, s90: float, floor: float) -> str:
    """One forecast's three table cells, its ES with the ratio to the split's floor."""
    return f"{es:.2f} ({es / floor:.2f}x) | {d:.2f} | {s90:.1f} %"


def main() -> None:
    lines = ["# A training split as the ensemble (training_split_as_ensemble.py)", "",
             "Each command's repeats of a training split scored as the ensemble against that command's repeats of a "
             f"test split: {PROTOCOL.horizon_s:g}-s ES (mm) over the window after the common "
             f"{PROTOCOL.common_history_s:g}-s history, with its ratio to the split's floor, D and S90; the split's "
             "floor and own S90 (each repeat against the others of its split) first. References: the models' "
             f"training split (seed 0) and a larger one of seed {REFERENCE_SEED} (used for nothing else). Rows "
             "'mean' average the commands, as metrics.json's `mean` does. What a forecaster sampling the "
             "generator's own distribution from the recorded starts would score on each split.", "",
             "| scenario | test split | command | repeats | floor (mm) | split's own S90 "
             "| training split (seed 0): ES | D | S90 "
             f"| seed {REFERENCE_SEED}: ES | D | S90 |", "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    references = {}
    for sc in SPLITS:
        reference = BAGS / f"reference_{sc}" / "train"
        references[sc] = windows(BAGS / sc / "train"), windows(reference)
        seed = test_split_record(reference)["generator_seed"]
        if seed != REFERENCE_SEED:
            raise SystemExit(f"bags/reference_{sc} has generator seed {seed}, not {REFERENCE_SEED} (regenerate it)")
    jobs = [(sc, split) for sc, splits in SPLITS.items() for split in splits]
    for sc, split in tqdm(jobs, desc="splits"):
        folder = BAGS / split
        (train, reference), test = references[sc], windows(folder)
        if not set(train) == set(reference) == set(test):
            raise SystemExit(f"{split}: commands {sorted(test)} differ from the references' "
                             f"{sorted(train)} / {sorted(reference)}")
        name = f"{split.split('/')[-1]} (seed {test_split_record(folder)['generator_seed']})"
        rows = {}
        for label in sorted(test):
            floor, own_s90 = leave_one_out_floors(test[label], {HORIZON: test[label].shape[1]})
            rows[label] = (floor[HORIZON], own_s90[HORIZON], *scores(train[label], test[label]),
                           *scores(reference[label], test[label]))
        rows["mean"] = tuple(float(np.mean(col)) for col in zip(*rows.values()))
        for label, (floor, own, *figures) in rows.items():
            sizes = "" if label == "mean" else f"{len(train[label])}, {len(reference[label])} / {len(test[label])}"
            lines.append(f"| {sc} | {name} | {label} | {sizes} | {floor:.2f} | {own:.1f} % | "
                         f"{cells(*figures[:3], floor)} | {cells(*figures[3:], floor)} |")
    lines += ["", "The two references against each other: each one's own floor (leave one out over its repeats) and D of "
              f"the training split's repeats as the ensemble for the seed-{REFERENCE_SEED} ones (above 1: the training "
              "split spreads wider than the generator).", "",
              "| scenario | command | training split: floor (mm) | larger reference: floor (mm) | D |",
              "|---|---|---:|---:|---:|"]
    for sc, (train, reference) in references.items():
        for label in sorted(train):
            # Over unmasked repeats the leave-one-out floor is exactly half their mean pairwise distance, and
            # D is the ratio of two such means: the larger reference's floor follows from the training
            # split's without leave_one_out_es_mm's N^3 pairs (over 10 min for 256 repeats here).
            floor, d = floor_mm(train[label]), spread_ratio(train[label], reference[label])
            lines.append(f"| {sc} | {label} | {floor:.2f} | {floor / d:.2f} | {d:.2f} |")
    write_summary("training_split_as_ensemble.md", lines)


if __name__ == "__main__":
    main()
