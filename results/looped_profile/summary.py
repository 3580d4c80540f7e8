"""The looped-profile trial's table (rule.md): per checkpoint label, split and rollout start, the mean over
evaluation seeds of the 5-s ES, the split's floor, their ratio, D and S90, from the metrics.json of
scores.sh's folders (<label>_<split>_start<index>_eval<seed>/). Writes summary.md beside them.

    .venv/bin/python results/looped_profile/summary.py [SCENARIO]   (friction_variation: this folder;
        another: its subfolder, as SCENARIO=... scores.sh writes it)
"""
from __future__ import annotations

import json
import re
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FOLDER = re.compile(r"(?P<label>.+?)_(?P<split>looped_dev|looped_heldout|select)"
                    r"_start(?P<start>\d+)_eval(?P<seed>\d+)$")
SPLITS = {"looped_dev": "looped dev (16)", "select": "third split (32)", "looped_heldout": "held-out looped (32)"}


def main(scenario: str = "friction_variation") -> None:
    folder = HERE if scenario == "friction_variation" else HERE / scenario
    cells: dict[tuple[str, str, int], list[dict]] = defaultdict(list)
    for metrics in sorted(folder.glob("*/metrics.json")):
        match = FOLDER.match(metrics.parent.name)
        if match is None:
            continue
        five = json.loads(metrics.read_text())["mean"]["5s"]
        cells[(match["split"], int(match["start"]), match["label"])].append(five | {"seed": int(match["seed"])})
    if not cells:
        raise SystemExit(f"no scores in {folder} (run scores.sh first)")
    lines = [f"# {scenario}: the online file against its recipe trained on looped executions (summary.py)", "",
             "5-s figures, mean over the evaluation seeds (test protocol, K = 64, Euler 2 at each file's own "
             "sampling). Rollout start 30 = 0.5 s (the paper's window, first run), 210 = 3.5 s (the restart 2.5 s "
             "into the horizon), 390 = 6.5 s (the restart in the history, the horizon the second run).", "",
             "| split | start | checkpoint | evaluation seeds | 5-s ES (mm) | floor (mm) | ES / floor | D | S90 |",
             "|---|---:|---|---|---:|---:|---:|---:|---:|"]
    order = list(SPLITS)
    for (split, start, label), rows in sorted(cells.items(), key=lambda kv: (order.index(kv[0][0]), *kv[0][1:])):
        mean = {k: float(np.mean([r[k] for r in rows])) for k in ("es_mm", "floor_es_mm", "spread_ratio", "s90_pct")}
        seeds = ",".join(str(s) for s in sorted(r["seed"] for r in rows))
        lines.append(f"| {SPLITS[split]} | {start} | {label} | {seeds} | {mean['es_mm']:.2f} | "
                     f"{mean['floor_es_mm']:.2f} | {mean['es_mm'] / mean['floor_es_mm']:.2f} | "
                     f"{mean['spread_ratio']:.2f} | {mean['s90_pct']:.1f} % |")
    lines += ["", "Looped dev, the mean of the three starts' figures (what source_scale_rule.md decides by):", "",
              "| checkpoint | evaluation seeds | 5-s ES (mm) | D | S90 |",
              "|---|---|---:|---:|---:|"]
    for label in sorted({label for (split, _, label) in cells if split == "looped_dev"}):
        rows = [cells.get(("looped_dev", start, label), []) for start in (30, 210, 390)]
        if not all(rows):
            continue
        mean = {k: float(np.mean([np.mean([r[k] for r in cell]) for cell in rows]))
                for k in ("es_mm", "spread_ratio", "s90_pct")}
        seeds = ",".join(str(s) for s in sorted(r["seed"] for r in rows[0]))
        lines.append(f"| {label} | {seeds} | {mean['es_mm']:.2f} | {mean['spread_ratio']:.2f} | "
                     f"{mean['s90_pct']:.1f} % |")
    (folder / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(*sys.argv[1:2])
