# Sourced by the results scripts (camera_run.sh, seeds/run_seeds.sh, heldout_seeds_flow_online/run.sh,
# heldout_paper_size/run.sh).
# trained CKPT: true once spirob-train has finished CKPT (train.minutes recorded). A stopped run
# leaves its best-so-far checkpoint, which must be trained again, not scored as a result.
trained() {
  [[ -f $1 ]] && .venv/bin/python -c 'import sys; from spirob_predictor.checkpoint import read_checkpoint
sys.exit(0 if "minutes" in read_checkpoint(sys.argv[1])["train"] else 1)' "$1"
}
# score OUT ARGS...: spirob-evaluate ARGS into OUT, unless OUT already holds its metrics.json. The
# ensembles it saves (the raw draws, not committed) are dropped.
score() {
  local out=$1
  shift
  if [[ ! -f $out/metrics.json ]]; then
    .venv/bin/spirob-evaluate --out "$out" "$@"
    rm -f "$out"/ensembles_*.npz
  fi
}
