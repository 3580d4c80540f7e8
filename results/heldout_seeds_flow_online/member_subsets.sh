#!/usr/bin/env bash
# Which members make the best mixture (issue 13: the friction file's over-dispersion is a mixture
# effect): every subset of SIZES members (default "2 3") of the seeds SEEDS of CONFIG is bundled by
# spirob-ensemble and scored with the test protocol on the two selection splits, dev and
# bags/select_<scenario>/test (never trained on), at evaluation seed 0, K = 64, Euler 2; then the
# subsets are ranked by the two ES together, weighted by execution. Nothing here reads the
# held-out split.
#
#   CONFIG=flow_online_reach_w32_geo1 SEEDS="2 0 6 4 1" results/heldout_seeds_flow_online/member_subsets.sh friction_variation
#
# Bundles and their scores (<config>_m<seeds>_<scenario>_{dev,select}_euler2/) in
# bags/checkpoints/heldout_seeds/subsets/ (not committed: 2 x 20 folders for five seeds), the ranking
# in results/heldout_seeds_flow_online/<config>_<scenario>_subsets.md. Two at a time.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
sc=${1:?scenario}
config=${CONFIG:?CONFIG=<config of run.sh>}
read -r -a seeds <<< "${SEEDS:?SEEDS=\"a b c ...\"}"
test -d bags/select_$sc/test || { echo "bags/select_$sc/test missing" >&2; exit 2; }
mkdir -p bags/checkpoints/heldout_seeds/subsets
subsets=$(.venv/bin/python -c 'import itertools, sys
seeds, sizes = sys.argv[1].split(), [int(k) for k in sys.argv[2].split()]
for k in sizes:
    for c in itertools.combinations(sorted(seeds, key=int), k):
        print("_".join(c))' "${seeds[*]}" "${SIZES:-2 3}")
one() {  # one subset: bundle, then score on both selection splits
  local subset=$1 members=() name ckpt
  for s in ${subset//_/ }; do members+=(bags/checkpoints/heldout_seeds/${config}_s${s}_$sc.pt); done
  name=${config}_m${subset}_$sc
  ckpt=bags/checkpoints/heldout_seeds/subsets/$name.pt
  test -f "$ckpt" || .venv/bin/spirob-ensemble --out "$ckpt" "${members[@]}" >/dev/null
  source results/trained.sh
  score_selection bags/checkpoints/heldout_seeds/subsets/$name "$ckpt" "$sc"
}
export -f one
export config sc
printf '%s\n' $subsets | xargs -P 2 -I{} bash -c 'one {}' >/dev/null
.venv/bin/python - "$config" "$sc" $subsets <<'PY'
import sys
from pathlib import Path
config, sc, subsets = sys.argv[1], sys.argv[2], sys.argv[3:]
sys.path.insert(0, "results/heldout_seeds_flow_online")
from selection_es import selection_scores
here = Path("bags/checkpoints/heldout_seeds/subsets")
rows = []
for subset in subsets:
    s = selection_scores(here / f"{config}_m{subset}_{sc}")
    rows.append((s["es"], subset.replace("_", ", "), [s["dev_es"], s["select_es"]], [s["dev_d"], s["select_d"]]))
lines = [f"# Member subsets of {config} on {sc}: dev + third split", "",
         "Written by `results/heldout_seeds_flow_online/member_subsets.sh` (5-s ES of the test protocol, "
         "evaluation seed 0, K = 64, Euler 2; weighted by execution). Lowest first.", "",
         "| seeds | dev ES (mm) | third split ES (mm) | together (mm) | D dev / third |", "|---|---:|---:|---:|---|"]
for total, seeds, es, d in sorted(rows):
    lines.append(f"| {seeds} | {es[0]:.2f} | {es[1]:.2f} | {total:.2f} | {d[0]:.2f} / {d[1]:.2f} |")
Path(f"results/heldout_seeds_flow_online/{config}_{sc}_subsets.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
PY
