#!/usr/bin/env bash
# rule.md's scores: bundles C1 and C2 (built here if missing, into bags/wider_bundles/) on the calibration split
# with the test protocol (score_protocol in results/trained.sh), evaluation seeds 0-5, two at a time, into
# results/wider_bundles/scores/<candidate>_eval<k>_<split>; then summary.py. A score already written is kept.
#   results/wider_bundles/scores.sh [c1 c2]
#   SPLIT=confirm|heldout results/wider_bundles/scores.sh c1     the report after the decision
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
here=results/wider_bundles split=${SPLIT:-calibration}
data=bags/${split}_friction_variation/test
[[ $split != heldout ]] || data=bags/heldout_friction_variation/test
file=src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt
ck=bags/checkpoints/heldout_seeds m=bags/own_states_members
mkdir -p "$here/scores" bags/wider_bundles "$m"
for i in 0 1 2; do file_member "$file" $i $m/file_member$i.pt; done
[[ -f bags/wider_bundles/c1.pt ]] || .venv/bin/spirob-ensemble --across-configs --bf16 --weights 3,3,1,3,3 \
    --out bags/wider_bundles/c1.pt $m/file_member{0,1,2}.pt $ck/flow_online_reach_w32_geo1_own_states_fit_recorded_s{0,2}_friction_variation.pt
# seeds 8 and 9 only once trained (`trained`: the trainer writes its best epoch as it goes)
[[ -f bags/wider_bundles/c2.pt ]] || { trained $ck/flow_online_reach_w32_geo1_s8_friction_variation.pt && \
    trained $ck/flow_online_reach_w32_geo1_s9_friction_variation.pt && \
    .venv/bin/spirob-ensemble --bf16 --weights 3,3,1,3,3 --out bags/wider_bundles/c2.pt \
        $m/file_member{0,1,2}.pt $ck/flow_online_reach_w32_geo1_s{8,9}_friction_variation.pt; } || true
for c in ${@:-c1 c2}; do
  [[ -f bags/wider_bundles/$c.pt ]] || { echo "scores.sh: bags/wider_bundles/$c.pt not built yet" >&2; continue; }
  for k in 0 1 2 3 4 5; do
    two_at_a_time score_protocol "$here/scores/${c}_eval${k}_$split" bags/wider_bundles/$c.pt "$data" --seed $k
  done
done
two_at_a_time_wait || { echo "scores.sh: a score failed (its message above)" >&2; exit 1; }
.venv/bin/python $here/summary.py
