"""correlation_rule.md's and source_scale_rule.md's reporting after the decisions: each model as its
rules chose (and at rho 0, or at the trained source scale 1) on the held-out split over evaluation
seeds 0-2, from the scores solver_scores.sh cached in solver/ (EVAL_SEED=1 and 2 runs; the commands
are in the rule files). Writes correlation_eval_seeds.md and source_scale_eval_seeds.md.

    .venv/bin/python results/heldout_paper_size/correlation_eval_seeds.py
"""
from __future__ import annotations

import statistics

from scored import CHOSEN_RHO, CHOSEN_SCALE, NAMES, five_second, write_summary

EVAL_SEEDS = (0, 1, 2)


def cell(model: str, scenario: str, rho: str, scale: str = "") -> str:
    runs = {(s, e): five_second(model, s, scenario, "heldout", rho=rho, eval_seed=e, scale=scale)
            for s in range(3) for e in EVAL_SEEDS}
    per_eval = [statistics.mean(runs[s, e]["es_mm"] for s in range(3)) for e in EVAL_SEEDS]
    per_seed = [statistics.mean(runs[s, e]["es_mm"] for e in EVAL_SEEDS) for s in range(3)]
    floor = runs[0, 0]["floor_es_mm"]  # the split's, the same for every run
    d = statistics.mean(r["spread_ratio"] for r in runs.values())
    s90 = statistics.mean(r["s90_pct"] for r in runs.values())
    return (f"{statistics.mean(per_eval):.2f} +/- {statistics.stdev(per_seed):.2f} "
            f"({' / '.join(f'{x:.2f}' for x in per_eval)}; {statistics.mean(per_eval) / floor:.2f}x) | "
            f"{d:.2f} / {s90:.1f} %")


def header(rule: str) -> list[str]:
    return [f"# Held-out 5-s ES over evaluation seeds 0-2 ({rule}, reported after the decisions)", "",
            "K = 64, mean history, 40 steps, generator seed 7919. Each cell: mean over training seeds 0-2 and "
            "evaluation seeds 0-2 +/- the sd over training seeds of their three-evaluation means (each "
            "evaluation seed's three-seed mean in brackets; the ratio to the split's floor, 12.44 mm friction and "
            "13.48 actuation), then D / S90 (means). Written by correlation_eval_seeds.py.", ""]


def main() -> None:
    lines = [*header("correlation_rule.md"),
             "| scenario | model | rho (dev's choice) | 5-s ES (mm), as chosen | D / S90 | at rho 0 | D / S90 |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for scenario, model, rho in ((sc, m, r) for sc, chosen in CHOSEN_RHO.items() for m, r in chosen.items()):
        name = NAMES[model]
        chosen = cell(model, scenario, rho)
        base = cell(model, scenario, "") if rho else "(the same) | -"
        lines.append(f"| {scenario} | {name} | {rho or '0'} | {chosen} | {base} |")
    write_summary("correlation_eval_seeds.md", lines)
    lines = [*header("source_scale_rule.md"),
             "| scenario | model | rho | source scale (dev's choice) | 5-s ES (mm), as chosen | D / S90 | at scale 1 "
             "| D / S90 |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for scenario, chosen in CHOSEN_SCALE.items():
        for model, scale in chosen.items():
            rho = CHOSEN_RHO[scenario][model]
            lines.append(f"| {scenario} | {NAMES[model]} | {rho or '0'} | {scale} | {cell(model, scenario, rho, scale)} "
                         f"| {cell(model, scenario, rho, '1.0')} |")
    write_summary("source_scale_eval_seeds.md", lines)


if __name__ == "__main__":
    main()
