#!/usr/bin/env bash
# Old and new side by side in one run: a bench script at an earlier commit (a temporary git
# worktree, its packages first on PYTHONPATH, the same .venv) and at the working tree,
# interleaved ROUNDS times so that both see the same moments of a noisy machine. Each bench
# prints its own yardstick.
#
#   bench/compare_revisions.sh REV [ROUNDS] -- bench/bench_predictor_speed.py --paths compiled ...
#
# e.g. the next-step change of the compiled rollout (README, "Sampling speed"):
#   bench/compare_revisions.sh 3941d9d 2 -- bench/bench_predictor_speed.py --checkpoints \
#     src/spirob_predictor/spirob_predictor/data/flow_online_friction_variation.pt --settings euler:2 \
#     --paths compiled --threads 1 2 --repeats 3
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench/compare_revisions.sh REV [ROUNDS] -- SCRIPT [ARGS...]}; shift
rounds=2
if [[ ${1:-} != -- ]]; then rounds=$1; shift; fi
[[ ${1:-} == -- ]] || { echo "usage: bench/compare_revisions.sh REV [ROUNDS] -- SCRIPT [ARGS...]" >&2; exit 2; }
shift
script=${1:?no bench script given}; shift
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-132}  # house rule, if the bench starts ROS
old=$(mktemp -d)
trap 'git worktree remove --force "$old" >/dev/null 2>&1 || rm -rf "$old"' EXIT
git worktree add --detach --force "$old" "$rev" >/dev/null
oldpath=$(printf "%s:" "$old"/src/*/ | sed 's/:$//')
oldscript=$old/$script
if [[ ! -f $oldscript ]]; then  # a bench written after REV: this tree's script on REV's packages
  echo "$script is not in $rev: timing $rev's packages with the working tree's script"
  oldscript=$script
fi
for round in $(seq "$rounds"); do
  echo "=== old ($rev) round $round"
  PYTHONPATH=$oldpath .venv/bin/python "$oldscript" "$@"
  echo "=== new (working tree) round $round"
  .venv/bin/python "$script" "$@"
done
