"""The paper's five models in their paper recipes on the held-out splits, three training seeds each:
the paper-size Flow (flow.yaml), its two ablations and the CVAE (cvae.yaml) as paper_recipes.sh
scores them, and diffusion (diffusion_v.yaml, the v-prediction the house trains in the paper's
epochs; scored by run.sh on an earlier host, its checkpoints not kept). Issue 13's "both ablations
worse than full conditioning" and "diffusion within 1.3x of Flow", and which of the five is lowest.
A scenario is summarised once all fifteen of its models are scored. Writes paper_recipes.md.

    .venv/bin/python results/heldout_paper_size/paper_recipes_summary.py
"""
from __future__ import annotations

import json
import statistics
from pathlib import Path

from scored import write_summary

HERE = Path(__file__).resolve().parent
SCENARIOS = ("friction_variation", "actuation_disturbance")
MODELS = {"flow": "Flow, full conditioning (flow.yaml)", "flow_no_physics": "without physics (flow_no_physics.yaml)",
          "flow_short_history": "short history (flow_short_history.yaml)", "cvae": "CVAE (cvae.yaml)",
          "diffusion_v": "diffusion, v-prediction (diffusion_v.yaml; run.sh)"}
ABLATIONS = ("flow_no_physics", "flow_short_history")
SEEDS = (0, 1, 2)


def five_second(model: str, seed: int, scenario: str) -> dict | None:
    """The mean-over-commands 5-s metrics of one scored model; None while it is not scored."""
    path = HERE / f"{model}_s{seed}_{scenario}" / "metrics.json"
    return json.loads(path.read_text())["mean"]["5s"] if path.is_file() else None


def main() -> None:
    lines = ["# The paper's recipes on the held-out splits (paper_recipes.sh)", "",
             "5-s ES (mm) of the test protocol (K = 64, mean history, 40 Euler / DDIM steps, evaluation seed 0) on "
             "the held-out split (generator seed 7919), per training seed, then mean +/- sd over seeds 0-2 and its "
             "ratio to the split's floor; D and S90 are seed means. Written by paper_recipes_summary.py.", ""]
    for sc in SCENARIOS:
        runs = {m: [five_second(m, s, sc) for s in SEEDS] for m in MODELS}
        missing = [f"{m}_s{s}" for m, rs in runs.items() for s, r in zip(SEEDS, rs) if r is None]
        if missing:
            lines += [f"## {sc}", "", f"Not scored yet: {', '.join(missing)}.", ""]
            continue
        floor = runs["flow"][0]["floor_es_mm"]
        lines += [f"## {sc} (floor {floor:.2f} mm)", "",
                  "| model | seeds 0 / 1 / 2 | mean +/- sd | D | S90 |", "|---|---:|---:|---:|---:|"]
        means = {}
        for m, rs in runs.items():
            es = [r["es_mm"] for r in rs]
            means[m] = statistics.mean(es)
            lines.append(f"| {MODELS[m]} | {' / '.join(f'{e:.2f}' for e in es)} | {means[m]:.2f} +/- "
                         f"{statistics.stdev(es):.2f} ({means[m] / floor:.2f}x) | "
                         f"{statistics.mean(r['spread_ratio'] for r in rs):.2f} | "
                         f"{statistics.mean(r['s90_pct'] for r in rs):.1f} % |")
        worse = [m for m in ABLATIONS if means[m] > means["flow"]]
        lowest = min(means, key=means.get)
        lines += ["", f"- Ablations with a higher three-seed mean than full conditioning: {len(worse)} of "
                  f"{len(ABLATIONS)}" + (f" ({', '.join(worse)})." if worse else "."),
                  f"- Diffusion / Flow: {means['diffusion_v'] / means['flow']:.2f}x.",
                  f"- Lowest three-seed mean: {MODELS[lowest]}, {means[lowest]:.2f} mm.", ""]
    write_summary("paper_recipes.md", lines)


if __name__ == "__main__":
    main()
