#!/usr/bin/env bash
# Seed ensembles of the online Flow (issue 13: the seed spread): for each scenario, the
# checkpoints of run.sh's seeds grouped in threes ({0,1,2}, {3,4,5}, {6,7,8}; SIZE=6: in sixes,
# {0..5}, ...) are bundled by spirob-ensemble into one checkpoint each (an equal-weight mixture:
# the K = 64 samples split 22/21/21, or 11/11/11/11/10/10, over the members; BEST=3 SIZE=6: the
# three of the six seeds with the lowest dev ES, the trainer's own selection score in run.sh's
# <config>_s<seed>_<scenario>_train.json, so the members are chosen on dev only; with RANK=splits
# instead: each member's test-protocol 5-s ES on dev and on the third selection split
# bags/select_<scenario>/test together, weighted by execution, both never trained on), then scored
# like the single seeds: spirob-evaluate on
# bags/heldout_<scenario>/test (generator seed 7919) at Euler 2 (the checkpoint's default), on
# bags/<scenario>/dev and, where it exists, on bags/select_<scenario>/test (the selection splits).
# Then the table (results/seeds/seed_summary.py --heldout-online).
#
#   CONFIG=flow_online_ema ENSEMBLES="0 1" results/heldout_seeds_flow_online/ensembles.sh [scenario ...]
#
#   CONFIG=flow_online_reach_w32 SIZE=6 ENSEMBLES=0 results/heldout_seeds_flow_online/ensembles.sh
#   CONFIG=flow_online_reach_w32 SIZE=6 BEST=3 ENSEMBLES=0 results/heldout_seeds_flow_online/ensembles.sh
#   CONFIG=flow_online_reach_w32_geo1 SIZE=6 BEST=3 RANK=splits ENSEMBLES=0 .../ensembles.sh friction_variation
#
# Ensemble e has seeds SIZE e .. SIZE e + SIZE - 1 (SIZE default 3, ENSEMBLES default "0 1 2"); it
# needs run.sh's checkpoints of those seeds (CONFIG=... SEEDS="0 1 2 3 4 5" run.sh for ENSEMBLES="0 1").
# Names: <config>_ens<e>_<scenario> for threes, <config>_x<SIZE>_ens<e>_<scenario> otherwise,
# <config>_best<BEST>of<SIZE>_ens<e>_<scenario> with BEST (..._best<BEST>of<SIZE>_splits_... with
# RANK=splits; each member's selection scores in <member>_{dev,select}_euler2/).
# Existing files are kept.
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
scenarios=("${@:-friction_variation actuation_disturbance}")
config=${CONFIG:-flow_online_ema}
size=${SIZE:-3}
best=${BEST:-}
rank=${RANK:-dev_train}
[[ $rank == dev_train || $rank == splits ]] || { echo "RANK is dev_train or splits, not $rank" >&2; exit 2; }
source results/trained.sh
if [[ -n $best && $rank == splits ]]; then tag=_best${best}of${size}_splits
elif [[ -n $best ]]; then tag=_best${best}of$size; elif [[ $size == 3 ]]; then tag=; else tag=_x$size; fi
for sc in ${scenarios[@]}; do
  for e in ${ENSEMBLES:-0 1 2}; do
    members=()
    for ((s = size * e; s < size * (e + 1); s++)); do
      members+=(bags/checkpoints/heldout_seeds/${config}_s${s}_${sc}.pt)
    done
    for m in "${members[@]}"; do test -f "$m" || { echo "$m missing: run run.sh first" >&2; exit 2; }; done
    if [[ -n $best && $rank == splits ]]; then  # each member on both selection splits first
      test -d bags/select_$sc/test || { echo "bags/select_$sc/test missing (RANK=splits)" >&2; exit 2; }
      for m in "${members[@]}"; do
        score_selection results/heldout_seeds_flow_online/$(basename "$m" .pt) "$m" "$sc"
      done
    fi
    if [[ -n $best ]]; then  # the BEST lowest scores (RANK), ties to the lower seed
      mapfile -t members < <(.venv/bin/python - "$best" "$rank" "${members[@]}" <<'PY'
import json, sys
from pathlib import Path
best, rank, members = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
here = Path("results/heldout_seeds_flow_online")
sys.path.insert(0, str(here))
from selection_es import selection_scores
def dev_train(m):
    record = here / (Path(m).stem + "_train.json")
    if not record.is_file():
        sys.exit(f"{record} missing: run run.sh first")
    return json.loads(record.read_text())["dev_es_mm"]
def splits(m):  # 5-s ES on dev and the third split, weighted by execution
    return selection_scores(here / Path(m).stem)["es"]
key = {"dev_train": dev_train, "splits": splits}[rank]
for m in sorted(members, key=key):
    print(f"{Path(m).stem}: {key(m):.2f}", file=sys.stderr)
for m in sorted(sorted(members, key=key)[:best]):
    print(m)
PY
)
      echo "ensembles.sh: $sc members (lowest $rank): ${members[*]}"
    fi
    name=${config}${tag}_ens${e}_${sc}
    ckpt=bags/checkpoints/heldout_seeds/${name}.pt
    test -f "$ckpt" || .venv/bin/spirob-ensemble --out "$ckpt" "${members[@]}"
    score_protocol results/heldout_seeds_flow_online/${name}_euler2 "$ckpt" bags/heldout_$sc/test
    score_selection results/heldout_seeds_flow_online/$name "$ckpt" "$sc"
  done
done
.venv/bin/python results/seeds/seed_summary.py --heldout-online
