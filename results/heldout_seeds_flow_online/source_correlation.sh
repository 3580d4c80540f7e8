#!/usr/bin/env bash
# The source correlation a bundle samples with (sampling.source_correlation, issue 13: the
# actuation file's 5-s ensembles were too narrow, D 0.87): CKPT scored with the test protocol on the
# two selection splits, dev and bags/select_<scenario>/test (never trained on), at each RHO and
# evaluation seeds SEEDS (K = 64, Euler 2; spirob-evaluate --source-correlation RHO), then ranked by
# the two 5-s ES together, weighted by execution, mean over the seeds. The rule, fixed before the
# scores: ship the lowest RHO row if it is lower than RHO 0 on both splits. Nothing here reads the
# held-out split.
#
#   CKPT=bags/checkpoints/shipped/flow_online_actuation_disturbance_rho0.pt \
#       results/heldout_seeds_flow_online/source_correlation.sh actuation_disturbance
#   RHOS="0 0.3 0.5" SEEDS="0 1 2" NAME=<tag> ...   (defaults: the grid below, seeds 0-2, the CKPT's stem)
#
# Scores in bags/source_correlation/ (not committed), the table in
# results/heldout_seeds_flow_online/source_correlation_<NAME>_<scenario>.md. Two at a time.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
sc=${1:?scenario}
ckpt=${CKPT:?CKPT=<checkpoint to score>}
name=${NAME:-$(basename "$ckpt" .pt)}
rhos=${RHOS:-0 0.3 0.5 0.6 0.65 0.7 0.75 0.8}
seeds=${SEEDS:-0 1 2}
test -d bags/select_$sc/test || { echo "bags/select_$sc/test missing" >&2; exit 2; }
mkdir -p bags/source_correlation
one() {  # one (rho, seed) on both selection splits
  source results/trained.sh
  score_selection "bags/source_correlation/${name}_${sc}_rho$1_seed$2" "$ckpt" "$sc" --seed "$2" --source-correlation "$1"
}
export -f one
export ckpt name sc
for rho in $rhos; do for seed in $seeds; do echo "$rho $seed"; done; done | xargs -P 2 -n 2 bash -c 'one "$0" "$1"' >/dev/null
.venv/bin/python - "$name" "$sc" "$seeds" $rhos <<'PY'
import sys
sys.path.insert(0, "results/heldout_seeds_flow_online")
from selection_es import selection_scores

name, sc, seeds, rhos = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4:]
keys = ("es", "dev_es", "select_es", "dev_d", "select_d")
rows = {}
for rho in rhos:
    runs = [selection_scores(f"bags/source_correlation/{name}_{sc}_rho{rho}_seed{s}") for s in seeds]
    rows[rho] = {k: sum(r[k] for r in runs) / len(runs) for k in keys}
best = min(rows, key=lambda r: rows[r]["es"])
zero = next((r for r in rows if float(r) == 0.0), None)
ships = zero is not None and best != zero and all(rows[best][k] < rows[zero][k] for k in ("dev_es", "select_es"))
lines = [f"# {name} on {sc}: source correlation on the selection splits",
         "", f"5-s ES (mm) and D of the test protocol, K = 64, Euler 2, mean over evaluation seeds {', '.join(seeds)};",
         "both: dev and bags/select_<scenario>/test together, weighted by execution. Written by",
         "results/heldout_seeds_flow_online/source_correlation.sh.", "",
         "| source correlation | both | dev | third split | D dev | D third split |", "|---:|---:|---:|---:|---:|---:|"]
for rho, r in rows.items():
    mark = "**" if rho == best else ""
    lines.append(f"| {mark}{rho}{mark} | {mark}{r['es']:.2f}{mark} | {r['dev_es']:.2f} | {r['select_es']:.2f} "
                 f"| {r['dev_d']:.2f} | {r['select_d']:.2f} |")
lines += ["", f"Lowest: {best}; " + (f"lower than 0 on both splits: ship {best}." if ships else
                                    "not lower than 0 on both splits: keep 0.")]
out = f"results/heldout_seeds_flow_online/source_correlation_{name}_{sc}.md"
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
