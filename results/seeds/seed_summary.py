"""Mean and spread over training seeds of Flow, its ablations and the CVAE (results/seeds/run_seeds.sh).

Why: one training seed per configuration (the paper's protocol) leaves the orderings of
Tables III-IV to one draw of initialisation, data order and dev selection; three seeds say
which differences are larger than that draw.

    .venv/bin/python results/seeds/seed_summary.py [--results results]

Seed 0 is results/<model>_<scenario>/ (make reproduce), seeds 1 and 2 are
results/seeds/<model>_s<seed>_<scenario>/; a trial config (TRIALS: flow_reach) has all three
there. Writes results/seeds/summary.{md,json}.

    .venv/bin/python results/seeds/seed_summary.py --heldout-online

The online Flow (config/train/flow_online.yaml) over training seeds 0, 1, 2 on the held-out
test splits (results/heldout_seeds_flow_online/run.sh): its dev score (the selection metric)
and the held-out metrics at Euler 2 (its default) and 40; writes
results/heldout_seeds_flow_online/{table.md,summary.json}.

    .venv/bin/python results/seeds/seed_summary.py --camera

Table VI (results/camera_run.sh) per test input over training seeds: results/camera_seeds.{md,json}.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

#: Trial configs that make reproduce does not run: every seed, 0 included, under results/seeds/.
TRIALS = ("flow_reach", "flow_windows16", "flow_ema", "flow_select_euler40", "diffusion_v", "flow_ema_head192",
          "diffusion_v_ema", "flow_ema_from_reference", "diffusion_v_ema_from_reference", "cvae_from_reference")
#: The summary's rows: make reproduce's models (seed 0 in results/<model>_<scenario>/), then the trials.
MODELS = ("flow", "flow_no_physics", "flow_short_history", "cvae", "diffusion") + TRIALS
SCENARIOS = ("friction_variation", "actuation_disturbance")
METRICS = (("5s", "es_mm", "5-s ES (mm)", 2), ("5s", "es_to_floor", "5-s ES / floor", 2),
           ("5s", "shape_mm", "5-s Shape (mm)", 2), ("5s", "spread_ratio", "5-s D", 2),
           ("5s", "s90_pct", "5-s S90 (%)", 1), ("one_step", "es_mm", "one-step ES (mm)", 3))


#: The online Flow over training seeds on the held-out splits (results/heldout_seeds_flow_online/run.sh).
HELDOUT_ONLINE, ONLINE_SEEDS, ONLINE_STEPS = "heldout_seeds_flow_online", tuple(range(12)), (2, 40)
#: configs whose seeds ensembles.sh bundles in threes ({0,1,2}, {3,4,5}, {6,7,8}), scored at Euler 2.
ENSEMBLE_CONFIGS, ENSEMBLES = ("flow_online_ema", "flow_online_reach", "flow_online_reach_long",
                              "flow_online_reach_w32", "flow_online_reach_w32_more_data",
                              "flow_online_reach_w32_short_stage1", "flow_online_reach_w32_geo1",
                              "flow_online_reach_w32_geo05"), (0, 1, 2)
#: Other bundles of ensembles.sh, (config, name tag, table label): SIZE=6 (<config>_x6_ens<e>) and
#: SIZE=6 BEST=3 (the three of six seeds with the lowest dev ES: <config>_best3of6_ens<e>; RANK=splits: the
#: lowest ES on dev and the third split together, <config>_best3of6_splits_ens<e>).
OTHER_ENSEMBLES = (("flow_online_reach_w32", "_x6", "x6"), ("flow_online_reach_w32", "_best3of6", "best 3 of 6"),
                   ("flow_online_reach_w32", "_best3of6_splits", "best 3 of 6 on dev + third split"),
                   ("flow_online_reach_w32_geo1", "_best3of6_splits", "best 3 of 6 on dev + third split"))
#: config/train/<name>.yaml run by that script (CONFIG=<name>): the shipped online Flow, then trials.
ONLINE_CONFIGS = ("flow_online", "flow_online_long", "flow_online_ema", "flow_online_lite", "flow_online_reach",
                  "flow_online_reach_long", "flow_online_reach_w32", "flow_online_reach_w32_more_data",
                  "flow_online_reach_w32_short_stage1", "flow_online_reach_w32_geo1", "flow_online_reach_w32_geo05",
                  "flow_online_reach_w32_geo015", "flow_online_reach_w32_k8", "flow_online_reach_w32_rho065",
                  "flow_online_reach_w32_long", "flow_online_reach_w32_geo2", "flow_online_reach_w32_from_reference",
                  "flow_online_reach_w32_geo1_from_reference")


def cell(values: np.ndarray, digits: int) -> str:
    """mean +/- sd (per-seed values)."""
    spread = f" +/- {values.std(ddof=1):.{digits}f}" if len(values) > 1 else ""
    return f"{values.mean():.{digits}f}{spread} ({', '.join(f'{v:.{digits}f}' for v in values)})"


def stats(values: np.ndarray) -> dict:
    return {"values": values.tolist(), "mean": float(values.mean()),
            "std": float(values.std(ddof=1)) if len(values) > 1 else None}


def write_summary(summary: dict, lines: list[str], json_path: Path, md_path: Path, empty: str) -> int:
    """Write and print a table (exit 0), or say why there is none (exit 2)."""
    if not summary:
        print(f"seed_summary: {empty}", file=sys.stderr)
        return 2
    json_path.write_text(json.dumps(summary, indent=2))
    md_path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


def heldout_online(results: Path) -> int:
    """results/heldout_seeds_flow_online/{table.md,summary.json} from its per-seed folders."""
    folder = results / HELDOUT_ONLINE
    summary: dict = {}
    lines = ["# The online Flow over three training seeds on the held-out test splits", "",
             "Written by `results/seeds/seed_summary.py --heldout-online` (commands: "
             "`results/heldout_seeds_flow_online/run.sh`). `config/train/<config>.yaml` (flow_online: the "
             "online Flow first shipped; flow_online_long: its stage-2 trial with rollout windows up to 64 "
             "transitions; flow_online_ema: its weights averaged over about two epochs; flow_online_lite: "
             "the same averaging on a cheaper model; flow_online_reach: flow_online_ema with stage-2 rollouts "
             "that first sample up to 120 or 284 transitions without gradient, reaching 5 s; flow_online_reach_long: "
             "the same with four more epochs at the 5-s reach; flow_online_reach_w32: its last two epochs at "
             "32-transition windows instead of 16; flow_online_reach_w32_more_data: that on 256 training executions, "
             "friction only, `bags/friction_variation_train256`, stage 1 at the same steps; its single rows' dev ES is on that folder's dev; "
             "flow_online_reach_w32_short_stage1: 20 stage-1 epochs instead of 60; flow_online_reach_w32_geo1: "
             "the stage-2 rollout Energy Score weighted up, geo_grad_ratio 1.0 instead of 0.3, the friction "
             "file since 2026-12-20 evening; flow_online_reach_w32_geo05 and _geo015: the same at 0.5 and 0.15; flow_online_reach_w32_k8: 8 samples a history in stage 2's Energy Score over 16 histories; flow_online_reach_w32_rho065: its training rollouts and its own sampling with the source correlated in time, sampling.source_correlation 0.65; flow_online_reach_w32_long: flow_online_reach_w32 with four more stage-2 epochs at window 32; flow_online_reach_w32_geo2: geo_grad_ratio 2.0; flow_online_reach_w32_from_reference and flow_online_reach_w32_geo1_from_reference: the generated increment measured from the physics reference, model.increment_base reference; the former's seeds 5, 4, 0 the actuation file since 2026-12-23) trained with `--seed` 0, 1, 2 (n: those run) on `bags/<scenario>` (train/dev from "
             "generator seed 0), each selected on dev "
             "by the trainer (dev ES: its selection score, 5 s, 4 starts x 32 samples at Euler 2); scored on "
             "`bags/heldout_<scenario>/test` (generator seed 7919, 32 executions) with spirob-evaluate, "
             "K = 64, mean initial 0.5-s history, 300 transitions, evaluation seed 0, Euler 2 (the "
             "checkpoint's default sampling, what predictor_node runs) and Euler 40. Each cell: mean +/- sd "
             "over the seeds (n), then the per-seed values (seeds 0, 1, 2 or those run). Floor: the split's leave-one-out "
             "floor (`floor_es_mm` of metrics.json), the same for every seed. Rows `<config> x3`: seed "
             "ensembles (`results/heldout_seeds_flow_online/ensembles.sh`: seeds {0,1,2}, {3,4,5}, {6,7,8} "
             "bundled by spirob-ensemble, K = 64 split 22/21/21; `x6`: seeds 0-5, K split "
             "11/11/11/11/10/10; `best 3 of 6`: the three of seeds 0-5 with the lowest dev ES, the trainer's "
             "selection score; `best 3 of 6 on dev + third split`: the three with the lowest 5-s ES of the test "
             "protocol on dev and `bags/select_<scenario>/test` together, weighted by execution), n = ensembles; their dev ES is "
             "spirob-evaluate's 5-s ES on the dev split (the test protocol, 1 start per command).", ""]
    header = ("| scenario | config | Euler steps | n | dev ES (mm) | 5-s ES (mm) | floor (mm) | ES / floor | 5-s D | "
              "5-s S90 (%) | 5-s Shape (mm) | one-step ES (mm) |")
    lines += [header, "|---|---|---:|---:|" + "---:|" * 8]
    # (scenario, config, steps, ensembles.sh's name tag or None for single seeds, label)
    rows = [(sc, c, n, None, c) for sc in SCENARIOS for c in ONLINE_CONFIGS for n in ONLINE_STEPS]
    rows += [(sc, c, 2, "", f"{c} x3") for sc in SCENARIOS for c in ENSEMBLE_CONFIGS]
    rows += [(sc, c, 2, tag, f"{c} {label}") for sc in SCENARIOS for c, tag, label in OTHER_ENSEMBLES]
    for scenario, config, steps, tag, label in sorted(rows, key=lambda r: SCENARIOS.index(r[0])):
        ensemble = tag is not None
        name = config + (tag or "")
        if ensemble:
            runs = {e: folder / f"{name}_ens{e}_{scenario}_euler{steps}" for e in ENSEMBLES}
        else:
            runs = {s: folder / f"{config}_s{s}_{scenario}_euler{steps}" for s in ONLINE_SEEDS}
        runs = {s: f for s, f in runs.items() if (f / "metrics.json").is_file()}
        if not runs:
            continue
        metrics = {s: json.loads((f / "metrics.json").read_text()) for s, f in runs.items()}
        if ensemble:
            dev_files = {e: folder / f"{name}_ens{e}_{scenario}_dev_euler{steps}" / "metrics.json" for e in runs}
            train = {e: {"dev_es_mm": json.loads(f.read_text())["mean"]["5s"]["es_mm"]}
                     for e, f in dev_files.items() if f.is_file()}
        else:
            train = {s: json.loads((folder / f"{config}_s{s}_{scenario}_train.json").read_text())
                     for s in runs if (folder / f"{config}_s{s}_{scenario}_train.json").is_file()}
        seeds = sorted(runs)
        get = lambda h, k: np.array([float(metrics[s]["mean"][h].get(k) or np.nan) for s in seeds])  # noqa: E731
        entry = {"config": f"config/train/{config}.yaml", "seeds": seeds, "steps": steps,
                 "test_split": metrics[seeds[0]].get("test_split"),
                 "dev_es_mm": stats(np.array([train[s]["dev_es_mm"] for s in seeds if s in train])),
                 "training_min": [train[s].get("minutes") for s in seeds if s in train]}
        for horizon, key in (("5s", "es_mm"), ("5s", "floor_es_mm"), ("5s", "es_to_floor"),
                             ("5s", "spread_ratio"), ("5s", "s90_pct"), ("5s", "shape_mm"), ("one_step", "es_mm")):
            entry[f"{horizon}.{key}"] = stats(get(horizon, key))
        summary[f"{name}_ens_{scenario}_euler{steps}" if ensemble else f"{config}_{scenario}_euler{steps}"] = entry
        dev = np.array(entry["dev_es_mm"]["values"])
        floor = get("5s", "floor_es_mm")
        lines.append(f"| {scenario} | {label} | {steps} | {len(seeds)} | {cell(dev, 2) if len(dev) else ''} | "
                     f"{cell(get('5s', 'es_mm'), 2)} | {floor.mean():.2f} | {cell(get('5s', 'es_to_floor'), 2)} | "
                     f"{cell(get('5s', 'spread_ratio'), 2)} | {cell(get('5s', 's90_pct'), 1)} | "
                     f"{cell(get('5s', 'shape_mm'), 2)} | {cell(get('one_step', 'es_mm'), 3)} |")
    return write_summary(summary, lines, folder / "summary.json", folder / "table.md", f"no results under {folder}")


#: Table VI's models (results/camera_run.sh): results/camera_<model>/ is seed 0, camera_<model>_s<seed>/ the others.
CAMERA_MODELS, CAMERA_SEEDS = ("flow", "cvae", "diffusion", "physics", "flow_fm_truncated", "diffusion_v",
                               "flow_reach", "flow_untruncated", "flow_reach_untruncated", "flow_gaussian",
                               "flow_gaussian_untruncated", "flow_fm_truncated_untruncated"), (0, 1, 2)
CAMERA_METRICS = (("shape_mm", 2), ("es_mm", 2), ("es_to_floor", 2), ("spread_ratio", 3), ("m90_pct", 1),
                  ("s90_pct", 1))


def camera(results: Path) -> int:
    """results/camera_seeds.{md,json}: Table VI per test input over the training seeds found."""
    summary: dict = {}
    lines = ["# Table VI through the camera pipeline over training seeds", "",
             "Written by `results/seeds/seed_summary.py --camera` (commands: `results/camera_run.sh`). "
             "Physical protocol on `bags/camera_20hz_test/test` (54 lab_session executions, 27 per held-out "
             "profile, through rendered frames and camera_node), scored on valid markers: K = 64, mean initial "
             "0.5-s history, 100 transitions (5 s at 20 Hz), RMSE per repeat, (0.556 mm)^2 covariance "
             "regularisation, 40 solver steps, Flow's source truncated to [-1, 1]. Each cell: mean +/- sd over "
             "the training seeds (n), then the per-seed values (seeds 0, 1, 2); the physics reference is each "
             "Flow checkpoint's fit. Floor: each test repeat scored against the other repeats of its input "
             "(the same for every seed).", "",
             "| input | model | n | RMSE (mm) | ES (mm) | ES / floor | D | M90 (%) | S90 (%) | floor (mm) |",
             "|---|---|---:|" + "---:|" * 7]
    for model in CAMERA_MODELS:
        runs = {s: results / (f"camera_{model}" + (f"_s{s}" if s else "")) / "metrics.json" for s in CAMERA_SEEDS}
        metrics = {s: json.loads(f.read_text()) for s, f in runs.items() if f.is_file()}
        if not metrics:
            continue
        seeds = sorted(metrics)
        # Test inputs 1, 2 in label order, as spirob-tables' Table VI (labels: profile names, or
        # command_<i> from evaluations before groups were named by profile).
        commands = {s: sorted(metrics[s]["commands"]) for s in seeds}
        if len({len(c) for c in commands.values()}) != 1:
            raise SystemExit(f"seed_summary: camera_{model}: seeds have different inputs {commands}")
        for number in range(len(commands[seeds[0]])):
            label = f"{number + 1} ({max(c[number] for c in commands.values())})"
            per = [metrics[s]["commands"][commands[s][number]]["metrics"]["5s"] for s in seeds]
            entry = {"seeds": seeds}
            cells = []
            for key, digits in CAMERA_METRICS:
                values = np.array([float(m.get(key) if m.get(key) is not None else np.nan) for m in per])
                entry[key] = stats(values)
                cells.append(cell(values, digits))
            summary[f"{model}_input{number + 1}"] = entry
            lines.append(f"| {label} | {model} | {len(seeds)} | " + " | ".join(cells) +
                         f" | {per[0].get('floor_es_mm', float('nan')):.2f} |")
    return write_summary(summary, lines, results / "camera_seeds.json", results / "camera_seeds.md",
                         f"no results/camera_<model>/ under {results}")


def seed_folders(results: Path, model: str, scenario: str) -> dict[int, Path]:
    folders = {} if model in TRIALS else {0: results / f"{model}_{scenario}"}
    folders.update({s: results / "seeds" / f"{model}_s{s}_{scenario}" for s in ((0, 1, 2) if model in TRIALS else (1, 2))})
    return {s: f for s, f in folders.items() if (f / "metrics.json").is_file()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--heldout-online", action="store_true",
                        help="the online Flow's seeds on the held-out splits (results/heldout_seeds_flow_online/)")
    parser.add_argument("--camera", action="store_true",
                        help="Table VI's models over seeds (results/camera_<model>[_s<seed>]/)")
    args = parser.parse_args(argv)
    if args.camera:
        return camera(args.results)
    if args.heldout_online:
        return heldout_online(args.results)
    summary: dict = {}
    lines = ["# Flow, its ablations and the CVAE over three training seeds", "",
             "Written by `results/seeds/seed_summary.py` (commands: `results/seeds/run_seeds.sh`). Each cell: "
             "mean +/- standard deviation over the seeds found (n), then the per-seed values (seeds 0, 1, 2). "
             "Protocol of the paper (K = 64, 40 Euler steps, mean initial history, 300 transitions), "
             "evaluation seed 0. ES / floor: over the test split's floor (`spirob_predictor.evaluation.floor`: "
             "each test repeat scored against the other repeats of its command), the same for every seed.", ""]
    header = "| scenario | model | n | " + " | ".join(m[2] for m in METRICS) + " |"
    lines += [header, "|---|---|---:|" + "---:|" * len(METRICS)]
    for scenario in SCENARIOS:
        for model in MODELS:
            folders = seed_folders(args.results, model, scenario)
            if not folders:
                continue
            per_seed = {s: json.loads((f / "metrics.json").read_text())["mean"] for s, f in folders.items()}
            entry = {"seeds": sorted(per_seed)}
            cells = []
            for horizon, key, _, digits in METRICS:
                values = np.array([float(per_seed[s][horizon].get(key) or np.nan) for s in sorted(per_seed)])
                entry[f"{horizon}.{key}"] = {"values": values.tolist(), "mean": float(values.mean()),
                                             "std": float(values.std(ddof=1)) if len(values) > 1 else None}
                spread = f" +/- {values.std(ddof=1):.{digits}f}" if len(values) > 1 else ""
                cells.append(f"{values.mean():.{digits}f}{spread} ({', '.join(f'{v:.{digits}f}' for v in values)})")
            summary[f"{model}_{scenario}"] = entry
            lines.append(f"| {scenario} | {model} | {len(per_seed)} | " + " | ".join(cells) + " |")
    out = args.results / "seeds"
    out.mkdir(parents=True, exist_ok=True)
    return write_summary(summary, lines, out / "summary.json", out / "summary.md", f"no results under {args.results}")


if __name__ == "__main__":
    sys.exit(main())
