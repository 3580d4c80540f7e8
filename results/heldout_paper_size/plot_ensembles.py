"""Figure of ensemble_rule.md: per scenario and test split, the 5-s ES of each paper-size model's nine
single models (training seeds 0-8) beside its three seed ensembles, against the split's floor, from
the scores that ensembles.sh cached in solver/ (ensemble_summary.py's tables, drawn).

    .venv/bin/python results/heldout_paper_size/plot_ensembles.py
"""
from __future__ import annotations

import statistics

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from ensemble_summary import EVAL_SEEDS, GROUPS, SINGLES, scores  # noqa: E402
from scored import CHOSEN_RHO, NAMES, save_figure  # noqa: E402

SPLITS = (("heldout", "held-out (seed 7919), mean over evaluation seeds 0-2", EVAL_SEEDS),
          ("test", "own test split, evaluation seed 0", (0,)))


def main() -> None:
    fig, axes = plt.subplots(len(SPLITS), len(CHOSEN_RHO), figsize=(11, 7.5))
    for col, (scenario, rho_of) in enumerate(CHOSEN_RHO.items()):
        for row, (split, title, eval_seeds) in enumerate(SPLITS):
            ax = axes[row, col]
            floor = None
            for x, (model, rho) in enumerate(rho_of.items()):
                single = scores(model, SINGLES, scenario, split, rho, eval_seeds)
                ens = scores(f"{model}_x3", GROUPS, scenario, split, rho, eval_seeds)
                if single is None or ens is None:
                    raise SystemExit(f"plot_ensembles.py: {model} on {scenario} {split} is not scored yet "
                                     "(run ensembles.sh with STAGE=report)")
                for dx, runs, color, label in ((-0.15, single, "0.55", "nine single models"),
                                               (0.15, ens, f"C{x}", "three seed ensembles")):
                    es = [m["es_mm"] for m in runs.values()]
                    ax.plot([x + dx] * len(es), es, "o", color=color, alpha=0.7, ms=5,
                            label=label if x == 0 else None)
                    ax.errorbar(x + dx, statistics.mean(es), yerr=statistics.stdev(es), fmt="_", ms=22,
                                color="k", capsize=4, zorder=3)
                floor = next(iter(single.values()))["floor_es_mm"]
            ax.axhline(floor, ls="--", color="k", lw=1, label=f"floor {floor:.2f} mm")
            ax.set_xticks(range(len(rho_of)),
                          [NAMES[m] + (f"\nrho {r}" if r else "\nindependent") for m, r in rho_of.items()])
            ax.set_ylabel("5-s ES (mm)")
            ax.set_title(f"{scenario}, {title}", fontsize=9)
            ax.grid(axis="y", alpha=0.3)
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("Paper-size models: single models against seed ensembles (K = 64, 40 steps, mean history); "
                 "bars: mean +/- sd", fontsize=10)
    save_figure(fig, "fig_ensembles.png")


if __name__ == "__main__":
    main()
