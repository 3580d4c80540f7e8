"""projection_limits_rule.md's tables: each model type's three-seed mean 5-s ES (+/- sd over the
training seeds, D, the 1-s ES) with the nominal and the data limits, side by side, per split; the
held-out split averaged over evaluation seeds 0-2, the third split (select) at evaluation seed 0,
where scored. Reads the solver_scores.sh folders (scored.py) of <model> and <model>_datalimits at
the model's chosen sampling.

    .venv/bin/python results/heldout_paper_size/projection_limits_summary.py actuation_disturbance
"""
from __future__ import annotations

import json
import statistics
import sys

from scored import CHOSEN_RHO, CHOSEN_SCALE, NAMES, folder, write_summary

SEEDS = (0, 1, 2)


def figures(model: str, scenario: str, split: str, eval_seeds: tuple[int, ...]) -> dict | None:
    """Three-seed mean (and sd) of the 5-s ES, D and the 1-s ES, each seed's figure first averaged over
    ``eval_seeds``; None where a folder is missing."""
    base = model.removesuffix("_datalimits")
    rho, scale = CHOSEN_RHO[scenario][base], CHOSEN_SCALE.get(scenario, {}).get(base, "")
    per_seed = []
    for seed in SEEDS:
        rows = []
        for ev in eval_seeds:
            path = folder(model, seed, scenario, split, rho=rho, scale=scale, eval_seed=ev) / "metrics.json"
            if not path.is_file():
                return None
            mean = json.loads(path.read_text())["mean"]
            rows.append((mean["5s"]["es_mm"], mean["5s"]["spread_ratio"], mean["1s"]["es_mm"]))
        per_seed.append([statistics.fmean(col) for col in zip(*rows)])
    es = [r[0] for r in per_seed]
    return {"es": statistics.fmean(es), "sd": statistics.stdev(es), "d": statistics.fmean(r[1] for r in per_seed),
            "es1": statistics.fmean(r[2] for r in per_seed), "seeds": es}


def main() -> None:
    scenario = sys.argv[1]
    lines = [f"# Projection limits, {scenario}: nominal against data (projection_limits_rule.md)", "",
             "Three-seed mean 5-s ES (mm) +/- sd over training seeds (each seed's figure), D, and the 1-s ES; "
             "K = 64, mean history, 40 steps, each model at its chosen sampling. Held-out: evaluation seeds 0-2; "
             "the third split (select): seed 0.", "",
             "| model | split | nominal: 5-s ES | D | 1-s ES | data: 5-s ES | D | 1-s ES |", "|---|---|---|---:|---:|---|---:|---:|"]
    for model, name in NAMES.items():
        for split, evals in (("dev", (0,)), ("test", (0,)), ("heldout", (0, 1, 2)), ("select", (0,))):
            a, b = figures(model, scenario, split, evals), figures(model + "_datalimits", scenario, split, evals)
            if a is None or b is None:
                continue
            cell = lambda f: (f"{f['es']:.2f} +/- {f['sd']:.2f} ({', '.join(f'{x:.2f}' for x in f['seeds'])}) | "  # noqa: E731
                              f"{f['d']:.2f} | {f['es1']:.2f}")
            lines.append(f"| {name} | {split} | {cell(a)} | {cell(b)} |")
    write_summary(f"projection_limits_{scenario.split('_')[0]}.md", lines)


if __name__ == "__main__":
    main()
