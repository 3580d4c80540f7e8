"""Figure of correlation_rule.md: the dev 5-s ES and D of the paper-size Flow, diffusion and CVAE
against the source correlation rho (mean +/- sd over training seeds 0-2), from the scores that
solver_scores.sh cached in solver/.

    .venv/bin/python results/heldout_paper_size/plot_correlation.py
"""
from __future__ import annotations

import statistics

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from scored import NAMES, five_second, save_figure  # noqa: E402

SCENARIOS = ("friction_variation", "actuation_disturbance")
RHOS = ("-0.5", "-0.3", "", "0.3", "0.5", "0.65", "0.8")  # "": independent draws


def seed_scores(model: str, scenario: str, rho: str, key: str) -> list[float]:
    return [five_second(model, s, scenario, "dev", rho=rho)[key] for s in range(3)]


def main() -> None:
    x = [float(r or 0) for r in RHOS]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for col, scenario in enumerate(SCENARIOS):
        for row, (key, label) in enumerate((("es_mm", "dev 5-s ES (mm)"), ("spread_ratio", "dev D"))):
            ax = axes[row, col]
            for model, name in NAMES.items():
                runs = [seed_scores(model, scenario, r, key) for r in RHOS]
                mean = [statistics.mean(v) for v in runs]
                sd = [statistics.stdev(v) for v in runs]
                line = ax.errorbar(x, mean, yerr=sd, marker="o", capsize=3, label=name)
                if key == "es_mm":
                    best = min(range(len(x)), key=mean.__getitem__)
                    ax.plot(x[best], mean[best], "*", ms=16, color=line[0].get_color())
            if key == "spread_ratio":
                ax.axhspan(0.9, 1.1, color="0.9", zorder=0, label="D in [0.9, 1.1]")
                ax.set_xlabel("source correlation rho (lag one transition, 1/60 s)")
            ax.set_ylabel(label)
            ax.set_title(scenario if row == 0 else "")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(title="star: the rule's choice")
    axes[1, 0].legend()
    fig.suptitle("Paper-size models, dev split, K = 64, 40 steps, evaluation seed 0; "
                 "mean +/- sd over training seeds 0-2")
    save_figure(fig, "fig_correlation_dev.png")


if __name__ == "__main__":
    main()
