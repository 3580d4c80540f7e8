"""rule.md's decision table: each candidate sampling of a shipped online file on the calibration split
(mean 5-s ES over evaluation seeds 0-5, ratio to the split's floor, D, S90), its paired difference
from the file's own sampling with twice its standard error, the decision, and the confirmation and
held-out splits' figures where scored (calibration.sh). Writes <scenario>.md beside this file.

    .venv/bin/python results/calibration_split/summary.py actuation_disturbance
"""
from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "heldout_seeds_flow_online"))
from selection_es import five_s_mean  # noqa: E402  (the mean 5-s figures over evaluation seeds)

SEEDS = range(6)
FILE = {"actuation_disturbance": "s0.8_rho0.3", "friction_variation": "w331_s1"}
SPLITS = {"calibration": "calibration split (seed 982451653)", "confirm": "confirmation split (seed 2038074743)",
          "heldout": "held-out split (seed 7919)"}


def five_s(sc: str, name: str, split: str) -> list[dict] | None:
    """The 5-s mean figures of one candidate on one split at each evaluation seed; None unless all six exist."""
    paths = [HERE / "scores" / f"{sc}_{name}_eval{k}_{split}" / "metrics.json" for k in SEEDS]
    if not all(p.is_file() for p in paths):
        return None
    return [json.loads(p.read_text())["mean"]["5s"] for p in paths]


def candidates(sc: str) -> list[str]:
    names = {p.name.removeprefix(f"{sc}_").rsplit("_eval", 1)[0] for p in (HERE / "scores").glob(f"{sc}_*_eval0_*")}
    return sorted(names)


def main() -> None:
    sc = sys.argv[1]
    own = FILE[sc]
    base = five_s(sc, own, "calibration")
    if base is None:
        sys.exit(f"the file's own sampling ({own}) is not scored on the calibration split: run calibration.sh {sc}")
    lines = [f"# {sc}: the online file's sampling on a large calibration split (rule.md)", "",
             "Test protocol (K = 64, mean history, Euler 2, bf16), mean over evaluation seeds 0-5. Difference: "
             f"the candidate's 5-s ES minus the file's own ({own}), paired by evaluation seed, with twice its "
             "standard error. Written by summary.py.", "",
             "| candidate | 5-s ES (mm) | ES / floor | D | S90 | difference (mm) | 2 SE |", "|---|---:|---:|---:|---:|---:|---:|"]
    ranked = []
    for name in candidates(sc):
        figures = five_s(sc, name, "calibration")
        if figures is None:
            continue
        diffs = [f["es_mm"] - b["es_mm"] for f, b in zip(figures, base)]
        se2 = 2 * statistics.stdev(diffs) / len(diffs) ** 0.5 if name != own else 0.0
        ranked.append((five_s_mean(figures), name, statistics.fmean(diffs), se2))
    ranked.sort(key=lambda r: r[0]["es_mm"])
    for m, name, diff, se2 in ranked:
        label = f"**{name}** (the file)" if name == own else name
        lines.append(f"| {label} | {m['es_mm']:.2f} | {m['ratio']:.3f} | {m['spread_ratio']:.2f} | {m['s90_pct']:.1f} % "
                     f"| {diff:+.2f} | {se2:.2f} |")
    best, name, diff, se2 = ranked[0]
    taken = name != own and -diff > se2
    lines += ["", f"Lowest: {name}. " + (f"Lower than the file's by {-diff:.2f} mm, more than 2 SE ({se2:.2f}): taken."
                                          if taken else "Not lower than the file's by more than 2 SE: the file stays.")]
    for split in ("confirm", "heldout"):
        rows = [(n, five_s(sc, n, split)) for n in candidates(sc)]
        rows = [(n, five_s_mean(f)) for n, f in rows if f is not None]
        if rows:
            lines += ["", f"{SPLITS[split]}, read after the decision:", "",
                      "| candidate | 5-s ES (mm) | ES / floor | D | S90 |", "|---|---:|---:|---:|---:|"]
            lines += [f"| {n} | {m['es_mm']:.2f} | {m['ratio']:.3f} | {m['spread_ratio']:.2f} | {m['s90_pct']:.1f} % |" for n, m in rows]
    text = "\n".join(lines)
    (HERE / f"{sc}.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
