"""projection_limits_rule.md's tables: each model type's three-seed mean 5-s ES (+/- sd over the
training seeds, D, the 1-s ES) with the nominal and the data limits, side by side, per split; the
held-out split averaged over evaluation seeds 0-2, the third split (select) at evaluation seed 0,
where scored. Reads the solver_scores.sh folders (scored.py) of <model> and <model>_datalimits at
the model's chosen sampling. With two variant names after the scenario, those two side by side
instead: "trained" is trained_data_limits_rule.md's models (<model>_trained_data_limits), "reach"
reach_trained_data_limits_rule.md's, "jitter" history_jitter_rule.md's (trained with jittered
histories, the data limits given after training), "data" the limits given after training, "nominal"
the nominal limits.

    .venv/bin/python results/heldout_paper_size/projection_limits_summary.py actuation_disturbance
    .venv/bin/python results/heldout_paper_size/projection_limits_summary.py actuation_disturbance data trained
    .venv/bin/python results/heldout_paper_size/projection_limits_summary.py actuation_disturbance data jitter
"""
from __future__ import annotations

import json
import statistics
import sys

from scored import CHOSEN_RHO, CHOSEN_SCALE, NAMES, folder, write_summary

SEEDS = (0, 1, 2)
# variant: (checkpoint name suffix, the rule that decides it)
VARIANTS = {"nominal": ("", "projection_limits_rule.md"), "data": ("_datalimits", "projection_limits_rule.md"),
            "trained": ("_trained_data_limits", "trained_data_limits_rule.md"),
            "reach": ("_reach_trained_data_limits", "reach_trained_data_limits_rule.md"),
            "jitter": ("_history_jitter_datalimits", "history_jitter_rule.md")}


def figures(model: str, variant: str, scenario: str, split: str, eval_seeds: tuple[int, ...]) -> dict | None:
    """Three-seed mean (and sd) of the 5-s ES, D and the 1-s ES of ``model``'s ``variant``, each seed's
    figure first averaged over ``eval_seeds``, at the sampling chosen for ``model``; None where a folder
    is missing."""
    rho, scale = CHOSEN_RHO[scenario][model], CHOSEN_SCALE.get(scenario, {}).get(model, "")
    model += VARIANTS[variant][0]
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
    scenario, (first, second) = sys.argv[1], (sys.argv[2:4] if len(sys.argv) > 2 else ("nominal", "data"))
    if first not in VARIANTS or second not in VARIANTS:
        sys.exit(f"variants are {', '.join(VARIANTS)}; got {first}, {second}")
    default = (first, second) == ("nominal", "data")
    lines = [f"# Projection limits, {scenario}: {first} against {second} ({VARIANTS[second][1]})", "",
             "Three-seed mean 5-s ES (mm) +/- sd over training seeds (each seed's figure), D, and the 1-s ES; "
             "K = 64, mean history, 40 steps, each model at its chosen sampling. Held-out: evaluation seeds 0-2; "
             "the third split (select): seed 0.", "",
             f"| model | split | {first}: 5-s ES | D | 1-s ES | {second}: 5-s ES | D | 1-s ES |", "|---|---|---|---:|---:|---|---:|---:|"]
    for model, name in NAMES.items():
        for split, evals in (("dev", (0,)), ("test", (0,)), ("heldout", (0, 1, 2)), ("select", (0,))):
            a, b = (figures(model, v, scenario, split, evals) for v in (first, second))
            if a is None or b is None:
                continue
            cell = lambda f: (f"{f['es']:.2f} +/- {f['sd']:.2f} ({', '.join(f'{x:.2f}' for x in f['seeds'])}) | "  # noqa: E731
                              f"{f['d']:.2f} | {f['es1']:.2f}")
            lines.append(f"| {name} | {split} | {cell(a)} | {cell(b)} |")
    stem = "projection_limits" if default else f"projection_limits_{first}_{second}"
    write_summary(f"{stem}_{scenario.split('_')[0]}.md", lines)


if __name__ == "__main__":
    main()
