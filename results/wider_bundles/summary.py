"""rule.md's decision table: the wider friction bundles C1 and C2 against the friction file on the calibration
split (evaluation seeds 0-5; the file's scores are calibration_split's), each one's paired difference with twice
its standard error, per command too, the decision, and the report splits where scored. Writes summary.md here.

    .venv/bin/python results/wider_bundles/summary.py
"""
from __future__ import annotations

import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "own_states"))
from summary import HEADER, SPLITS, metrics, row  # noqa: E402  (the own-states trial's table cells)

CANDIDATES = ("c1", "c2")


def main() -> None:
    file = metrics("file", "calibration", range(6))
    lines = ["# Wider friction bundles (rule.md)", "", "Test protocol (K = 64, mean history, Euler 2, bf16), evaluation "
             "seeds 0-5. Written by summary.py from scores.sh's scores.", "", f"## {SPLITS['calibration']}", ""] + HEADER
    lines.append(row("the file", file))
    passed = []
    for name in CANDIDATES:
        runs = metrics(name, "calibration", range(6), HERE / "scores")
        if runs is None:
            continue
        diffs = [r["mean"]["5s"]["es_mm"] - f["mean"]["5s"]["es_mm"] for r, f in zip(runs, file)]
        diff, se2 = statistics.fmean(diffs), 2 * statistics.stdev(diffs) / len(diffs) ** 0.5
        lines.append(row(f"{name} ({diff:+.2f} mm, 2 SE {se2:.2f})", runs))
        if -diff > se2:
            passed.append((diff, name))
    lines += ["", ("Taken: " + min(passed)[1] + " (lower than the file by more than 2 SE)." if passed
                   else "No candidate is lower than the file by more than 2 SE: the file stays.")]
    for split in ("confirm", "heldout"):
        rows = [(n, metrics(n, split, range(6), HERE / "scores")) for n in CANDIDATES]
        rows = [(n, r) for n, r in rows if r is not None]
        if rows:
            lines += ["", f"## {SPLITS[split]}, read after the decision", ""] + HEADER
            lines += [row("the file", metrics("file", split, range(6)))] + [row(n, r) for n, r in rows]
    text = "\n".join(lines)
    (HERE / "summary.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
