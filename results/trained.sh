# Sourced by the results scripts (camera_run.sh, seeds/run_seeds.sh, heldout_paper_size/run.sh and
# those in heldout_seeds_flow_online/).
# trained CKPT: true once spirob-train has finished CKPT (train.minutes recorded), or CKPT is a seed
# ensemble (spirob-ensemble) of finished members. A stopped run leaves its best-so-far checkpoint,
# which must be trained again, not scored as a result.
trained() {
  [[ -f $1 ]] && .venv/bin/python -c 'import sys; from spirob_predictor.checkpoint import read_checkpoint
train = read_checkpoint(sys.argv[1])["train"]
done = [m.get("minutes") is not None for m in train["members"]] if "members" in train else ["minutes" in train]
sys.exit(0 if all(done) else 1)' "$1"
}
# train_seed MODEL SEED SCENARIO: config/train/MODEL.yaml on bags/SCENARIO with training seed SEED into
# bags/checkpoints/seeds/MODEL_sSEED_SCENARIO.pt (one thread), unless that checkpoint is trained already.
train_seed() {
  local ckpt=bags/checkpoints/seeds/$1_s$2_$3.pt
  trained "$ckpt" || .venv/bin/spirob-train --config config/train/$1.yaml --data bags/$3 --out "$ckpt" \
      --seed "$2" --threads 1 --no-progress
}
# score OUT ARGS...: spirob-evaluate ARGS into OUT, unless OUT already holds its metrics.json. The
# ensembles it saves (the raw draws, not committed) are dropped.
score() {
  local out=$1
  shift
  if [[ ! -f $out/metrics.json ]]; then
    .venv/bin/spirob-evaluate --out "$out" "$@" || return  # its status, with or without set -e
    rm -f "$out"/ensembles_*.npz
  fi
}
# score_protocol OUT CKPT DATA [ARGS...]: CKPT on the test split DATA with the test protocol of issue 13
# (K = 64, Euler 2, evaluation seed 0, one thread, no figures) into OUT; ARGS (e.g. --seed 1,
# --steps 40) are added to spirob-evaluate's and win.
score_protocol() {
  local out=$1 ckpt=$2 data=$3
  shift 3
  score "$out" --checkpoint "$ckpt" --data "$data" --samples 64 --steps 2 --solver euler --seed 0 --threads 1 \
      --no-figures --no-progress "$@"
}
# score_selection STEM CKPT SCENARIO [ARGS...]: CKPT on the two selection splits with the test protocol
# (score_protocol; ARGS as there): bags/<scenario>/dev into STEM_dev_euler2 and, where it exists, the
# third split bags/select_<scenario>/test into STEM_select_euler2 (heldout_seeds_flow_online/selection_es.py
# reads them).
score_selection() {
  local stem=$1 ckpt=$2 sc=$3 split data
  shift 3
  for split in dev select; do
    if [[ $split == dev ]]; then data=bags/$sc/dev; else data=bags/select_$sc/test; fi
    [[ -d $data ]] || continue
    score_protocol ${stem}_${split}_euler2 "$ckpt" "$data" "$@" || return
  done
}
# file_member BUNDLE I OUT: member I of the seed ensemble BUNDLE as a checkpoint of its own at OUT
# (spirob-ensemble --member), unless OUT is there already.
file_member() {
  [[ -f $3 ]] || .venv/bin/spirob-ensemble --member "$2" --out "$3" "$1"
}
# two_at_a_time CMD [ARGS...]: CMD (a command or one of these functions) in the background, two at
# once on the 2-core hosts: each second call waits for its pair. two_at_a_time_wait waits for the
# rest and returns 1 if any of them failed since the last wait.
_pair_pids=() _pair_failed=0
two_at_a_time() {
  local pid
  "$@" &
  _pair_pids+=($!)
  (( ${#_pair_pids[@]} == 2 )) || return 0
  for pid in "${_pair_pids[@]}"; do wait "$pid" || _pair_failed=1; done
  _pair_pids=()
}
two_at_a_time_wait() {
  local pid failed
  for pid in "${_pair_pids[@]}"; do wait "$pid" || _pair_failed=1; done
  failed=$_pair_failed _pair_pids=() _pair_failed=0
  return $failed
}
# score_variants OUT SC VARIANT...: sampling variants of shipped files on scenario SC, two runs at a
# time. Each VARIANT is one string "NAME CKPT [ARGS...]" (ARGS to spirob-evaluate, e.g. --source-scale
# 0.8). By default the selection protocol (score_selection) at evaluation seeds 0-2 into
# OUT/SC_NAME_eval<k>; with SPLITS=heldout the held-out split bags/heldout_SC/test at seeds 0-5 into
# OUT/SC_NAME_eval<k>_heldout_euler2 (the report, read after the decision), where FP32=1 samples in
# float32 (--no-bf16, as a host without AVX512-BF16 does) into folders ending _fp32. selection_es.py's
# variant_table reads both.
score_variants() {
  local out=$1 sc=$2 variant name ckpt k rc=0 tag=${FP32:+_fp32}
  local -a words args fp32=(${FP32:+--no-bf16})
  shift 2
  if [[ -n ${FP32:-} && ${SPLITS:-select} != heldout ]]; then
    echo "score_variants: FP32=1 is for the held-out report (SPLITS=heldout); selection scores use the files' own precision" >&2
    return 2
  fi
  mkdir -p "$out"
  local -a seeds=(0 1 2)
  [[ ${SPLITS:-select} != heldout ]] || seeds=(0 1 2 3 4 5)
  for variant in "$@"; do
    read -ra words <<< "$variant"
    name=${words[0]} ckpt=${words[1]} args=("${words[@]:2}")
    for k in "${seeds[@]}"; do
      if [[ ${SPLITS:-select} == heldout ]]; then
        two_at_a_time score_protocol "$out/${sc}_${name}_eval${k}_heldout_euler2$tag" "$ckpt" \
            "bags/heldout_$sc/test" --seed $k "${args[@]}" "${fp32[@]}"
      else
        two_at_a_time score_selection "$out/${sc}_${name}_eval${k}" "$ckpt" "$sc" --seed $k "${args[@]}"
      fi
    done
  done
  two_at_a_time_wait || rc=1
  (( rc == 0 )) || echo "score_variants: a score failed (its message above); no table from a partial grid" >&2
  return $rc
}
