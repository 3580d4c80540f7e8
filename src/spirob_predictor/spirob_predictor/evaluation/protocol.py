"""The paper's prediction protocol ("Prediction Protocol", "Experimental Protocol").

Test executions are grouped into repeats of one nominal command by comparing their command
arrays (never by reading the ``execution.yaml`` sidecar: its hidden parameters are for
analysis only). Per command group:

- one-step queries: at a set of query times, each repeat's *own* measured history predicts
  its next configuration (K samples); Shape/EE/ES/M90/S90 with H = 1 against that repeat's
  measured next configuration, averaged equally over repeats and query times;
- recursive forecast: K trajectories from the *common* history (the repeats' histories
  averaged at each time step) under the prescribed nominal commands for ``horizon_s``
  (5 s: 300 steps at 60 Hz, 100 at 20 Hz), scored against all N repeats, with the metrics
  also reported on the leading 1-s and 2-s prefixes of the same ensemble.

Index convention (spirob_predictor.forecaster): q_hist = q_{s-L+1..s}, u_hist = u_{s-L..s-1}, u_future =
u_{s..s+H-1}, the rollout predicts q_{s+1..s+H}; so the first usable start is s = L.
"""
from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from tqdm import tqdm

from spirob_description import RobotDescription, forward_kinematics, marker_positions

from ..forecaster import Forecaster
from .floor import leave_one_out_floors
from .metrics import DEFAULT_COV_REG_MM, ForecastMetrics, forecast_metrics


@dataclass(frozen=True)
class Execution:
    """One recorded execution: stamps t [T] (s), joint angles q [T, n] (rad), commands u [T, 2]
    (N); optionally the camera's marker observations on the same stamps, markers [T, M, 2] (m,
    base frame; any value where unseen) and marker_valid [T, M] (False: occluded or unmatched)."""

    name: str
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    markers: np.ndarray | None = None
    marker_valid: np.ndarray | None = None

    def sliced(self, index: slice) -> "Execution":
        """The execution restricted to samples ``index`` (markers too)."""
        cut = (lambda a: None if a is None else a[index])  # noqa: E731
        return Execution(self.name, self.t[index], self.q[index], self.u[index], cut(self.markers),
                         cut(self.marker_valid))

    def __post_init__(self) -> None:
        t, q, u = (np.asarray(a, np.float64) for a in (self.t, self.q, self.u))
        if t.ndim != 1 or q.ndim != 2 or u.ndim != 2 or u.shape[1] != 2:
            raise ValueError(f"execution {self.name}: need t [T], q [T, n], u [T, 2], got "
                             f"{t.shape}, {q.shape}, {u.shape}")
        if not (len(t) == len(q) == len(u)):
            raise ValueError(f"execution {self.name}: lengths differ (t {len(t)}, q {len(q)}, u {len(u)})")
        for label, a in (("t", t), ("q", q), ("u", u)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"execution {self.name}: {label} holds NaN or inf")
        if len(t) > 1 and np.any(np.diff(t) <= 0):
            raise ValueError(f"execution {self.name}: stamps are not strictly increasing")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "u", u)
        if (self.markers is None) != (self.marker_valid is None):
            raise ValueError(f"execution {self.name}: markers and marker_valid come together")
        if self.markers is not None:
            xy, ok = np.asarray(self.markers, np.float64), np.asarray(self.marker_valid)
            shaped = xy.ndim == 3 and xy.shape[0] == len(t) and xy.shape[2] == 2
            if not shaped or ok.dtype != bool or ok.shape != xy.shape[:2]:
                raise ValueError(f"execution {self.name}: need markers [T, M, 2] and a bool marker_valid [T, M] "
                                 f"on the {len(t)} stamps, got {xy.shape}, {ok.dtype} {ok.shape}")
            if not np.all(np.isfinite(xy[ok])):
                raise ValueError(f"execution {self.name}: a valid marker holds NaN or inf")
            object.__setattr__(self, "markers", np.where(ok[..., None], xy, 0.0))
            object.__setattr__(self, "marker_valid", ok)


@dataclass(frozen=True)
class CommandGroup:
    """The repeats of one nominal command: same command array, same length."""

    label: str
    executions: tuple[Execution, ...]

    @property
    def u(self) -> np.ndarray:
        return self.executions[0].u

    @property
    def t(self) -> np.ndarray:
        """Stamps relative to each execution's start (the first repeat's)."""
        t = self.executions[0].t
        return t - t[0]

    @property
    def q(self) -> np.ndarray:
        """Stacked joint angles [N, T, n]."""
        return np.stack([e.q for e in self.executions])

    @property
    def dt(self) -> float:
        return float(np.median(np.diff(self.executions[0].t)))

    @property
    def markers(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Stacked marker observations ([N, T, M, 2] m, valid [N, T, M]), or None if any repeat has none."""
        if any(e.markers is None for e in self.executions):
            return None
        return np.stack([e.markers for e in self.executions]), np.stack([e.marker_valid for e in self.executions])


def load_executions(split_folder: str | Path, robot: RobotDescription,
                    progress: bool = True, markers: bool = False) -> list[Execution]:
    """Every rosbag2 execution folder directly under ``split_folder`` (sorted by name).

    Reads only the bags (joint states, tendon commands; with ``markers`` also the camera's
    marker observations, see ``marker_observations``); the sidecar is never opened.
    Raises FileNotFoundError / ValueError with the folder's name on a bad split.
    """
    from spirob_msgs_py.bags import read_bag_arrays, read_bag_markers

    root = Path(split_folder)
    if not root.is_dir():
        raise FileNotFoundError(f"data folder {root} does not exist")
    folders = sorted(p for p in root.iterdir() if (p / "metadata.yaml").is_file())
    if not folders:
        raise ValueError(f"{root} holds no rosbag2 execution folder (no */metadata.yaml)")
    out = []
    for folder in tqdm(folders, desc="reading bags", disable=not progress, leave=False):
        arrays = read_bag_arrays(folder, joint_names=list(robot.joint_names), drop_before_first_command=True)
        seen = marker_observations(read_bag_markers(folder), arrays.t, robot, folder.name) if markers else (None, None)
        out.append(Execution(folder.name, arrays.t, arrays.q, arrays.u, *seen))
    return out


def marker_observations(bag_markers, t: np.ndarray, robot: RobotDescription, name: str,
                        tol_s: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """The markers observed at each joint-state stamp t [T]: (xy [T, M, 2], valid [T, M]).

    camera_node stamps a frame's markers and joint state with the same image stamp; a stamp
    without a markers message counts as unobserved (all invalid), never interpolated. The ids
    must be the robot's markers 0..M-1 (ids index ``robot.marker_links``)."""
    n_markers = len(robot.marker_links)
    if not np.array_equal(bag_markers.ids, np.arange(n_markers)):
        raise ValueError(f"execution {name}: marker ids {bag_markers.ids.tolist()}, the robot has markers "
                         f"0..{n_markers - 1}")
    at = np.clip(np.searchsorted(bag_markers.t, t), 0, len(bag_markers.t) - 1)
    before = np.clip(at - 1, 0, len(bag_markers.t) - 1)
    nearest = np.where(np.abs(bag_markers.t[before] - t) < np.abs(bag_markers.t[at] - t), before, at)
    matched = np.abs(bag_markers.t[nearest] - t) <= tol_s
    valid = bag_markers.valid[nearest] & matched[:, None]
    return np.where(valid[..., None], bag_markers.xy[nearest], 0.0), valid


def _without_index(name: str) -> str:
    """'004_hw_test_1' -> 'hw_test_1': spirob-dataset's and lab_session's leading execution index."""
    return re.sub(r"^[0-9]+[_\-.]+", "", name)


def _repeat_stem(name: str) -> str:
    """'curl_chirp_r03' or '004_curl_chirp' -> 'curl_chirp': a name without its repeat/index number."""
    return re.sub(r"[_\-.]*(?:r|rep|repeat|run)?[_\-]?[0-9]+$", "", _without_index(name), flags=re.IGNORECASE)


def _group_label(names: Sequence[str], index: int) -> str:
    """The execution names' shared profile name after their leading index ('004_hw_test_1',
    '031_hw_test_1' -> 'hw_test_1'), else their shared stem (repeat numbers stripped), else
    command_<i>."""
    stems = {_without_index(n) for n in names}
    if len(stems) > 1 or any(_without_index(n) == n for n in names):
        stems = {_repeat_stem(n) for n in names}
    stem = stems.pop() if len(stems) == 1 else os.path.commonprefix(list(names)).rstrip("_-.0123456789")
    stem = re.sub(r"[^A-Za-z0-9_\-]+", "_", stem).strip("_-")
    return stem or f"command_{index + 1}"


def command_onset(u: np.ndarray, tol_n: float) -> int | None:
    """First sample whose command differs from the first sample's by more than ``tol_n``
    (N), or None for a command that never changes."""
    moved = np.flatnonzero(np.abs(u - u[0]).max(axis=1) > tol_n)
    return int(moved[0]) if len(moved) else None


def align_on_command_onset(executions: Sequence[Execution], tol_n: float) -> list[Execution]:
    """Crop recordings so the commands' onsets fall on one index.

    Repeats recorded live (``lab_session``, a recorder started by hand) begin at different
    offsets into the same profile, so their command arrays are shifted copies. Each is cut to
    start ``lead`` samples before its onset, ``lead`` the shortest lead-in of all; a command
    that never changes is kept as it is.
    """
    onsets = [command_onset(e.u, tol_n) for e in executions]
    known = [o for o in onsets if o is not None]
    if not known:
        return list(executions)
    lead = min(known)
    out = []
    for e, onset in zip(executions, onsets):
        start = 0 if onset is None else onset - lead
        out.append(e.sliced(slice(start, None)))
    return out


def _crop(e: Execution, length: int) -> Execution:
    return e if len(e.t) == length else e.sliced(slice(0, length))


def group_by_command(executions: Sequence[Execution], atol: float | None = None,
                     align_onset_n: float | None = None) -> list[CommandGroup]:
    """Repeats with the same nominal command.

    By default (simulated datasets) repeats have equal length and |u - u'| <= atol (1e-9)
    everywhere. With ``align_onset_n`` (recorded sessions), executions are first aligned on their
    command onset (see ``align_on_command_onset``), commands are compared over their common
    length with tolerance ``atol`` (N; default ``align_onset_n``), and each group is cut to its
    shortest member.
    """
    aligned = align_onset_n is not None
    if atol is None:
        atol = align_onset_n if aligned else 1e-9
    if aligned:
        executions = align_on_command_onset(executions, align_onset_n)
    groups: list[list[Execution]] = []
    for ex in executions:
        for g in groups:
            ref = g[0].u
            n = min(len(ref), len(ex.u))
            if (aligned or ref.shape == ex.u.shape) and np.allclose(ref[:n], ex.u[:n], rtol=0.0, atol=atol):
                g.append(ex)
                break
        else:
            groups.append([ex])
    groups = [[_crop(e, min(len(x.t) for x in g)) for e in g] for g in groups]
    labels = [_group_label([e.name for e in g], i) for i, g in enumerate(groups)]
    if len(set(labels)) != len(labels):  # shared stems across commands: number them
        labels = [f"command_{i + 1}" for i in range(len(groups))]
    return [CommandGroup(label, tuple(g)) for label, g in zip(labels, groups)]


#: What predictions can be scored against (ProtocolConfig.observations).
OBSERVATIONS = ("links", "markers")
#: Where a recursive forecast starts: the repeats' mean history (the paper) or each repeat's own.
INITIAL_HISTORIES = ("mean", "own")


def check_initial_history(value: str) -> None:
    """Refuse a start that is not one of INITIAL_HISTORIES (ProtocolConfig and recursive_forecast)."""
    if value not in INITIAL_HISTORIES:
        raise ValueError(f"initial_history must be one of {INITIAL_HISTORIES}, got {value!r}")


@dataclass
class ProtocolConfig:
    """How a forecaster is queried and scored.

    Args:
        n_samples: K, sampled trajectories per query (paper: 64).
        horizon_s: recursive-forecast horizon (paper: 5 s).
        prefix_horizons_s: shorter horizons scored on the same ensemble's leading steps.
        start_index: rollout start s (the last history index); None = ``common_start``.
        common_history_s: the paper's common 0.5-s initial history. Rollouts start, and one-step
            queries begin, this far into each execution (or at L if a model's history is
            longer) for every model, so a model with a shorter history (the short-history
            ablation: 2 observations) is scored on the same 5-s window and query times as the
            others instead of one that begins with the robot still at rest.
        n_queries: one-step query times per command, evenly spaced over the usable range.
        figure_queries: how many of them (evenly chosen) the one-step figure shows.
        cov_reg_mm: S90 covariance regularisation (0.5 mm in simulation, 0.556 physical).
        rmse_per_repeat: RMSE per repeat then averaged (physical protocol) instead of
            mean-vs-mean (Table I).
        seed: torch generator seed for sampling.
        max_batch: most one-step queries (repeats x query times) per forecaster call.
        observations: what the predictions are scored against: "links" (link centres by
            forward kinematics of the measured joint angles) or "markers" (the physical
            protocol: the camera's marker observations, occluded or unmatched ones excluded;
            predicted markers by forward kinematics of the predicted joint angles).
        initial_history: where the recursive forecast starts. "mean" (the paper): all K samples
            from the repeats' mean history. "own": sample k from repeat k mod N's own measured
            history, as the node starts from one real history; the mean hides how far and how
            fast each repeat had already gone, and a model trained on real histories has never
            seen one. One K-sample rollout per command either way (Forecaster.rollout_each),
            an ensemble's members drawing the same blocks of samples.
    """

    n_samples: int = 64
    horizon_s: float = 5.0
    prefix_horizons_s: tuple[float, ...] = (1.0, 2.0)
    start_index: int | None = None
    common_history_s: float = 0.5
    n_queries: int = 20
    figure_queries: int = 3
    cov_reg_mm: float = DEFAULT_COV_REG_MM
    rmse_per_repeat: bool = False
    seed: int = 0
    max_batch: int = 64
    observations: str = "links"
    initial_history: str = "mean"

    def common_start(self, history_length: int, dt: float) -> int:
        """The first query / rollout start index: max(L, common_history_s / dt)."""
        return max(int(history_length), int(round(self.common_history_s / dt)))

    def __post_init__(self) -> None:
        if self.n_samples < 2:
            raise ValueError(f"n_samples must be >= 2 (the fair ES needs two samples), got {self.n_samples}")
        if not (np.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ValueError(f"horizon_s must be > 0, got {self.horizon_s}")
        if any(not (0 < h < self.horizon_s) for h in self.prefix_horizons_s):
            raise ValueError(f"prefix_horizons_s must lie in (0, {self.horizon_s}), got {self.prefix_horizons_s}")
        if not (np.isfinite(self.common_history_s) and self.common_history_s >= 0):
            raise ValueError(f"common_history_s must be >= 0, got {self.common_history_s}")
        if self.start_index is not None and self.start_index < 1:
            raise ValueError(f"start_index must be >= 1, got {self.start_index}")
        if self.n_queries < 1 or self.figure_queries < 1:
            raise ValueError(f"n_queries and figure_queries must be >= 1, got {self.n_queries}, {self.figure_queries}")
        if self.max_batch < 1:
            raise ValueError(f"max_batch must be >= 1, got {self.max_batch}")
        if self.observations not in OBSERVATIONS:
            raise ValueError(f"observations must be one of {OBSERVATIONS}, got {self.observations!r}")
        check_initial_history(self.initial_history)


def horizon_name(seconds: float) -> str:
    """'5s', '1s', '0.5s': the key of a rollout horizon in metrics.json."""
    return f"{seconds:g}s"


@dataclass
class OneStepResult:
    """Next-step predictions from each repeat's own history at the query indices.

    predicted_q [K, N, Q, n], measured_q [N, Q, n] (= q_{s+1}), current_q [N, Q, n] (= q_s),
    query_index [Q] (s), query_time_s [Q].
    """

    predicted_q: np.ndarray
    measured_q: np.ndarray
    current_q: np.ndarray
    query_index: np.ndarray
    query_time_s: np.ndarray


@dataclass
class RolloutResult:
    """The recursive forecast: predicted_q [K, H, n] and measured_q [N, H, n] of q_{s+1..s+H},
    t_s [H] (stamps from the execution start), the common history q_hist [L, n], the start s
    and the wall time of the rollout call."""

    predicted_q: np.ndarray
    measured_q: np.ndarray
    t_s: np.ndarray
    q_hist: np.ndarray
    start_index: int
    seconds: float


@dataclass
class GroupEvaluation:
    """Everything evaluated for one command group; ``floor_es_mm`` {horizon: mm} is the split's
    floor on the same window (``floor.leave_one_out_es_mm``; NaN below three repeats) and
    ``floor_s90_pct`` {horizon: %} its S90 (``floor.leave_one_out_s90_pct``)."""

    group: CommandGroup
    metrics: dict[str, ForecastMetrics]
    one_step: OneStepResult
    rollout: RolloutResult
    figure_query_positions: list[int] = field(default_factory=list)
    floor_es_mm: dict[str, float] = field(default_factory=dict)
    floor_s90_pct: dict[str, float] = field(default_factory=dict)


def _history(q: np.ndarray, u: np.ndarray, s: int, length: int):
    """q_{s-L+1..s} [.., L, n] and u_{s-L..s-1} [.., L, 2] for q [.., T, n], u [T, 2]."""
    return q[..., s - length + 1:s + 1, :], u[s - length:s]


def _to_numpy(x, expected: tuple[int, ...], what: str) -> np.ndarray:
    arr = x.detach().cpu().numpy().astype(np.float64) if isinstance(x, torch.Tensor) else np.asarray(x, np.float64)
    if arr.shape != expected:
        raise ValueError(f"forecaster.{what} returned shape {arr.shape}, expected {expected}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"forecaster.{what} returned NaN or inf")
    return arr


def check_compatible(forecaster: Forecaster, group: CommandGroup, dt_rtol: float = 0.02) -> None:
    """Refuse a forecaster whose sampling interval or joint count differs from the data's."""
    n = group.executions[0].q.shape[1]
    if forecaster.robot.n_joints != n:
        raise ValueError(f"forecaster predicts {forecaster.robot.n_joints} joints, data has {n}")
    if abs(group.dt - forecaster.dt) > dt_rtol * forecaster.dt:
        raise ValueError(f"data of command {group.label!r} is sampled every {group.dt:.5f} s, "
                         f"the forecaster every {forecaster.dt:.5f} s")


def query_indices(length: int, n_steps: int, n_queries: int, first: int | None = None) -> np.ndarray:
    """n_queries evenly spaced one-step query indices s in [first, T-2] (unique, sorted);
    ``first`` defaults to (and may not undercut) the history length L."""
    lo, hi = max(length, first if first is not None else length), n_steps - 2
    if hi < lo:
        raise ValueError(f"executions of {n_steps} samples are too short for a history of {length}")
    return np.unique(np.linspace(lo, hi, n_queries).round().astype(int))


def one_step_queries(forecaster: Forecaster, group: CommandGroup, indices: np.ndarray,
                     n_samples: int, generator: torch.Generator | None = None,
                     max_batch: int = 64) -> OneStepResult:
    """Next-step samples from every repeat's own history at every query index (batched)."""
    length = forecaster.history_length
    q = group.q  # [N, T, n]
    n_rep, _, n_j = q.shape
    cases = [(r, s) for r in range(n_rep) for s in indices]
    out = np.empty((n_samples, len(cases), n_j))
    for start in range(0, len(cases), max_batch):
        batch = cases[start:start + max_batch]
        q_hist = np.stack([q[r, s - length + 1:s + 1] for r, s in batch])
        u_hist = np.stack([group.u[s - length:s] for _, s in batch])
        u_now = np.stack([group.u[s] for _, s in batch])
        as_t = lambda a: torch.as_tensor(a, dtype=torch.float32)  # noqa: E731
        with torch.no_grad():
            pred = forecaster.one_step(as_t(q_hist), as_t(u_hist), as_t(u_now), n_samples, generator=generator)
        out[:, start:start + len(batch)] = _to_numpy(pred, (n_samples, len(batch), n_j), "one_step")
    idx = np.asarray(indices)
    return OneStepResult(
        predicted_q=out.reshape(n_samples, n_rep, len(idx), n_j),
        measured_q=q[:, idx + 1], current_q=q[:, idx], query_index=idx, query_time_s=group.t[idx])


@dataclass(frozen=True)
class RolloutWindow:
    """What a recursive forecast from start s sees and is scored on: the repeats' mean history
    q_hist [L, n] (q_{s-L+1..s}) and u_hist [L, 2] (u_{s-L..s-1}), the nominal commands
    u_future [H, 2] (u_{s..s+H-1}) and every repeat's measured future measured_q [N, H, n]."""

    q_hist: np.ndarray
    u_hist: np.ndarray
    u_future: np.ndarray
    measured_q: np.ndarray
    start_index: int


def rollout_window(group: CommandGroup, start_index: int, history_length: int, horizon_steps: int) -> RolloutWindow:
    """The window of one recursive forecast (the test protocol and the trainer's dev selection
    both take theirs from here)."""
    s, length, q = int(start_index), int(history_length), group.q
    n_steps = q.shape[1]
    if s < length:
        raise ValueError(f"rollout start {s} leaves no room for a history of {length} samples")
    if s + horizon_steps > n_steps - 1:
        raise ValueError(f"command {group.label!r}: {n_steps} samples cannot hold a history of {length}, "
                         f"start {s} and a horizon of {horizon_steps} steps "
                         f"({horizon_steps * group.dt:.2f} s); shorten --horizon or the start")
    q_hist, u_hist = _history(q.mean(0), group.u, s, length)
    return RolloutWindow(q_hist, u_hist, group.u[s:s + horizon_steps], q[:, s + 1:s + 1 + horizon_steps], s)


def recursive_forecast(forecaster: Forecaster, group: CommandGroup, horizon_steps: int,
                       n_samples: int, start_index: int | None = None,
                       generator: torch.Generator | None = None, initial_history: str = "mean") -> RolloutResult:
    """K trajectories from the repeats' mean history under the group's nominal commands, or with
    ``initial_history`` "own" sample k from repeat k mod N's own history (``ProtocolConfig``; one
    ``rollout_each``, so both cost one K-sample rollout, ``seconds``); ``q_hist`` is the mean
    history either way."""
    check_initial_history(initial_history)
    n_repeats = group.q.shape[0]
    if initial_history == "own" and n_samples < n_repeats:
        raise ValueError(f"command {group.label!r}: own histories need at least one sample per repeat, "
                         f"got {n_samples} samples for {n_repeats} repeats")
    length = forecaster.history_length
    w = rollout_window(group, length if start_index is None else start_index, length, horizon_steps)
    s = w.start_index
    as_t = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32)  # noqa: E731
    shape = (n_samples, horizon_steps, w.measured_q.shape[2])
    tic = time.perf_counter()
    with torch.no_grad():
        if initial_history == "mean":
            out = forecaster.rollout(as_t(w.q_hist), as_t(w.u_hist), as_t(w.u_future), n_samples, generator=generator)
        else:
            repeats = np.stack([_history(q, group.u, s, length)[0] for q in group.q])  # [N, L, n], once
            own = repeats[np.arange(n_samples) % n_repeats]
            u_hist = np.broadcast_to(w.u_hist, (n_samples, *w.u_hist.shape))
            out = forecaster.rollout_each(as_t(own), as_t(u_hist), as_t(w.u_future), generator=generator)
    seconds = time.perf_counter() - tic
    return RolloutResult(predicted_q=_to_numpy(out, shape, "rollout"), measured_q=w.measured_q,
                         t_s=group.t[s + 1:s + 1 + horizon_steps], q_hist=w.q_hist, start_index=s, seconds=seconds)


def _scored_positions(predicted_q, measured_q, robot: RobotDescription, markers=None):
    """(predicted, measured, valid) positions that a score compares: link centres by forward
    kinematics, or with ``markers`` = (xy [N, ..., M, 2], valid [N, ..., M]) the predicted
    markers against the observed ones (valid None: every point observed)."""
    if markers is None:
        return (forward_kinematics(np.asarray(predicted_q, np.float64), robot),
                forward_kinematics(np.asarray(measured_q, np.float64), robot), None)
    xy, ok = markers
    return marker_positions(np.asarray(predicted_q, np.float64), robot), np.asarray(xy, np.float64), np.asarray(ok)


def one_step_metrics(result: OneStepResult, robot: RobotDescription, cov_reg_mm: float,
                     rmse_per_repeat: bool = False, markers=None) -> ForecastMetrics:
    """H = 1 metrics of each (repeat, query) against that repeat's next state, averaged;
    ``markers`` (xy [N, Q, M, 2], valid [N, Q, M]): against its observed markers, a query
    whose next frame has no valid marker left out."""
    pred, meas, valid = _scored_positions(result.predicted_q, result.measured_q, robot, markers)
    items = [forecast_metrics(pred[:, r, i][:, None], meas[r, i][None, None],
                              None if valid is None else valid[r, i][None, None], cov_reg_mm=cov_reg_mm,
                              rmse_per_repeat=rmse_per_repeat)
             for r in range(meas.shape[0]) for i in range(meas.shape[1]) if valid is None or valid[r, i].any()]
    if not items:
        raise ValueError("no one-step query has a valid marker observation in its next frame")
    return ForecastMetrics.mean(items)


def rollout_metrics(result: RolloutResult, robot: RobotDescription, dt: float, horizons_s: Sequence[float],
                    cov_reg_mm: float, rmse_per_repeat: bool = False) -> dict[str, ForecastMetrics]:
    """Metrics of the leading round(h / dt) steps of the rollout, for each horizon h."""
    return score_rollout(result.predicted_q, result.measured_q, robot, dt, horizons_s, cov_reg_mm, rmse_per_repeat)


def score_rollout(predicted_q, measured_q, robot: RobotDescription, dt: float, horizons_s: Sequence[float],
                  cov_reg_mm: float = DEFAULT_COV_REG_MM, rmse_per_repeat: bool = False,
                  markers=None) -> dict[str, ForecastMetrics]:
    """Table I metrics of predicted_q [K, H, n] against measured_q [N, H, n] (rad) over the
    leading round(h / dt) steps, per horizon h (keyed ``horizon_name``): the one scoring of a
    recursive forecast, for the test protocol and the trainer's dev selection alike.
    ``markers`` (xy [N, H, M, 2] m, valid [N, H, M]): scored on the observed markers instead."""
    pred, meas, valid = _scored_positions(predicted_q, measured_q, robot, markers)
    out = {}
    for h in horizons_s:
        steps = min(pred.shape[1], max(1, int(round(h / dt))))
        out[horizon_name(h)] = forecast_metrics(pred[:, :steps], meas[:, :steps],
                                                None if valid is None else valid[:, :steps],
                                                cov_reg_mm=cov_reg_mm, rmse_per_repeat=rmse_per_repeat)
    return out


def horizon_steps(dt: float, seconds: float) -> int:
    """Transitions in ``seconds`` at interval dt (300 for 5 s at 60 Hz, 100 at 20 Hz)."""
    return max(1, int(round(seconds / dt)))


def evaluate_group(forecaster: Forecaster, group: CommandGroup, config: ProtocolConfig,
                   generator: torch.Generator | None = None) -> GroupEvaluation:
    """One-step and recursive evaluation of one command group (metrics keyed by horizon)."""
    check_compatible(forecaster, group)
    dt = forecaster.dt
    length = forecaster.history_length
    steps = horizon_steps(dt, config.horizon_s)
    first = config.common_start(length, dt)
    indices = query_indices(length, group.q.shape[1], config.n_queries, first)
    one = one_step_queries(forecaster, group, indices, config.n_samples, generator, config.max_batch)
    start = config.start_index if config.start_index is not None else first
    roll = recursive_forecast(forecaster, group, steps, config.n_samples, start, generator, config.initial_history)
    observed = group.markers if config.observations == "markers" else None
    if config.observations == "markers" and observed is None:
        raise ValueError(f"command {group.label!r}: no marker observations to score on (record the camera's "
                         "markers topic with the joint states)")
    window = slice(roll.start_index + 1, roll.start_index + 1 + steps)
    roll_markers = None if observed is None else (observed[0][:, window], observed[1][:, window])
    one_markers = None if observed is None else (observed[0][:, indices + 1], observed[1][:, indices + 1])
    metrics = {"one_step": one_step_metrics(one, forecaster.robot, config.cov_reg_mm, config.rmse_per_repeat,
                                            one_markers)}
    horizons = [*config.prefix_horizons_s, config.horizon_s]
    metrics.update(score_rollout(roll.predicted_q, roll.measured_q, forecaster.robot, dt, horizons, config.cov_reg_mm,
                                 config.rmse_per_repeat, roll_markers))
    floor_positions, floor_valid = roll_markers or (forward_kinematics(roll.measured_q, forecaster.robot), None)
    floor, floor_s90 = leave_one_out_floors(floor_positions, {horizon_name(h): horizon_steps(dt, h) for h in horizons},
                                            floor_valid, config.cov_reg_mm)
    shown = np.unique(np.linspace(0, len(indices) - 1, min(config.figure_queries, len(indices))).round().astype(int))
    return GroupEvaluation(group, metrics, one, roll, shown.tolist(), floor, floor_s90)


def evaluate_forecaster(forecaster: Forecaster, groups: Sequence[CommandGroup], config: ProtocolConfig,
                        progress: bool = True) -> tuple[list[GroupEvaluation], dict[str, ForecastMetrics]]:
    """Evaluate every command group; also the equal-weight mean over commands per horizon."""
    if not groups:
        raise ValueError("no command group to evaluate")
    generator = torch.Generator().manual_seed(config.seed)
    results = [evaluate_group(forecaster, g, config, generator)
               for g in tqdm(groups, desc="evaluating commands", disable=not progress)]
    mean = {h: ForecastMetrics.mean([r.metrics[h] for r in results]) for h in results[0].metrics}
    return results, mean
