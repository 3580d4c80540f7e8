"""projection_limits_rule.md's decision table for a shipped online file: the file (nominal limits) and its
copy with the data limits, the execution-weighted 5-s ES over dev and the third split (selection_es.py),
mean over evaluation seeds 0-2; and, where projection_limits_online.sh SPLITS=heldout has scored it,
the held-out split over evaluation seeds 0-5 (5-s ES, its ratio to the floor, D, S90).

    .venv/bin/python results/heldout_seeds_flow_online/projection_limits_online.py friction_variation
"""
from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

from selection_es import selection_scores

HERE = Path(__file__).resolve().parent
OUT = HERE / "projection_limits"


def main() -> None:
    sc, tag = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "")  # tag "_fp32": the float32 held-out report
    lines = [f"# The shipped online file for {sc}: nominal against data projection limits (projection_limits_rule.md)", "",
             "Selection splits (dev and the third split, execution-weighted), K = 64, mean history, Euler 2, the "
             "file's sampling; mean over evaluation seeds 0-2 (each seed's figure in brackets).", "",
             "| limits | 5-s ES, selection splits | dev | third split | dev D | third-split D |", "|---|---|---:|---:|---:|---:|"]
    for limits in ("nominal", "data"):
        rows = [selection_scores(OUT / f"{sc}_{limits}_eval{k}") for k in range(3)]
        m = {key: statistics.fmean(r[key] for r in rows) for key in rows[0]}
        each = ", ".join(f"{r['es']:.2f}" for r in rows)
        lines.append(f"| {limits} | {m['es']:.2f} ({each}) | {m['dev_es']:.2f} | "
                     f"{m['select_es']:.2f} | {m['dev_d']:.2f} | {m['select_d']:.2f} |")
    held = {limits: [OUT / f"{sc}_{limits}_eval{k}_heldout_euler2{tag}" / "metrics.json" for k in range(6)]
            for limits in ("nominal", "data")}
    if all(p.is_file() for paths in held.values() for p in paths):
        precision = "float32" if tag else "bf16 where the host has it"
        lines += ["", f"Held-out (generator seed 7919), evaluation seeds 0-5, {precision}, reported after the decision:", "",
                  "| limits | 5-s ES | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|"]
        for limits, paths in held.items():
            five = [json.loads(p.read_text())["mean"]["5s"] for p in paths]
            mean = lambda key: statistics.fmean(f[key] for f in five)  # noqa: E731
            lines.append(f"| {limits} | {mean('es_mm'):.2f} | {mean('es_mm') / mean('floor_es_mm'):.3f} | "
                         f"{mean('spread_ratio'):.2f} | {mean('s90_pct'):.1f} % |")
    text = "\n".join(lines)
    (HERE / f"projection_limits_online_{sc}{tag}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
