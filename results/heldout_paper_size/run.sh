#!/usr/bin/env bash
# The paper-size diffusion (v-prediction, seeds 0-2) and the paper-size Flow's seed-0 model on the
# held-out splits (generator seed 7919, never used for training or selection), issue 13's
# "diffusion within 1.3x of Flow" on held-out data. Checkpoints from results/seeds/run_seeds.sh
# (MODELS=diffusion_v SEEDS="0 1 2"; flow_windows16 seed 0, which selected flow.yaml's seed-0
# model). Flow's seeds 1-2 are not on disk, so flow.yaml here is one seed; flow_ema.yaml's seeds 0-2
# (the weight-average trial) and diffusion_v_ema.yaml's (diffusion on its schedule) are scored
# with NAMES below.
#
#   results/heldout_paper_size/run.sh [scenario ...]   (one scenario per process, side by side)
#   NAMES="flow_ema_s0 flow_ema_s1 flow_ema_s2" results/heldout_paper_size/run.sh   (other checkpoints
#       of bags/checkpoints/seeds/, named <config>_s<seed>)
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
for sc in ${@:-friction_variation actuation_disturbance}; do
  for name in ${NAMES:-flow_windows16_s0 diffusion_v_s0 diffusion_v_s1 diffusion_v_s2}; do
    score results/heldout_paper_size/${name}_${sc} --checkpoint bags/checkpoints/seeds/${name}_${sc}.pt \
        --data bags/heldout_${sc}/test --samples 64 --steps 40 --solver euler --seed 0 --threads 1 \
        --no-figures --no-progress
  done
done
