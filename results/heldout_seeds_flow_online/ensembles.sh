#!/usr/bin/env bash
# Seed ensembles of the online Flow (issue 13: the seed spread): for each scenario, the
# checkpoints of run.sh's seeds grouped in threes ({0,1,2}, {3,4,5}, {6,7,8}; SIZE=6: in sixes,
# {0..5}, ...) are bundled by spirob-ensemble into one checkpoint each (an equal-weight mixture:
# the K = 64 samples split 22/21/21, or 11/11/11/11/10/10, over the members; BEST=3 SIZE=6: the
# three of the six seeds with the lowest dev ES, the trainer's own selection score in run.sh's
# <config>_s<seed>_<scenario>_train.json, so the members are chosen on dev only), then scored
# like the single seeds: spirob-evaluate on
# bags/heldout_<scenario>/test (generator seed 7919) at Euler 2 (the checkpoint's default), and
# on bags/<scenario>/dev (the selection of the shipped ensemble: dev only). Then the table
# (results/seeds/seed_summary.py --heldout-online).
#
#   CONFIG=flow_online_ema ENSEMBLES="0 1" results/heldout_seeds_flow_online/ensembles.sh [scenario ...]
#
#   CONFIG=flow_online_reach_w32 SIZE=6 ENSEMBLES=0 results/heldout_seeds_flow_online/ensembles.sh
#   CONFIG=flow_online_reach_w32 SIZE=6 BEST=3 ENSEMBLES=0 results/heldout_seeds_flow_online/ensembles.sh
#
# Ensemble e has seeds SIZE e .. SIZE e + SIZE - 1 (SIZE default 3, ENSEMBLES default "0 1 2"); it
# needs run.sh's checkpoints of those seeds (CONFIG=... SEEDS="0 1 2 3 4 5" run.sh for ENSEMBLES="0 1").
# Names: <config>_ens<e>_<scenario> for threes, <config>_x<SIZE>_ens<e>_<scenario> otherwise,
# <config>_best<BEST>of<SIZE>_ens<e>_<scenario> with BEST.
# Existing files are kept.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
scenarios=("${@:-friction_variation actuation_disturbance}")
config=${CONFIG:-flow_online_ema}
size=${SIZE:-3}
best=${BEST:-}
if [[ -n $best ]]; then tag=_best${best}of$size; elif [[ $size == 3 ]]; then tag=; else tag=_x$size; fi
for sc in ${scenarios[@]}; do
  for e in ${ENSEMBLES:-0 1 2}; do
    members=()
    for ((s = size * e; s < size * (e + 1); s++)); do
      members+=(bags/checkpoints/heldout_seeds/${config}_s${s}_${sc}.pt)
    done
    for m in "${members[@]}"; do test -f "$m" || { echo "$m missing: run run.sh first" >&2; exit 2; }; done
    if [[ -n $best ]]; then  # the BEST lowest dev ES of the trainer's records, ties to the lower seed
      mapfile -t members < <(.venv/bin/python - "$best" "${members[@]}" <<'PY'
import json, sys
from pathlib import Path
best, members = int(sys.argv[1]), sys.argv[2:]
def dev(m):
    record = Path("results/heldout_seeds_flow_online") / (Path(m).stem + "_train.json")
    if not record.is_file():
        sys.exit(f"{record} missing: run run.sh first")
    return json.loads(record.read_text())["dev_es_mm"]
for m in sorted(sorted(members, key=dev)[:best]):
    print(m)
PY
)
      echo "ensembles.sh: $sc members (lowest dev ES): ${members[*]}"
    fi
    name=${config}${tag}_ens${e}_${sc}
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
