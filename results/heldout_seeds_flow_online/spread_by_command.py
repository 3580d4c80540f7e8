"""Whose spread the models reproduce, command by command (issue 13's unmet goals: the online
friction file too wide on `curl` and off-centre on `curl_chirp`; on actuation the paper-size Flow
behind the CVAE).

For each checkpoint, its 5-s ensemble on the held-out split (the test protocol: K = 64, the
repeats' mean history, evaluation seed 0, the checkpoint's own sampling; spirob-evaluate, kept in
bags/spread_by_command/, not committed) beside three sets of real repeats of the same command:
the held-out split's own (generator seed 7919), the models' training split (seed 0) and the large
reference of generator seed 49979687 (training_split_as_ensemble.py's; 128 a command, 256 for
actuation). Per command:

- D against each set of repeats (spread_ratio: mean pairwise RMS body distance of the ensemble over
  that of the repeats). D against the training split says whether a model spreads as the data it
  learnt from; against the reference, as the generator.
- the mean's offset (shape RMSE of the ensemble mean against the held-out repeats' mean, mm) beside
  the same for the reference's mean: what 16 held-out repeats' own sampling noise gives.

Writes spread_by_command_<scenario>.md and fig_spread_by_command_<scenario>.png (the spread and the
mean's offset along the 5 s). Needs bags/heldout_<scenario>, bags/<scenario> and
bags/reference_<scenario> (the commands in training_split_as_ensemble.py's docstring); the other
test splits of the scenario on disk (friction: bags/select_friction_variation, seed 104729, and the
dev64 trial's, dev64_trial.sh data) are read where they exist.

    .venv/bin/python results/heldout_seeds_flow_online/spread_by_command.py --scenario friction_variation
    .venv/bin/python results/heldout_seeds_flow_online/spread_by_command.py --scenario actuation_disturbance \
        --over-trial-ensembles   (8-11 min more: the ES before and after 3 s over the trials' ensembles and seeds)
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from spirob_predictor.evaluation.metrics import energy_score_mm, shape_rmse_mm, spread_ratio  # noqa: E402
from tqdm import tqdm  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "results" / "heldout_paper_size"))
from floor_by_split import windows  # noqa: E402
from scored import CHOSEN_RHO, NAMES  # noqa: E402  (the paper-size trials' models and their sampling)

BAGS = ROOT / "bags"
SEEDS = BAGS / "checkpoints" / "seeds"
DATA = ROOT / "src/spirob_predictor/spirob_predictor/data"
RATE_HZ = 60.0  # both simulated scenarios' sample rate
MM = 1e3
LATE_S, FAR_FACTOR = 4.0, 5.0  # the settled last second; a far sample is 5x farther than any repeat
SPLIT_S = 3.0  # the ES before and after 3 s: actuation's snap-through spread has peaked and fallen by then


def checkpoints(scenario: str) -> dict[str, tuple[Path, int, str]]:
    """label: (checkpoint, Euler steps, source correlation: "" for the file's own), each sampled as it
    ships or as its trial chose (the trials' ensembles at scored.CHOSEN_RHO, passed to spirob-evaluate
    as heldout_paper_size/ensembles.sh does: their files record independent draws)."""
    trials = {f"{name}, best trial (x3 ensemble 0{rho_label(stem, scenario)})": (trial_ensemble(stem, 0, scenario), 40,
                                                                           CHOSEN_RHO[scenario][stem])
              for stem, name in NAMES.items()}
    if scenario == "friction_variation":
        return {"online file (shipped)": (DATA / "flow_online_friction_variation.pt", 2, ""),
                "online, dev64 bundle (not shipped)":
                    (BAGS / "checkpoints/heldout_seeds/flow_online_reach_w32_geo1_dev64_best3of8_friction_variation.pt", 2, ""),
                "paper-size Flow (shipped, flow.yaml)": (DATA / "flow_friction_variation.pt", 40, ""), **trials}
    return {"online file (shipped)": (DATA / f"flow_online_{scenario}.pt", 2, ""),
            "paper-size Flow (flow.yaml seed 0)": (SEEDS / f"flow_s0_{scenario}.pt", 40, ""), **trials}


def rho_label(stem: str, scenario: str) -> str:
    rho = CHOSEN_RHO[scenario][stem]
    return f", source correlation {rho}" if rho else ""


def trial_ensemble(stem: str, group: int, scenario: str) -> Path:
    """The paper-size trials' seed ensemble of seeds 3 group .. 3 group + 2 (heldout_paper_size/ensembles.sh)."""
    return SEEDS / f"{stem}_x3_s{group}_{scenario}.pt"


def other_splits(scenario: str) -> dict[str, Path]:
    """The scenario's other test splits on disk (for the means' table)."""
    named = {"third split": BAGS / f"select_{scenario}" / "test", "decision split": BAGS / f"decide_{scenario}" / "test",
             "dev64": BAGS / f"dev64_{scenario}" / "test"}
    return {k: v for k, v in named.items() if v.is_dir()}


def ensembles(ckpt: Path, steps: int, split: Path, rho: str = "", seed: int = 0) -> dict[str, np.ndarray]:
    """Per command, the checkpoint's predicted positions [K, H, J, 2] (m) on the held-out split."""
    out = cache(ckpt, split, rho, seed)
    if not (out / "metrics.json").is_file():
        subprocess.run([str(ROOT / ".venv/bin/spirob-evaluate"), "--checkpoint", str(ckpt), "--data", str(split),
                        "--out", str(out), "--samples", "64", "--steps", str(steps), "--seed", str(seed), "--threads", "1",
                        "--no-figures", "--no-progress", *(["--source-correlation", rho] if rho else [])], check=True,
                       env={**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}, stdout=subprocess.DEVNULL)
    return {f.stem.removeprefix("ensembles_"): np.load(f)["predicted"] for f in sorted(out.glob("ensembles_*.npz"))}


def cache(ckpt: Path, split: Path, rho: str = "", seed: int = 0) -> Path:
    """Where spirob-evaluate's ensembles of ckpt on split are kept (not committed)."""
    return (BAGS / "spread_by_command" / split.parent.name
            / (ckpt.stem + (f"_rho{rho}" if rho else "") + (f"_seed{seed}" if seed else "")))


def es_split(predicted: np.ndarray, measured: np.ndarray, split_at: int) -> tuple[float, float, float]:
    """One command's ES (mm) over the whole window, before split_at and from it."""
    return (energy_score_mm(predicted, measured), energy_score_mm(predicted[:, :split_at], measured[:, :split_at]),
            energy_score_mm(predicted[:, split_at:], measured[:, split_at:]))


def es_parts(ens: dict[str, np.ndarray], repeats: dict[str, np.ndarray], split_at: int) -> tuple[float, float, float]:
    """es_split, each part the mean over the commands."""
    parts = [es_split(p, repeats[c], split_at) for c, p in ens.items()]
    return tuple(float(np.mean(v)) for v in zip(*parts))


def trial_es_parts(sc: str, split: Path, repeats: dict[str, np.ndarray], split_at: int) -> list[str]:
    """Table rows: each trial model's ES parts, mean +/- sd over its three ensembles x evaluation seeds 0-2."""
    jobs = [(stem, trial_ensemble(stem, g, sc), seed) for stem in NAMES for g in range(3) for seed in range(3)]
    for _, ckpt, _ in jobs:
        if not ckpt.is_file():
            raise SystemExit(f"{ckpt} is missing (heldout_paper_size/ensembles.sh)")
    with ThreadPoolExecutor(2) as pool:  # two one-thread spirob-evaluate processes at a time
        done = list(tqdm(pool.map(lambda j: es_parts(ensembles(j[1], 40, split, CHOSEN_RHO[sc][j[0]], j[2]), repeats,
                                                     split_at), jobs), total=len(jobs), desc="trial ensembles"))
    rows = []
    for stem, name in NAMES.items():
        v = np.array([d for (s, _, _), d in zip(jobs, done) if s == stem])
        rows.append(f"| {name}{rho_label(stem, sc)} | "
                    + " | ".join(f"{m:.2f} +/- {sd:.2f}" for m, sd in zip(v.mean(0), v.std(0, ddof=1))) + " |")
    return rows


def spread_along(x: np.ndarray) -> np.ndarray:
    """Mean pairwise RMS body distance (mm) at each step [H] of positions [N, H, J, 2]."""
    n = len(x)
    total = np.zeros(x.shape[1])
    for i in range(n - 1):
        total += np.sqrt(((x[i + 1:] - x[i]) ** 2).sum(-1).mean(-1)).sum(0)
    return total * MM / (n * (n - 1) / 2)


def rms_to(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """RMS body distance (mm) over the window of every x to every y: [len(x), len(y)]."""
    return np.sqrt(((x[:, None] - y[None]) ** 2).sum(-1).mean((-1, -2))) * MM


def nearest_other(y: np.ndarray) -> float:
    """The largest distance (mm) from a repeat to its nearest other repeat."""
    d = rms_to(y, y)
    np.fill_diagonal(d, np.inf)
    return float(d.min(1).max())


def offset_along(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """RMS body distance (mm) between the two sets' means at each step [H]."""
    return np.sqrt(((x.mean(0) - y.mean(0)) ** 2).sum(-1).mean(-1)) * MM


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=("friction_variation", "actuation_disturbance"), default="friction_variation")
    parser.add_argument("--over-trial-ensembles", action="store_true",
                        help="also the ES before and after 3 s of the paper-size trials over their three seed ensembles "
                             "and evaluation seeds 0-2 (27 more spirob-evaluate runs at 40 steps)")
    args = parser.parse_args(argv)
    sc = args.scenario
    split = BAGS / f"heldout_{sc}" / "test"
    chosen = checkpoints(sc)
    for ckpt, _, _ in chosen.values():
        if not ckpt.is_file():
            raise SystemExit(f"{ckpt} is missing (its command is in the README / data/README.md)")
    sets = {"held-out": windows(split), "training split": windows(BAGS / sc / "train"),
            "reference": windows(BAGS / f"reference_{sc}" / "train")}
    models = {label: ensembles(ckpt, steps, split, rho) for label, (ckpt, steps, rho) in chosen.items()}
    commands = list(sets["held-out"])
    for label, ens in models.items():
        if set(ens) != set(commands):
            raise SystemExit(f"{label}: commands {sorted(ens)} against the split's {sorted(commands)}")
    for f in sorted(cache(next(iter(chosen.values()))[0], split).glob("ensembles_*.npz")):  # the online file's
        measured = np.load(f)["measured"]  # spirob-evaluate's scored window is the one windows() cuts
        if not np.allclose(measured, sets["held-out"][f.stem.removeprefix("ensembles_")], atol=1e-9):
            raise SystemExit(f"{f}: its measured window is not the held-out repeats' window")
    lines = [f"# Whose spread the {sc} models reproduce, command by command (spread_by_command.py)", "",
             f"Held-out {sc} split (generator seed 7919), 5-s window after the common 0.5-s history. Each "
             "row's ensemble (K = 64, mean history, evaluation seed 0, its own sampling; the paper-size trials at "
             "the source correlation each chose, heldout_paper_size/correlation_rule.md) or set of real repeats "
             "against three sets of repeats of the same command: D (spread_ratio, mean pairwise RMS body distance "
             "over the repeats') against the held-out repeats (the goal's D), the training split (what the models "
             "learnt from) and the large reference of generator seed 49979687 (the generator), then the "
             "offset of its mean from the held-out repeats' mean (shape RMSE of the means, mm).", "",
             "| command | ensemble or repeats | D vs held-out | D vs training split | D vs reference | mean's offset (mm) |",
             "|---|---|---:|---:|---:|---:|"]
    rows = {**{f"{k} repeats": v for k, v in sets.items() if k != "held-out"}, **models}
    for cmd in commands:
        for label, data in rows.items():
            x = data[cmd]
            d = [spread_ratio(x, s[cmd]) for s in sets.values()]
            lines.append(f"| {cmd} | {label} | " + " | ".join(f"{v:.2f}" for v in d)
                         + f" | {shape_rmse_mm(x, sets['held-out'][cmd]):.2f} |")
    lines += ["", f"The last second ({LATE_S:g}-5 s), where the repeats have settled: the spread (mean pairwise RMS "
              "body distance, mm) of the held-out repeats and of each ensemble, and of the ensemble without its far "
              f"samples: those whose nearest held-out repeat is more than {FAR_FACTOR:g}x as far as any repeat's "
              "nearest other repeat (none of the repeats is). First, both spreads at the step where the repeats "
              "spread widest.", "",
              "| command | ensemble | widest: t (s), repeats', ensemble's spread | last second: repeats' spread "
              "| ensemble's spread | far samples (of 64) | spread without them |",
              "|---|---|---|---:|---:|---:|---:|"]
    curves = {"held-out repeats": sets["held-out"], "training split repeats": sets["training split"],
              "reference repeats": sets["reference"], **models}
    spreads = {label: {cmd: spread_along(data[cmd]) for cmd in commands} for label, data in curves.items()}
    late = slice(int(round(LATE_S * RATE_HZ)) - 1, None)
    for cmd in commands:
        along = spreads["held-out repeats"][cmd]
        widest = int(along.argmax())
        rep = sets["held-out"][cmd][:, late]
        far_mm = FAR_FACTOR * nearest_other(rep)
        for label, ens in models.items():
            x = ens[cmd][:, late]
            far = rms_to(x, rep).min(1) > far_mm
            lines.append(f"| {cmd} | {label} | {(widest + 1) / RATE_HZ:.2f}, {along[widest]:.1f}, "
                         f"{spreads[label][cmd][widest]:.1f} | {along[late].mean():.1f} | "
                         f"{spreads[label][cmd][late].mean():.1f} | {int(far.sum())} | {spread_along(x[~far]).mean():.1f} |")
    split_at = int(round(SPLIT_S * RATE_HZ))
    lines += ["", f"Where the 5-s ES is lost: each ensemble's Energy Score (mm) over the whole window, its first "
              f"{SPLIT_S:g} s and the rest (the same ES, on that part of the window only).", "",
              f"| command | ensemble | 0-5 s | 0-{SPLIT_S:g} s | {SPLIT_S:g}-5 s |", "|---|---|---:|---:|---:|"]
    for cmd in commands:
        for label, ens in models.items():
            lines.append(f"| {cmd} | {label} | "
                         + " | ".join(f"{v:.2f}" for v in es_split(ens[cmd], sets["held-out"][cmd], split_at)) + " |")
    if args.over_trial_ensembles:
        lines += ["", f"The same over the paper-size trials' three seed ensembles each (seeds 0-2, 3-5, 6-8) x evaluation "
                  f"seeds 0-2: mean +/- sd over the nine, each the mean over the commands.", "",
                  f"| model | 0-5 s | 0-{SPLIT_S:g} s | {SPLIT_S:g}-5 s |", "|---|---:|---:|---:|",
                  *trial_es_parts(sc, split, sets["held-out"], split_at)]
    means = {**sets, **{k: windows(v) for k, v in other_splits(sc).items()}}
    lines += ["", "The mean's offset (shape RMSE of the means over the 5 s, mm) from each split's repeats' mean: "
              "the models' rollouts start from the held-out repeats' mean history, the other splits' repeats from "
              "their own, so a row of data reads what a split's mean moves by between generator draws.", "",
              "| command | ensemble or repeats | " + " | ".join(means) + " |", "|---|---|" + "---:|" * len(means)]
    for cmd in commands:
        for label, data in {**{f"{k} repeats": v for k, v in means.items()}, **models}.items():
            lines.append(f"| {cmd} | {label} | " + " | ".join(f"{shape_rmse_mm(data[cmd], m[cmd]):.2f}"
                                                          for m in means.values()) + " |")
    (HERE / f"spread_by_command_{sc}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))

    fig, axes = plt.subplots(2, len(commands), figsize=(max(8.0, 6.0 * len(commands)), 8.5), sharex=True,
                             squeeze=False)
    t = np.arange(1, sets["held-out"][commands[0]].shape[1] + 1) / RATE_HZ
    styles = {"held-out repeats": ("k", "-", 2.4), "training split repeats": ("tab:gray", "--", 2.0),
              "reference repeats": ("tab:gray", ":", 2.0)}
    colors = iter(plt.cm.tab10.colors)
    for label in models:
        styles[label] = (next(colors), "-", 1.3)
    for col, cmd in enumerate(commands):
        for label, data in curves.items():
            c, ls, lw = styles[label]
            axes[0, col].plot(t, spreads[label][cmd], color=c, ls=ls, lw=lw, label=label)
            if label != "held-out repeats":
                axes[1, col].plot(t, offset_along(data[cmd], sets["held-out"][cmd]), color=c, ls=ls, lw=lw)
        axes[0, col].set_title(f"{cmd}: spread (mean pairwise RMS body distance)")
        axes[1, col].set_title(f"{cmd}: offset of the mean from the held-out repeats' mean")
        axes[1, col].set_xlabel("time after the 0.5-s history (s)")
        for row in range(2):
            axes[row, col].set_ylabel("mm")
            axes[row, col].grid(alpha=0.3)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=8)
    fig.suptitle(f"Held-out {sc} split (seed 7919):\neach ensemble's spread and mean against real repeats")
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    fig.savefig(HERE / f"fig_spread_by_command_{sc}.png", dpi=110)
    print(f"wrote {HERE / f'spread_by_command_{sc}.md'} and fig_spread_by_command_{sc}.png")


if __name__ == "__main__":
    main()
