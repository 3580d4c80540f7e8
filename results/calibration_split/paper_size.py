"""rule.md's addendum: the paper-size actuation Flow and diffusion on the calibration split, per training
seed (mean over evaluation seeds 0-2) and over the three seeds (mean +/- sd), with the ratio to the
split's floor, D and S90 (paper_size.sh scores them). Writes paper_size.md. Decides nothing.

    .venv/bin/python results/calibration_split/paper_size.py
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

HERE = Path(__file__).resolve().parent
MODELS = {"flow_ema_from_reference_select64_datalimits": "Flow (Euler 40, source scale 1.1)",
          "diffusion_v_ema_from_reference_datalimits": "diffusion (40 steps, source scale 1.2)"}


def main() -> None:
    lines = ["# The paper-size actuation Flow and diffusion on the calibration split (rule.md, addendum)", "",
             "Calibration split (generator seed 982451653, 256 repeats of uncurl_recurl), test protocol, K = 64, "
             "mean history; each training seed the mean over evaluation seeds 0-2. Written by paper_size.py.", "",
             "| model | seed 0 | seed 1 | seed 2 | mean +/- sd (mm) | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for model, label in MODELS.items():
        per_seed, five = [], []
        for s in range(3):
            cells = [json.loads((HERE / "scores" / f"paper_{model}_s{s}_eval{k}" / "metrics.json").read_text())["mean"]["5s"]
                     for k in range(3)]
            five += cells
            per_seed.append(statistics.fmean(c["es_mm"] for c in cells))
        mean = statistics.fmean(per_seed)
        floor = statistics.fmean(c["floor_es_mm"] for c in five)
        d, s90 = (statistics.fmean(c[key] for c in five) for key in ("spread_ratio", "s90_pct"))
        lines.append(f"| {label} | " + " | ".join(f"{x:.2f}" for x in per_seed)
                     + f" | {mean:.2f} +/- {statistics.stdev(per_seed):.2f} | {mean / floor:.3f} | {d:.2f} | {s90:.1f} % |")
    text = "\n".join(lines)
    (HERE / "paper_size.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
