"""Where solver_scores.sh caches one paper-size score, and its 5-s figures: one naming for the
script's tables and for the figure and summaries read from them (plot_correlation.py,
correlation_eval_seeds.py, ensemble_summary.py), and where the summaries and figures are written.
The script's bash half writes the same names (its ``one``). Also the trials' models and the source
correlation correlation_rule.md chose for each, which the summaries and ensembles.sh read from here, and
the source scale source_scale_rule.md chose."""
from __future__ import annotations

import json
from pathlib import Path

SOLVER_DIR = Path(__file__).resolve().parent / "solver"
# The three learned paper-size models of the correlated-source and ensemble trials, and their names in tables.
NAMES = {"flow_ema_from_reference_select64": "Flow", "diffusion_v_ema_from_reference": "diffusion",
         "cvae_from_reference": "CVAE"}
# correlation_rule.md's dev choice of each model's source correlation, per scenario ("" = independent draws).
CHOSEN_RHO = {"friction_variation": dict(zip(NAMES, ("0.5", "0.65", "0.8"))),
              "actuation_disturbance": dict(zip(NAMES, ("", "", "0.5")))}
# source_scale_rule.md's dev choice of each model's source scale on actuation (each at its CHOSEN_RHO).
CHOSEN_SCALE = {"actuation_disturbance": dict(zip(NAMES, ("1.1", "1.2", "1.1")))}


def folder(model: str, seed: int, scenario: str, split: str, solver: str = "euler", steps: int | str = 40,
           rho: str = "", eval_seed: int = 0, scale: str = "") -> Path:
    """solver/<model>_s<seed>_<scenario>_<split>_<steps<S> | midpoint<S>>[_rho<r>][_scale<s>][_eval<k>];
    ``rho`` and ``scale`` as written in SETTINGS ("": independent draws, the trained source scale 1)."""
    name = f"{model}_s{seed}_{scenario}_{split}_{solver.replace('euler', 'steps')}{steps}"
    return SOLVER_DIR / (name + (f"_rho{rho}" if rho else "") + (f"_scale{scale}" if scale else "")
                         + (f"_eval{eval_seed}" if eval_seed else ""))


def five_second(*args, **kwargs) -> dict:
    """The mean-over-commands 5-s metrics of ``folder(*args, **kwargs)``'s metrics.json."""
    return json.loads((folder(*args, **kwargs) / "metrics.json").read_text())["mean"]["5s"]


def write_summary(name: str, lines: list[str]) -> None:
    """Write this folder's ``name`` (a summary table) from ``lines``, and print it."""
    text = "\n".join(lines)
    (SOLVER_DIR.parent / name).write_text(text + "\n")
    print(text)


def save_figure(fig, name: str) -> None:
    """Save a matplotlib figure as this folder's ``name`` (PNG, 110 dpi), and print where."""
    fig.tight_layout()
    out = SOLVER_DIR.parent / name
    fig.savefig(out, dpi=110)
    print(out)
