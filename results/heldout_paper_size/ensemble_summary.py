"""ensemble_rule.md's decision and report, from the scores ensembles.sh cached in solver/: each model
type's nine single models (training seeds 0-8) against its three seed ensembles (seeds {0,1,2},
{3,4,5}, {6,7,8}) on one scenario. Dev decides (evaluation seed 0); the held-out split (over
evaluation seeds 0-2) and the own test split are reported once they are scored. Writes
ensemble_<actuation|friction>.md.

    .venv/bin/python results/heldout_paper_size/ensemble_summary.py [actuation_disturbance | friction_variation]
"""
from __future__ import annotations

import statistics
import sys

from scored import CHOSEN_RHO, NAMES, five_second, folder, write_summary

SINGLES, GROUPS, EVAL_SEEDS = range(9), range(3), (0, 1, 2)


def scores(model: str, seeds: range, scenario: str, split: str, rho: str, eval_seeds: tuple[int, ...]) -> dict | None:
    """Per seed, its 5-s metrics averaged over ``eval_seeds``; None while any is not scored yet."""
    if not all((folder(model, s, scenario, split, rho=rho, eval_seed=e) / "metrics.json").is_file()
               for s in seeds for e in eval_seeds):
        return None
    runs = {s: [five_second(model, s, scenario, split, rho=rho, eval_seed=e) for e in eval_seeds] for s in seeds}
    return {s: {k: statistics.mean(r[k] for r in rs) for k in ("es_mm", "spread_ratio", "s90_pct", "floor_es_mm")}
            for s, rs in runs.items()}


def cell(per_seed: dict) -> str:
    es = [m["es_mm"] for m in per_seed.values()]
    floor = next(iter(per_seed.values()))["floor_es_mm"]
    return (f"{statistics.mean(es):.2f} +/- {statistics.stdev(es):.2f} ({statistics.mean(es) / floor:.2f}x) | "
            f"{statistics.mean(m['spread_ratio'] for m in per_seed.values()):.2f} / "
            f"{statistics.mean(m['s90_pct'] for m in per_seed.values()):.1f} %")


def mean_es(per_seed: dict) -> float:
    return statistics.mean(m["es_mm"] for m in per_seed.values())


def main(scenario: str) -> None:
    if scenario not in CHOSEN_RHO:
        raise SystemExit(f"ensemble_summary.py: unknown scenario {scenario!r} (one of {', '.join(CHOSEN_RHO)})")
    rho_of = CHOSEN_RHO[scenario]  # each model at its source correlation for the scenario
    rhos = "; ".join(f"{NAMES[model]} at source correlation {rho}" for model, rho in rho_of.items() if rho)
    lines = [f"# Seed ensembles of the paper-size models, {scenario} (ensemble_rule.md)", "",
             f"5-s ES (mm), the test protocol (K = 64, mean history, 40 steps; the {rhos}): "
             "mean +/- sd over the nine single models (training seeds 0-8) or over the three seed ensembles "
             "({0,1,2}, {3,4,5}, {6,7,8}), the ratio to the split's floor, then D / S90 (means). Written by "
             "ensemble_summary.py from solver/.", "",
             "## Dev, evaluation seed 0 (the decision)", "",
             "| model | single models | D / S90 | ensembles | D / S90 | takes the ensemble |",
             "|---|---:|---:|---:|---:|---|"]
    chosen = {}
    for model, rho in rho_of.items():
        name = NAMES[model]
        single, ens = (scores(model, SINGLES, scenario, "dev", rho, (0,)),
                       scores(f"{model}_x3", GROUPS, scenario, "dev", rho, (0,)))
        if single is None or ens is None:
            lines.append(f"| {name} | (not scored yet) | | | | |")
            continue
        chosen[model] = mean_es(ens) < mean_es(single)
        lines.append(f"| {name} | {cell(single)} | {cell(ens)} | {'yes' if chosen[model] else 'no'} |")
    for split, title, eval_seeds in (("heldout", "Held-out (generator seed 7919), evaluation seeds 0-2", EVAL_SEEDS),
                                     ("test", "Own test split, evaluation seed 0", (0,))):
        rows, as_chosen = [], {}
        for model, rho in rho_of.items():
            name = NAMES[model]
            single = scores(model, SINGLES, scenario, split, rho, eval_seeds)
            ens = scores(f"{model}_x3", GROUPS, scenario, split, rho, eval_seeds)
            if single is None or ens is None or model not in chosen:
                break
            as_chosen[name] = mean_es(ens if chosen[model] else single)
            rows.append(f"| {name} | {cell(single)} | {cell(ens)} | {as_chosen[name]:.2f} |")
        else:
            lowest = min(as_chosen, key=as_chosen.get)
            lines += ["", f"## {title} (reported after the decision)", "",
                      "Each cell: per seed (or ensemble), its mean over the evaluation seeds; then mean +/- sd over "
                      "seeds (or ensembles).", "",
                      "| model | single models | D / S90 | ensembles | D / S90 | as dev chose |",
                      "|---|---:|---:|---:|---:|---:|", *rows, "",
                      f"Lowest as chosen: {lowest} ({as_chosen[lowest]:.2f} mm)."]
    write_summary(f"ensemble_{scenario.split('_')[0]}.md", lines)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "actuation_disturbance")
