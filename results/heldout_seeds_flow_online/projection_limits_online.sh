#!/usr/bin/env bash
# projection_limits_rule.md, the shipped online files: each file and its copy with the data limits
# (spirob-ensemble --data-limits bags/<scenario> --out bags/checkpoints/datalimits/<file>.pt <file>)
# scored side by side with the selection protocol (score_selection: dev and the third split, Euler 2,
# the file's own sampling) at evaluation seeds 0-2, then the decision table
# (projection_limits_online.py). SPLITS=heldout scores the held-out split instead, seeds 0-5 (the report);
# FP32=1 with it samples in float32 (--no-bf16, as a host without AVX512-BF16 does), folders *_fp32.
#   results/heldout_seeds_flow_online/projection_limits_online.sh friction_variation
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
sc=$1
file=flow_online_$sc.pt
out=results/heldout_seeds_flow_online/projection_limits
# The files as shipped before this rule (the actuation file has been re-bundled with the data limits since c690d2f).
declare -A ckpt=([nominal]=bags/checkpoints/datalimits/nominal_$file [data]=bags/checkpoints/datalimits/$file)
mkdir -p bags/checkpoints/datalimits
[[ -f ${ckpt[nominal]} ]] || git show 86feab8:src/spirob_predictor/spirob_predictor/data/$file > "${ckpt[nominal]}"
[[ -f ${ckpt[data]} ]] || .venv/bin/spirob-ensemble --data-limits bags/$sc --out "${ckpt[data]}" "${ckpt[nominal]}"
jobs=()
fp32=() tag=
[[ -z ${FP32:-} ]] || { fp32=(--no-bf16); tag=_fp32; }
if [[ ${SPLITS:-select} == heldout ]]; then
  for limits in nominal data; do for k in 0 1 2 3 4 5; do
    score_protocol $out/${sc}_${limits}_eval${k}_heldout_euler2$tag "${ckpt[$limits]}" bags/heldout_$sc/test --seed $k "${fp32[@]}" &
    jobs+=($!); (( ${#jobs[@]} % 2 )) || wait
  done; done
else
  for limits in nominal data; do for k in 0 1 2; do
    score_selection $out/${sc}_${limits}_eval${k} "${ckpt[$limits]}" "$sc" --seed $k &
    jobs+=($!); (( ${#jobs[@]} % 2 )) || wait
  done; done
fi
wait
.venv/bin/python results/heldout_seeds_flow_online/projection_limits_online.py "$sc" $tag
