#!/usr/bin/env bash
# The online Flow (config/train/flow_online.yaml, the node's model) over three training seeds on
# the held-out test splits (issue 13): per scenario and seed, spirob-train on bags/<scenario>
# (train, dev: generator seed 0; selection on dev as the trainer does), then spirob-evaluate on
# bags/heldout_<scenario>/test (generator seed 7919, reproduce.HELDOUT_TEST_SEED; created by
# `python -m spirob_predictor.apps.reproduce` or spirob-dataset --seed 7919) at the checkpoint's
# own sampling (Euler 2) and at Euler 40, K = 64, evaluation seed 0, into
# results/heldout_seeds_flow_online/flow_online_s<seed>_<scenario>_euler<steps>/; then the table
# (results/seeds/seed_summary.py --heldout-online -> table.md, summary.json here).
#
#   results/heldout_seeds_flow_online/run.sh [scenario ...]   (default: both simulated scenarios)
#   CONFIG=flow_online_long SEEDS="0 1" results/heldout_seeds_flow_online/run.sh friction_variation
#       (a trial config, config/train/<CONFIG>.yaml, and its seeds: <CONFIG>_s<seed>_<scenario>_...)
#   STEPS=2 ...   (score at these Euler step counts only; default "2 40")
#   DATA=bags/friction_variation_train256 CONFIG=flow_online_reach_w32_more_data ... friction_variation
#       (train on another dataset folder of that scenario; the scoring splits stay the same)
#   SCORE=0 ...   (train and record the dev selection only: no held-out scores, no table)
#
# Existing checkpoints and metrics are kept (delete them to redo a run).
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
scenarios=("${@:-friction_variation actuation_disturbance}")
config=${CONFIG:-flow_online}
for sc in ${scenarios[@]}; do
  test -d bags/heldout_$sc/test || { echo "bags/heldout_$sc/test missing (generator seed 7919)" >&2; exit 2; }
  for seed in ${SEEDS:-0 1 2}; do
    name=${config}_s${seed}_${sc}
    ckpt=bags/checkpoints/heldout_seeds/${name}.pt
    if ! trained "$ckpt"; then
      .venv/bin/spirob-train --config config/train/${config}.yaml --data "${DATA:-bags/$sc}" --out "$ckpt" \
          --seed "$seed" --threads 1 --no-progress
    fi
    record=results/heldout_seeds_flow_online/${name}_train.json   # the dev selection, kept beside the results
    if [[ ! -f $record ]]; then
      .venv/bin/python -c 'import hashlib, json, sys; from spirob_predictor.checkpoint import read_checkpoint
t = read_checkpoint(sys.argv[1])["train"]; keep = ("epoch", "dev_es_mm", "minutes", "epochs", "parameters")
rec = {"checkpoint": sys.argv[1], "sha256": hashlib.sha256(open(sys.argv[1], "rb").read()).hexdigest()[:16],
       "seed": int(sys.argv[2]), **{k: t.get(k) for k in keep}}
open(sys.argv[3], "w").write(json.dumps(rec, indent=2) + "\n")' "$ckpt" "$seed" "$record"
    fi
    [[ ${SCORE:-1} == 0 ]] && continue
    for steps in ${STEPS:-2 40}; do
      score_protocol results/heldout_seeds_flow_online/${name}_euler${steps} "$ckpt" bags/heldout_$sc/test \
          --steps "$steps"
    done
  done
done
[[ ${SCORE:-1} == 0 ]] || .venv/bin/python results/seeds/seed_summary.py --heldout-online
