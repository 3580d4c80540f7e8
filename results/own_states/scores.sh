#!/usr/bin/env bash
# rule.md's scores: the test protocol (score_protocol in results/trained.sh: K = 64, mean history, Euler 2, one
# thread) into results/own_states/scores/<candidate>_eval<k>_<split>, two at a time; then summary.py's table.
#   results/own_states/scores.sh 1   step 1: the file's members 0 and 1 (seeds 0, 2; spirob-ensemble --member)
#                                    and the own-states seeds 0 and 2, evaluation seeds 0-2, calibration split
#   results/own_states/scores.sh 2   step 2 (after a go): own-states seed 6 (seeds 0-2) and the 3,3,1 bundle of
#                                    seeds 0, 2, 6 (seeds 0-5; the file's own scores are calibration_split's)
#   SPLIT=confirm|heldout results/own_states/scores.sh 2   the bundle's report after the decision
#   TRIAL=fit_recorded ...   rule_fit_recorded.md's config instead of rule.md's (candidates own_fit_recorded_*)
#   TRIAL=fit_recorded results/own_states/scores.sh own_start   a report after both decisions: the file, its
#       members 0 and 1, the trial's seeds 0 and 2 and those two bundled (equal weights, bf16) from each repeat's own
#       history (the node's start; --initial-history own, K = 128, one sample per repeat's history), evaluation
#       seeds 0-2, calibration split: candidates <name>_ownstart; the bundle from the mean history too
# A score already written is kept.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
here=results/own_states step=${1:?step 1 or 2} split=${SPLIT:-calibration}
data=bags/${split}_friction_variation/test
[[ $split != heldout ]] || data=bags/heldout_friction_variation/test
[[ -d $data ]] || { echo "scores.sh: $data missing" >&2; exit 2; }
trial=${TRIAL:+_$TRIAL}   # '' (rule.md) or _fit_recorded (rule_fit_recorded.md)
ck=bags/checkpoints/heldout_seeds/flow_online_reach_w32_geo1_own_states$trial
members=bags/own_states_members
file=src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt   # its own scores: calibration_split/scores
mkdir -p "$here/scores" "$members"
for i in 0 1; do file_member "$file" $i $members/file_member$i.pt; done
candidates=()   # "NAME CKPT SEEDS [spirob-evaluate ARGS...]"
if [[ $step == 1 ]]; then
  for i in 0 1; do candidates+=("file_member$i $members/file_member$i.pt 0,1,2"); done
  candidates+=("own${trial}_s0 ${ck}_s0_friction_variation.pt 0,1,2" "own${trial}_s2 ${ck}_s2_friction_variation.pt 0,1,2")
elif [[ $step == own_start ]]; then
  pair=$members/own${trial}_bundle2.pt
  [[ -f $pair ]] || .venv/bin/spirob-ensemble --bf16 --out "$pair" ${ck}_s{0,2}_friction_variation.pt
  candidates+=("own${trial}_bundle2 $pair 0,1,2")   # from the mean history, beside the file's calibration scores
  own=(--initial-history own --samples 128)
  for c in "file $file" "file_member0 $members/file_member0.pt" "file_member1 $members/file_member1.pt" \
           "own${trial}_s0 ${ck}_s0_friction_variation.pt" "own${trial}_s2 ${ck}_s2_friction_variation.pt" \
           "own${trial}_bundle2 $pair"; do
    read -r name ckpt <<< "$c"
    candidates+=("${name}_ownstart $ckpt 0,1,2 ${own[*]}")
  done
else
  bundle=$members/own_states${trial}_bundle.pt
  [[ -f $bundle ]] || .venv/bin/spirob-ensemble --bf16 --weights 3,3,1 --out "$bundle" \
      ${ck}_s{0,2,6}_friction_variation.pt
  [[ $split != calibration ]] || candidates+=("own${trial}_s6 ${ck}_s6_friction_variation.pt 0,1,2")
  candidates+=("own${trial}_bundle $bundle 0,1,2,3,4,5")
fi
for c in "${candidates[@]}"; do
  read -ra words <<< "$c"
  for k in ${words[2]//,/ }; do
    two_at_a_time score_protocol "$here/scores/${words[0]}_eval${k}_$split" "${words[1]}" "$data" --seed $k "${words[@]:3}"
  done
done
two_at_a_time_wait || { echo "scores.sh: a score failed (its message above)" >&2; exit 1; }
.venv/bin/python $here/summary.py ${TRIAL:-}
