"""The selection score of ensembles.sh (RANK=splits) and member_subsets.sh: a checkpoint's 5-s ES
of the test protocol on dev and on the third selection split together, weighted by execution.

Reads `<stem>_dev_euler2/metrics.json` and `<stem>_select_euler2/metrics.json` (written by
`score_selection` in results/trained.sh)."""
from __future__ import annotations

import json
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

SPLITS = ("dev", "select")


def selection_scores(stem: str | Path) -> dict:
    """{'es': together, 'dev_es', 'select_es', 'dev_d', 'select_d', 'dev_s90', 'select_s90'} of one scored checkpoint; exits
    with a message naming the missing folder."""
    scores = {}
    for split in SPLITS:
        path = Path(f"{stem}_{split}_euler2") / "metrics.json"
        if not path.is_file():
            sys.exit(f"{path} missing: score it first (score_selection in results/trained.sh)")
        scores[split] = json.loads(path.read_text())
    n = {split: sum(c["n_repeats"] for c in m["commands"].values()) for split, m in scores.items()}
    out = {f"{split}_es": m["mean"]["5s"]["es_mm"] for split, m in scores.items()}
    out.update({f"{split}_d": m["mean"]["5s"]["spread_ratio"] for split, m in scores.items()})
    out.update({f"{split}_s90": m["mean"]["5s"]["s90_pct"] for split, m in scores.items()})
    out["es"] = sum(n[split] * out[f"{split}_es"] for split in SPLITS) / sum(n.values())
    return out


def seed_mean(stems: list[str | Path]) -> tuple[dict, list[float]]:
    """The selection scores of one setting over evaluation seeds: their means and each seed's 'es'."""
    rows = [selection_scores(stem) for stem in stems]
    return {key: statistics.fmean(r[key] for r in rows) for key in rows[0]}, [r["es"] for r in rows]


def heldout_mean(paths: list[Path]) -> dict | None:
    """Mean 5-s figures ('es_mm', 'ratio', 'spread_ratio', 's90_pct') of metrics.json files over
    evaluation seeds; None while any is missing."""
    if not all(p.is_file() for p in paths):
        return None
    return five_s_mean([json.loads(p.read_text())["mean"]["5s"] for p in paths])


def five_s_mean(five: list[dict]) -> dict:
    """The mean of metrics.json 5-s cells over evaluation seeds ('es_mm', 'floor_es_mm', 'spread_ratio',
    's90_pct') and 'ratio', the mean ES over the mean floor."""
    out = {key: statistics.fmean(f[key] for f in five) for key in ("es_mm", "floor_es_mm", "spread_ratio", "s90_pct")}
    out["ratio"] = out["es_mm"] / out["floor_es_mm"]
    return out


def variant_table(title: str, label: str, stems: dict[str, Callable[[int], Path]], sampling: str, tag: str = "") -> str:
    """The decision table of a sampling-variant rule (projection_limits_online.py, source_scale_online.py):
    each variant's selection scores over evaluation seeds 0-2, then, for the variants whose held-out
    report exists (`<stem>_heldout_euler2<tag>`, seeds 0-5; score_variants SPLITS=heldout), the
    held-out 5-s ES, its ratio to the floor, D and S90. stems maps a variant to its stem at seed k;
    tag "_fp32" reads the float32 held-out report."""
    lines = [title, "",
             "Selection splits (dev and the third split, execution-weighted), K = 64, mean history, Euler 2, "
             f"{sampling}; mean over evaluation seeds 0-2 (each seed's figure in brackets).", "",
             f"| {label} | 5-s ES, selection splits | dev | third split | dev D | third-split D | dev S90 | third-split S90 |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for name, stem in stems.items():
        m, each = seed_mean([stem(k) for k in range(3)])
        lines.append(f"| {name} | {m['es']:.2f} ({', '.join(f'{e:.2f}' for e in each)}) | {m['dev_es']:.2f} | "
                     f"{m['select_es']:.2f} | {m['dev_d']:.2f} | {m['select_d']:.2f} | {m['dev_s90']:.1f} % | "
                     f"{m['select_s90']:.1f} % |")
    held = {name: heldout_mean([Path(f"{stem(k)}_heldout_euler2{tag}") / "metrics.json" for k in range(6)])
            for name, stem in stems.items()}
    if any(held.values()):
        precision = "float32" if tag else "bf16 where the host has it"
        lines += ["", f"Held-out (generator seed 7919), evaluation seeds 0-5, {precision}, reported after the decision:", "",
                  f"| {label} | 5-s ES | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|"]
        lines += [f"| {name} | {h['es_mm']:.2f} | {h['ratio']:.3f} | {h['spread_ratio']:.2f} | {h['s90_pct']:.1f} % |"
                  for name, h in held.items() if h]
    return "\n".join(lines)
