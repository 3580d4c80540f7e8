"""ROS-free core of the predictor node: streams of joint states and commands -> 5-s ensembles.

- `ResampledHistory` keeps the newest L configurations on the checkpoint's sampling grid
  (interval dt). Input at another rate is resampled by linear interpolation between
  consecutive valid samples (and `note` says so); a grid point within a tenth of an interval
  of a sample is that sample, so input at the checkpoint's rate passes through unchanged
  with its own stamps. Out-of-order or repeated stamps are rejected; a gap longer than
  `max_gap_s` (or a jump back in time, e.g. a replayed bag starting over) resets the history,
  so an ensemble is only ever conditioned on L contiguous valid samples.
- `CommandTrack` keeps recent tendon commands (zero-order hold: the command in force at t is
  the newest one stamped <= t, as `spirob_msgs_py.bags.read_bag_arrays` reads recordings) and
  the newest `tendon_command_plan`; the future commands of a query come from the plan where
  it reaches, else the last command is held.
- `OnlinePredictor` ties both to a Forecaster: `query()` snapshots a conditioning (cheap,
  under the lock) and `predict(query)` samples K trajectories (slow, outside the lock), so
  intake never waits for sampling. Every buffer is bounded: a 1 kHz flood costs time, not
  memory.
"""
from __future__ import annotations

import math
import threading
from collections import Counter, deque
from dataclasses import dataclass, field

import numpy as np
import torch

from spirob_description import forward_kinematics

#: Stamps closer than this count as equal (float rounding of t + k dt; stamps have ns resolution).
STAMP_EPS_S = 1e-9
#: Rejection reasons reported in diagnostics (counts per reason).
REASONS = ("non_finite", "wrong_count", "unknown_names", "malformed", "out_of_order", "repeated_stamp")


def rejection_reason(names, expected_names, error: Exception) -> str:
    """Diagnostic key for a joint state the codec refused (`error` from decode_joint_state)."""
    if "non-finite" in str(error):
        return "non_finite"
    names = list(names)
    if set(names) - set(expected_names):
        return "unknown_names"
    if len(names) != len(expected_names):
        return "wrong_count"
    return "malformed"


@dataclass
class OnlineConfig:
    """Args:
        horizon_s: prediction horizon (s); H = round(horizon_s / dt) steps of the checkpoint.
        n_samples: K sampled trajectories per ensemble.
        max_gap_s: a longer interval between valid joint states resets the history;
            0 = automatic, 2.5 x max(dt, the median input interval).
        rate_tolerance: |median input interval - dt| / dt above this counts as another rate.
        clock_jump_s: a stamp this much older than the newest one is a restart of the source
            (history and commands reset) rather than one out-of-order message.
        command_window_s: commands kept beyond what the history needs (s).
        max_commands: hard bound on the commands kept (a 1 kHz command flood stays bounded).
    """

    horizon_s: float = 5.0
    n_samples: int = 64
    max_gap_s: float = 0.0
    rate_tolerance: float = 0.05
    clock_jump_s: float = 1.0
    command_window_s: float = 1.0
    max_commands: int = 4096

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ValueError(f"horizon_s must be > 0, got {self.horizon_s}")
        if self.n_samples < 2:
            raise ValueError(f"K (n_samples) must be >= 2 (an ensemble needs a spread), got {self.n_samples}")
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s >= 0):
            raise ValueError(f"max_gap_s must be >= 0 (0 = automatic), got {self.max_gap_s}")
        if not 0 < self.rate_tolerance < 0.5:
            raise ValueError(f"rate_tolerance must be in (0, 0.5), got {self.rate_tolerance}")
        if not self.clock_jump_s > 0 or not self.command_window_s > 0:
            raise ValueError(f"clock_jump_s and command_window_s must be > 0, got {self.clock_jump_s}, "
                             f"{self.command_window_s}")
        if self.max_commands < 16:
            raise ValueError(f"max_commands must be >= 16, got {self.max_commands}")


class ResampledHistory:
    """The newest `length` configurations on the grid anchor + k dt (see the module doc)."""

    def __init__(self, dt: float, length: int, n_joints: int, config: OnlineConfig) -> None:
        self.dt, self.length, self.n_joints, self.config = float(dt), int(length), int(n_joints), config
        self.times: deque[float] = deque(maxlen=self.length)
        self.positions: deque[np.ndarray] = deque(maxlen=self.length)
        self.received: deque[float] = deque(maxlen=self.length)  # receive time of the sample behind each point
        self.intervals: deque[float] = deque(maxlen=64)  # recent input intervals (rate estimate)
        self.rejected: Counter = Counter()
        self.resets: Counter = Counter()
        self.accepted = 0
        self.last_reset = ""
        self._last: tuple[float, np.ndarray] | None = None
        self._anchor = 0.0
        self._next_index = 0

    @property
    def ready(self) -> bool:
        return len(self.times) == self.length

    @property
    def newest_stamp(self) -> float | None:
        return None if self._last is None else self._last[0]

    def input_interval_s(self) -> float | None:
        return float(np.median(self.intervals)) if self.intervals else None

    def resampling(self) -> bool:
        interval = self.input_interval_s()
        return interval is not None and abs(interval - self.dt) > self.config.rate_tolerance * self.dt

    def note(self) -> str:
        interval = self.input_interval_s()
        if interval is None:
            return "no input rate yet"
        if self.resampling():
            return (f"resampling input at {1 / interval:.1f} Hz to the checkpoint's {1 / self.dt:.1f} Hz "
                    f"(linear interpolation)")
        return f"input at the checkpoint's rate ({1 / self.dt:.1f} Hz), no resampling"

    def max_gap_s(self) -> float:
        """The configured limit, or 2.5 intervals of the input (or of the checkpoint if slower);
        until three input intervals are known, the input rate is unknown: up to 0.5 s."""
        if self.config.max_gap_s > 0:
            return self.config.max_gap_s
        if len(self.intervals) < 3:
            return max(2.5 * self.dt, 0.5)
        return 2.5 * max(self.dt, self.input_interval_s())

    def reset(self, reason: str) -> None:
        self.times.clear()
        self.positions.clear()
        self.received.clear()
        self._last = None
        self.resets[reason.split(":")[0]] += 1
        self.last_reset = reason

    def add(self, stamp_s: float, position: np.ndarray, received_s: float) -> str | None:
        """Take one valid sample; returns a rejection reason, or None when accepted."""
        if self._last is not None:
            last_stamp, last_q = self._last
            interval = stamp_s - last_stamp
            if interval < -self.config.clock_jump_s:
                self.reset(f"clock_jump_back: stamp {stamp_s:.3f} s is {-interval:.3f} s before the newest")
                self.intervals.clear()
            elif interval <= 0:
                reason = "repeated_stamp" if interval == 0 else "out_of_order"
                self.rejected[reason] += 1
                return reason
            elif interval > self.max_gap_s():
                self.reset(f"gap: {interval:.3f} s without joint states (> {self.max_gap_s():.3f} s)")
            else:
                self.intervals.append(interval)
        self.accepted += 1
        if self._last is None:
            self._anchor, self._next_index = stamp_s, 0
        # A grid point this close to a sample is that sample, stamp included (jitter at equal
        # rates: input at the checkpoint's rate passes through unchanged).
        tolerance = 0.1 * min(self.dt, self.input_interval_s() or self.dt)
        while (grid := self._anchor + self._next_index * self.dt) <= stamp_s + tolerance:
            if self._last is None or grid >= stamp_s - tolerance:
                grid, q = stamp_s, position
            else:
                w = (grid - last_stamp) / (stamp_s - last_stamp)
                q = (1.0 - w) * last_q + w * position
            self.times.append(grid)
            self.positions.append(np.array(q, dtype=np.float64))
            self.received.append(received_s)
            self._next_index += 1
        self._last = (stamp_s, np.array(position, dtype=np.float64))
        return None

    def state(self) -> str:
        if self.ready:
            return "ready"
        if self._last is None:
            return "waiting for joint states"
        return f"filling {len(self.times)}/{self.length}"


@dataclass(frozen=True)
class Plan:
    stamp_s: float
    times: np.ndarray  # [P] s after stamp, increasing
    tensions: np.ndarray  # [P, 2]

    @property
    def end_s(self) -> float:
        return self.stamp_s + float(self.times[-1])


class CommandTrack:
    """Recent commands (stamp-ordered, bounded) and the newest plan."""

    def __init__(self, config: OnlineConfig, keep_s: float) -> None:
        self.config = config
        self.keep_s = keep_s + config.command_window_s
        self.stamps: deque[float] = deque(maxlen=config.max_commands)
        self.tensions: deque[np.ndarray] = deque(maxlen=config.max_commands)
        self.plan: Plan | None = None
        self.rejected: Counter = Counter()
        self.received = 0

    def add_command(self, stamp_s: float, tensions: np.ndarray) -> str | None:
        if self.stamps:
            if stamp_s < self.stamps[-1] - self.config.clock_jump_s:
                self.stamps.clear()
                self.tensions.clear()
                self.plan = None
            elif stamp_s < self.stamps[-1]:
                self.rejected["command_out_of_order"] += 1
                return "command_out_of_order"
            elif stamp_s == self.stamps[-1]:  # a re-send: the newer value replaces it
                self.stamps.pop()
                self.tensions.pop()
        self.stamps.append(stamp_s)
        self.tensions.append(np.asarray(tensions, dtype=np.float64))
        self.received += 1
        while len(self.stamps) > 2 and self.stamps[1] < stamp_s - self.keep_s:  # keep the one in force
            self.stamps.popleft()
            self.tensions.popleft()
        return None

    def add_plan(self, stamp_s: float, times: np.ndarray, tensions: np.ndarray) -> str | None:
        if self.plan is not None and self.plan.stamp_s - self.config.clock_jump_s < stamp_s < self.plan.stamp_s:
            self.rejected["plan_out_of_order"] += 1
            return "plan_out_of_order"
        self.plan = Plan(stamp_s, np.asarray(times, np.float64), np.asarray(tensions, np.float64))
        return None

    def at(self, times_s: np.ndarray) -> np.ndarray | None:
        """[T, 2] commands in force at each time (zero-order hold), None if one precedes every command."""
        if not self.stamps:
            return None
        stamps = np.fromiter(self.stamps, float, len(self.stamps))
        index = np.searchsorted(stamps, times_s + STAMP_EPS_S, side="right") - 1
        if (index < 0).any():
            return None
        return np.stack(self.tensions)[index]

    def future(self, times_s: np.ndarray) -> tuple[np.ndarray, int]:
        """[H, 2] commands at future times and how many came from the plan: the recorded
        commands up to the newest one; after it the newest plan where it reaches (past its end,
        its last value is held); without a plan reaching past the newest command, that command
        is held."""
        newest = self.stamps[-1]
        out = np.repeat(self.tensions[-1][None], len(times_s), axis=0)
        known = times_s <= newest + STAMP_EPS_S
        if known.any():
            out[known] = self.at(times_s[known])
        plan = self.plan
        if plan is None or plan.end_s <= newest:
            return out, 0
        offsets = times_s - plan.stamp_s + STAMP_EPS_S
        use = ~known & (offsets >= plan.times[0]) & (offsets <= plan.times[-1])
        if use.any():
            out[use] = plan.tensions[np.searchsorted(plan.times, offsets[use], side="right") - 1]
        after = ~known & (offsets > plan.times[-1])
        out[after] = plan.tensions[-1]
        return out, int(use.sum() + after.sum())


@dataclass(frozen=True)
class Query:
    """One conditioning: the history at grid time stamp_s and the commands over the horizon."""

    stamp_s: float  # time of the newest configuration (the ensemble's header stamp)
    q_hist: np.ndarray  # [L, n]
    u_hist: np.ndarray  # [L, 2] = u_{t-L..t-1}
    u_future: np.ndarray  # [H, 2], u_future[0] = u_t
    received_s: float  # receive time (monotonic) of the newest joint state behind stamp_s
    plan_steps: int  # how many of the H commands came from the plan


@dataclass(frozen=True)
class Prediction:
    stamp_s: float
    times: np.ndarray  # [H] s after stamp
    angles: np.ndarray  # [K, H, n] rad, float32
    positions: np.ndarray  # [K, H, n, 2] m, float32
    query: Query


class PredictionError(RuntimeError):
    """The forecaster produced something that must not be published (NaN, wrong shape)."""


@dataclass
class OnlineStatus:
    """What diagnostics show (plain values)."""

    history: str
    note: str
    rejected: dict = field(default_factory=dict)
    resets: dict = field(default_factory=dict)
    last_reset: str = ""
    accepted: int = 0
    commands: int = 0
    command_age_s: float | None = None
    plan: str = "none"
    waiting_for: str = ""
    history_points: int = 0  # buffer sizes, bounded whatever the input rate
    commands_kept: int = 0


class OnlinePredictor:
    """Forecaster + history + commands; thread-safe intake, sampling outside the lock.

    Args:
        forecaster: a Forecaster (contracts.md); its dt, history_length and robot rule.
        config: OnlineConfig.
        steps, solver: ODE sampling overrides for a generative forecaster (None = the checkpoint's).
    """

    def __init__(self, forecaster, config: OnlineConfig, steps: int | None = None, solver: str | None = None) -> None:
        self.forecaster, self.config = forecaster, config
        self.dt = float(forecaster.dt)
        self.robot = forecaster.robot
        self.joint_names = list(self.robot.joint_names)
        self.horizon_steps = max(1, int(round(config.horizon_s / self.dt)))
        self.times = np.arange(1, self.horizon_steps + 1) * self.dt
        self.sampling = {}
        if hasattr(forecaster, "steps"):  # generative: ODE settings; physics: deterministic, none
            if steps is not None and steps < 1:
                raise ValueError(f"steps must be >= 1, got {steps}")
            self.sampling = {"steps": steps or forecaster.steps, "solver": solver or forecaster.solver}
            from .config import SOLVERS
            if self.sampling["solver"] not in SOLVERS:
                raise ValueError(f"solver must be one of {SOLVERS}, got {self.sampling['solver']!r}")
        self.lock = threading.Lock()
        self.history = ResampledHistory(self.dt, forecaster.history_length, len(self.joint_names), config)
        self.commands = CommandTrack(config, keep_s=(forecaster.history_length + 2) * self.dt)
        self.rejected_inputs: Counter = Counter()

    # ------------------------------------------------------------------ intake
    def reject(self, reason: str) -> None:
        with self.lock:
            self.rejected_inputs[reason] += 1

    def add_joint_state(self, stamp_s: float, position: np.ndarray, received_s: float) -> str | None:
        position = np.asarray(position, dtype=np.float64)
        if position.shape != (len(self.joint_names),) or not np.isfinite(position).all() or not math.isfinite(stamp_s):
            reason = "wrong_count" if position.shape != (len(self.joint_names),) else "non_finite"
            self.reject(reason)
            return reason
        with self.lock:
            return self.history.add(stamp_s, position, received_s)

    def add_command(self, stamp_s: float, tensions: np.ndarray) -> str | None:
        with self.lock:
            return self.commands.add_command(stamp_s, tensions)

    def add_plan(self, stamp_s: float, times: np.ndarray, tensions: np.ndarray) -> str | None:
        with self.lock:
            return self.commands.add_plan(stamp_s, times, tensions)

    # ------------------------------------------------------------------ sampling
    def query(self) -> Query | None:
        """The conditioning on the newest L grid points, or None when not ready (see status())."""
        with self.lock:
            h = self.history
            if not h.ready:
                return None
            grid = np.fromiter(h.times, float, h.length)
            u_hist = self.commands.at(grid - self.dt)  # u_{t-L..t-1}
            if u_hist is None:
                return None
            future, from_plan = self.commands.future(grid[-1] + np.arange(self.horizon_steps) * self.dt)
            return Query(float(grid[-1]), np.stack(h.positions), u_hist, future, h.received[-1], from_plan)

    def predict(self, query: Query, generator: torch.Generator | None = None) -> Prediction:
        """K trajectories over the horizon; PredictionError if any value is not finite."""
        q = self.forecaster.rollout(torch.as_tensor(query.q_hist, dtype=torch.float32),
                                    torch.as_tensor(query.u_hist, dtype=torch.float32),
                                    torch.as_tensor(query.u_future, dtype=torch.float32),
                                    self.config.n_samples, generator, **self.sampling)
        angles = q.detach().cpu().numpy().astype(np.float32)
        expected = (self.config.n_samples, self.horizon_steps, len(self.joint_names))
        if angles.shape != expected:
            raise PredictionError(f"forecaster returned {angles.shape}, expected {expected}")
        if not np.isfinite(angles).all():
            raise PredictionError(f"forecaster returned {int((~np.isfinite(angles)).sum())} non-finite angle(s)")
        positions = forward_kinematics(angles.astype(np.float64), self.robot).astype(np.float32)
        return Prediction(query.stamp_s, self.times.copy(), angles, positions, query)

    def status(self) -> OnlineStatus:
        with self.lock:
            h, c = self.history, self.commands
            rejected = dict(self.rejected_inputs + h.rejected + c.rejected)
            age = None if not c.stamps or h.newest_stamp is None else h.newest_stamp - c.stamps[-1]
            if c.plan is None:
                plan = "none: holding the last command over the horizon"
            else:
                plan = f"stamp {c.plan.stamp_s:.3f} s, reaches {c.plan.end_s:.3f} s"
            waiting = ""
            if not h.ready:
                waiting = h.state()
            elif not c.stamps:
                waiting = "no tendon_command received: not predicting"
            elif c.at(np.array([h.times[0] - self.dt])) is None:
                waiting = "no tendon_command in force at the start of the history"
            return OnlineStatus(h.state(), h.note(), rejected, dict(h.resets), h.last_reset, h.accepted,
                                c.received, age, plan, waiting, len(h.times), len(c.stamps))


# ---------------------------------------------------------------------- RViz markers
#: Chi-square(2) quantile of the drawn tip regions (90 %).
CHI2_90 = 4.605


@dataclass(frozen=True)
class MarkerSpec:
    """One RViz marker, ROS-free: a line strip through `points` or a flat ellipse."""

    ns: str
    id: int
    kind: str  # "line_strip" | "ellipse"
    rgba: tuple[float, float, float, float]
    points: np.ndarray | None = None  # [N, 2] m (line_strip)
    center: np.ndarray | None = None  # [2] m (ellipse)
    axes: tuple[float, float] = (0.0, 0.0)  # full lengths (m) along the ellipse's own x and y
    yaw: float = 0.0  # rad, orientation of the ellipse's x axis
    width: float = 0.001  # line width (m)


def _time_colour(fraction: float, alpha: float) -> tuple[float, float, float, float]:
    """Early = blue, late = orange, so the bodies read as a sequence."""
    return (0.1 + 0.9 * fraction, 0.4, 1.0 - 0.8 * fraction, alpha)


def marker_specs(prediction: Prediction, at_s=(1.0, 2.5, 5.0), n_paths: int = 16) -> list[MarkerSpec]:
    """What RViz shows of one ensemble: `n_paths` sampled tip paths (ns tip_paths), the mean
    body at the steps nearest `at_s` (ns mean_body; times past the horizon mean its end) and
    the tip's 90 % Gaussian ellipse there (ns tip_spread). Ids are fixed per namespace so each
    ensemble replaces the last."""
    positions = prediction.positions.astype(np.float64)
    k, h = positions.shape[:2]
    specs = []
    for i, sample in enumerate(np.linspace(0, k - 1, min(n_paths, k)).round().astype(int)):
        specs.append(MarkerSpec("tip_paths", i, "line_strip", (0.2, 0.5, 1.0, 0.35), points=positions[sample, :, -1]))
    steps = sorted({int(np.argmin(np.abs(prediction.times - min(t, prediction.times[-1])))) for t in at_s})
    for i, step in enumerate(steps):
        colour = _time_colour(i / max(len(steps) - 1, 1), 0.9)
        specs.append(MarkerSpec("mean_body", i, "line_strip", colour, points=positions[:, step].mean(0), width=0.003))
        tip = positions[:, step, -1]
        cov = np.cov(tip, rowvar=False) + np.eye(2) * 1e-8
        eigenvalues, eigenvectors = np.linalg.eigh(cov)
        axes = 2.0 * np.sqrt(CHI2_90 * np.maximum(eigenvalues, 0.0))
        yaw = float(np.arctan2(eigenvectors[1, 0], eigenvectors[0, 0]))
        specs.append(MarkerSpec("tip_spread", i, "ellipse", colour[:3] + (0.3,), center=tip.mean(0),
                                axes=(float(axes[0]), float(axes[1])), yaw=yaw))
    return specs
