"""spirob-evaluate: the paper's protocol on a test split, writing results/<name>/.

    spirob-evaluate --checkpoint C --data bags/<dataset>/test --out results/<name>
        [--samples 64 --steps 40 --solver euler --seed 0 --truncate] [--physics]

Writes metrics.json (per command and averaged, per horizon: shape_mm, ee_mm, es_mm,
spread_ratio, m90_pct, s90_pct; for the recursive horizons also the split's floor
``floor_es_mm``, ``es_to_floor`` and the split's own S90 ``floor_s90_pct``, see
``evaluation.floor``; ``test_split``: the split and
the generator seed its dataset.yaml records), table.md, ensembles_<command>.npz (predicted [K,H,23,2],
measured [N,H,23,2] link centres in m, t [H] s), fig_one_step_<command>.png (Fig. 4),
fig_rollout_<command>.png (Fig. 5) and command.txt. ``--physics`` evaluates the checkpoint's
fitted physics reference as a deterministic forecaster (K copies of one rollout).
"""
from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import torch
import yaml

from spirob_description import RobotDescription, forward_kinematics

from ..config import check_source_correlation
from ..forecaster import Forecaster
from .floor import attach_floor
from .plots import plot_one_step, plot_rollout
from .protocol import (INITIAL_HISTORIES, OBSERVATIONS, GroupEvaluation, ProtocolConfig, evaluate_forecaster,
                       group_by_command, horizon_name, horizon_steps, load_executions)
from .tables import parse_result_name, single_result_markdown


class UsageError(Exception):
    """A bad argument or input: reported on stderr with exit code 2."""


def _default_loader(checkpoint: str, physics: bool, sampling: dict, data: Path) -> Forecaster:
    """Load a forecaster through ``spirob_predictor.checkpoint.load_forecaster``.

    Sampling options (steps, solver, truncate, bf16, source_correlation, source_scale) go to ``load_forecaster``
    where it accepts them, else onto the forecaster's attributes of the same names. ``physics`` wraps the
    checkpoint's fitted physics reference in a deterministic ``PhysicsForecaster``. The
    checkpoint's robot must match the data's robot.yaml (``data`` is the split folder).
    """
    try:
        from spirob_predictor import checkpoint as ckpt
    except ImportError as exc:
        raise UsageError(f"cannot load checkpoints: spirob_predictor.checkpoint is not importable ({exc})") from exc
    if not Path(checkpoint).is_file():
        raise UsageError(f"checkpoint {checkpoint} does not exist")
    accepted = inspect.signature(ckpt.load_forecaster).parameters
    options = {k: v for k, v in sampling.items() if k in accepted}
    if "robot" in accepted and (data.parent / "robot.yaml").is_file():
        options["robot"] = data
    try:
        forecaster = ckpt.load_forecaster(checkpoint, **options)
    except (ValueError, KeyError, RuntimeError) as exc:
        raise UsageError(f"cannot load checkpoint {checkpoint}: {exc}") from exc
    if physics:
        if getattr(forecaster, "model_type", None) == "physics":
            return forecaster
        from spirob_predictor.forecaster import PhysicsForecaster

        if not hasattr(forecaster, "physics"):
            raise UsageError(f"checkpoint {checkpoint} holds no physics reference for --physics")
        return PhysicsForecaster(forecaster.physics, forecaster.dt, forecaster.history_length, forecaster.robot)
    for key, value in sampling.items():
        if key in accepted:
            continue
        if not hasattr(forecaster, key):
            raise UsageError(f"the {type(forecaster).__name__} of {checkpoint} has no sampling option {key!r}")
        try:
            setattr(forecaster, key, value)
        except ValueError as exc:
            raise UsageError(f"{checkpoint}: {exc}") from exc
    if hasattr(forecaster, "source_correlation"):  # --truncate on a file that samples a correlated source
        try:
            check_source_correlation(forecaster.source_correlation, forecaster.truncate)
        except ValueError as exc:
            raise UsageError(f"{checkpoint}: {exc}; add --source-correlation 0") from exc
    return forecaster


def _training_minutes(checkpoint: str) -> float | None:
    """The wall minutes spirob-train recorded in the checkpoint (Table V), if readable."""
    if not Path(checkpoint).is_file():
        return None
    try:
        from spirob_predictor.checkpoint import read_checkpoint

        minutes = read_checkpoint(checkpoint).get("train", {}).get("minutes")
    except (ImportError, ValueError):
        return None
    return float(minutes) if minutes is not None else None


def _parameter_count(forecaster) -> int | None:
    count = getattr(forecaster, "n_parameters", None)
    if count is not None:
        return int(count() if callable(count) else count)
    module = forecaster if isinstance(forecaster, torch.nn.Module) else getattr(forecaster, "model", None)
    if isinstance(module, torch.nn.Module):
        return int(sum(p.numel() for p in module.parameters()))
    return None


def measure_timing(forecaster: Forecaster, group, config: ProtocolConfig, rollout_seconds: float) -> dict:
    """Next-step latency for n_samples states from one history (median of 5 after a warm-up)
    and the measured wall time of the recursive ensemble (Table V's two latencies)."""
    length = forecaster.history_length
    s = length
    as_t = lambda a: torch.as_tensor(np.asarray(a)[None], dtype=torch.float32)  # noqa: E731
    args = (as_t(group.q.mean(0)[s - length + 1:s + 1]), as_t(group.u[s - length:s]), as_t(group.u[s]))
    times = []
    with torch.no_grad():
        for _ in range(6):
            tic = time.perf_counter()
            forecaster.one_step(*args, config.n_samples)
            times.append(time.perf_counter() - tic)
    return {"next_step_ms": 1e3 * float(np.median(times[1:])), "rollout_5s_s": rollout_seconds,
            "n_samples": config.n_samples, "horizon_steps": horizon_steps(forecaster.dt, config.horizon_s),
            "device": "cpu", "torch_threads": torch.get_num_threads()}


def test_split_record(split: Path) -> dict:
    """Which split the numbers are on: its folder, the dataset's scenario and generator seed
    (from the dataset.yaml that spirob-dataset writes beside robot.yaml; None where absent,
    e.g. recorded sessions) and the execution count. Why: final numbers must be on a split
    whose generator seed training and selection never saw, and the reader must see which."""
    record: dict = {"folder": str(split), "split": split.name, "generator_seed": None, "scenario": None,
                    "n_executions": sum(1 for p in split.iterdir() if (p / "metadata.yaml").is_file())}
    meta = split.parent / "dataset.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text()) or {}
        except yaml.YAMLError as exc:
            raise UsageError(f"{meta} is not valid YAML: {exc}") from exc
        record["generator_seed"] = info.get("seed")
        scenario = info.get("scenario")  # spirob-dataset: the scenario's config; lab_session: its name
        record["scenario"] = scenario.get("name") if isinstance(scenario, dict) else scenario
    return record


def file_sha256(path: str | Path) -> str | None:
    """Short content hash of a checkpoint: a shipped file is retrained in place, its path alone
    does not say which weights were scored."""
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest()[:16] if p.is_file() else None


def _metrics_json(args, forecaster: Forecaster, results: list[GroupEvaluation], mean: dict,
                  config: ProtocolConfig, timing: dict, checkpoint_sha256: str | None) -> dict:
    metrics = {
        "name": Path(args.out).name, "model": "physics" if args.physics else getattr(forecaster, "model_type", "?"),
        "checkpoint": str(args.checkpoint), "checkpoint_sha256": checkpoint_sha256,
        "physics_reference": bool(args.physics), "data": str(args.data),
        "test_split": test_split_record(Path(args.data)),
        "n_samples": config.n_samples, "steps": args.steps, "solver": args.solver, "truncate": bool(args.truncate),
        "precision": getattr(forecaster, "precision", "fp32"),
        "source_correlation": float(getattr(forecaster, "source_correlation", 0.0)),
        "source_scale": float(getattr(forecaster, "source_scale", 1.0)),
        "seed": config.seed, "dt": float(forecaster.dt), "history_length": int(forecaster.history_length),
        "cov_reg_mm": config.cov_reg_mm, "rmse_per_repeat": config.rmse_per_repeat,
        "observations": config.observations, "initial_history": config.initial_history,
        "horizons": {"one_step": 1, **{horizon_name(h): horizon_steps(forecaster.dt, h)
                                       for h in [*config.prefix_horizons_s, config.horizon_s]}},
        "one_step_queries": config.n_queries,
        "commands": {
            r.group.label: {
                "n_repeats": len(r.group.executions),
                "executions": [e.name for e in r.group.executions],
                "rollout_start_s": float(r.group.t[r.rollout.start_index]),
                "one_step_query_times_s": [float(x) for x in r.one_step.query_time_s],
                "metrics": {h: m.to_dict() for h, m in r.metrics.items()},
            } for r in results},
        "mean": {h: m.to_dict() for h, m in mean.items()},
        "timing": timing,
    }
    return attach_floor(metrics, {r.group.label: r.floor_es_mm for r in results},
                        {r.group.label: r.floor_s90_pct for r in results})


def _write_outputs(out: Path, args, forecaster: Forecaster, results: list[GroupEvaluation],
                   metrics: dict) -> None:
    robot: RobotDescription = forecaster.robot
    name = metrics["name"]
    for r in results:
        label = r.group.label
        np.savez_compressed(out / f"ensembles_{label}.npz",
                            predicted=forward_kinematics(r.rollout.predicted_q, robot),
                            measured=forward_kinematics(r.rollout.measured_q, robot),
                            t=r.rollout.t_s)
        if args.no_figures:
            continue
        shown = r.figure_query_positions
        one = r.one_step
        plot_one_step(one.predicted_q[:, :, shown], one.measured_q[:, shown], one.current_q[:, shown],
                      one.query_time_s[shown], robot, out / f"fig_one_step_{label}.png",
                      f"{name}: one-step distributions, command {label} ({len(r.group.executions)} repeats, "
                      f"K = {one.predicted_q.shape[0]} per repeat)")
        m5 = r.metrics[horizon_name(args.horizon)]
        plot_rollout(r.rollout.predicted_q, r.rollout.measured_q, r.rollout.t_s, r.rollout.q_hist, robot,
                     out / f"fig_rollout_{label}.png",
                     f"{name}: {args.horizon:g}-s recursive prediction, command {label} "
                     f"(ES {m5.es_mm:.2f} mm, D {m5.spread_ratio:.2f}, S90 {m5.s90_pct:.1f} %)")
    parsed = parse_result_name(name)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    (out / "table.md").write_text(single_result_markdown(metrics, *(parsed or (None, None))))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="spirob-evaluate", description=__doc__.split("\n\n")[0])
    p.add_argument("--checkpoint", required=True, help="checkpoint file written by spirob-train")
    p.add_argument("--physics", action="store_true",
                   help="evaluate the checkpoint's fitted physics reference (deterministic) instead of its model")
    p.add_argument("--data", required=True, help="test split folder: bags/<dataset>/test")
    p.add_argument("--out", required=True, help="output folder, e.g. results/flow_friction_variation")
    p.add_argument("--samples", type=int, default=64, help="K sampled trajectories per query (paper: 64)")
    p.add_argument("--steps", type=int, default=40, help="solver steps per transition (paper: 40)")
    p.add_argument("--solver", default="euler", help="ODE solver / sampler (euler, midpoint, ddim, ...)")
    p.add_argument("--truncate", action="store_true", help="truncate the Gaussian source to [-1, 1]")
    p.add_argument("--bf16", action=argparse.BooleanOptionalAction, default=None,
                   help="the compiled rollout's hidden-layer matmuls in bf16, or not (default: the checkpoint's "
                        "sampling.bf16; float32 where the host has no AVX512-BF16: metrics.json's precision says)")
    p.add_argument("--source-correlation", type=float, default=None, metavar="RHO",
                   help="Flow, CVAE, diffusion: the rollout's source draws as an AR(1) process over the "
                        "transitions, lag-one correlation RHO in (-1, 1) (default: the checkpoint's sampling.source_correlation; "
                        "0: independent, the paper)")
    p.add_argument("--source-scale", type=float, default=None, metavar="S",
                   help="Flow, CVAE, diffusion: every source draw multiplied by S > 0, the source's standard "
                        "deviation (default: the checkpoint's sampling.source_scale; 1: the trained source, the paper)")
    p.add_argument("--seed", type=int, default=0, help="sampling seed")
    p.add_argument("--horizon", type=float, default=5.0, help="recursive horizon (s), paper: 5")
    p.add_argument("--queries", type=int, default=20, help="one-step query times per command")
    p.add_argument("--start", type=int, default=None,
                   help="rollout start index (default: --common-history, or L if the model's history is longer)")
    p.add_argument("--common-history", type=float, default=0.5, metavar="S",
                   help="the paper's common initial history (s): rollouts start and one-step queries begin "
                        "here for every model, whatever its own history length")
    p.add_argument("--cov-reg-mm", type=float, default=0.5, help="S90 regularisation (0.5 sim, 0.556 physical)")
    p.add_argument("--rmse-per-repeat", action="store_true", help="physical protocol: RMSE per repeat, averaged")
    p.add_argument("--observations", choices=OBSERVATIONS, default="links",
                   help="score against link centres of the measured joint angles (simulation) or against the "
                        "camera's valid marker observations (the physical protocol: the bags must hold markers)")
    p.add_argument("--initial-history", choices=INITIAL_HISTORIES, default="mean",
                   help="start every sample from the repeats' mean history (the paper) or sample k from "
                        "repeat k mod N's own history, as the node starts from one real history (one rollout "
                        "of K either way)")
    p.add_argument("--align-commands", type=float, default=None, metavar="TOL_N",
                   help="recorded sessions: align repeats on their command onset and group commands "
                        "equal within TOL_N newtons (e.g. 0.1); default: exact equality (simulated data)")
    p.add_argument("--threads", type=int, default=None, help="torch intra-op threads (default: torch's)")
    p.add_argument("--no-figures", action="store_true", help="metrics, tables and ensembles only")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    return p


def run(argv: Sequence[str] | None = None,
        loader: Callable[[str, bool, dict, Path], Forecaster] = _default_loader) -> int:
    """Entry point body; ``loader(checkpoint, physics, sampling_options, data_folder)`` builds the forecaster."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        if args.align_commands is not None and not args.align_commands > 0:
            raise UsageError(f"--align-commands must be a positive tension tolerance (N), got {args.align_commands}")
        if args.threads is not None:
            if args.threads < 1:
                raise UsageError(f"--threads must be >= 1, got {args.threads}")
            torch.set_num_threads(args.threads)
        if args.samples < 2 or args.steps < 1 or args.queries < 1:
            raise UsageError(f"need --samples >= 2, --steps >= 1, --queries >= 1; got {args.samples}, "
                             f"{args.steps}, {args.queries}")
        try:
            config = ProtocolConfig(n_samples=args.samples, horizon_s=args.horizon,
                                    prefix_horizons_s=tuple(h for h in (1.0, 2.0) if h < args.horizon),
                                    start_index=args.start, common_history_s=args.common_history,
                                    n_queries=args.queries, cov_reg_mm=args.cov_reg_mm,
                                    rmse_per_repeat=args.rmse_per_repeat, seed=args.seed,
                                    observations=args.observations, initial_history=args.initial_history)
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        data = Path(args.data)
        if not data.is_dir():
            raise UsageError(f"data folder {data} does not exist")
        sampling = {"steps": args.steps, "solver": args.solver, "truncate": args.truncate}
        if args.bf16 is not None:
            sampling["bf16"] = args.bf16
        if args.source_correlation is not None:
            sampling["source_correlation"] = args.source_correlation
        if args.source_scale is not None:
            sampling["source_scale"] = args.source_scale
        checkpoint_sha256 = file_sha256(args.checkpoint)  # of what is loaded now, not of a later retrain
        forecaster = loader(args.checkpoint, args.physics, sampling, data)
        robot_yaml = data.parent / "robot.yaml"
        if robot_yaml.is_file() and not forecaster.robot.matches(RobotDescription.load_yaml(robot_yaml)):
            raise UsageError(f"the checkpoint's robot differs from the data's {robot_yaml}")
        try:
            executions = load_executions(data, forecaster.robot, progress=not args.no_progress,
                                         markers=args.observations == "markers")
            # None: simulated data, exact equality, no onset alignment
            groups = group_by_command(executions, align_onset_n=args.align_commands)
            torch.manual_seed(args.seed)
            results, mean = evaluate_forecaster(forecaster, groups, config, progress=not args.no_progress)
        except (ValueError, FileNotFoundError) as exc:
            raise UsageError(str(exc)) from exc
    except UsageError as exc:
        print(f"spirob-evaluate: error: {exc}", file=sys.stderr)
        return 2
    timing = measure_timing(forecaster, results[0].group, config, results[0].rollout.seconds)
    n_params = _parameter_count(forecaster)
    if n_params is not None:
        timing["n_params"] = n_params
    minutes = None if args.physics else _training_minutes(args.checkpoint)
    if minutes is not None:
        timing["training_min"] = minutes
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    metrics = _metrics_json(args, forecaster, results, mean, config, timing, checkpoint_sha256)
    _write_outputs(out, args, forecaster, results, metrics)
    (out / "command.txt").write_text("spirob-evaluate " + shlex.join(argv) + "\n")
    five = mean[horizon_name(args.horizon)]
    floor = metrics["mean"][horizon_name(args.horizon)]
    ratio = f"{floor['es_to_floor']:.2f}x" if floor.get("es_to_floor") is not None else "n/a"
    bf16 = ", bf16 matmuls" if metrics["precision"] == "bf16" else ""
    print(f"{len(groups)} command(s), {len(executions)} executions{bf16}: one-step ES "
          f"{mean['one_step'].es_mm:.3f} mm; {args.horizon:g}-s ES {five.es_mm:.3f} mm, D {five.spread_ratio:.3f}, "
          f"S90 {five.s90_pct:.1f} %; floor {floor.get('floor_es_mm') or float('nan'):.3f} mm ({ratio}), "
          f"S90 {floor.get('floor_s90_pct') or float('nan'):.1f} % -> {out}")
    return 0


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    main()
