"""The paper's simulation comparison by one command: datasets, training, evaluation, tables.

    python -m spirob_predictor.apps.reproduce [--scenarios friction_variation,actuation_disturbance]
        [--models flow,cvae,diffusion,flow_short_history,flow_no_physics] [--quick]
        [--data SCENARIO=FOLDER ...] [--results results] [--force]

Per scenario: generate the dataset with ``spirob-dataset`` (skipped when the folder already
holds robot.yaml and train/dev/test, or when ``--data`` names a folder of your own bags).
Final numbers are on a held-out test split: train and dev come from generator seed ``--seed``
(``bags/<scenario>``), the scored test split from ``--test-seed`` (default 7919, a seed no
training or dev split uses) in ``bags/heldout_<scenario>/test``; metrics.json records the
split and its seed (``test_split``). With ``--data`` the folder's own test split is scored
unless ``--test-data SCENARIO=SPLIT_FOLDER`` names another.
Per model and scenario: train (``spirob-train``'s Trainer, config ``config/train/<base>.yaml``;
the ablations are the Flow config with one override each, so nothing else can differ), then
evaluate (``spirob-evaluate``) into ``results/<model>_<scenario>/``, measure Table V's timings
into its ``timing.json`` and finally regenerate the tables (``spirob-tables``' code, with
``results/seeds`` and ``results/heldout_tables.yaml`` where present) into
``results/README-tables.md``. A model whose checkpoint, training record, metrics and timing
exist for the same effective config is skipped, so training can be spread over sessions; an
interrupted training resumes from its state file. Every trained configuration is appended to
``results/tuning.json`` / ``tuning.md`` (what was tried per model). All seeds are fixed.

``--quick`` runs the ``*_tiny.yaml`` configs for a few steps (``--debug`` training) on small
datasets: a smoke test of the whole pipeline in about a minute, not results.
Exit codes: 0 done, 2 bad arguments or inputs (a message says which), 1 a stage failed.
"""
from __future__ import annotations

import argparse
import fcntl
import datetime as _dt
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
import yaml

from spirob_description import NominalMechanics, forward_kinematics
from spirob_msgs_py.bags import read_bag_arrays

from ..checkpoint import load_forecaster, read_checkpoint
from ..config import ConfigError, ExperimentConfig, _merge
from ..evaluation import cli
from ..evaluation.tables import SCENARIOS, write_tables
from ..physics.reference import physics_identity
from ..training.trainer import Trainer, state_path_for
from ..variants import TRAINED, ablation_of, names

SIM_SCENARIOS = ("friction_variation", "actuation_disturbance")
#: Generator seed of the held-out test splits (train/dev: --seed): no training or dev split uses it.
HELDOUT_TEST_SEED = 7919
#: What reproduce trains (spirob_predictor.variants: the models, then the ablations).
MODELS: tuple[str, ...] = TRAINED
#: train.* keys that make up the training budget: equal for every model (checked).
BUDGET_KEYS = ("seed", "batch_size", "stage1_epochs", "rollout_windows", "rollout_epochs", "rollout_steps_per_epoch",
               "rollout_batch", "rollout_samples", "rollout_sample_steps", "val_starts", "val_horizon", "val_samples",
               "val_sample_steps", "debug_steps")
#: Table V's timing setup: 64 states / trajectories, 300 transitions.
TIMING_SAMPLES, TIMING_HORIZON = 64, 300


class ReproduceError(Exception):
    """Bad arguments or inputs; reported with exit code 2."""


@dataclass
class Settings:
    """One reproduce run (the parsed command line)."""

    scenarios: list[str]
    models: list[str]
    quick: bool = False
    bags: Path = Path("bags")
    results: Path = Path("results")
    checkpoints: Path = Path("bags/checkpoints")
    config_dir: Path = Path("config/train")
    data: dict[str, Path] = field(default_factory=dict)
    test_data: dict[str, Path] = field(default_factory=dict)
    force: bool = False
    seed: int = 0
    test_seed: int = HELDOUT_TEST_SEED
    samples: int = 64
    counts: tuple[int, int, int] = (64, 16, 32)
    progress: bool = True
    retime: bool = False

    @property
    def suffix(self) -> str:
        return "_tiny" if self.quick else ""


# --- configs ---------------------------------------------------------------------------
def config_sha(config_dict: dict) -> str:
    """Short hash of an effective config without its run name, so one configuration trained
    on two scenarios counts as one configuration tried. It also covers what the config points
    to: the nominal mechanics file's values and the physics reference's fitted terms, so a
    change to either retrains."""
    content = {k: v for k, v in config_dict.items() if k != "name"}
    identity = physics_identity(NominalMechanics.load((config_dict.get("physics") or {}).get("mechanics")))
    content["_mechanics"], content["_physics_terms"] = identity["mechanics"], identity["terms"]
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:12]


def model_config(settings: Settings, model: str, scenario: str) -> tuple[ExperimentConfig, Path]:
    """(ExperimentConfig, config file) of ``model``: ``<model>[_tiny].yaml`` where it exists,
    else (an ablation without its own tiny file) its base's tiny file plus the ablation's
    override, read from the ablation's own config (variants.ablation_of)."""
    if model not in MODELS:
        raise ReproduceError(f"unknown model {model!r}; known {list(MODELS)}")
    own = settings.config_dir / f"{model}{settings.suffix}.yaml"
    path, overrides = own, {}
    if not own.is_file():
        try:
            base, overrides = ablation_of(settings.config_dir / f"{model}.yaml")
        except (OSError, ValueError) as exc:
            raise ReproduceError(f"{own} does not exist and {model} is no ablation of another config: {exc}") from None
        path = settings.config_dir / f"{base}{settings.suffix}.yaml"
    try:
        raw = ExperimentConfig.load(path).to_dict()
        if path != own:
            raw = _merge(raw, overrides)
        cfg = ExperimentConfig.from_dict({**raw, "name": f"{model}_{scenario}"}, str(path))
    except ConfigError as exc:
        raise ReproduceError(str(exc)) from None
    return cfg, path


def check_budgets(settings: Settings, scenario: str) -> None:
    """Every model must train with the Flow's budget (epochs, steps, batches, samples) on the
    Flow's data and physics settings; only the head (or the one ablated input) may differ."""
    reference, ref_path = model_config(settings, "flow", scenario)
    ablated = {model: set(_flatten(ablation_of(settings.config_dir / f"{model}.yaml")[1])) for model in names("ablation")}
    for model in settings.models:
        cfg, path = model_config(settings, model, scenario)
        differ = [f"train.{k}" for k in BUDGET_KEYS if getattr(cfg.train, k) != getattr(reference.train, k)]
        for section in ("data", "physics"):
            mine, ref = _flatten({section: cfg.to_dict()[section]}), _flatten({section: reference.to_dict()[section]})
            differ += [k for k in mine if mine[k] != ref.get(k) and k not in ablated.get(model, set())]
        if differ:
            raise ReproduceError(f"{path} differs from {ref_path} in {differ}: every model gets the Flow's data, "
                                 "physics reference and training budget")


def _flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


# --- stages ----------------------------------------------------------------------------
def _complete_dataset(folder: Path) -> bool:
    return (folder / "robot.yaml").is_file() and all((folder / s).is_dir() for s in ("train", "dev", "test"))


def _generate(settings: Settings, scenario: str, folder: Path, counts: tuple[int, int, int], seed: int,
              log: Callable[[str], None]) -> None:
    """spirob-dataset into ``folder`` (train, dev, test counts) from generator seed ``seed``."""
    if scenario not in SIM_SCENARIOS:
        raise ReproduceError(f"no dataset for scenario {scenario!r}: pass --data {scenario}=FOLDER")
    exe = shutil.which("spirob-dataset") or shutil.which("spirob-dataset", path=str(Path(sys.executable).parent))
    if exe is None:
        raise ReproduceError("spirob-dataset is not installed (package spirob_sim); generate the dataset or pass "
                             f"--data {scenario}=FOLDER")
    train, dev, test = counts
    cmd = [exe, "--scenario", scenario, "--out", str(folder), "--train", str(train), "--dev", str(dev),
           "--test", str(test), "--seed", str(seed)] + ([] if settings.progress else ["--no-progress"])
    log(f"[{scenario}] generating dataset: {shlex.join(cmd)}")
    if subprocess.run(cmd).returncode != 0 or not _complete_dataset(folder):
        raise RuntimeError(f"spirob-dataset failed for {scenario} (command: {shlex.join(cmd)})")


def ensure_dataset(settings: Settings, scenario: str, log: Callable[[str], None]) -> Path:
    """The dataset folder of ``scenario`` (train and dev are trained and selected on): the
    user's (``--data``), an existing one, or generated from ``settings.seed``."""
    if scenario in settings.data:
        folder = settings.data[scenario]
        if not _complete_dataset(folder):
            raise ReproduceError(f"--data {scenario}={folder}: need robot.yaml and train/, dev/, test/ bag folders")
        return folder
    folder = settings.bags / (f"quick_{scenario}" if settings.quick else scenario)
    if _complete_dataset(folder):
        log(f"[{scenario}] dataset {folder} exists: kept")
        return folder
    _generate(settings, scenario, folder, settings.counts, settings.seed, log)
    return folder


def _generator_seed(dataset_folder: Path) -> int | None:
    meta = dataset_folder / "dataset.yaml"
    try:
        return (yaml.safe_load(meta.read_text()) or {}).get("seed") if meta.is_file() else None
    except yaml.YAMLError as exc:
        raise ReproduceError(f"{meta} is not valid YAML: {exc}") from None


def ensure_test_split(settings: Settings, scenario: str, data: Path, log: Callable[[str], None]) -> Path:
    """The split the final numbers are scored on. Generated datasets: the test split of
    ``bags/heldout_<scenario>`` from ``settings.test_seed`` (one train and one dev execution
    come with it, unused), refused if it holds another seed or the training seed. ``--data``:
    ``--test-data`` where given, else the folder's own test split."""
    if scenario in settings.test_data:
        split = settings.test_data[scenario]
        if not split.is_dir() or not any((p / "metadata.yaml").is_file() for p in split.iterdir()):
            raise ReproduceError(f"--test-data {scenario}={split}: not a folder of bag folders")
        return split
    if scenario in settings.data:
        return data / "test"
    folder = settings.bags / (f"quick_heldout_{scenario}" if settings.quick else f"heldout_{scenario}")
    if not _complete_dataset(folder):
        _generate(settings, scenario, folder, (1, 1, settings.counts[2]), settings.test_seed, log)
    seed = _generator_seed(folder)
    if seed != settings.test_seed or seed == _generator_seed(data):
        raise ReproduceError(f"{folder} holds generator seed {seed}, the held-out test split needs --test-seed "
                             f"{settings.test_seed} and a seed other than the training data's "
                             f"({_generator_seed(data)}); remove the folder or pass --test-seed")
    log(f"[{scenario}] test split {folder / 'test'} (held-out generator seed {seed})")
    return folder / "test"


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text()) if path.is_file() else None
    except json.JSONDecodeError:
        return None


def train_model(settings: Settings, cfg, data: Path, checkpoint: Path, record_path: Path,
                log: Callable[[str], None]) -> dict:
    """Train (resuming an interrupted run of the same config) and write the training record."""
    resume = state_path_for(checkpoint).is_file() and not settings.force
    t0 = time.time()
    def make(resume_: bool) -> Trainer:
        return Trainer(cfg, data, checkpoint, debug=settings.quick, resume=resume_, progress=settings.progress, log=log)

    try:
        trainer = make(resume)
    except ConfigError:
        if not resume:
            raise
        log(f"state {state_path_for(checkpoint)} is from another config: training afresh")
        trainer = make(False)
    setup_s = time.time() - t0
    try:
        summary = trainer.run()
    finally:
        trainer.dist.close()
    epoch_s = sum(float(h.get("seconds", 0.0)) for h in summary.get("history", []))
    record = {"config_sha": config_sha(cfg.to_dict()), "model_type": cfg.model.type,
              "parameters": int(summary.get("parameters", 0)),
              "training_min": (setup_s + epoch_s) / 60, "best_dev_es_mm": summary.get("best_dev_es_mm"),
              "epochs": len(summary.get("history", [])), "debug": settings.quick,
              "finished": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
              "torch_threads": torch.get_num_threads(), "config": cfg.to_dict(),
              "physics_fit": read_checkpoint(checkpoint).get("fit") if checkpoint.is_file() else None}
    record_path.parent.mkdir(parents=True, exist_ok=True)
    record_path.write_text(json.dumps(record, indent=2))
    return record


def evaluate_model(settings: Settings, cfg, test: Path, checkpoint: Path, out: Path, scenario: str,
                   physics: bool = False) -> None:
    """spirob-evaluate on the test split ``test``; ``physics``: the checkpoint's fitted reference alone."""

    argv = ["--checkpoint", str(checkpoint), "--data", str(test), "--out", str(out),
            "--samples", str(settings.samples), "--steps", str(cfg.sampling.steps), "--solver", cfg.sampling.solver,
            "--seed", str(settings.seed)]
    if cfg.sampling.truncate:
        argv.append("--truncate")
    if physics:
        argv.append("--physics")
    if settings.quick:
        argv += ["--queries", "3"]
    if scenario == "physical":
        argv += ["--cov-reg-mm", "0.556", "--rmse-per-repeat"]
    if not settings.progress:
        argv.append("--no-progress")
    if cli.run(argv) != 0:
        raise RuntimeError(f"spirob-evaluate failed: spirob-evaluate {shlex.join(argv)}")


def _median_seconds(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        tic = time.perf_counter()
        fn()
        times.append(time.perf_counter() - tic)
    return float(np.median(times))


def measure_timing(checkpoint: Path, split: Path, n_samples: int = TIMING_SAMPLES, horizon: int = TIMING_HORIZON,
                   repeats: int = 5, seed: int = 0) -> dict:
    """Table V: next-step latency (ms) for ``n_samples`` states from one measured history
    (median of ``repeats`` after a warm-up) and the wall time (s) of ``n_samples`` x ``horizon``
    recursive trajectories, both including conditioning, sampling and forward kinematics."""
    forecaster = load_forecaster(checkpoint)
    bags = sorted(p for p in split.iterdir() if (p / "metadata.yaml").is_file())  # one history of the split
    arrays = read_bag_arrays(bags[0], joint_names=list(forecaster.robot.joint_names))
    length = forecaster.history_length
    q = torch.as_tensor(arrays.q, dtype=torch.float32)
    u = torch.as_tensor(arrays.u, dtype=torch.float32)
    q_hist, u_hist = q[1:length + 1], u[:length]
    u_future = u[length:length + horizon]
    if len(u_future) < horizon:  # hold the last command beyond the recording
        u_future = torch.cat([u_future, u_future[-1:].expand(horizon - len(u_future), 2)])
    generator = torch.Generator().manual_seed(seed)

    def next_step():
        forward_kinematics(forecaster.one_step(q_hist[None], u_hist[None], u_future[:1], n_samples, generator)[:, 0],
                           forecaster.robot)

    def five_seconds():
        forward_kinematics(forecaster.rollout(q_hist, u_hist, u_future, n_samples, generator), forecaster.robot)

    next_step()  # warm-up
    model = getattr(forecaster, "model", None)
    return {"next_step_ms": 1e3 * _median_seconds(next_step, repeats),
            "rollout_5s_s": _median_seconds(five_seconds, 1),
            "n_samples": n_samples, "horizon_steps": horizon, "device": "cpu",
            "torch_threads": torch.get_num_threads(), "steps": getattr(forecaster, "steps", None),
            "solver": getattr(forecaster, "solver", None), "load_avg_1min": os.getloadavg()[0],
            **({"n_params": sum(p.numel() for p in model.parameters())} if model is not None else {})}


# --- tuning log --------------------------------------------------------------------------
def update_tuning_log(results: Path, model: str, scenario: str, config_file: Path, record: dict) -> None:
    """Append one trained configuration to results/tuning.json and re-render tuning.md (under a
    lock: one reproduce per scenario may run at once)."""
    results.mkdir(parents=True, exist_ok=True)
    with open(results / ".tuning.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        _update_tuning_log(results, model, scenario, config_file, record)


def _update_tuning_log(results: Path, model: str, scenario: str, config_file: Path, record: dict) -> None:
    log_path = results / "tuning.json"
    entries = (_read_json(log_path) or {}).get("entries", [])
    entry = {"model": model, "scenario": scenario, "config_file": str(config_file), "config_sha": record["config_sha"],
             "parameters": record["parameters"], "training_min": round(record["training_min"], 3),
             "best_dev_es_mm": record["best_dev_es_mm"], "debug": record["debug"], "finished": record["finished"],
             "model_section": record["config"]["model"],
             "optimiser": {k: record["config"]["train"][k] for k in ("lr", "weight_decay", "grad_clip")}}
    entries = [e for e in entries if (e["model"], e["scenario"], e["config_sha"]) !=
               (model, scenario, record["config_sha"])] + [entry]
    log_path.parent.mkdir(parents=True, exist_ok=True)
    log_path.write_text(json.dumps({"entries": entries}, indent=2))
    lines = ["# Configurations tried per model", "",
             "Written by `python -m spirob_predictor.apps.reproduce` (one row per trained configuration; "
             "`results/tuning.json` holds the full model sections). Every model trains with the Flow's budget "
             f"(train.{{{', '.join(BUDGET_KEYS)}}} equal, checked before training); only the generative head, or "
             "for the ablations the one ablated input, differs.", ""]
    for name in MODELS:
        rows = [e for e in entries if e["model"] == name]
        if not rows:
            continue
        shas = sorted({e["config_sha"] for e in rows})
        lines += [f"## {name}: {len(shas)} configuration(s) tried", "",
                  "| scenario | config | sha | params | lr | train (min) | best dev ES (mm) | debug | finished |",
                  "|---|---|---|---:|---:|---:|---:|---|---|"]
        for e in rows:
            dev = e["best_dev_es_mm"]
            lines.append(f"| {e['scenario']} | `{e['config_file']}` | {e['config_sha']} | {e['parameters']:,} | "
                         f"{e['optimiser']['lr']:g} | {e['training_min']:.2f} | "
                         f"{'n/a' if dev is None else f'{dev:.3f}'} | {e['debug']} | {e['finished']} |")
        lines.append("")
    (results / "tuning.md").write_text("\n".join(lines))


# --- the run -----------------------------------------------------------------------------
def run_one(settings: Settings, model: str, scenario: str, data: Path, test: Path, log: Callable[[str], None]) -> str:
    """Train on ``data`` (train, dev), evaluate on the test split ``test`` and time one model on
    one scenario; returns what was done. Results scored on another test split are re-evaluated
    (the checkpoint is kept)."""
    cfg, config_file = model_config(settings, model, scenario)
    name = f"{model}_{scenario}"
    out = settings.results / name
    checkpoint = settings.checkpoints / f"{name}.pt"
    record_path = out / "training.json"
    sha = config_sha(cfg.to_dict())
    record = _read_json(record_path)
    trained = (not settings.force and checkpoint.is_file() and record is not None
               and record.get("config_sha") == sha and record.get("debug") == settings.quick)
    scored_on = ((_read_json(out / "metrics.json") or {}).get("test_split") or {}).get("folder")
    evaluated = trained and scored_on == str(test) and (out / "timing.json").is_file()
    horizon = 20 if settings.quick else TIMING_HORIZON
    if evaluated and settings.retime:
        timing = {**(_read_json(out / "timing.json") or {}),
                  **measure_timing(checkpoint, test, horizon=horizon, seed=settings.seed),
                  "source": "reproduce --retime (measure_timing)"}
        (out / "timing.json").write_text(json.dumps(timing, indent=2))
        log(f"[{name}] retimed: next step {timing['next_step_ms']:.2f} ms, 5 s {timing['rollout_5s_s']:.2f} s "
            f"(load average {timing['load_avg_1min']:.2f})")
        return "retimed"
    if settings.retime:
        log(f"[{name}] no finished results for config {sha}: nothing to retime")
        return "not retimed (no results)"
    if evaluated:
        log(f"[{name}] checkpoint and results exist for config {sha}: skipped")
        return "skipped"
    if not trained:
        if record is not None and record.get("config_sha") != sha:
            log(f"[{name}] config changed ({record.get('config_sha')} -> {sha}): retraining")
        log(f"[{name}] training {config_file} ({'quick' if settings.quick else 'full'}) -> {checkpoint}")
        record = train_model(settings, cfg, data, checkpoint, record_path, log)
        update_tuning_log(settings.results, model, scenario, config_file, record)
        log(f"[{name}] trained in {record['training_min']:.2f} min, {record['parameters']:,} parameters")
    if trained and scored_on is not None and scored_on != str(test):
        log(f"[{name}] results were scored on {scored_on}: re-evaluating on {test}")
    log(f"[{name}] evaluating on {test} -> {out}")
    evaluate_model(settings, cfg, test, checkpoint, out, scenario)
    evaluated_timing = (_read_json(out / "metrics.json") or {}).get("timing", {})
    if (evaluated_timing.get("n_samples"), evaluated_timing.get("horizon_steps")) == (TIMING_SAMPLES, horizon):
        # spirob-evaluate already timed exactly Table V's setup (64 x 300 at 60 Hz): no second 5-s run.
        timing = {**evaluated_timing, "source": "spirob-evaluate (metrics.json timing)"}
    else:
        timing = {**measure_timing(checkpoint, test, horizon=horizon, seed=settings.seed),
                  "source": "reproduce.measure_timing"}
    timing["training_min"] = record["training_min"]
    timing["n_params"] = record["parameters"]
    (out / "timing.json").write_text(json.dumps(timing, indent=2))
    (out / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    log(f"[{name}] next step {timing['next_step_ms']:.2f} ms ({TIMING_SAMPLES} states), "
        f"{timing['n_samples']} x {horizon} rollout {timing['rollout_5s_s']:.2f} s")
    if model == "flow":  # Table III's deterministic physics-reference row, from the Flow's fit
        log(f"[physics_{scenario}] evaluating the Flow checkpoint's fitted physics reference")
        evaluate_model(settings, cfg, test, checkpoint, settings.results / f"physics_{scenario}", scenario,
                       physics=True)
    return "trained and evaluated" if not trained else "evaluated"


def reproduce(settings: Settings, log: Callable[[str], None] = print) -> dict[str, str]:
    """Every (model, scenario) of ``settings``, then the tables; returns {name: what was done}."""
    torch.manual_seed(settings.seed)
    for scenario in settings.scenarios:
        check_budgets(settings, scenario)
    done = {}
    for scenario in settings.scenarios:
        data = ensure_dataset(settings, scenario, log)
        test = ensure_test_split(settings, scenario, data, log)
        for model in settings.models:
            done[f"{model}_{scenario}"] = run_one(settings, model, scenario, data, test, log)
    seeds, heldout = settings.results / "seeds", settings.results / "heldout_tables.yaml"
    tables = write_tables([settings.results, *([seeds] if seeds.is_dir() else [])],
                          settings.results / "README-tables.md",
                          heldout_tables=heldout if heldout.is_file() else None)
    log(f"tables -> {tables}")
    return done


def _csv(value: str, known: Sequence[str], what: str) -> list[str]:
    items = [v.strip() for v in value.split(",") if v.strip()]
    unknown = [v for v in items if v not in known]
    if unknown or not items:
        raise argparse.ArgumentTypeError(f"unknown {what} {unknown or value!r}; known: {', '.join(known)}")
    return items


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m spirob_predictor.apps.reproduce", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", type=lambda v: _csv(v, list(SCENARIOS), "scenario"), default=list(SIM_SCENARIOS),
                   help="comma-separated (default: both simulated scenarios)")
    p.add_argument("--models", type=lambda v: _csv(v, list(MODELS), "model"), default=list(MODELS),
                   help=f"comma-separated (default: {','.join(MODELS)})")
    p.add_argument("--quick", action="store_true", help="tiny configs, a few steps, small datasets (smoke test)")
    p.add_argument("--data", action="append", default=[], metavar="SCENARIO=FOLDER",
                   help="use this dataset folder (robot.yaml, train/, dev/, test/) instead of generating one")
    p.add_argument("--bags", type=Path, default=Path("bags"), help="where generated datasets go")
    p.add_argument("--results", type=Path, default=Path("results"), help="results folder (tables, per-model folders)")
    p.add_argument("--checkpoints", type=Path, default=None, help="checkpoint folder (default: <bags>/checkpoints)")
    p.add_argument("--config-dir", type=Path, default=Path("config/train"), help="training configs")
    p.add_argument("--force", action="store_true", help="retrain and re-evaluate even where results exist")
    p.add_argument("--test-data", action="append", default=[], metavar="SCENARIO=SPLIT_FOLDER",
                   help="score this test split (a folder of bag folders) instead of the held-out or --data one")
    p.add_argument("--seed", type=int, default=0, help="generator seed of train/dev, and the evaluation seed")
    p.add_argument("--test-seed", type=int, default=HELDOUT_TEST_SEED,
                   help=f"generator seed of the held-out test split (default {HELDOUT_TEST_SEED}; not --seed)")
    p.add_argument("--samples", type=int, default=None, help="K trajectories in evaluation (default 64; quick 8)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--retime", action="store_true",
                   help="re-measure Table V's timings of finished models (on a quiet machine); trains nothing")
    p.add_argument("--threads", type=int, default=None,
                   help="torch intra-op threads (default: torch's); 1 for one reproduce per scenario side by side")
    return p


def _scenario_folders(items: Sequence[str], flag: str, scenarios: Sequence[str]) -> dict[str, Path]:
    """{scenario: folder} of repeated ``flag SCENARIO=FOLDER`` arguments."""
    out = {}
    for item in items:
        scenario, sep, folder = item.partition("=")
        if not sep or not folder:
            raise ReproduceError(f"{flag} expects SCENARIO=FOLDER, got {item!r}")
        out[scenario] = Path(folder)
    unused = sorted(set(out) - set(scenarios))
    if unused:
        raise ReproduceError(f"{flag} names scenarios {unused} that --scenarios {list(scenarios)} does not run")
    return out


def settings_from_args(args: argparse.Namespace) -> Settings:
    data = _scenario_folders(args.data, "--data", args.scenarios)
    test_data = _scenario_folders(args.test_data, "--test-data", args.scenarios)
    if args.test_seed == args.seed:
        raise ReproduceError(f"--test-seed {args.test_seed} equals --seed: the test split must come from a generator "
                             "seed that training and selection never saw")
    samples = args.samples if args.samples is not None else (8 if args.quick else 64)
    if samples < 2:
        raise ReproduceError(f"--samples must be >= 2, got {samples}")
    if not args.config_dir.is_dir():
        raise ReproduceError(f"config folder {args.config_dir} does not exist (run from the repository root)")
    return Settings(scenarios=args.scenarios, models=args.models, quick=args.quick, bags=args.bags,
                    results=args.results, checkpoints=args.checkpoints or args.bags / "checkpoints",
                    config_dir=args.config_dir, data=data, test_data=test_data, force=args.force, seed=args.seed,
                    test_seed=args.test_seed, samples=samples,
                    counts=(4, 2, 4) if args.quick else (64, 16, 32), progress=not args.no_progress,
                    retime=args.retime)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.threads is not None:
            if args.threads < 1:
                raise ReproduceError(f"--threads must be >= 1, got {args.threads}")
            torch.set_num_threads(args.threads)
        settings = settings_from_args(args)
        done = reproduce(settings)
    except (ReproduceError, ValueError, FileNotFoundError) as exc:  # incl. ConfigError, DatasetError
        print(f"reproduce: error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"reproduce: failed: {exc}", file=sys.stderr)
        return 1
    for name, what in done.items():
        print(f"{name}: {what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
