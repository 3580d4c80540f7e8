"""rule.md's decision tables from scores.sh's scores: step 1, the own-states seeds 0 and 2 against the friction
file's members 0 and 1 (seeds 0, 2) on the calibration split (mean 5-s ES over evaluation seeds 0-2, per
command too); step 2, the own-states bundle against the file (its scores in calibration_split/scores),
evaluation seeds 0-5, the paired difference with twice its standard error; then the report splits where
scored. Writes summary.md beside this file, or with a trial name (fit_recorded: rule_fit_recorded.md's
candidates own_fit_recorded_*) summary_<trial>.md.

    .venv/bin/python results/own_states/summary.py [fit_recorded]
"""
from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "heldout_seeds_flow_online"))
from selection_es import five_s_mean  # noqa: E402  (the mean 5-s figures over evaluation seeds)

FILE_SCORES = HERE.parent / "calibration_split" / "scores"
SPLITS = {"calibration": "calibration split (generator seed 982451653, 256 executions)",
          "confirm": "confirmation split (seed 2038074743, 32 executions)", "heldout": "held-out split (seed 7919, 32)"}


def metrics(name: str, split: str, seeds, folder: Path = HERE / "scores") -> list[dict] | None:
    """metrics.json of one candidate (in ``folder``; "file": the friction file's, calibration_split's) at each
    evaluation seed; None unless all exist."""
    paths = [(FILE_SCORES / f"friction_variation_w331_s1_eval{k}_{split}" if name == "file"
              else folder / f"{name}_eval{k}_{split}") / "metrics.json" for k in seeds]
    return [json.loads(p.read_text()) for p in paths] if all(p.is_file() for p in paths) else None


def row(label: str, runs: list[dict]) -> str:
    m = five_s_mean([r["mean"]["5s"] for r in runs])
    cmds = [five_s_mean([r["commands"][c]["metrics"]["5s"] for r in runs]) for c in ("curl", "curl_chirp")]
    per = " | ".join(f"{c['es_mm']:.2f} ({c['es_mm'] / c['floor_es_mm']:.3f}x, D {c['spread_ratio']:.2f})" for c in cmds)
    return f"| {label} | {m['es_mm']:.2f} | {m['ratio']:.3f} | {m['spread_ratio']:.2f} | {m['s90_pct']:.1f} % | {per} |"


HEADER = ["| model | 5-s ES (mm) | ES / floor | D | S90 | curl: ES (ratio, D) | curl_chirp: ES (ratio, D) |",
          "|---|---:|---:|---:|---:|---:|---:|"]


def main() -> None:
    trial = sys.argv[1] if len(sys.argv) > 1 else ""
    own = f"own_{trial}" if trial else "own"
    rule = f"rule_{trial}.md" if trial else "rule.md"
    lines = [f"# The own-states (DAgger) trial ({rule})", "",
             "Test protocol (K = 64, mean history, Euler 2, one thread), each model at its own sampling. Written by "
             "summary.py from scores.sh's scores.", "",
             "## Step 1: singles on the calibration split, evaluation seeds 0-2", ""] + HEADER
    pairs = {}
    for label, names in (("the file's members 0, 1 (seeds 0, 2)", ("file_member0", "file_member1")),
                         ("own-states seeds 0, 2", (f"{own}_s0", f"{own}_s2"))):
        runs = [metrics(n, "calibration", range(3)) for n in names]
        if any(r is None for r in runs):
            continue
        for n, r in zip(names, runs):
            lines.append(row(n, r))
        pairs[label] = statistics.fmean(five_s_mean([x["mean"]["5s"] for x in r])["es_mm"] for r in runs)
    for label, value in pairs.items():
        lines.append(f"\nPair mean, {label}: {value:.2f} mm")
    if len(pairs) == 2:
        old, new = pairs.values()
        lines.append(f"\nStep 1: {'go' if new < old else 'no go'} ({new:.2f} against {old:.2f} mm).")
    bundle, file = metrics(f"{own}_bundle", "calibration", range(6)), metrics("file", "calibration", range(6))
    six = metrics(f"{own}_s6", "calibration", range(3))
    if bundle and file:
        diffs = [b["mean"]["5s"]["es_mm"] - f["mean"]["5s"]["es_mm"] for b, f in zip(bundle, file)]
        diff, se2 = statistics.fmean(diffs), 2 * statistics.stdev(diffs) / len(diffs) ** 0.5
        lines += ["", "## Step 2: the bundle (seeds 0, 2, 6, weights 3,3,1, bf16) against the file, evaluation "
                  "seeds 0-5", ""] + HEADER
        if six:
            lines.append(row(f"{own}_s6 (single, seeds 0-2)", six))
        lines += [row("the file", file), row("own-states bundle", bundle), "",
                  f"Difference {diff:+.2f} mm, 2 SE {se2:.2f}: " +
                  ("lower by more than 2 SE: it replaces the file." if -diff > se2 else "the file stays.")]
        for split in ("confirm", "heldout"):
            b, f = metrics(f"{own}_bundle", split, range(6)), metrics("file", split, range(6))
            if b and f:
                lines += ["", f"{SPLITS[split]}, read after the decision, evaluation seeds 0-5:", ""] + HEADER
                lines += [row("the file", f), row("own-states bundle", b)]
    start = [(n, metrics(f"{n}_ownstart", "calibration", range(3))) for n in
             ("file", "file_member0", "file_member1", f"{own}_s0", f"{own}_s2", f"{own}_bundle2")]
    start = [(n, r) for n, r in start if r is not None]
    if trial and start:
        lines += ["", "## Report, after both decisions: from each repeat's own history (the node's start)", "",
                  "`scores.sh own_start`: `--initial-history own`, K = 128 (one sample per repeat's history), "
                  "evaluation seeds 0-2, calibration split. Not a selection: the rule's start is the mean history.",
                  ""] + HEADER + [row(n, r) for n, r in start]
        pair, file3 = metrics(f"{own}_bundle2", "calibration", range(3)), metrics("file", "calibration", range(3))
        if pair and file3:
            lines += ["", f"From the mean history (the rule's start), evaluation seeds 0-2: the file and {own}_bundle2 "
                      "(seeds 0 and 2, equal weights, bf16).", ""] + HEADER + [row("the file", file3),
                                                                             row(f"{own}_bundle2", pair)]
    text = "\n".join(lines)
    (HERE / (f"summary_{trial}.md" if trial else "summary.md")).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
