"""Figures of correlation_rule.md and source_scale_rule.md: the dev 5-s ES and D of the paper-size
Flow, diffusion and CVAE against the swept sampling choice (mean +/- sd over training seeds 0-2),
from the scores that solver_scores.sh cached in solver/: the source correlation rho (both
scenarios, fig_correlation_dev.png) and the source scale s (actuation, each model at its chosen rho,
fig_source_scale_dev.png).

    .venv/bin/python results/heldout_paper_size/plot_correlation.py
"""
from __future__ import annotations

import statistics
from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scored import CHOSEN_RHO, NAMES, five_second, save_figure  # noqa: E402

RHOS = ("-0.5", "-0.3", "", "0.3", "0.5", "0.65", "0.8")  # "": independent draws
SCALES = ("0.9", "1.0", "1.1", "1.2", "1.3")


def sweep_figure(scenarios: tuple[str, ...], values: tuple[str, ...], folder: Callable[[str, str, str], dict],
                 xlabel: str, out: str) -> None:
    """One column per scenario, ES above D; ``folder(model, scenario, value)``: scored.folder's
    keyword arguments for that point of the sweep."""
    x = [float(v or 0) for v in values]
    fig, axes = plt.subplots(2, len(scenarios), figsize=(max(6.5, 5 * len(scenarios)), 7), sharex=True, squeeze=False)
    for col, scenario in enumerate(scenarios):
        for row, (key, label) in enumerate((("es_mm", "dev 5-s ES (mm)"), ("spread_ratio", "dev D"))):
            ax = axes[row, col]
            for model, name in NAMES.items():
                runs = [[five_second(model, s, scenario, "dev", **folder(model, scenario, v))[key] for s in range(3)]
                        for v in values]
                mean = [statistics.mean(v) for v in runs]
                sd = [statistics.stdev(v) for v in runs]
                line = ax.errorbar(x, mean, yerr=sd, marker="o", capsize=3, label=name)
                if key == "es_mm":
                    best = min(range(len(x)), key=mean.__getitem__)
                    ax.plot(x[best], mean[best], "*", ms=16, color=line[0].get_color())
            if key == "spread_ratio":
                ax.axhspan(0.9, 1.1, color="0.9", zorder=0, label="D in [0.9, 1.1]")
                ax.set_xlabel(xlabel)
            ax.set_ylabel(label)
            ax.set_title(scenario if row == 0 else "")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(title="star: the rule's choice")
    axes[1, 0].legend()
    fig.suptitle("Paper-size models, dev split, K = 64, 40 steps, evaluation seed 0;"
                 + ("\n" if len(scenarios) == 1 else " ") + "mean +/- sd over training seeds 0-2",
                 fontsize=11 if len(scenarios) == 1 else 12)
    save_figure(fig, out)


def main() -> None:
    sweep_figure(("friction_variation", "actuation_disturbance"), RHOS, lambda m, sc, v: {"rho": v},
                 "source correlation rho (lag one transition, 1/60 s)", "fig_correlation_dev.png")
    sweep_figure(("actuation_disturbance",), SCALES, lambda m, sc, v: {"rho": CHOSEN_RHO[sc][m], "scale": v},
                 "source scale s (each model at its chosen rho)", "fig_source_scale_dev.png")


if __name__ == "__main__":
    main()
