#!/usr/bin/env bash
# The rules of results/heldout_paper_size/*_rule.md (solver, reach, select64, ...): paper-size models (training seeds
# SEEDS, default "0 1 2", both scenarios, bags/checkpoints/seeds/<model>_s<seed>_<scenario>.pt; for a seed ensemble,
# ensemble_rule.md, <seed> is the ensemble's index) scored with the test
# protocol (K = 64, mean history, evaluation seed EVAL_SEED, default 0, one thread) at each solver setting of
# SETTINGS (default "euler:40 euler:4"; solver:steps, or solver:steps:rho with the rollout's source
# correlated in time, --source-correlation rho, or solver:steps:rho:scale with its draws scaled,
# --source-scale scale, rho empty for independent draws: euler:40::1.1), on the splits of SPLITS (default "dev heldout test": dev,
# the decision; the held-out split, generator seed 7919; the own test split; or select, the third split
# bags/select_<scenario>/test, generator seed 104729, which no paper-size choice read) of the scenarios of SCENARIOS
# (default "friction_variation actuation_disturbance"); then results/heldout_paper_size/<TABLE>_<model>.md
# (TABLE default "solver"), the 5-s ES mean +/- sd over the seeds, one column pair per setting.
#
#   results/heldout_paper_size/solver_scores.sh flow_ema_from_reference [diffusion_v_ema_from_reference]
#   SETTINGS="euler:40 euler:4 midpoint:20" results/heldout_paper_size/solver_scores.sh flow_ema_from_reference
#   SPLITS=dev SETTINGS=euler:40 results/heldout_paper_size/solver_scores.sh flow_ema_from_reference_reach   (dev only)
#   TABLE=correlation_dev SPLITS=dev SETTINGS="euler:40 euler:40:0.3" results/heldout_paper_size/solver_scores.sh flow_ema_from_reference_select64
#   TABLE=source_scale_dev SPLITS=dev SETTINGS="euler:40 euler:40::1.1" results/heldout_paper_size/solver_scores.sh flow_ema_from_reference_select64
#
# Two at a time. Scores in results/heldout_paper_size/solver/<model>_s<seed>_<scenario>_<split>_<dir>/,
# dir steps<S> for Euler, midpoint<S> for the midpoint solver, with _rho<r> for a correlated source,
# _scale<s> for a scaled one and _eval<k> for an evaluation seed other than 0 (scored.py's folder).
set -euo pipefail
cd "$(dirname "$0")/../.."
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST   # nothing here starts ROS; house rule
(( $# >= 1 )) || { echo "give one or more model configs" >&2; exit 2; }
splits=${SPLITS:-dev heldout test}
seeds=${SEEDS:-0 1 2}
for s in $seeds; do
  [[ $s =~ ^[0-9]+$ ]] || { echo "SEEDS must be non-negative integers, got '$s'" >&2; exit 2; }
done
(( $(wc -w <<<"$seeds") >= 2 )) || { echo "SEEDS needs two seeds or more (a mean +/- sd), got '$seeds'" >&2; exit 2; }
scenarios=${SCENARIOS:-friction_variation actuation_disturbance}
export EVAL_SEED=${EVAL_SEED:-0}
[[ $EVAL_SEED =~ ^[0-9]+$ ]] || { echo "EVAL_SEED must be a non-negative integer, got '$EVAL_SEED'" >&2; exit 2; }
for sc in $scenarios; do
  [[ $sc == @(friction_variation|actuation_disturbance) ]] || { echo "unknown scenario '$sc' in SCENARIOS" >&2; exit 2; }
done
settings=${SETTINGS:-euler:40 euler:4}
for sp in $splits; do
  [[ $sp == @(dev|heldout|test|select) ]] || { echo "unknown split '$sp' in SPLITS (dev, heldout, test, select)" >&2; exit 2; }
done
one() {  # model scenario seed split solver:steps
  source results/trained.sh
  local ckpt=bags/checkpoints/seeds/$1_s$3_$2.pt data
  case $4 in dev) data=bags/$2/dev ;; heldout) data=bags/heldout_$2/test ;; test) data=bags/$2/test ;;
    select) data=bags/select_$2/test ;; esac
  trained "$ckpt" || { echo "$ckpt is not trained" >&2; exit 2; }
  local solver steps rho scale
  IFS=: read -r solver steps rho scale <<<"$5"
  local tag=; (( EVAL_SEED == 0 )) || tag=_eval$EVAL_SEED
  score results/heldout_paper_size/solver/$1_s$3_$2_$4_${solver/euler/steps}$steps${rho:+_rho$rho}${scale:+_scale$scale}$tag \
      --checkpoint "$ckpt" --data "$data" --samples 64 --solver "$solver" --steps "$steps" \
      ${rho:+--source-correlation "$rho"} ${scale:+--source-scale "$scale"} --seed "$EVAL_SEED" \
      --threads 1 --no-figures --no-progress >/dev/null
}
export -f one
for m in "$@"; do for sc in $scenarios; do for s in $seeds; do for sp in $splits; do
  for st in $settings; do echo "$m $sc $s $sp $st"; done; done; done; done; done | xargs -P 2 -n 5 bash -c 'one "$@"' _
.venv/bin/python - "$splits" "$settings" "$scenarios" "${TABLE:-solver}" "$EVAL_SEED" "$seeds" "$@" <<'PY'
import statistics
import sys
from pathlib import Path

sys.path.insert(0, "results/heldout_paper_size")
from scored import five_second  # noqa: E402

from spirob_predictor.checkpoint import read_checkpoint  # noqa: E402

splits, scenarios, table, models = sys.argv[1].split(), sys.argv[3].split(), sys.argv[4], sys.argv[7:]
eval_seed = int(sys.argv[5])
seeds = [int(s) for s in sys.argv[6].split()]
settings = [(s.split(":") + ["", ""])[:4] for s in sys.argv[2].split()]  # solver, steps, rho, scale ("": 0, 1)
root = Path("results/heldout_paper_size")
names = {"dev": "dev (the decision)", "heldout": "held-out (seed 7919)", "test": "own test split",
         "select": "third split (seed 104729)"}
seed_text = (f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1))
             else ", ".join(map(str, seeds)))


def checkpoints(model: str) -> list[dict]:
    """The model's checkpoints over the seeds and scenarios, each read once for the caption's facts."""
    return [read_checkpoint(f"bags/checkpoints/seeds/{model}_s{s}_{sc}.pt") for s in seeds for sc in scenarios]


def rollout_steps(ckpts: list[dict]) -> str:
    """The solver steps of the models' stage-2 training rollouts, as their configs hold them."""
    found = set()
    for ckpt in ckpts:
        for payload in ckpt["members"] if "members" in ckpt else [ckpt]:
            found.add("one decoder pass" if payload["model_type"] == "cvae"
                      else f"{payload['config']['train']['rollout_sample_steps']} sampler steps")
    return " / ".join(sorted(found))


def ensembles(model: str, ckpts: list[dict]) -> bool:
    """Whether the model's checkpoints are seed ensembles (ensemble_rule.md): their <seed> is the group's index."""
    found = {"members" in ckpt for ckpt in ckpts}
    if len(found) != 1:
        raise SystemExit(f"{model}: some checkpoints are seed ensembles and some are not")
    return found.pop()


for m in models:
    ckpts = checkpoints(m)
    over = (f"ensembles {seed_text} (each of three training seeds, ensemble_rule.md; each ensemble's in brackets)"
            if ensembles(m, ckpts) else f"training seeds {seed_text} (each seed's in brackets)")
    named = [f"{solver} {steps}" + (f" rho {rho}" if rho else "") + (f" scale {scale}" if scale else "")
             for solver, steps, rho, scale in settings]
    lines = [f"# {m}: {' against '.join(named)}", "",
             f"5-s ES (mm) of the test protocol (K = 64, mean history, evaluation seed {eval_seed}), mean +/- sd over "
             f"{over} and its ratio to the split's floor, with D and S90 (seed means), "
             "at each solver setting (the paper: "
             f"euler 40; the training rollouts: {rollout_steps(ckpts)}); the decision rules in this folder's *_rule.md. Written by "
             "results/heldout_paper_size/solver_scores.sh.", "",
             "| scenario | split | floor (mm) | " + " | ".join(f"{n} | D / S90" for n in named) + " |",
             "|---|---|---:|" + "---:|---:|" * len(named)]
    for sc in scenarios:
        for sp in splits:
            cells, floors = [], set()
            for solver, st, rho, scale in settings:
                runs = [five_second(m, s, sc, sp, solver, st, rho, eval_seed, scale) for s in seeds]
                es = [r["es_mm"] for r in runs]
                floors |= {round(r["floor_es_mm"], 6) for r in runs}  # the split's, whatever the model
                cells += [f"{statistics.mean(es):.2f} +/- {statistics.stdev(es):.2f} ({', '.join(f'{e:.2f}' for e in es)}; "
                          f"{statistics.mean(es) / runs[0]['floor_es_mm']:.2f}x)",
                          f"{statistics.mean(r['spread_ratio'] for r in runs):.2f} / "
                          f"{statistics.mean(r['s90_pct'] for r in runs):.1f} %"]
            if len(floors) != 1:
                raise SystemExit(f"{m} {sc} {sp}: the runs disagree on the split's floor {sorted(floors)}")
            lines.append(f"| {sc} | {names[sp]} | {floors.pop():.2f} | " + " | ".join(cells) + " |")
    (root / f"{table}_{m}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
PY
