"""projection_limits_rule.md's decision table for a shipped online file: the file (nominal limits) and its
copy with the data limits, the execution-weighted 5-s ES over dev and the third split (selection_es.py),
mean over evaluation seeds 0-2; and, where projection_limits_online.sh SPLITS=heldout has scored it,
the held-out split over evaluation seeds 0-5 (5-s ES, its ratio to the floor, D, S90).

    .venv/bin/python results/heldout_seeds_flow_online/projection_limits_online.py friction_variation
"""
from __future__ import annotations

import sys
from pathlib import Path

from selection_es import heldout_mean, seed_mean

HERE = Path(__file__).resolve().parent
OUT = HERE / "projection_limits"


def main() -> None:
    sc, tag = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "")  # tag "_fp32": the float32 held-out report
    lines = [f"# The shipped online file for {sc}: nominal against data projection limits (projection_limits_rule.md)", "",
             "Selection splits (dev and the third split, execution-weighted), K = 64, mean history, Euler 2, the "
             "file's sampling; mean over evaluation seeds 0-2 (each seed's figure in brackets).", "",
             "| limits | 5-s ES, selection splits | dev | third split | dev D | third-split D |", "|---|---|---:|---:|---:|---:|"]
    for limits in ("nominal", "data"):
        m, each = seed_mean([OUT / f"{sc}_{limits}_eval{k}" for k in range(3)])
        lines.append(f"| {limits} | {m['es']:.2f} ({', '.join(f'{e:.2f}' for e in each)}) | {m['dev_es']:.2f} | "
                     f"{m['select_es']:.2f} | {m['dev_d']:.2f} | {m['select_d']:.2f} |")
    held = {limits: heldout_mean([OUT / f"{sc}_{limits}_eval{k}_heldout_euler2{tag}" / "metrics.json" for k in range(6)])
            for limits in ("nominal", "data")}
    if all(held.values()):
        precision = "float32" if tag else "bf16 where the host has it"
        lines += ["", f"Held-out (generator seed 7919), evaluation seeds 0-5, {precision}, reported after the decision:", "",
                  "| limits | 5-s ES | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|"]
        for limits, h in held.items():
            lines.append(f"| {limits} | {h['es_mm']:.2f} | {h['ratio']:.3f} | {h['spread_ratio']:.2f} | {h['s90_pct']:.1f} % |")
    text = "\n".join(lines)
    (HERE / f"projection_limits_online_{sc}{tag}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
