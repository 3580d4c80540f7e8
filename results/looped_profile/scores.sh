#!/usr/bin/env bash
# The looped-profile trial's scores (rule.md): CHECKPOINT, the test protocol at the file's own sampling
# (K = 64, Euler 2, one thread; score_protocol in results/trained.sh) from rollout starts 0.5, 3.5 and
# 6.5 s, into results/looped_profile/<label>_<split>_start<index>_eval<seed>/.
#
#   results/looped_profile/scores.sh LABEL CHECKPOINT dev       (the decision: evaluation seeds 0-2;
#       looped dev at the three starts, bags/select_${sc}/test at 0.5 s)
#   results/looped_profile/scores.sh LABEL CHECKPOINT heldout   (after it: the held-out looped split, seeds 0-5)
#   results/looped_profile/scores.sh LABEL CHECKPOINT dev --source-scale 0.8   (more spirob-evaluate arguments)
#   then: .venv/bin/python results/looped_profile/summary.py
#   SCENARIO=actuation_disturbance results/looped_profile/scores.sh ...   (another scenario, actuation_rule.md:
#       bags/<scenario>_looped, bags/select_<scenario>, bags/heldout_<scenario>_looped; into
#       results/looped_profile/<scenario>/, summary.py <scenario>)
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
source results/trained.sh
label=$1 ckpt=$2 stage=$3
shift 3   # the rest: spirob-evaluate arguments for every score
sc=${SCENARIO:-friction_variation}
out=results/looped_profile
[[ $sc == friction_variation ]] || out=$out/$sc
mkdir -p "$out"
case $stage in
  dev)
    for seed in 0 1 2; do
      for start in 30 210 390; do
        score_protocol $out/${label}_looped_dev_start${start}_eval${seed} "$ckpt" bags/${sc}_looped/dev \
            --seed $seed --start $start "$@"
      done
      score_protocol $out/${label}_select_start30_eval${seed} "$ckpt" bags/select_${sc}/test --seed $seed "$@"
    done ;;
  heldout)
    for seed in 0 1 2 3 4 5; do
      for start in 30 210 390; do
        score_protocol $out/${label}_looped_heldout_start${start}_eval${seed} "$ckpt" \
            bags/heldout_${sc}_looped/test --seed $seed --start $start "$@"
      done
    done ;;
  *) echo "stage must be dev or heldout, got $stage" >&2; exit 2 ;;
esac
