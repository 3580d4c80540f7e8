#!/usr/bin/env bash
# The friction members selected on a larger, fresh dev split (issue 13; the rule: dev64_rule.md
# beside this script, written before any of its scores). Stages, in order:
#
#   results/heldout_seeds_flow_online/dev64_trial.sh data     the splits (27 s each, not committed)
#   results/heldout_seeds_flow_online/dev64_trial.sh train    seeds 0-7, two side by side (31 min on 2026-12-24)
#   results/heldout_seeds_flow_online/dev64_trial.sh decide   rank, bundle, the decision (no held-out split)
#   results/heldout_seeds_flow_online/dev64_trial.sh report   held-out 7919 and 32452843, after the decision
#
# data: bags/dev64_friction_variation (generator seed 86028121, 64 test executions: the trainer's dev),
# bags/decide_friction_variation (179424673, 64: a decision split), bags/friction_variation_dev64 (the
# training folder: train/ of bags/friction_variation, dev/ the 64 above), and for the report
# bags/heldout2_friction_variation (32452843, 32; regenerated, its floor reads 15.12 mm as on 2026-12-23).
# Scores go through split_scores.sh (test protocol, K = 64, Euler 2; split_dev64_<what>.md here).
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-73} MUJOCO_GL=egl  # nothing here starts ROS
here=results/heldout_seeds_flow_online
config=flow_online_reach_w32_geo1_dev64
file=src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt
bundle=bags/checkpoints/heldout_seeds/${config}_best3of8_friction_variation.pt
members=()
for s in 0 1 2 3 4 5 6 7; do members+=(bags/checkpoints/heldout_seeds/${config}_s${s}_friction_variation.pt); done
make_split() {  # make_split FOLDER SEED TEST: spirob-dataset's friction split of generator seed SEED, unless made
  [[ -d $1/test ]] || .venv/bin/spirob-dataset --scenario friction_variation --out "$1" --train 1 --dev 1 \
      --test "$3" --seed "$2" --workers 2 --no-progress
}
case ${1:?stage: data, train, decide or report} in
  data)
    make_split bags/dev64_friction_variation 86028121 64
    make_split bags/decide_friction_variation 179424673 64
    mkdir -p bags/friction_variation_dev64
    ln -sfn ../friction_variation/train bags/friction_variation_dev64/train
    ln -sfn ../dev64_friction_variation/test bags/friction_variation_dev64/dev
    cp bags/friction_variation/robot.yaml bags/friction_variation_dev64/robot.yaml
    ;;
  train)
    pids=()
    for seeds in "0 2 4 6" "1 3 5 7"; do
      SCORE=0 STEPS=2 DATA=bags/friction_variation_dev64 CONFIG=$config SEEDS="$seeds" \
          $here/run.sh friction_variation > /tmp/${config}_$(echo $seeds | tr ' ' _).log 2>&1 &
      pids+=($!)
    done
    for pid in "${pids[@]}"; do wait "$pid" || { echo "a training queue failed: /tmp/${config}_*.log" >&2; exit 1; }; done
    ;;
  decide)
    NAME=dev64_members_select SPLIT=bags/select_friction_variation/test SEEDS=0 $here/split_scores.sh "${members[@]}" >/dev/null
    NAME=dev64_members_decide SPLIT=bags/decide_friction_variation/test SEEDS=0 $here/split_scores.sh "${members[@]}" >/dev/null
    mapfile -t best < <(.venv/bin/python - "${members[@]}" <<'PY'
import sys
from pathlib import Path
sys.path.insert(0, "results/heldout_seeds_flow_online")
from dev64_summary import together  # 5-s ES on the two decision splits, weighted by execution
ranked = sorted(sys.argv[1:], key=lambda m: together(Path(m).stem))  # stable: ties to the lower seed
for m in ranked:
    print(f"{Path(m).stem}: {together(Path(m).stem):.2f} mm", file=sys.stderr)
print("\n".join(sorted(ranked[:3])))
PY
)
    echo "members: ${best[*]}"
    [[ -f $bundle ]] || .venv/bin/spirob-ensemble --bf16 --out "$bundle" "${best[@]}"
    NAME=dev64_decision_select SPLIT=bags/select_friction_variation/test $here/split_scores.sh "$file" "$bundle"
    NAME=dev64_decision_decide SPLIT=bags/decide_friction_variation/test $here/split_scores.sh "$file" "$bundle"
    ;;
  report)
    make_split bags/heldout2_friction_variation 32452843 32
    NAME=dev64_report_heldout SPLIT=bags/heldout_friction_variation/test SEEDS="0 1 2 3 4 5" \
        $here/split_scores.sh "$file" "$bundle"
    NAME=dev64_report_heldout2 SPLIT=bags/heldout2_friction_variation/test SEEDS="0 1 2 3 4 5" \
        $here/split_scores.sh "$file" "$bundle"
    NAME=dev64_report_dev64 SPLIT=bags/dev64_friction_variation/test $here/split_scores.sh "$file" "$bundle"
    ;;
  *) echo "stage: data, train, decide or report" >&2; exit 2 ;;
esac
