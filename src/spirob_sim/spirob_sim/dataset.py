"""Scenario datasets as bags: one rosbag2 (mcap) folder per simulated execution.

Layout: ``<out>/robot.yaml``, ``<out>/dataset.yaml`` (scenario, counts,
seed) and ``<out>/<split>/<index>_<profile>/`` holding the bag (``/spirob/joint_states``,
``/spirob/tendon_command``, stamps in sim time from 0) plus its sidecar ``execution.yaml``
(scenario, hidden parameters, command profile, repeat, seed: for analysis only).

Complete executions stay in one split. Train and dev executions cycle through the
scenario's profiles; test executions are independent repeats of each nominal command
(``n_test`` split evenly over the profiles). Every execution has its own seed derived from
(dataset seed, split, index), so the same seed gives identical bags with any worker count.
"""
from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from spirob_description import default_robot, get_profile
from spirob_msgs_py.bags import write_execution_bag

from .scenarios import ScenarioConfig, load_scenario, scenario_names
from .simulator import Simulator

SPLITS = ("train", "dev", "test")
MIN_TEST_REPEATS_PER_COMMAND = 16


@dataclass(frozen=True)
class ExecutionSpec:
    """One execution to simulate: where it goes and what drives it."""

    split: str
    index: int
    profile: str
    repeat: int  # how many executions of this profile came before it in this split
    seed: int

    @property
    def name(self) -> str:
        return f"{self.index:03d}_{self.profile}"


@dataclass
class Execution:
    """The arrays of one simulated execution (what the bag holds, plus the hidden truth)."""

    spec: ExecutionSpec
    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, n) rad
    qdot: np.ndarray  # (T, n) rad/s
    u: np.ndarray  # (T, 2) nominal tension applied from t_k (N)
    applied: np.ndarray  # (T, 2) what the cables really pulled over [t_k, t_k+1): NOT recorded
    hidden: dict


def execution_seed(dataset_seed: int, split: str, index: int) -> int:
    return int(np.random.SeedSequence([int(dataset_seed), SPLITS.index(split), int(index)]).generate_state(1)[0])


def plan_executions(scenario: ScenarioConfig, n_train: int, n_dev: int, n_test: int, seed: int) -> list[ExecutionSpec]:
    """Executions of every split; the test split holds n_test // n_profiles repeats per
    profile (the remainder goes to the first profiles)."""
    specs = []
    for split, count in zip(SPLITS, (n_train, n_dev, n_test)):
        per_profile: dict[str, int] = {}
        for i in range(count):
            if split == "test":
                profile = scenario.profiles[i * len(scenario.profiles) // count]
            else:
                profile = scenario.profiles[i % len(scenario.profiles)]
            repeat = per_profile.get(profile, 0)
            per_profile[profile] = repeat + 1
            specs.append(ExecutionSpec(split, i, profile, repeat, execution_seed(seed, split, i)))
    return specs


def simulate_execution(scenario: ScenarioConfig, spec: ExecutionSpec) -> Execution:
    """Run one execution: q_k is measured at t_k = k dt, then u_k = profile(t_k) is held (t_k
    wrapped at the profile's end when the scenario loops it)."""
    sim = Simulator(scenario, spec.seed)
    t = np.arange(scenario.n_samples) * scenario.dt_s
    profile = get_profile(spec.profile)
    u = profile(scenario.profile_time(t, profile.duration_s))
    sim.reset(settle_tensions=u[0])
    n = sim.robot.n_joints
    q, qdot, applied = np.empty((len(t), n)), np.empty((len(t), n)), np.empty((len(t), 2))
    for k in range(len(t)):
        state = sim.state
        q[k], qdot[k] = state.q, state.qdot
        applied[k] = sim.step(u[k]).applied_tension_n
    return Execution(spec, t, q, qdot, u, applied, sim.hidden.to_dict())


def write_execution(out: Path, scenario: ScenarioConfig, execution: Execution) -> Path:
    """The bag (nominal command only) and its sidecar execution.yaml."""
    spec = execution.spec
    folder = out / spec.split / spec.name
    folder.parent.mkdir(parents=True, exist_ok=True)
    write_execution_bag(folder, execution.t, execution.q, execution.u, qdot=execution.qdot,
                        names=default_robot().joint_names)
    sidecar = {"scenario": scenario.name, "split": spec.split, "index": spec.index, "profile": spec.profile,
               "repeat": spec.repeat, "seed": spec.seed, "dt_s": scenario.dt_s, "n_samples": len(execution.t),
               "hidden_parameters": execution.hidden}
    (folder / "execution.yaml").write_text(yaml.safe_dump(sidecar, sort_keys=False))
    return folder


_WORKER: dict = {}


def _init_worker(scenario: ScenarioConfig, out: str) -> None:
    _WORKER.update(scenario=scenario, out=Path(out))


def _run_one(spec: ExecutionSpec) -> str:
    execution = simulate_execution(_WORKER["scenario"], spec)
    return str(write_execution(_WORKER["out"], _WORKER["scenario"], execution))


def check_output_folder(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise FileExistsError(f"output folder {out} exists and is not empty; choose a new one (nothing was written)")


def generate_dataset(scenario: ScenarioConfig, out: str | Path, n_train: int, n_dev: int, n_test: int,
                     seed: int, workers: int = 2, progress: bool = True) -> list[Path]:
    """Simulate and write every execution; returns the execution folders in plan order."""
    for what, count in (("train", n_train), ("dev", n_dev), ("test", n_test)):
        if int(count) != count or count <= 0:
            raise ValueError(f"--{what} must be a positive integer, got {count}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    out = Path(out)
    check_output_folder(out)
    specs = plan_executions(scenario, n_train, n_dev, n_test, seed)
    out.mkdir(parents=True, exist_ok=True)
    default_robot().save_yaml(out / "robot.yaml")
    (out / "dataset.yaml").write_text(yaml.safe_dump({
        "scenario": scenario.to_dict(), "seed": int(seed), "counts": {"train": n_train, "dev": n_dev, "test": n_test},
        "executions": [asdict(s) | {"name": s.name} for s in specs]}, sort_keys=False))
    from tqdm import tqdm

    bar = tqdm(total=len(specs), desc=f"{scenario.name} executions", unit="exec", disable=not progress)
    folders: list[Path] = []
    try:
        if workers == 1:
            _init_worker(scenario, str(out))
            for spec in specs:
                folders.append(Path(_run_one(spec)))
                bar.update()
        else:
            with mp.get_context("fork").Pool(workers, _init_worker, (scenario, str(out))) as pool:
                for folder in pool.imap(_run_one, specs):
                    folders.append(Path(folder))
                    bar.update()
    finally:
        bar.close()
    return folders


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0 or not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="spirob-dataset", description=(
        "Simulate a scenario's executions into bags: <out>/<split>/<execution>/ (rosbag2 mcap + execution.yaml)."))
    parser.add_argument("--scenario", required=True,
                        help=f"scenario name ({', '.join(scenario_names())}) or a scenario YAML path")
    parser.add_argument("--out", required=True, type=Path, help="new or empty output folder, e.g. bags/NAME")
    parser.add_argument("--train", type=_positive_int, default=64)
    parser.add_argument("--dev", type=_positive_int, default=16)
    parser.add_argument("--test", type=_positive_int, default=32,
                        help=f"test repeats, split evenly over the commands (>= {MIN_TEST_REPEATS_PER_COMMAND} "
                             "per command for the evaluation protocol)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=_positive_float, default=None,
                        help="seconds per execution (default: the scenario's; short ones for sample bags)")
    parser.add_argument("--workers", type=_positive_int, default=2)
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except (KeyError, FileNotFoundError, ValueError) as err:
        parser.error(str(err).strip('"'))
    if args.duration is not None:
        scenario = replace(scenario, duration_s=args.duration)
    try:
        check_output_folder(args.out)
    except FileExistsError as err:
        parser.error(str(err))
    per_command = args.test // len(scenario.profiles)
    if per_command < MIN_TEST_REPEATS_PER_COMMAND:
        print(f"note: {per_command} test repeats per command (< {MIN_TEST_REPEATS_PER_COMMAND}): "
              "fine for samples, too few for the evaluation protocol", file=sys.stderr)
    start = time.perf_counter()
    folders = generate_dataset(scenario, args.out, args.train, args.dev, args.test, args.seed,
                               workers=args.workers, progress=not args.no_progress)
    print(f"wrote {len(folders)} executions of {scenario.name} to {args.out} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
