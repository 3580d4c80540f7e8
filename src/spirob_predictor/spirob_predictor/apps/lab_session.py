"""Record a dataset through the camera pipeline, as a lab session on the physical robot would.

    python -m spirob_predictor.apps.lab_session --out bags/<name> --train N --dev N --test N --seed S
        [--rate-hz 20] [--duration 10] [--real-time-factor 1] [--domain-id 78] [--retries 2]

Per execution, in a ROS domain of its own on loopback, as subprocesses (spirob_predictor
imports neither spirob_sim nor spirob_hardware): recorder_node (`/spirob/joint_states`,
`/spirob/tendon_command`, `/spirob/markers`), camera_node (markers -> joint angles at `rate_hz`), command_player
(the execution's profile, on the simulated clock) and sim_node (friction_variation, its own
seed, camera frames at `rate_hz`, simulated time on /clock, its ground-truth joint states and
markers remapped to `sim/...`). So the bag's joint states are the camera's reconstructions,
stamped with their image stamps, and the commands are stamped on the same (simulated) clock
the robot moves on, even when the machine is too slow for real time.
Train and dev executions cycle through hw_train_1..3, test executions are repeats of
hw_test_1 and hw_test_2 (split evenly, like spirob-dataset).

Layout (the same as spirob-dataset's): `<out>/robot.yaml`, `<out>/dataset.yaml` (counts, seed,
rate, the plan), `<out>/<split>/<index>_<profile>/` = one mcap bag plus `execution.yaml`
(profile, repeat, sim seed, what the nodes reported; no hidden parameters), and node logs
under `<out>/logs/`. Every bag is checked with the training loader's own rules (regular
stamps within its tolerance, the loader's drop of joint states before the first command);
a recording with dropped frames (a gap in the camera's joint states) is recorded again, at
most `--retries` times, and the session stops with the loader's message and the nodes'
counts if it still fails: interpolating over dropped frames would invent data.
"""
from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from .bringup import BringupError, NodeGroup, Watcher, bad_exit_codes, interrupt_on_sigterm, node_env

SPLITS = ("train", "dev", "test")
TRAIN_PROFILES = ("hw_train_1", "hw_train_2", "hw_train_3")
TEST_PROFILES = ("hw_test_1", "hw_test_2")
SCENARIO = "friction_variation"
#: Relative to /spirob: the camera's joint states and its marker observations (the physical
#: protocol scores on valid markers: spirob-evaluate --observations markers).
RECORDED = ["joint_states", "tendon_command", "markers"]
HOLD_S = 1.0  # the command player holds the profile's first value (the settle tension) this long


class LabSessionError(RuntimeError):
    """A recording that could not be made or that the training loader would refuse; says why."""


class IrregularRecording(LabSessionError):
    """Frames were dropped (a gap, a short span): recording the execution again can fix it."""


@dataclass(frozen=True)
class SessionConfig:
    """Args:
        out: new (or empty) dataset folder.
        n_train, n_dev, n_test: executions per split (>= 0; train and dev >= 1 to train on it).
        seed: dataset seed; each execution's sim seed derives from (seed, split, index).
        rate_hz: camera rate = the dataset's sampling rate (Hz).
        duration_s: commanded robot time per execution (s; the profiles last 10 s).
        real_time_factor: sim speed (1 = real time, as a lab session).
        domain_id: ROS_DOMAIN_ID of the session's nodes.
        retries: recordings again after one the loader would refuse.
        tolerance: relative stamp jitter the loader accepts (its default).
    """

    out: Path
    n_train: int
    n_dev: int
    n_test: int
    seed: int = 0
    rate_hz: float = 20.0
    duration_s: float = 10.0
    real_time_factor: float = 1.0
    domain_id: int = 78
    retries: int = 2
    tolerance: float = 0.05
    progress: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        counts = {"n_train": self.n_train, "n_dev": self.n_dev, "n_test": self.n_test}
        for name, value in counts.items():
            if int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value}")
        if self.n_train + self.n_dev + self.n_test == 0:
            raise ValueError("nothing to record: n_train, n_dev and n_test are all 0")
        for name in ("rate_hz", "duration_s", "real_time_factor", "tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if self.duration_s * self.rate_hz < 3:
            raise ValueError(f"duration_s {self.duration_s} at rate_hz {self.rate_hz} gives fewer than 3 frames")
        if not 0 <= self.domain_id <= 232:
            raise ValueError(f"domain_id must be in 0..232, got {self.domain_id}")
        if int(self.retries) != self.retries or self.retries < 0:
            raise ValueError(f"retries must be an integer >= 0, got {self.retries}")


@dataclass(frozen=True)
class PlannedExecution:
    """One execution to record: where it goes and what drives it."""

    split: str
    index: int
    profile: str
    repeat: int  # executions of this profile before it in this split
    seed: int  # the simulated robot's seed (hidden friction draws)

    @property
    def name(self) -> str:
        return f"{self.index:03d}_{self.profile}"


@dataclass
class RecordingReport:
    """What one recording gave, for the sidecar."""

    attempts: int
    frames: int  # joint states the loader keeps
    span_s: float
    dt_s: float
    worst_interval_s: float
    node_counts: dict = field(default_factory=dict)


def execution_seed(dataset_seed: int, split: str, index: int) -> int:
    return int(np.random.SeedSequence([int(dataset_seed), SPLITS.index(split), int(index)]).generate_state(1)[0])


def plan_executions(cfg: SessionConfig) -> list[PlannedExecution]:
    """Train/dev: TRAIN_PROFILES round robin; test: TEST_PROFILES split evenly (repeats)."""
    plan = []
    for split, count in zip(SPLITS, (cfg.n_train, cfg.n_dev, cfg.n_test)):
        repeats: dict[str, int] = {}
        for i in range(count):
            profile = (TEST_PROFILES[i * len(TEST_PROFILES) // count] if split == "test"
                       else TRAIN_PROFILES[i % len(TRAIN_PROFILES)])
            plan.append(PlannedExecution(split, i, profile, repeats.get(profile, 0), execution_seed(cfg.seed, split, i)))
            repeats[profile] = repeats.get(profile, 0) + 1
    return plan


def check_recording(folder: Path, cfg: SessionConfig, profile_start_s: float) -> RecordingReport:
    """The training loader's view of a bag (same reader, same rules): IrregularRecording for dropped
    frames, LabSessionError for anything else it would refuse."""
    from spirob_msgs_py.bags import BagError, read_bag_arrays

    from ..data.dataset import DatasetError, sampling_interval

    try:
        arrays = read_bag_arrays(folder, drop_before_first_command=True)
    except BagError as err:
        raise LabSessionError(str(err)) from None
    try:
        dt = sampling_interval(arrays.t, cfg.tolerance, f"bag {folder}")
    except DatasetError as err:
        raise IrregularRecording(str(err)) from None
    expected = 1.0 / cfg.rate_hz
    if abs(dt - expected) > cfg.tolerance * expected:
        raise IrregularRecording(f"bag {folder}: sampling interval {dt * 1e3:.3f} ms, expected "
                                 f"{expected * 1e3:.3f} ms (camera rate {cfg.rate_hz:g} Hz)")
    if arrays.t[0] > profile_start_s + expected:
        raise IrregularRecording(f"bag {folder}: the recording starts {arrays.t[0] - profile_start_s:.2f} s after "
                                 f"the profile (the recorder matched the command player late)")
    covered = float(arrays.t[-1] - profile_start_s)
    if covered < cfg.duration_s:
        raise IrregularRecording(f"bag {folder}: {covered:.2f} s of joint states after the profile start, "
                                 f"expected {cfg.duration_s:g} s")
    span = float(arrays.t[-1] - arrays.t[0])
    return RecordingReport(0, int(arrays.t.size), span, dt, float(np.max(np.diff(arrays.t))))


def profile_start_s(watcher: Watcher) -> float | None:
    """Stamp of profile time 0 (the player's start + its hold), from its diagnostics; None before."""
    player = watcher.diagnostics("command_player")
    if "start_stamp_s" not in player:
        return None
    return float(player["start_stamp_s"]) + float(player["start_delay_s"])


def run_execution(planned: PlannedExecution, folder: Path, logs: Path, cfg: SessionConfig) -> tuple[float, dict]:
    """Bring the nodes up, record into `folder` until `cfg.duration_s` s of the profile are covered,
    bring them down (also on error); (stamp of profile time 0, the nodes' last counts).

    Order, as in a lab: robot and camera first; the recorder once the camera tracks (its first
    reconstruction has no velocity yet, and the bag reader wants velocities in every joint state
    or in none); the command player last, holding the first value for `HOLD_S` so the recorder
    has matched its publisher before the profile starts."""
    from spirob_description import get_profile

    group = NodeGroup(logs, node_env(cfg.domain_id))
    watcher = None
    try:
        watcher = Watcher(cfg.domain_id, "lab_session_watcher")
        # The sim's rendered frames come reliable: take every one (the default, best effort, is for drivers).
        group.start("camera_node", {"rate_hz": cfg.rate_hz, "image_reliability": "reliable"})
        startup = 60.0
        first = [float(v) for v in get_profile(planned.profile)(np.zeros(1))[0]]
        group.start("sim_node", {"scenario": SCENARIO, "seed": planned.seed, "publish_camera": True,
                                 "camera_rate_hz": cfg.rate_hz, "real_time_factor": cfg.real_time_factor,
                                 "publish_clock": True, "initial_tensions": first,
                                 "command_timeout_s": startup},  # hold the settle tension until commanded
                    ["-r", "joint_states:=sim/joint_states", "-r", "markers:=sim/markers"])
        watcher.spin_until(lambda: watcher.joint_states >= 2, group, startup,
                           "camera_node's first reconstructed joint states", poll_s=0.2)
        group.start("recorder_node", {"output": str(folder), "topics": RECORDED})
        watcher.spin_until(lambda: "recorder_node" in watcher.subscribers("/spirob/joint_states"),
                           group, startup, "recorder_node's joint_states subscription", poll_s=0.2)
        # On the simulated clock: command stamps on the robot's (and camera's) time base.
        # It starts its clock once sim_node's and recorder_node's subscriptions have matched its
        # publisher (the graph above can list the recorder before DDS has matched it: under load
        # recordings began up to 0.7 s into the profile).
        group.start("command_player", {"profile": planned.profile, "loop": False, "use_sim_time": True,
                                       "start_delay_s": HOLD_S, "wait_for_subscribers": 2})
        watcher.spin_until(lambda: "recorder_node" in watcher.subscribers("/spirob/tendon_command"),
                           group, startup, "recorder_node's tendon_command subscription", poll_s=0.2)

        wall = (HOLD_S + cfg.duration_s) / cfg.real_time_factor
        watcher.spin_until(lambda: profile_start_s(watcher) is not None and watcher.last_stamp is not None
                           and watcher.last_stamp >= profile_start_s(watcher) + cfg.duration_s + 1.5 / cfg.rate_hz,
                           group, startup + 3 * wall, f"{cfg.duration_s:g} s of reconstructed joint states "
                           f"after the profile start (sim_node, camera_node and command_player running?)")
        start = profile_start_s(watcher)
        # The nodes' latest reports (at most a diagnostics period old).
        counts = {node: {k: v for k, v in watcher.diagnostics(node).items() if k in keys}
                  for node, keys in (("sim_node", ("steps", "frames", "steps_dropped", "real_time_factor")),
                                     ("camera_node", ("frames", "published", "lost", "bad_images", "skipped")))}
        return start, counts
    finally:
        if watcher is not None:
            watcher.close()
        bad = bad_exit_codes(group.stop())
        if bad:
            print(f"lab_session: warning: nodes exited with {bad} (logs in {logs})", file=sys.stderr)


def record_execution(planned: PlannedExecution, cfg: SessionConfig) -> Path:
    """Record one execution until its bag passes the loader's checks (at most 1 + retries tries)."""
    folder = cfg.out / planned.split / planned.name
    folder.parent.mkdir(parents=True, exist_ok=True)
    problems = []
    for attempt in range(1, cfg.retries + 2):
        logs = cfg.out / "logs" / planned.split / f"{planned.name}_try{attempt}"
        if folder.exists():
            shutil.rmtree(folder)  # our own rejected recording
        profile_start, counts = run_execution(planned, folder, logs, cfg)
        try:
            report = check_recording(folder, cfg, profile_start)
        except IrregularRecording as err:
            problems.append(f"try {attempt}: {err}; node counts {counts}")
            print(f"lab_session: {planned.split}/{planned.name} recorded again: {err}", file=sys.stderr)
            continue
        report.attempts, report.node_counts = attempt, counts
        sidecar = {"source": "lab_session (sim_node camera -> camera_node)", "scenario": SCENARIO,
                   **asdict(planned), "rate_hz": cfg.rate_hz, "duration_s": cfg.duration_s,
                   "real_time_factor": cfg.real_time_factor, "recording": asdict(report)}
        (folder / "execution.yaml").write_text(yaml.safe_dump(sidecar, sort_keys=False))
        return folder
    raise LabSessionError(f"{planned.split}/{planned.name}: no recording the training loader accepts after "
                          f"{cfg.retries + 1} tries (is the machine too loaded for the camera pipeline? "
                          f"try --real-time-factor 0.5):\n" + "\n".join(problems))


def record_session(cfg: SessionConfig) -> list[Path]:
    """Record every planned execution; returns their folders in plan order."""
    from tqdm import tqdm

    from spirob_description import default_robot

    if cfg.out.exists() and (not cfg.out.is_dir() or any(cfg.out.iterdir())):
        raise LabSessionError(f"output folder {cfg.out} exists and is not empty; choose a new one")
    plan = plan_executions(cfg)
    cfg.out.mkdir(parents=True, exist_ok=True)
    default_robot().save_yaml(cfg.out / "robot.yaml")
    (cfg.out / "dataset.yaml").write_text(yaml.safe_dump({
        "source": "lab_session", "scenario": SCENARIO, "seed": int(cfg.seed), "rate_hz": cfg.rate_hz,
        "duration_s": cfg.duration_s, "real_time_factor": cfg.real_time_factor,
        "counts": {"train": cfg.n_train, "dev": cfg.n_dev, "test": cfg.n_test},
        "executions": [asdict(p) | {"name": p.name} for p in plan]}, sort_keys=False))
    folders = []
    with tqdm(plan, desc="lab session executions", unit="exec", disable=not cfg.progress) as bar:
        for planned in bar:
            bar.set_postfix_str(f"{planned.split}/{planned.name}")
            folders.append(record_execution(planned, cfg))
    return folders


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m spirob_predictor.apps.lab_session", description=(
        "Record a dataset through the simulated camera pipeline (sim_node -> camera_node) into "
        "<out>/<split>/<index>_<profile>/ bags, the layout spirob-train and spirob-evaluate read."))
    parser.add_argument("--out", required=True, type=Path, help="new or empty dataset folder, e.g. bags/camera_20hz")
    parser.add_argument("--train", type=_count, required=True)
    parser.add_argument("--dev", type=_count, required=True)
    parser.add_argument("--test", type=_count, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rate-hz", type=float, default=20.0, help="camera rate = sampling rate (Hz)")
    parser.add_argument("--duration", type=float, default=10.0, help="commanded robot time per execution (s)")
    parser.add_argument("--real-time-factor", type=float, default=1.0, help="sim speed (1 = real time)")
    parser.add_argument("--domain-id", type=int, default=78, help="ROS_DOMAIN_ID of the session's nodes")
    parser.add_argument("--retries", type=int, default=2, help="re-recordings of a bag the loader would refuse")
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        cfg = SessionConfig(args.out, args.train, args.dev, args.test, args.seed, args.rate_hz, args.duration,
                            args.real_time_factor, args.domain_id, args.retries, progress=not args.no_progress)
    except ValueError as err:
        parser.error(str(err))
    if cfg.out.exists() and (not cfg.out.is_dir() or any(cfg.out.iterdir())):
        parser.error(f"output folder {cfg.out} exists and is not empty; choose a new one")
    interrupt_on_sigterm()
    start = time.monotonic()
    try:
        folders = record_session(cfg)
    except (LabSessionError, BringupError, KeyboardInterrupt) as err:
        print(f"lab_session: {err or 'interrupted'}", file=sys.stderr)
        return 1
    print(f"recorded {len(folders)} executions at {cfg.rate_hz:g} Hz into {cfg.out} "
          f"in {time.monotonic() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
