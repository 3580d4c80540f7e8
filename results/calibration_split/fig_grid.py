"""rule.md's grids as heatmaps: each candidate sampling's mean 5-s ES on the calibration split (colour,
and the figure in mm), with its D beneath; the file's own cell framed. Reads the scores summary.py reads;
writes fig_grid.png beside this file (both scenarios).

    .venv/bin/python results/calibration_split/fig_grid.py
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from summary import FILE, HERE, five_s, five_s_mean

GRIDS = {  # scenario: (row label, rows, column label, columns, candidate name)
    "actuation_disturbance": ("source correlation", ["0", "0.3", "0.5"], "source scale", ["0.8", "0.9", "1", "1.1", "1.2"],
                              lambda r, c: f"s{c}_rho{r}"),
    "friction_variation": ("member weights", ["331", "221", "111", "231"], "source scale", ["0.9", "1", "1.1"],
                           lambda r, c: f"w{r}_s{c}"),
}


def main() -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [5, 3.4]})
    for ax, (sc, (row_label, rows, col_label, cols, name)) in zip(axes, GRIDS.items()):
        cells = [[five_s_mean(five_s(sc, name(r, c), "calibration")) for c in cols] for r in rows]
        es = np.array([[cell["es_mm"] for cell in line] for line in cells])
        image = ax.imshow(es, cmap="viridis_r", aspect="auto")
        for i, r in enumerate(rows):
            for j, c in enumerate(cols):
                ax.text(j, i, f"{es[i, j]:.2f}\nD {cells[i][j]['spread_ratio']:.2f}", ha="center", va="center",
                        fontsize=8, color="white" if es[i, j] > es.mean() else "black")
                if name(r, c) == FILE[sc]:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="red", linewidth=2))
        ax.set_xticks(range(len(cols)), cols)
        ax.set_yticks(range(len(rows)), [",".join(r) if sc == "friction_variation" else r for r in rows])
        ax.set_xlabel(col_label)
        ax.set_ylabel(row_label)
        floor = cells[0][0]["floor_es_mm"]
        ax.set_title(f"{sc}: 5-s ES (mm), floor {floor:.2f}", fontsize=10)
        fig.colorbar(image, ax=ax, fraction=0.05)
    fig.suptitle("Online files' sampling on the calibration split (256 executions, evaluation seeds 0-5; red: the file)",
                 fontsize=10)
    fig.tight_layout()
    out = HERE / "fig_grid.png"
    fig.savefig(out, dpi=120)
    print(out)


if __name__ == "__main__":
    main()
