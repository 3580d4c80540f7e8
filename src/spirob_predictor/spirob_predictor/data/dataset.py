"""Bag folders -> training samples (history windows, current command, next increment).

Layout: ``<root>/robot.yaml`` and ``<root>/<split>/<execution>/`` rosbag2 folders (splits
train/dev/test). Only joint states and commands are read; ``execution.yaml`` (hidden
parameters) never is. The sampling interval comes from the stamps; a bag with an irregular
rate, joint names other than robot.yaml's, or a different interval from the other bags is
refused with a message that names it.

Indexing: one split's executions are concatenated into q [N, n], u [N, 2]; a sample is a
global row index t whose execution holds rows t - L .. t + 1 (so u_hist = u_{t-L..t-1} exists).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from spirob_description import RobotDescription
from spirob_msgs_py.bags import BagError, read_bag_arrays

SPLITS = ("train", "dev", "test")


class DatasetError(ValueError):
    """A dataset folder or bag that cannot be used for training; the message says why."""


@dataclass
class Execution:
    """One recorded execution on its joint-state stamps."""

    name: str
    t: np.ndarray  # [T] s
    q: np.ndarray  # [T, n] rad
    u: np.ndarray  # [T, 2] N: u[k] applies from t[k] and leads to q[k + 1]


def sampling_interval(t: np.ndarray, tolerance: float, where: str) -> float:
    """The median stamp interval, refusing jitter beyond ``tolerance`` (relative)."""
    if t.size < 3:
        raise DatasetError(f"{where}: only {t.size} joint states; need at least 3")
    steps = np.diff(t)
    dt = float(np.median(steps))
    worst = int(np.argmax(np.abs(steps - dt)))
    if abs(steps[worst] - dt) > tolerance * dt:
        raise DatasetError(f"{where}: irregular sampling: interval {worst} is {steps[worst] * 1e3:.3f} ms, the median "
                           f"{dt * 1e3:.3f} ms (tolerance {tolerance:.0%}); resample the recording first")
    return dt


def load_robot(root: str | Path) -> RobotDescription:
    path = Path(root) / "robot.yaml"
    if not path.is_file():
        raise DatasetError(f"dataset {root}: no robot.yaml (the description the data was recorded with)")
    try:
        return RobotDescription.load_yaml(path)
    except (ValueError, TypeError) as err:
        raise DatasetError(f"{path}: not a valid robot description ({err})") from None


def read_execution(folder: Path, robot: RobotDescription, tolerance: float) -> tuple[Execution, float]:
    try:
        # A live recording usually starts before the command source: joint states with no
        # command yet cannot form a transition, so they are dropped (never the later ones).
        arrays = read_bag_arrays(folder, drop_before_first_command=True)
    except BagError as err:
        raise DatasetError(str(err)) from None
    if arrays.names != robot.joint_names:
        missing = sorted(set(robot.joint_names) - set(arrays.names))
        unknown = sorted(set(arrays.names) - set(robot.joint_names))
        if missing or unknown:
            raise DatasetError(f"bag {folder}: joint names differ from robot.yaml: missing {missing}, unknown {unknown}")
        order = [arrays.names.index(name) for name in robot.joint_names]
        q = arrays.q[:, order]
    else:
        q = arrays.q
    dt = sampling_interval(arrays.t, tolerance, f"bag {folder}")
    return Execution(folder.name, arrays.t, np.asarray(q, dtype=np.float64), np.asarray(arrays.u, dtype=np.float64)), dt


def load_split(folder: str | Path, robot: RobotDescription, tolerance: float = 0.05) -> tuple[list[Execution], float]:
    """All executions under ``folder`` (each a bag folder with metadata.yaml), sorted by name,
    and their common sampling interval."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DatasetError(f"split folder {folder} does not exist")
    bags = sorted(p for p in folder.iterdir() if p.is_dir() and (p / "metadata.yaml").is_file())
    if not bags:
        raise DatasetError(f"split folder {folder} holds no bag folders (subfolders with metadata.yaml)")
    executions, intervals = [], []
    for bag in bags:
        execution, dt = read_execution(bag, robot, tolerance)
        executions.append(execution)
        intervals.append(dt)
    dt = float(np.median(intervals))
    for bag, interval in zip(bags, intervals):
        if abs(interval - dt) > tolerance * dt:
            raise DatasetError(f"bag {bag}: sampling interval {interval * 1e3:.3f} ms differs from the split's "
                               f"{dt * 1e3:.3f} ms")
    return executions, dt


def check_interval(dt: float, expected: float, tolerance: float, where: str) -> None:
    if abs(dt - expected) > tolerance * expected:
        raise DatasetError(f"{where}: sampling interval {dt * 1e3:.3f} ms, expected {expected * 1e3:.3f} ms")


class TransitionSet:
    """The samples of one split for history length L, gathered by index as float32 tensors."""

    def __init__(self, executions: list[Execution], history_length: int, name: str = "split") -> None:
        if history_length < 2:
            raise DatasetError(f"history length must be >= 2, got {history_length}")
        self.name = name
        self.history_length = L = history_length
        self.q = torch.as_tensor(np.concatenate([e.q for e in executions]), dtype=torch.float32)
        self.u = torch.as_tensor(np.concatenate([e.u for e in executions]), dtype=torch.float32)
        lengths = np.array([len(e.t) for e in executions])
        self.starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
        self.ends = self.starts + lengths  # exclusive
        self.execution_names = [e.name for e in executions]
        self.samples = self.window_starts(1)
        if len(self.samples) == 0:
            raise DatasetError(f"{name}: no execution is long enough for a history of {L} plus one transition "
                               f"(lengths {lengths.tolist()})")

    def window_starts(self, horizon: int) -> torch.Tensor:
        """Every t with a full history and ``horizon`` recorded transitions after it."""
        rows = [np.arange(s + self.history_length, e - horizon) for s, e in zip(self.starts, self.ends)]
        return torch.as_tensor(np.concatenate(rows), dtype=torch.long)

    def history(self, t: torch.Tensor):
        """q_hist [B, L, n], u_hist [B, L, 2] ending at rows t."""
        offsets = torch.arange(-self.history_length + 1, 1)
        rows = t[:, None] + offsets
        return self.q[rows], self.u[rows - 1]

    def one_step(self, t: torch.Tensor):
        """(q_hist, u_hist, u_now, q_next) for rows t."""
        q_hist, u_hist = self.history(t)
        return q_hist, u_hist, self.u[t], self.q[t + 1]

    def window(self, t: torch.Tensor, horizon: int):
        """(q_hist, u_hist, u_future [B, H, 2] = u_{t..t+H-1}, q_future [B, H, n] = q_{t+1..t+H})."""
        q_hist, u_hist = self.history(t)
        steps = t[:, None] + torch.arange(horizon)
        return q_hist, u_hist, self.u[steps], self.q[steps + 1]


@dataclass
class Dataset:
    robot: RobotDescription
    dt: float
    splits: dict[str, list[Execution]]


def load_dataset(root: str | Path, splits: tuple[str, ...] = ("train", "dev"), tolerance: float = 0.05) -> Dataset:
    """The named splits of a dataset folder; all must share one sampling interval."""
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset folder {root} does not exist")
    robot = load_robot(root)
    loaded, dt = {}, None
    for split in splits:
        executions, split_dt = load_split(root / split, robot, tolerance)
        if dt is not None:
            check_interval(split_dt, dt, tolerance, f"split {root / split}")
        dt = split_dt if dt is None else dt
        loaded[split] = executions
    return Dataset(robot, float(dt), loaded)
