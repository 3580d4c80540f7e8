"""source_scale_online_rule.md's decision table for a shipped online file: the execution-weighted 5-s
ES over dev and the third split (selection_es.py) at each source scale, mean over evaluation seeds
0-2; and, for the scales source_scale_online.sh SPLITS=heldout has scored, the held-out split over
evaluation seeds 0-5 beside s = 1 (5-s ES, its ratio to the floor, D, S90); a second argument
_fp32 reads the float32 report (FP32=1).

    .venv/bin/python results/heldout_seeds_flow_online/source_scale_online.py friction_variation
"""
from __future__ import annotations

import sys
from pathlib import Path

from selection_es import heldout_mean, seed_mean

HERE = Path(__file__).resolve().parent
OUT = HERE / "source_scale"
SCALES = ("0.8", "0.9", "1", "1.1", "1.2", "1.3")
# s = 1 is the shipped file, scored by projection_limits_online.sh (the friction file projects onto
# the nominal limits, the actuation file onto the data limits).
SHIPPED = {"friction_variation": "nominal", "actuation_disturbance": "data"}


def stem(sc: str, scale: str, k: int) -> Path:
    if scale == "1":
        return HERE / "projection_limits" / f"{sc}_{SHIPPED[sc]}_eval{k}"
    return OUT / f"{sc}_scale{scale}_eval{k}"


def main() -> None:
    sc, tag = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "")  # tag "_fp32": the float32 held-out report
    lines = [f"# The shipped online file for {sc} at other source scales (source_scale_online_rule.md)", "",
             "Selection splits (dev and the third split, execution-weighted), K = 64, mean history, Euler 2, the "
             "file's sampling but for the source scale s; mean over evaluation seeds 0-2 (each seed's figure in brackets).", "",
             "| s | 5-s ES, selection splits | dev | third split | dev D | third-split D | dev S90 | third-split S90 |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    for scale in SCALES:
        m, each = seed_mean([stem(sc, scale, k) for k in range(3)])
        lines.append(f"| {scale} | {m['es']:.2f} ({', '.join(f'{e:.2f}' for e in each)}) | {m['dev_es']:.2f} | "
                     f"{m['select_es']:.2f} | {m['dev_d']:.2f} | {m['select_d']:.2f} | {m['dev_s90']:.1f} % | "
                     f"{m['select_s90']:.1f} % |")
    held = {scale: heldout_mean([Path(f"{stem(sc, scale, k)}_heldout_euler2{tag}") / "metrics.json" for k in range(6)])
            for scale in SCALES}
    if any(h for scale, h in held.items() if scale != "1"):
        precision = "float32" if tag else "bf16 where the host has it"
        lines += ["", f"Held-out (generator seed 7919), evaluation seeds 0-5, {precision}, reported after the decision:", "", "| s | 5-s ES | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|"]
        lines += [f"| {scale} | {h['es_mm']:.2f} | {h['ratio']:.3f} | {h['spread_ratio']:.2f} | {h['s90_pct']:.1f} % |"
                  for scale, h in held.items() if h]
    text = "\n".join(lines)
    (HERE / f"source_scale_online_{sc}{tag}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
