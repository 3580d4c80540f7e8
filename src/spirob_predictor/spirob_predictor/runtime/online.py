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
- `ClockOffset` measures, per stream, how far its stamps lag the node's clock at receipt (a low
  percentile over recent messages: the transport floor, robust to late deliveries and to a few
  absurd stamps). When joint states and commands lag by different amounts (two publishers'
  clocks disagree, e.g. a sim that fell behind the wall clock) by more than
  `clock_offset_tolerance_s` (0.5 s), commands are looked up at joint-state time + that difference, and
  diagnostics say so; commands are kept in their own stamps, so a changing offset never
  corrupts them. (A controller that stamps commands ahead of when it sends them looks like an
  offset: commands are expected to be sent when they apply, as command_player does.)
- `StateLog` turns the predictor's state (predicting / not predicting and why / a reset / a
  clock offset in use) into one log line per change, throttled, for the node to log.
- `OnlinePredictor` ties both to a Forecaster: `query()` snapshots a conditioning (cheap,
  under the lock) and `predict(query)` samples K trajectories (slow, outside the lock), so
  intake never waits for sampling. Every buffer is bounded: a 1 kHz flood costs time, not
  memory.
"""
from __future__ import annotations

import math
import re
import threading
from collections import Counter, deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import torch

from spirob_description import NominalMechanics, RobotDescription, forward_kinematics

#: Stamps closer than this count as equal (float rounding of t + k dt; stamps have ns resolution).
STAMP_EPS_S = 1e-9
#: Rejection reasons reported in diagnostics (counts per reason, `rejected_<reason>`): joint
#: states that are non-finite, have the wrong number of or unknown joint names, are otherwise
#: malformed, or are stamped out of order or twice; tendon commands that are malformed or
#: non-finite (bad_command), outside the description's tension limits (command_out_of_range),
#: out of order; plans likewise (bad_plan, plan_out_of_range, plan_out_of_order).
REASONS = ("non_finite", "wrong_count", "unknown_names", "malformed", "out_of_order", "repeated_stamp",
           "bad_command", "command_out_of_range", "command_out_of_order",
           "bad_plan", "plan_out_of_range", "plan_out_of_order")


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
            0 = automatic, 2.5 x max(dt, the median input interval) but at least bridge_s.
        bridge_s: with the automatic max_gap, a pause up to this long (a few samples lost in
            transport under load) is interpolated over and counted, not a reset that would
            cost a whole history length of waiting.
        rate_tolerance: |median input interval - dt| / dt above this counts as another rate.
        clock_jump_s: a stamp this much older than the newest one is a restart of the source
            (history and commands reset) rather than one out-of-order message.
        command_window_s: commands kept beyond what the history needs (s).
        max_commands: hard bound on the commands kept (a 1 kHz command flood stays bounded).
        clock_offset_tolerance_s: a difference between the lags of joint-state and command stamps
            behind the node's clock above this is a clock offset between their publishers,
            measured and applied (below half of it, no longer applied: hysteresis). Smaller
            differences are left alone: a node that cannot keep up takes a deep queue (joint
            states) later than a shallow one (commands), a lag that is no clock offset, and
            the stall this prevents needs offsets beyond the ~1 s of commands kept.
        offset_window: messages per stream over which the lag is measured.
        log_interval_s: at most one state-change log line per this many seconds (throttle).
    """

    horizon_s: float = 5.0
    n_samples: int = 64
    max_gap_s: float = 0.0
    bridge_s: float = 0.2
    rate_tolerance: float = 0.05
    clock_jump_s: float = 1.0
    command_window_s: float = 1.0
    max_commands: int = 4096
    clock_offset_tolerance_s: float = 0.5
    offset_window: int = 128
    log_interval_s: float = 2.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.horizon_s) and self.horizon_s > 0):
            raise ValueError(f"horizon_s must be > 0, got {self.horizon_s}")
        if self.n_samples < 2:
            raise ValueError(f"K (n_samples) must be >= 2 (an ensemble needs a spread), got {self.n_samples}")
        if not (math.isfinite(self.max_gap_s) and self.max_gap_s >= 0):
            raise ValueError(f"max_gap_s must be >= 0 (0 = automatic), got {self.max_gap_s}")
        if not (math.isfinite(self.bridge_s) and self.bridge_s >= 0):
            raise ValueError(f"bridge_s must be >= 0, got {self.bridge_s}")
        if not 0 < self.rate_tolerance < 0.5:
            raise ValueError(f"rate_tolerance must be in (0, 0.5), got {self.rate_tolerance}")
        if not self.clock_jump_s > 0 or not self.command_window_s > 0:
            raise ValueError(f"clock_jump_s and command_window_s must be > 0, got {self.clock_jump_s}, "
                             f"{self.command_window_s}")
        if self.max_commands < 16:
            raise ValueError(f"max_commands must be >= 16, got {self.max_commands}")
        if not (math.isfinite(self.clock_offset_tolerance_s) and self.clock_offset_tolerance_s > 0):
            raise ValueError(f"clock_offset_tolerance_s must be > 0, got {self.clock_offset_tolerance_s}")
        if self.offset_window < 8:
            raise ValueError(f"offset_window must be >= 8, got {self.offset_window}")
        if not (math.isfinite(self.log_interval_s) and self.log_interval_s >= 0):
            raise ValueError(f"log_interval_s must be >= 0, got {self.log_interval_s}")


class ClockOffset:
    """How far one stream's stamps lag the receiving node's clock (s): the 5th percentile of
    (clock at receipt - stamp) over the last `window` messages, i.e. the transport floor.
    Late deliveries only raise single values (a node busy sampling takes a burst of messages
    late: their lags spread from the stall down to the floor, and a median would read the
    stall as an offset), and a few absurd stamps move a low percentile little."""

    PERCENTILE = 5.0

    def __init__(self, window: int) -> None:
        self.lags: deque[float] = deque(maxlen=window)

    def add(self, clock_s: float | None, stamp_s: float) -> None:
        if clock_s is not None and math.isfinite(clock_s):
            self.lags.append(clock_s - stamp_s)

    def clear(self) -> None:
        self.lags.clear()

    def lag_s(self) -> float | None:
        """The measured lag, None until a quarter of the window is in."""
        if len(self.lags) < max(4, self.lags.maxlen // 4):
            return None
        return float(np.percentile(np.fromiter(self.lags, float, len(self.lags)), self.PERCENTILE))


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
        self.bridged = 0  # pauses up to bridge_s interpolated over
        self.rephased = 0  # same-rate input whose phase jumped: the grid moved onto its samples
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
        """Whether the measured input rate differs from the checkpoint's. As for max_gap_s, three
        intervals are needed first: one gap at the start (a camera's first frames) is no rate."""
        interval = self.input_interval_s()
        return (len(self.intervals) >= 3 and interval is not None
                and abs(interval - self.dt) > self.config.rate_tolerance * self.dt)

    def note(self) -> str:
        interval = self.input_interval_s()
        if interval is None:
            return "no input rate yet"
        if self.resampling():
            return (f"resampling input at {1 / interval:.1f} Hz to the checkpoint's {1 / self.dt:.1f} Hz "
                    f"(linear interpolation)")
        return f"input at the checkpoint's rate ({1 / self.dt:.1f} Hz), no resampling"

    def expected_interval_s(self) -> float:
        return max(self.dt, self.input_interval_s() or self.dt)

    def max_gap_s(self) -> float:
        """The configured limit, or 2.5 intervals of the input (or of the checkpoint if slower)
        but at least bridge_s; until three input intervals are known, the input rate is
        unknown: up to 0.5 s."""
        if self.config.max_gap_s > 0:
            return self.config.max_gap_s
        if len(self.intervals) < 3:
            return max(2.5 * self.dt, 0.5)
        return max(2.5 * self.expected_interval_s(), self.config.bridge_s)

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
                if interval > 2.5 * self.expected_interval_s():
                    self.bridged += 1  # samples lost: interpolated over below
                self.intervals.append(interval)
        self.accepted += 1
        if self._last is None:
            self._anchor, self._next_index = stamp_s, 0
        # A grid point this close to a sample is that sample, stamp included (jitter at equal
        # rates: input at the checkpoint's rate passes through unchanged).
        tolerance = 0.1 * min(self.dt, self.input_interval_s() or self.dt)
        if self._last is not None and self.times and not self.resampling():
            off = stamp_s - self._anchor - self._next_index * self.dt
            if abs(off - round(off / self.dt) * self.dt) > tolerance:
                self._rephase(stamp_s, position, received_s)  # e.g. a source that skipped a step
                return None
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

    def _rephase(self, stamp_s: float, position: np.ndarray, received_s: float) -> None:
        """Same-rate input whose phase jumped (a source that skipped part of a step): move the
        grid onto the new sample, stamp_s - k dt, interpolating the kept points onto it, so the
        newest point stays an observation (the ensemble's stamp) and the grid stays uniform."""
        times = np.array([*self.times, stamp_s])
        positions = np.stack([*self.positions, np.asarray(position, dtype=np.float64)])
        received = [*self.received, received_s]
        count = min(self.length, int(np.floor((stamp_s - times[0]) / self.dt + 1e-9)) + 1)
        grid = stamp_s - self.dt * np.arange(count - 1, -1, -1)
        after = np.clip(np.searchsorted(times, grid, side="left"), 1, len(times) - 1)
        w = ((grid - times[after - 1]) / (times[after] - times[after - 1]))[:, None]
        q = (1.0 - w) * positions[after - 1] + w * positions[after]
        q[-1] = positions[-1]
        self.times.clear()
        self.positions.clear()
        self.received.clear()
        for t, qk, k in zip(grid, q, after):
            self.times.append(float(t))
            self.positions.append(qk)
            self.received.append(received[k])
        self._anchor, self._next_index = stamp_s, 1
        self._last = (stamp_s, np.array(position, dtype=np.float64))
        self.rephased += 1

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

    def __init__(self, config: OnlineConfig, keep_s: float, tension_max_n: float = math.inf) -> None:
        self.config = config
        self.tension_max_n = float(tension_max_n)
        self.keep_s = keep_s + config.command_window_s
        self.stamps: deque[float] = deque(maxlen=config.max_commands)
        self.tensions: deque[np.ndarray] = deque(maxlen=config.max_commands)
        self.plan: Plan | None = None
        self.rejected: Counter = Counter()
        self.received = 0

    def out_of_range(self, tensions: np.ndarray) -> bool:
        """Cables only pull, and at most tension_max_n (the description's mechanics)."""
        tensions = np.asarray(tensions, dtype=np.float64)
        return bool((tensions < 0).any() or (tensions > self.tension_max_n).any())

    def add_command(self, stamp_s: float, tensions: np.ndarray) -> str | None:
        if self.out_of_range(tensions):
            self.rejected["command_out_of_range"] += 1
            return "command_out_of_range"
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
        if self.out_of_range(tensions):
            self.rejected["plan_out_of_range"] += 1
            return "plan_out_of_range"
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
    query: Query
    robot: RobotDescription

    @cached_property
    def positions(self) -> np.ndarray:
        """[K, H, n, 2] m, float32. Computed on first use: forward kinematics of a whole 64 x 300
        ensemble costs tens of ms, and the markers need only a few samples and steps of it."""
        return self.kinematics(slice(None), slice(None)).astype(np.float32)

    def kinematics(self, samples, steps) -> np.ndarray:
        """Link centres [k, h, n, 2] (m, float64) of the chosen samples at the chosen steps."""
        return forward_kinematics(self.angles[samples][:, steps].astype(np.float64), self.robot)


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
    clock: str = ""  # the measured lags of both streams and whether an offset is applied
    offset_s: float = 0.0  # applied clock offset (0 = none)
    bridged: int = 0  # short pauses in the joint states interpolated over


PREDICTING = "predicting"  #: the state text while the inputs allow sampling


class StateLog:
    """State changes as log lines, once each, at most one line per `interval_s`.

    A change that comes within the interval is held back and goes out with the first update
    after it, so the current state is always logged in the end and a flapping state cannot
    flood the log. A state is its text with the numbers taken out, so a changing count
    ("filling 3/30") or age is one state. Updates only sample the state, so ensembles made
    since the last line while the log says "not predicting" (a loaded host whose inputs stall
    again before the next update) get their own "predicting" line: the log never hides that
    the predictor resumed."""

    def __init__(self, interval_s: float) -> None:
        self.interval_s = interval_s
        self.logged: tuple[str, bool] | None = None  # (state key, offset applied) last logged
        self.last_time = -math.inf
        self.resets = 0
        self.predictions = 0

    @staticmethod
    def key(state: str) -> str:
        return re.sub(r"[-+]?\d[\d.]*", "#", state)

    def update(self, now_s: float, state: str, resets: int, last_reset: str, offset: bool, clock: str,
               predictions: int = 0) -> list[str]:
        """Lines for what changed since the last line: new resets, the state, the clock offset;
        `predictions` counts the ensembles made so far."""
        current, new_resets = (self.key(state), offset), resets - self.resets
        # Ensembles while neither the last line nor the state line to come says "predicting".
        said = PREDICTING in (self.logged[0] if self.logged else "", current[0])
        unlogged = 0 if said else predictions - self.predictions
        if (current == self.logged and not new_resets and not unlogged) or now_s - self.last_time < self.interval_s:
            return []  # nothing new, or held back until the interval has passed
        lines = []
        if new_resets:
            lines.append(f"history reset ({new_resets} since the last line; the last: {last_reset})")
            self.resets = resets
        if unlogged:
            lines.append(f"state: {PREDICTING} ({unlogged} ensemble(s) since the last line)")
            self.logged = (PREDICTING, self.logged[1] if self.logged else False)
        self.predictions = predictions
        if current != self.logged:
            before = self.logged or ("", False)
            parts = [state] if current[0] != before[0] else []
            if offset != before[1]:
                parts.append(f"clock: {clock}")
            lines.append("state: " + "; ".join(parts))
            self.logged = current
        self.last_time = now_s
        return lines


class OnlinePredictor:
    """Forecaster + history + commands; thread-safe intake, sampling outside the lock.

    Args:
        forecaster: a Forecaster (spirob_predictor.forecaster); its dt, history_length and robot rule.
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
            from ..config import SOLVERS
            if self.sampling["solver"] not in SOLVERS:
                raise ValueError(f"solver must be one of {SOLVERS}, got {self.sampling['solver']!r}")
        self.lock = threading.Lock()
        self.history = ResampledHistory(self.dt, forecaster.history_length, len(self.joint_names), config)
        mechanics = getattr(getattr(forecaster, "physics", None), "mechanics", None) or NominalMechanics.load()
        self.tension_max_n = float(mechanics.tension_max_n)
        self.commands = CommandTrack(config, keep_s=(forecaster.history_length + 2) * self.dt,
                                     tension_max_n=self.tension_max_n)
        self.rejected_inputs: Counter = Counter()
        self.joint_lag = ClockOffset(config.offset_window)
        self.command_lag = ClockOffset(config.offset_window)
        self.offset_s = 0.0  # applied: command time = joint-state time + offset_s
        self.offset_applied = False
        self.log = StateLog(config.log_interval_s)
        self.predictions = 0  # ensembles made (predict() calls that returned)

    # ------------------------------------------------------------------ intake
    def reject(self, reason: str) -> None:
        """Count one rejected input under `reason`, one of REASONS (the documented list)."""
        if reason not in REASONS:
            raise ValueError(f"undocumented rejection reason {reason!r}; add it to REASONS and the README")
        with self.lock:
            self.rejected_inputs[reason] += 1

    def add_joint_state(self, stamp_s: float, position: np.ndarray, received_s: float,
                        clock_s: float | None = None) -> str | None:
        """One joint state; `received_s` (monotonic) times latency, `clock_s` (the node's clock
        at receipt, None = not measured) the stream's lag for the clock-offset estimate."""
        position = np.asarray(position, dtype=np.float64)
        if position.shape != (len(self.joint_names),) or not np.isfinite(position).all() or not math.isfinite(stamp_s):
            reason = "wrong_count" if position.shape != (len(self.joint_names),) else "non_finite"
            self.reject(reason)
            return reason
        with self.lock:
            resets = sum(self.history.resets.values())
            reason = self.history.add(stamp_s, position, received_s)
            if sum(self.history.resets.values()) != resets:
                self.joint_lag.clear()  # a restarted source may run on another clock
            if reason is None:
                self.joint_lag.add(clock_s, stamp_s)
                self._update_offset()
            return reason

    def add_command(self, stamp_s: float, tensions: np.ndarray, clock_s: float | None = None) -> str | None:
        with self.lock:
            reason = self.commands.add_command(stamp_s, tensions)
            if reason is None:
                self.command_lag.add(clock_s, stamp_s)
            return reason

    def add_plan(self, stamp_s: float, times: np.ndarray, tensions: np.ndarray) -> str | None:
        with self.lock:
            return self.commands.add_plan(stamp_s, times, tensions)

    def _update_offset(self) -> None:
        """Measured offset between the streams' clocks, applied beyond the tolerance (hysteresis)."""
        joint, command = self.joint_lag.lag_s(), self.command_lag.lag_s()
        if joint is None or command is None:
            return
        offset = joint - command  # a command stamped c applies at joint-state time c - offset
        tolerance = self.config.clock_offset_tolerance_s
        if abs(offset) > tolerance or (self.offset_applied and abs(offset) > tolerance / 2):
            self.offset_s, self.offset_applied = offset, True
        else:
            self.offset_s, self.offset_applied = 0.0, False

    # ------------------------------------------------------------------ sampling
    def query(self) -> Query | None:
        """The conditioning on the newest L grid points, or None when not ready (see status())."""
        with self.lock:
            h = self.history
            if not h.ready:
                return None
            grid = np.fromiter(h.times, float, h.length) + self.offset_s  # in the commands' time base
            u_hist = self.commands.at(grid - self.dt)  # u_{t-L..t-1}
            if u_hist is None:
                return None
            future, from_plan = self.commands.future(grid[-1] + np.arange(self.horizon_steps) * self.dt)
            grid -= self.offset_s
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
        with self.lock:
            self.predictions += 1
        return Prediction(query.stamp_s, self.times.copy(), angles, query, self.robot)

    def status(self, now_s: float | None = None) -> OnlineStatus:
        """What diagnostics show; with `now_s` (the monotonic clock of received_s), a stream of
        joint states that stopped is named as such."""
        with self.lock:
            h, c = self.history, self.commands
            rejected = dict(self.rejected_inputs + h.rejected + c.rejected)
            age = None if not c.stamps or h.newest_stamp is None else h.newest_stamp - c.stamps[-1]
            if c.plan is None:
                plan = "none: holding the last command over the horizon"
            else:
                plan = f"stamp {c.plan.stamp_s:.3f} s, reaches {c.plan.end_s:.3f} s"
            waiting = ""
            silent_s = None if now_s is None or not h.received else now_s - h.received[-1]
            if silent_s is not None and silent_s > h.max_gap_s():
                waiting = f"no joint states for {silent_s:.1f} s"
            elif not h.ready:
                waiting = h.state()
            elif not c.stamps:
                waiting = "no tendon_command received"
            elif c.at(np.array([h.times[0] + self.offset_s - self.dt])) is None:
                first = c.stamps[0] - self.offset_s
                waiting = (f"no tendon_command in force at the start of the history (the oldest kept, "
                           f"{first:.3f} s in joint-state time, is {first - h.times[0] + self.dt:.3f} s after it)")
            joint, command = self.joint_lag.lag_s(), self.command_lag.lag_s()
            if joint is None or command is None:
                clock = "not measured yet"
            else:
                clock = (f"joint_states lag the clock by {joint:.3f} s, tendon_command by {command:.3f} s: "
                         + (f"offset {self.offset_s:+.3f} s applied to align them" if self.offset_applied
                            else "aligned as stamped"))
            return OnlineStatus(h.state(), h.note(), rejected, dict(h.resets), h.last_reset, h.accepted,
                                c.received, age, plan, waiting, len(h.times), len(c.stamps), clock,
                                self.offset_s if self.offset_applied else 0.0, h.bridged)

    def events(self, now_s: float) -> list[str]:
        """The state changes since the last call, as log lines (throttled; see StateLog);
        `now_s` on the monotonic clock of received_s."""
        status = self.status(now_s)
        state = f"not predicting: {status.waiting_for}" if status.waiting_for else PREDICTING
        with self.lock:
            predictions = self.predictions
        return self.log.update(now_s, state, sum(status.resets.values()), status.last_reset,
                               status.offset_s != 0.0, status.clock, predictions)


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
    k = prediction.angles.shape[0]
    specs = []
    samples = np.linspace(0, k - 1, min(n_paths, k)).round().astype(int)
    tips = prediction.kinematics(samples, slice(None))[:, :, -1]
    for i, path in enumerate(tips):
        specs.append(MarkerSpec("tip_paths", i, "line_strip", (0.2, 0.5, 1.0, 0.35), points=path))
    steps = sorted({int(np.argmin(np.abs(prediction.times - min(t, prediction.times[-1])))) for t in at_s})
    bodies = prediction.kinematics(slice(None), steps)  # [K, len(steps), n, 2]
    for i in range(len(steps)):
        colour = _time_colour(i / max(len(steps) - 1, 1), 0.9)
        specs.append(MarkerSpec("mean_body", i, "line_strip", colour, points=bodies[:, i].mean(0), width=0.003))
        tip = bodies[:, i, -1]
        cov = np.cov(tip, rowvar=False) + np.eye(2) * 1e-8
        eigenvalues, eigenvectors = np.linalg.eigh(cov)
        axes = 2.0 * np.sqrt(CHI2_90 * np.maximum(eigenvalues, 0.0))
        yaw = float(np.arctan2(eigenvectors[1, 0], eigenvectors[0, 0]))
        specs.append(MarkerSpec("tip_spread", i, "ellipse", colour[:3] + (0.3,), center=tip.mean(0),
                                axes=(float(axes[0]), float(axes[1])), yaw=yaw))
    return specs
