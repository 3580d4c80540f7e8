#!/usr/bin/env bash
# rule.md: the shipped online file of SCENARIO under each candidate sampling, the test protocol
# (score_protocol in results/trained.sh: K = 64, mean history, Euler 2, one thread) on the calibration
# split bags/calibration_<scenario>/test, evaluation seeds 0-5, two runs at a time, into
# results/calibration_split/scores/<scenario>_<candidate>_eval<k>_<split>; then summary.py's table.
# SPLIT=confirm or SPLIT=heldout scores bags/confirm_<scenario>/test or bags/heldout_<scenario>/test
# instead, for the candidates named in CANDIDATES (the report after the decision). A score already
# written is kept (score in results/trained.sh). The files' own candidates: s0.8_rho0.3, w331_s1.
#   results/calibration_split/calibration.sh actuation_disturbance
#   SPLIT=confirm CANDIDATES="s0.8_rho0.3 s1_rho0.3" results/calibration_split/calibration.sh actuation_disturbance
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
sc=$1 split=${SPLIT:-calibration}
here=results/calibration_split
file=src/spirob_predictor/spirob_predictor/data/flow_online_$sc.pt
data=bags/${split}_$sc/test
[[ $split != heldout ]] || data=bags/heldout_$sc/test
[[ -d $data ]] || { echo "calibration.sh: $data missing (rule.md has the spirob-dataset command)" >&2; exit 2; }
mkdir -p "$here/scores" bags/calibration_bundles
# Each candidate: "NAME CKPT [spirob-evaluate ARGS...]".
candidates=()
if [[ $sc == actuation_disturbance ]]; then
  for s in 0.8 0.9 1 1.1 1.2; do for rho in 0 0.3 0.5; do
    candidates+=("s${s}_rho$rho $file --source-scale $s --source-correlation $rho")
  done; done
else
  for w in 3,3,1 2,2,1 1,1,1 2,3,1; do
    bundle=bags/calibration_bundles/flow_online_${sc}_w${w//,/}.pt
    [[ -f $bundle ]] || .venv/bin/spirob-ensemble --weights "$w" --out "$bundle" "$file" >/dev/null
    for s in 0.9 1 1.1; do candidates+=("w${w//,/}_s$s $bundle --source-scale $s"); done
  done
fi
for c in "${candidates[@]}"; do
  read -ra words <<< "$c"
  name=${words[0]}
  if [[ -n ${CANDIDATES:-} ]]; then [[ " $CANDIDATES " == *" $name "* ]] || continue; fi
  for k in 0 1 2 3 4 5; do
    out=$here/scores/${sc}_${name}_eval${k}_$split
    two_at_a_time score_protocol "$out" "${words[1]}" "$data" --seed $k "${words[@]:2}"
  done
done
two_at_a_time_wait || { echo "calibration.sh: a score failed (its message above)" >&2; exit 1; }
.venv/bin/python $here/summary.py "$sc"
