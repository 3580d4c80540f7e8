#!/usr/bin/env bash
# The paper's recipes on the held-out splits (generator seed 7919), three training seeds each, for
# issue 13's "both ablations worse than full conditioning" and "diffusion within 1.3x of Flow": the
# paper-size Flow (config/train/flow.yaml, full conditioning), its two ablations
# (flow_no_physics.yaml, flow_short_history.yaml) and the CVAE (cvae.yaml), seeds 0-2, trained here
# where bags/checkpoints/seeds/ lacks them (trained.sh's train_seed, as results/seeds/run_seeds.sh), scored
# with the test protocol (K = 64, mean history, 40 Euler steps, evaluation seed 0) into
# results/heldout_paper_size/<model>_s<seed>_<scenario>/, then summarised into paper_recipes.md
# with diffusion_v.yaml's seeds 0-2 (scored by run.sh).
#
#   results/heldout_paper_size/paper_recipes.sh [scenario ...]   (one scenario per process, side by side)
#   MODELS=cvae results/heldout_paper_size/paper_recipes.sh ...   (some of the models)
#   .venv/bin/python results/heldout_paper_size/paper_recipes_summary.py   (the summary alone)
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
for sc in ${@:-friction_variation actuation_disturbance}; do
  for seed in 0 1 2; do
    for model in ${MODELS:-flow flow_no_physics flow_short_history cvae}; do
      name=${model}_s${seed}_${sc}
      train_seed "$model" "$seed" "$sc"
      score results/heldout_paper_size/${name} --checkpoint bags/checkpoints/seeds/${name}.pt \
          --data bags/heldout_${sc}/test --samples 64 --steps 40 --solver euler --seed 0 --threads 1 --no-figures --no-progress
    done
  done
done
.venv/bin/python results/heldout_paper_size/paper_recipes_summary.py
