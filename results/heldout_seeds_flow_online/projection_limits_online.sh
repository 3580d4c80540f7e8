#!/usr/bin/env bash
# projection_limits_rule.md, the shipped online files: each file and its copy with the data limits
# (spirob-ensemble --data-limits bags/<scenario> --out bags/checkpoints/datalimits/<file>.pt <file>)
# scored side by side with the selection protocol (score_variants in results/trained.sh: dev and the
# third split, Euler 2, the file's own sampling) at evaluation seeds 0-2, then the decision table
# (projection_limits_online.py). SPLITS=heldout scores the held-out split instead, seeds 0-5 (the report);
# FP32=1 with it samples in float32 (--no-bf16, as a host without AVX512-BF16 does), folders *_fp32.
#   results/heldout_seeds_flow_online/projection_limits_online.sh friction_variation
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
sc=$1
file=flow_online_$sc.pt
# The files as shipped before this rule (the actuation file has been re-bundled with the data limits since c690d2f).
nominal=bags/checkpoints/datalimits/nominal_$file data=bags/checkpoints/datalimits/$file
mkdir -p bags/checkpoints/datalimits
[[ -f $nominal ]] || git show 86feab8:src/spirob_predictor/spirob_predictor/data/$file > "$nominal"
[[ -f $data ]] || .venv/bin/spirob-ensemble --data-limits bags/$sc --out "$data" "$nominal"
score_variants results/heldout_seeds_flow_online/projection_limits "$sc" "nominal $nominal" "data $data"
.venv/bin/python results/heldout_seeds_flow_online/projection_limits_online.py "$sc" ${FP32:+_fp32}
