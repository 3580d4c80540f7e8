#!/usr/bin/env bash
# ensemble_rule.md: seed ensembles of the paper-size models on SCENARIO (default actuation_disturbance;
# friction_variation under the rule's addendum). Trains seeds 3-8 of each model (seeds 0-2 are the models
# scored before), bundles seeds {0,1,2}, {3,4,5} and {6,7,8} into
# bags/checkpoints/seeds/<model>_x3_s<i>_<scenario>.pt (i the group, equal weights, the members' own
# sampling), then scores with solver_scores.sh: STAGE=dev (the decision: the nine single models and
# the three ensembles on dev) or STAGE=report (held-out over evaluation seeds 0-2 and the own test
# split, after the decision). Each model at its source correlation for the scenario (scored.py's CHOSEN_RHO), as
# correlation_rule.md chose (actuation: the CVAE 0.5, the others independent draws; friction: Flow
# 0.5, diffusion 0.65, CVAE 0.8).
#
#   STAGE=dev results/heldout_paper_size/ensembles.sh
#   STAGE=report results/heldout_paper_size/ensembles.sh
#   SCENARIO=friction_variation STAGE=dev results/heldout_paper_size/ensembles.sh   (then STAGE=report; the addendum)
#
# Two jobs at a time, one thread each (the 2-core machine).
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
sc=${SCENARIO:-actuation_disturbance}
[[ $sc == @(actuation_disturbance|friction_variation) ]] ||
  { echo "SCENARIO must be actuation_disturbance or friction_variation, got '$sc'" >&2; exit 2; }
export SCENARIO=$sc
# "model solver:steps[:rho]" per line: scored.py's models at their CHOSEN_RHO for the scenario
declare -A setting
models=()
while read -r m st; do models+=("$m"); setting[$m]=$st; done < <(.venv/bin/python -c 'import sys
sys.path.insert(0, "results/heldout_paper_size")
from scored import CHOSEN_RHO
for m, rho in CHOSEN_RHO[sys.argv[1]].items():
    print(m, "euler:40" + (f":{rho}" if rho else ""))' "$sc")
(( ${#models[@]} > 0 )) || { echo "read no models from scored.py's CHOSEN_RHO" >&2; exit 2; }
stage=${STAGE:-dev}
[[ $stage == @(dev|report) ]] || { echo "STAGE must be dev or report, got '$stage'" >&2; exit 2; }

train_one() {  # model seed
  source results/trained.sh
  train_seed "$1" "$2" "$SCENARIO"
}
export -f train_one
for s in 3 4 5 6 7 8; do for m in "${models[@]}"; do echo "$m $s"; done; done |
  xargs -P 2 -n 2 bash -c 'train_one "$@"' _

for m in "${models[@]}"; do
  for i in 0 1 2; do
    out=bags/checkpoints/seeds/${m}_x3_s${i}_$sc.pt
    trained "$out" && continue
    .venv/bin/spirob-ensemble --out "$out" $(for s in $((3 * i)) $((3 * i + 1)) $((3 * i + 2)); do
      echo bags/checkpoints/seeds/${m}_s${s}_$sc.pt; done)
  done
done

scores() {  # each model's nine single seeds and its three ensembles (TABLE, SPLITS, EVAL_SEED from the caller)
  local m
  for m in "${models[@]}"; do
    SEEDS="0 1 2 3 4 5 6 7 8" SCENARIOS=$sc SETTINGS=${setting[$m]} results/heldout_paper_size/solver_scores.sh "$m"
    SEEDS="0 1 2" SCENARIOS=$sc SETTINGS=${setting[$m]} results/heldout_paper_size/solver_scores.sh "${m}_x3"
  done >/dev/null
}
if [[ $stage == dev ]]; then
  TABLE=ensemble_${sc%%_*}_dev SPLITS=dev scores
else
  for e in 0 1 2; do EVAL_SEED=$e TABLE=ensemble_${sc%%_*}_heldout_eval$e SPLITS=heldout scores; done
  TABLE=ensemble_${sc%%_*}_test SPLITS=test scores
fi
.venv/bin/python results/heldout_paper_size/ensemble_summary.py "$sc"
