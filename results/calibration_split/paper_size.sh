#!/usr/bin/env bash
# rule.md, addendum: the paper-size actuation Flow and diffusion (each type's best recipe, as its
# held-out row in results/heldout_tables.yaml) on the calibration split, training seeds 0-2 x
# evaluation seeds 0-2, two runs at a time, into results/calibration_split/scores/paper_<model>_s<seed>_eval<k>;
# then the table paper_size.md (paper_size.py). A report: it decides nothing.
#   results/calibration_split/paper_size.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
here=results/calibration_split data=bags/calibration_actuation_disturbance/test
declare -A scale=([flow_ema_from_reference_select64_datalimits]=1.1 [diffusion_v_ema_from_reference_datalimits]=1.2)
for model in flow_ema_from_reference_select64_datalimits diffusion_v_ema_from_reference_datalimits; do
  for s in 0 1 2; do for k in 0 1 2; do
    two_at_a_time score_protocol "$here/scores/paper_${model}_s${s}_eval$k" \
        bags/checkpoints/seeds/${model}_s${s}_actuation_disturbance.pt "$data" --steps 40 \
        --source-scale "${scale[$model]}" --seed $k
  done; done
done
two_at_a_time_wait || { echo "paper_size.sh: a score failed (its message above)" >&2; exit 1; }
.venv/bin/python $here/paper_size.py
