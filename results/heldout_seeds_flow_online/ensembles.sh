#!/usr/bin/env bash
# Seed ensembles of the online Flow (issue 13: the seed spread): for each scenario, the
# checkpoints of run.sh's seeds grouped in threes ({0,1,2}, {3,4,5}, {6,7,8}) are bundled by
# spirob-ensemble into one checkpoint each (an equal-weight mixture: the K = 64 samples split
# 22/21/21 over the members), then scored like the single seeds: spirob-evaluate on
# bags/heldout_<scenario>/test (generator seed 7919) at Euler 2 (the checkpoint's default), and
# on bags/<scenario>/dev (the selection of the shipped ensemble: dev only). Then the table
# (results/seeds/seed_summary.py --heldout-online).
#
#   CONFIG=flow_online_ema ENSEMBLES="0 1" results/heldout_seeds_flow_online/ensembles.sh [scenario ...]
#
# Ensemble e has seeds 3e, 3e+1, 3e+2 (default ENSEMBLES="0 1 2"); it needs run.sh's checkpoints of
# those seeds (CONFIG=... SEEDS="0 1 2 3 4 5" run.sh for ENSEMBLES="0 1"). Existing files are kept.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
scenarios=("${@:-friction_variation actuation_disturbance}")
config=${CONFIG:-flow_online_ema}
for sc in ${scenarios[@]}; do
  for e in ${ENSEMBLES:-0 1 2}; do
    members=()
    for s in $((3 * e)) $((3 * e + 1)) $((3 * e + 2)); do
      members+=(bags/checkpoints/heldout_seeds/${config}_s${s}_${sc}.pt)
    done
    for m in "${members[@]}"; do test -f "$m" || { echo "$m missing: run run.sh first" >&2; exit 2; }; done
    name=${config}_ens${e}_${sc}
    ckpt=bags/checkpoints/heldout_seeds/${name}.pt
    test -f "$ckpt" || .venv/bin/spirob-ensemble --out "$ckpt" "${members[@]}"
    for split in heldout dev; do
      if [[ $split == heldout ]]; then data=bags/heldout_$sc/test; out=results/heldout_seeds_flow_online/${name}_euler2
      else data=bags/$sc/dev; out=results/heldout_seeds_flow_online/${name}_dev_euler2; fi
      if [[ ! -f $out/metrics.json ]]; then
        .venv/bin/spirob-evaluate --checkpoint "$ckpt" --data "$data" --out "$out" \
            --samples 64 --steps 2 --solver euler --seed 0 --threads 1 --no-figures --no-progress
        rm -f "$out"/ensembles_*.npz
      fi
    done
  done
done
.venv/bin/python results/seeds/seed_summary.py --heldout-online
