#!/usr/bin/env bash
# A bundle's sampling choices on the selection splits (issue 13: the actuation file's 5-s ensembles
# too narrow, D 0.87; the friction file's too wide, D 1.40, a mixture of two members near D 1 and
# one at 2): CKPT scored with the test protocol on dev and bags/select_<scenario>/test (never trained
# on), for each of VALUES of VARY, at evaluation seeds SEEDS (K = 64, Euler 2), then ranked by the two
# 5-s ES together, weighted by execution, mean over the seeds.
#   VARY=source_correlation: spirob-evaluate --source-correlation V (sampling.source_correlation);
#   VARY=weights: CKPT re-bundled with spirob-ensemble --weights V (the members' sample shares);
#   VARY=checkpoint: VALUES are checkpoint files, each scored at its own sampling (CKPT unused;
#       NAME required; rows named by file stem);
#   VARY=truncate: VALUES off and/or on: spirob-evaluate --truncate (the Flow source drawn in
#       [-1, 1] by rejection, sampling.truncate) or not;
#   VARY=latent_scale: CKPT one model with a per-rollout latent (model.rollout_latent_dim), copied
#       with its latent scaled by each of VALUES (scale_latent.py: A -> s A); the lowest row is
#       reported, the trial's own rule (in its config) decides.
# The rule, fixed before the scores: ship the lowest row if it is lower than the BASELINE row
# (default: the first value) on both splits. Nothing here reads the held-out split.
#
#   CKPT=bags/checkpoints/shipped/flow_online_actuation_disturbance_rho0.pt VARY=source_correlation \
#       VALUES="0 0.3 0.5 0.6 0.65 0.7 0.75 0.8" results/heldout_seeds_flow_online/bundle_grid.sh actuation_disturbance
#   CKPT=bags/checkpoints/shipped/flow_online_friction_variation.pt VARY=weights \
#       VALUES="1,1,1 2,2,1 3,3,1 1,1,0.5" results/heldout_seeds_flow_online/bundle_grid.sh friction_variation
#   NAME=long VARY=checkpoint VALUES="<shipped copy>.pt <candidate>.pt" results/heldout_seeds_flow_online/bundle_grid.sh actuation_disturbance
#   CKPT=<latent member>.pt VARY=latent_scale VALUES="0.25 0.5 0.75 1" SEEDS=0 \
#       results/heldout_seeds_flow_online/bundle_grid.sh friction_variation
#   SEEDS="0 1 2" NAME=<tag> BASELINE=<value>   (defaults: seeds 0-2, the CKPT's stem, the first value)
#
# Bundles and scores in bags/bundle_grid/ (not committed), the table in
# results/heldout_seeds_flow_online/<VARY>_<NAME>_<scenario>.md. Two at a time.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
sc=${1:?scenario}
vary=${VARY:?VARY=source_correlation|weights|checkpoint|truncate}
values=${VALUES:?VALUES=\"v v ...\"}
[[ $vary == source_correlation || $vary == weights || $vary == checkpoint || $vary == truncate || $vary == latent_scale ]] \
    || { echo "VARY must be source_correlation, weights, checkpoint, truncate or latent_scale" >&2; exit 2; }
if [[ $vary == truncate ]]; then
  for v in $values; do [[ $v == off || $v == on ]] || { echo "VARY=truncate takes VALUES off and on, got $v" >&2; exit 2; }; done
fi
if [[ $vary == checkpoint ]]; then
  ckpt=""; name=${NAME:?NAME=<tag> for VARY=checkpoint}
  for v in $values; do test -f "$v" || { echo "$v missing" >&2; exit 2; }; done
else
  ckpt=${CKPT:?CKPT=<bundle to score>}; name=${NAME:-$(basename "$ckpt" .pt)}
fi
seeds=${SEEDS:-0 1 2}
test -d bags/select_$sc/test || { echo "bags/select_$sc/test missing" >&2; exit 2; }
mkdir -p bags/bundle_grid
label() { if [[ $vary == checkpoint ]]; then basename "$1" .pt; else echo "${1//,/_}"; fi; }
stem() { echo "bags/bundle_grid/${vary}_${name}_${sc}_$(label "$1")"; }
if [[ $vary == weights ]]; then  # one bundle per weighting, made here, not in parallel
  for v in $values; do
    test -f "$(stem "$v").pt" || .venv/bin/spirob-ensemble --out "$(stem "$v").pt" --weights "$v" "$ckpt" >/dev/null
  done
elif [[ $vary == latent_scale ]]; then  # one scaled copy per value
  for v in $values; do
    test -f "$(stem "$v").pt" || .venv/bin/python results/heldout_seeds_flow_online/scale_latent.py "$ckpt" "$v" "$(stem "$v").pt" >/dev/null
  done
fi
one() {  # one (value, seed) on both selection splits
  source results/trained.sh
  local s
  s=$(stem "$1")
  if [[ $vary == weights || $vary == latent_scale ]]; then
    score_selection "${s}_seed$2" "$s.pt" "$sc" --seed "$2"
  elif [[ $vary == checkpoint ]]; then
    score_selection "${s}_seed$2" "$1" "$sc" --seed "$2"
  elif [[ $vary == truncate ]]; then
    score_selection "${s}_seed$2" "$ckpt" "$sc" --seed "$2" $([[ $1 == on ]] && echo --truncate)
  else
    score_selection "${s}_seed$2" "$ckpt" "$sc" --seed "$2" --source-correlation "$1"
  fi
}
export -f one stem label
export ckpt name sc vary
for v in $values; do for seed in $seeds; do echo "$v $seed"; done; done | xargs -P 2 -n 2 bash -c 'one "$0" "$1"' >/dev/null
.venv/bin/python - "$vary" "$name" "$sc" "$seeds" "${BASELINE:-}" $values <<'PY'
import sys
from pathlib import Path
sys.path.insert(0, "results/heldout_seeds_flow_online")
from selection_es import selection_scores

vary, name, sc, seeds, baseline, values = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(), sys.argv[5], sys.argv[6:]
baseline = baseline or values[0]
if vary == "checkpoint":  # rows by file stem
    values, baseline = [Path(v).stem for v in values], Path(baseline).stem
keys = ("es", "dev_es", "select_es", "dev_d", "select_d", "dev_s90", "select_s90")
rows = {}
for v in values:
    runs = [selection_scores(f"bags/bundle_grid/{vary}_{name}_{sc}_{v.replace(',', '_')}_seed{s}") for s in seeds]
    rows[v] = {k: sum(r[k] for r in runs) / len(runs) for k in keys}
best = min(rows, key=lambda v: rows[v]["es"])
ships = best != baseline and all(rows[best][k] < rows[baseline][k] for k in ("dev_es", "select_es"))
label = {"source_correlation": "source correlation", "weights": "member weights", "checkpoint": "checkpoint",
         "truncate": "source truncated to [-1, 1]", "latent_scale": "latent scale s"}[vary]
lines = [f"# {name} on {sc}: {label} on the selection splits",
         "", f"5-s ES (mm), D and S90 (%) of the test protocol, K = 64, Euler 2, mean over evaluation seeds {', '.join(seeds)};",
         "both: dev and bags/select_<scenario>/test together, weighted by execution. Written by",
         "results/heldout_seeds_flow_online/bundle_grid.sh.", "",
         f"| {label} | both | dev | third split | D dev | D third split | S90 dev | S90 third split |",
         "|---:|---:|---:|---:|---:|---:|---:|---:|"]
for v, r in rows.items():
    mark = "**" if v == best else ""
    lines.append(f"| {mark}{v}{mark} | {mark}{r['es']:.2f}{mark} | {r['dev_es']:.2f} | {r['select_es']:.2f} "
                 f"| {r['dev_d']:.2f} | {r['select_d']:.2f} | {r['dev_s90']:.1f} | {r['select_s90']:.1f} |")
if vary == "latent_scale":  # a trial's choice of s, decided by the rule in its config
    lines += ["", f"Lowest: s = {best}; the trial's rule, in its config, decides what follows."]
else:
    lines += ["", f"Lowest: {best}; " + (f"lower than {baseline} on both splits: ship {best}." if ships else
                                        f"not lower than {baseline} on both splits: keep {baseline}.")]
out = f"results/heldout_seeds_flow_online/{vary}_{name}_{sc}.md"
open(out, "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
