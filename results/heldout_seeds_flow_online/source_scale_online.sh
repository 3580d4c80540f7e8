#!/usr/bin/env bash
# source_scale_online_rule.md: the shipped online file of SCENARIO sampled at source scales 0.8-1.3
# (spirob-evaluate --source-scale), scored with the selection protocol (score_variants in
# results/trained.sh: dev and the third split, Euler 2, the file's own sampling otherwise) at evaluation
# seeds 0-2, then the decision table (source_scale_online.py). s = 1 is the shipped file as scored by
# projection_limits_online.sh. SPLITS=heldout SCALE=s scores the held-out split at scale s, evaluation
# seeds 0-5 (the report); FP32=1 with it samples in float32 (--no-bf16, as a host without AVX512-BF16
# does), folders *_fp32.
#   results/heldout_seeds_flow_online/source_scale_online.sh friction_variation
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
sc=$1
file=src/spirob_predictor/spirob_predictor/data/flow_online_$sc.pt
if [[ ${SPLITS:-select} == heldout ]]; then
  scales=("${SCALE:?SPLITS=heldout needs SCALE=<the scale to report>}")
else
  scales=(0.8 0.9 1.1 1.2 1.3)
fi
variants=()
for s in "${scales[@]}"; do variants+=("scale$s $file --source-scale $s"); done
score_variants results/heldout_seeds_flow_online/source_scale "$sc" "${variants[@]}"
.venv/bin/python results/heldout_seeds_flow_online/source_scale_online.py "$sc" ${FP32:+_fp32}
