#!/usr/bin/env bash
# Extra training seeds for Flow, its two ablations and the CVAE (issue 4: are the orderings more than one
# seed's draw?). Seed 0 is the `make reproduce` run in results/<model>_<scenario>/; this trains
# seeds 1 and 2 with the same configs and evaluates them with the same protocol (evaluation
# seed 0) into results/seeds/<model>_s<seed>_<scenario>/, then summarises all three seeds.
#
#   results/seeds/run_seeds.sh [scenario ...]     (default: both simulated scenarios)
#   MODELS=flow_reach SEEDS="0 1 2" results/seeds/run_seeds.sh   (a trial config, seed 0 included)
#
# One scenario per process runs side by side on the 2-core machine (--threads 1 each).
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
scenarios=("${@:-friction_variation actuation_disturbance}")
for sc in ${scenarios[@]}; do
  for seed in ${SEEDS:-1 2}; do
    for model in ${MODELS:-flow flow_no_physics flow_short_history cvae}; do
      name=${model}_s${seed}_${sc}
      ckpt=bags/checkpoints/seeds/${name}.pt
      out=results/seeds/${name}
      train_seed "$model" "$seed" "$sc"
      score "$out" --checkpoint "$ckpt" --data bags/$sc/test --samples 64 --steps 40 --no-figures --no-progress
    done
  done
done
.venv/bin/python results/seeds/seed_summary.py
