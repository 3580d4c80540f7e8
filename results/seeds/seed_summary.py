"""Mean and spread over training seeds of Flow, its ablations and the CVAE (results/seeds/run_seeds.sh).

Why: one training seed per configuration (the paper's protocol) leaves the orderings of
Tables III-IV to one draw of initialisation, data order and dev selection; three seeds say
which differences are larger than that draw.

    .venv/bin/python results/seeds/seed_summary.py [--results results]

Seed 0 is results/<model>_<scenario>/ (make reproduce), seeds 1 and 2 are
results/seeds/<model>_s<seed>_<scenario>/. Writes results/seeds/summary.{md,json}.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

MODELS = ("flow", "flow_no_physics", "flow_short_history", "cvae")
SCENARIOS = ("friction_variation", "actuation_disturbance")
METRICS = (("5s", "es_mm", "5-s ES (mm)", 2), ("5s", "es_to_floor", "5-s ES / floor", 2),
           ("5s", "shape_mm", "5-s Shape (mm)", 2), ("5s", "spread_ratio", "5-s D", 2),
           ("5s", "s90_pct", "5-s S90 (%)", 1), ("one_step", "es_mm", "one-step ES (mm)", 3))


def seed_folders(results: Path, model: str, scenario: str) -> dict[int, Path]:
    folders = {0: results / f"{model}_{scenario}"}
    folders.update({s: results / "seeds" / f"{model}_s{s}_{scenario}" for s in (1, 2)})
    return {s: f for s, f in folders.items() if (f / "metrics.json").is_file()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args(argv)
    summary: dict = {}
    lines = ["# Flow, its ablations and the CVAE over three training seeds", "",
             "Written by `results/seeds/seed_summary.py` (commands: `results/seeds/run_seeds.sh`). Each cell: "
             "mean +/- standard deviation over the seeds found (n), then the per-seed values (seeds 0, 1, 2). "
             "Protocol of the paper (K = 64, 40 Euler steps, mean initial history, 300 transitions), "
             "evaluation seed 0. ES / floor: over the test split's floor (`spirob_predictor.evaluation.floor`: "
             "each test repeat scored against the other repeats of its command), the same for every seed.", ""]
    header = "| scenario | model | n | " + " | ".join(m[2] for m in METRICS) + " |"
    lines += [header, "|---|---|---:|" + "---:|" * len(METRICS)]
    for scenario in SCENARIOS:
        for model in MODELS:
            folders = seed_folders(args.results, model, scenario)
            if not folders:
                continue
            per_seed = {s: json.loads((f / "metrics.json").read_text())["mean"] for s, f in folders.items()}
            entry = {"seeds": sorted(per_seed)}
            cells = []
            for horizon, key, _, digits in METRICS:
                values = np.array([float(per_seed[s][horizon].get(key) or np.nan) for s in sorted(per_seed)])
                entry[f"{horizon}.{key}"] = {"values": values.tolist(), "mean": float(values.mean()),
                                             "std": float(values.std(ddof=1)) if len(values) > 1 else None}
                spread = f" +/- {values.std(ddof=1):.{digits}f}" if len(values) > 1 else ""
                cells.append(f"{values.mean():.{digits}f}{spread} ({', '.join(f'{v:.{digits}f}' for v in values)})")
            summary[f"{model}_{scenario}"] = entry
            lines.append(f"| {scenario} | {model} | {len(per_seed)} | " + " | ".join(cells) + " |")
    if not summary:
        print(f"seed_summary: no results under {args.results}", file=sys.stderr)
        return 2
    out = args.results / "seeds"
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
