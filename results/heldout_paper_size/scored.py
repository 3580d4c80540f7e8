"""Where solver_scores.sh caches one paper-size score, and its 5-s figures: one naming for the
script's tables and for the figure and summaries read from them (plot_correlation.py,
correlation_eval_seeds.py). The script's bash half writes the same names (its ``one``)."""
from __future__ import annotations

import json
from pathlib import Path

SOLVER_DIR = Path(__file__).resolve().parent / "solver"


def folder(model: str, seed: int, scenario: str, split: str, solver: str = "euler", steps: int | str = 40,
           rho: str = "", eval_seed: int = 0) -> Path:
    """solver/<model>_s<seed>_<scenario>_<split>_<steps<S> | midpoint<S>>[_rho<r>][_eval<k>];
    ``rho`` as written in SETTINGS ("" = independent draws)."""
    name = f"{model}_s{seed}_{scenario}_{split}_{solver.replace('euler', 'steps')}{steps}"
    return SOLVER_DIR / (name + (f"_rho{rho}" if rho else "") + (f"_eval{eval_seed}" if eval_seed else ""))


def five_second(*args, **kwargs) -> dict:
    """The mean-over-commands 5-s metrics of ``folder(*args, **kwargs)``'s metrics.json."""
    return json.loads((folder(*args, **kwargs) / "metrics.json").read_text())["mean"]["5s"]
