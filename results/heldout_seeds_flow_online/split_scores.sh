#!/usr/bin/env bash
# Checkpoints on one test split of a generator seed of its own (issue 13: a split that nothing
# before has read, to confirm a choice or to report the final figures of the one it kept): each
# checkpoint at its own sampling, the test protocol (K = 64, Euler 2), at evaluation seeds SEEDS;
# then a table of the 5-s ES, the split's floor, the ratio, D and S90 beside the split's own
# S90 (its repeats against one another), mean over the seeds.
#
#   spirob-dataset --scenario actuation_disturbance --out bags/select2_actuation_disturbance \
#       --train 1 --dev 1 --test 32 --seed 15485863
#   NAME=confirm_from_reference_best3 SPLIT=bags/select2_actuation_disturbance/test \
#       results/heldout_seeds_flow_online/split_scores.sh <file>.pt <candidate>.pt
#   SEEDS="0 1 2"   (default)
#   ARGS="--initial-history own"   (more spirob-evaluate arguments, the same for every checkpoint)
#
# Scores in results/heldout_seeds_flow_online/split_<NAME>/<checkpoint stem>_seed<S>/ (metrics.json,
# table.md), the table in results/heldout_seeds_flow_online/split_<NAME>.md. Two at a time.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
name=${NAME:?NAME=<tag>}
split=${SPLIT:?SPLIT=<a test split folder>}
seeds=${SEEDS:-0 1 2}
args=${ARGS:-}
(( $# >= 1 )) || { echo "give one or more checkpoints" >&2; exit 2; }
test -d "$split" || { echo "$split missing" >&2; exit 2; }
for c in "$@"; do test -f "$c" || { echo "$c missing" >&2; exit 2; }; done
out=results/heldout_seeds_flow_online/split_$name
one() {  # one (checkpoint, seed)
  source results/trained.sh
  # shellcheck disable=SC2086  # ARGS is a list of words
  score_protocol "$out/$(basename "$1" .pt)_seed$2" "$1" "$split" --seed "$2" $args
}
export -f one
export out split args
for c in "$@"; do for s in $seeds; do echo "$c $s"; done; done | xargs -P 2 -n 2 bash -c 'one "$0" "$1"' >/dev/null
.venv/bin/python - "$out" "$split" "$seeds" "$args" "$@" <<'PY'
import json
import sys
from pathlib import Path

out, split, seeds, args, ckpts = Path(sys.argv[1]), sys.argv[2], sys.argv[3].split(), sys.argv[4], sys.argv[5:]
keys = ("es_mm", "floor_es_mm", "es_to_floor", "spread_ratio", "s90_pct")
lines = [f"# {out.name.removeprefix('split_')}: checkpoints on {split}", "",
         f"5-s ES (mm) of the test protocol, K = 64, Euler 2, each checkpoint at its own sampling"
         f"{f' and with spirob-evaluate {args} (these win)' if args else ''}, "
         f"mean over evaluation seeds {', '.join(seeds)} (each seed's ES in brackets); the split's floor "
         "(its repeats scored against one another), the ratio, D, and S90 beside the split's own (each repeat "
         "inside the others' ellipse: what a perfect model's S90 is near). Written by "
         "results/heldout_seeds_flow_online/split_scores.sh.", "",
         "| checkpoint | 5-s ES | floor | ratio | D | S90 (%) | split's S90 (%) |",
         "|---|---:|---:|---:|---:|---:|---:|"]
for c in ckpts:
    runs = [json.loads((out / f"{Path(c).stem}_seed{s}" / "metrics.json").read_text())["mean"]["5s"] for s in seeds]
    m = {k: sum(r[k] for r in runs) / len(runs) for k in keys}
    each = ", ".join(f"{r['es_mm']:.2f}" for r in runs)
    own = runs[0].get("floor_s90_pct")  # results scored before the split's S90 was recorded: n/a
    own = "n/a" if own is None else f"{own:.1f}"
    lines.append(f"| {Path(c).stem} | {m['es_mm']:.2f} ({each}) | {m['floor_es_mm']:.2f} | {m['es_to_floor']:.3f} "
                 f"| {m['spread_ratio']:.2f} | {m['s90_pct']:.1f} | {own} |")
Path(f"{out}.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
