"""dev64_trial.md: what the larger dev split changed, seed by seed (dev64_rule.md).

Each seed's kept epoch and dev ES under the old dev (16 executions of generator seed 0, the file's
members' records) and the new one (64 of seed 86028121), then its 5-s ES on the third and the
decision split (evaluation seed 0), which rank the members, and, where the report stage has run,
its held-out figures are in the split_dev64_*.md tables beside this file (written by
split_scores.sh). Run after `dev64_trial.sh decide` (whose member ranking is `together` here):

    .venv/bin/python results/heldout_seeds_flow_online/dev64_summary.py
"""
from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
OLD, NEW = "flow_online_reach_w32_geo1", "flow_online_reach_w32_geo1_dev64"
SPLITS = {"third split (32)": "dev64_members_select", "decision split (64)": "dev64_members_decide"}
STAGE1_EPOCHS = 60  # flow_online.yaml's stage1_epochs: later epochs are stage-2 rollouts


def record(config: str, seed: int) -> dict:
    return json.loads((HERE / f"{config}_s{seed}_friction_variation_train.json").read_text())


def five_s(name: str, stem: str) -> tuple[float, float, int]:
    """(5-s ES, D, executions) of one member on one split at evaluation seed 0."""
    m = json.loads((HERE / f"split_{name}" / f"{stem}_seed0" / "metrics.json").read_text())
    return (m["mean"]["5s"]["es_mm"], m["mean"]["5s"]["spread_ratio"],
            sum(c["n_repeats"] for c in m["commands"].values()))


def together(stem: str) -> float:
    """The members' ranking score (dev64_rule.md): 5-s ES on the two decision splits, weighted by execution."""
    scores = [five_s(name, stem) for name in SPLITS.values()]
    return sum(es * n for es, _, n in scores) / sum(n for _, _, n in scores)


def main() -> None:
    lines = ["# The friction members selected on a fresh 64-execution dev split, seed by seed", "",
             "Written by dev64_summary.py from the trainer's records (`*_train.json`) and the members' "
             "split_scores.sh results (test protocol, K = 64, Euler 2, evaluation seed 0). Epochs after "
             f"{STAGE1_EPOCHS} are stage 2. The rule: dev64_rule.md.", "",
             "| seed | old dev: epoch, dev ES (mm) | new dev: epoch, dev ES (mm) | "
             + " | ".join(f"{k}: 5-s ES, D" for k in SPLITS) + " | together (mm) |",
             "|---:|---|---|" + "---:|" * len(SPLITS) + "---:|"]
    for seed in range(8):
        old, new = record(OLD, seed), record(NEW, seed)
        stem = f"{NEW}_s{seed}_friction_variation"
        scores = [five_s(name, stem) for name in SPLITS.values()]
        lines.append(f"| {seed} | {old['epoch']}, {old['dev_es_mm']:.2f} | {new['epoch']}, {new['dev_es_mm']:.2f} | "
                     + " | ".join(f"{es:.2f}, {d:.2f}" for es, d, _ in scores) + f" | {together(stem):.2f} |")
    out = HERE / "dev64_trial.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
