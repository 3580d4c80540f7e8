#!/usr/bin/env bash
# Table VI through the camera pipeline (issue 13, point 5): the paper's physical protocol on the
# simulated robot seen through rendered frames.
#
# Data (lab_session: sim_node renders 640x480 frames at 20 Hz, camera_node tracks the 18 markers
# and reconstructs the joint angles, recorder_node writes the bags; friction_variation's hidden
# friction draws per execution):
#   bags/camera_20hz:       80 train + 20 dev executions, hw_train_1..3 round robin, session seed 20
#   bags/camera_20hz_test:  54 test executions, 27 repeats each of hw_test_1 and hw_test_2 (profiles
#                           never trained on), session seed 21 (no training or selection use)
# Models: config/train/camera_{flow,cvae,diffusion}.yaml (the paper-size configs at 20 Hz), seed
# 0 by default; scored on valid marker observations (the paper: 64 trajectories per test input
# from the repeats' mean 0.5-s history, 100 transitions, RMSE per repeat, (0.556 mm)^2
# covariance regularisation; Flow's source truncated to [-1, 1], the baselines' untruncated),
# repeats grouped after aligning their command onsets (--align-commands 1.0: the player's phase
# against the camera frames moves onset-aligned commands of two repeats by up to 0.26 N). The fitted physics reference of
# the Flow checkpoint is scored beside them. Outputs: results/camera_<model>[_s<seed>]/ (seed 0
# without suffix: Table VI in results/README-tables.md), checkpoints under bags/checkpoints/camera/;
# each Flow model is also scored with an untruncated source into results/camera_<model>_untruncated*/
# (not the paper's protocol: the truncation delays the predicted onset, results/README.md).
#
#   results/camera_run.sh                 (everything missing; existing data, checkpoints and
#                                          metrics are kept: delete them to redo a step)
#   SEEDS="1 2" MODELS="flow cvae" results/camera_run.sh
#   MODELS=flow_reach results/camera_run.sh   (a trial config, config/train/camera_flow_reach.yaml;
#                                            likewise flow_gaussian, flow_fm_truncated, diffusion_v)
set -euo pipefail
cd "$(dirname "$0")/.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST MUJOCO_GL=egl
source results/trained.sh
train=bags/camera_20hz
test=bags/camera_20hz_test
session() {  # out, executions expected, then lab_session's --train --dev --test --seed --domain-id
  local out=$1 expected=$2
  if [[ ! -d $out ]]; then
    ROS_DOMAIN_ID=$7 .venv/bin/python -m spirob_predictor.apps.lab_session --out "$out" --train "$3" --dev "$4" \
        --test "$5" --seed "$6" --domain-id "$7" --real-time-factor 2
  fi
  local found
  found=$(find "$out" -name execution.yaml | wc -l)
  [[ $found == "$expected" ]] || { echo "$out holds $found of $expected executions: delete it to record it again" >&2; exit 2; }
}
session $train 100 80 20 0 20 172
session $test 54 0 0 54 21 173
# evaluate OUT CKPT [options]: the physical protocol on the test split, unless OUT has its metrics.
evaluate() {
  local out=$1 ckpt=$2
  shift 2
  score "$out" --checkpoint "$ckpt" --data $test/test --observations markers --cov-reg-mm 0.556 \
      --rmse-per-repeat --align-commands 1.0 --samples 64 --steps 40 --solver euler --seed 0 --threads 1 \
      $figures --no-progress "$@"
}
mkdir -p bags/checkpoints/camera
for seed in ${SEEDS:-0}; do
  suffix=$([[ $seed == 0 ]] || echo "_s$seed")
  figures=$([[ $seed == 0 ]] || echo --no-figures)  # Table VI's seed 0 keeps its figures
  for model in ${MODELS:-flow cvae diffusion}; do
    ckpt=bags/checkpoints/camera/camera_${model}${suffix}.pt
    trained "$ckpt" || .venv/bin/spirob-train --config config/train/camera_${model}.yaml --data $train \
        --out "$ckpt" --seed "$seed" --threads 1 --no-progress
    # Flow models: the paper's truncated source; then once more untruncated (not the paper's
    # protocol): the truncation to [-1, 1] clips the rare large increments a curl's onset is made of.
    if [[ $model == flow* ]]; then
      evaluate results/camera_${model}${suffix} "$ckpt" --truncate
      evaluate results/camera_${model}_untruncated${suffix} "$ckpt"
    else
      evaluate results/camera_${model}${suffix} "$ckpt"
    fi
  done
  [[ " ${MODELS:-flow} " == *" flow "* ]] || continue  # the physics reference is the Flow checkpoint's fit
  ckpt=bags/checkpoints/camera/camera_flow${suffix}.pt
  [[ ! -f $ckpt ]] || evaluate results/camera_physics${suffix} "$ckpt" --physics
done
.venv/bin/spirob-tables --results results results/seeds --heldout-tables results/heldout_tables.yaml
