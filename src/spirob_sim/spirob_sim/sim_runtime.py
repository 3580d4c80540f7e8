"""ROS-free policies of the sim node: what tension to apply when commands stop, and how many
simulator steps are due so that simulated time follows the wall clock.

- ``CommandHold``: the last accepted command applies for ``timeout_s`` after it arrived (a
  zero-order hold between messages); past that it is stale and ramps linearly to the
  pretension over ``decay_time_s``, then stays there. Before the first command the initial
  (settle) tensions play the part of the last command. Ages are in simulated time, measured
  from when a command arrived, so the policy does not depend on the sender's clock.
- ``StepPacer``: with a real-time factor r > 0 the simulated time is r times the wall time
  since the start. A late tick catches up: it runs every step due, up to
  ``max_steps_per_tick`` (the sim node's ``max_catch_up_s`` of simulated time, 0.5 s), so a
  stalled process loses nothing. A longer backlog is skipped (the simulation cannot spiral),
  counted in ``dropped``, and ``stamp()`` adds the skipped time to the stamps, so that they
  keep following the wall clock like every other publisher's, instead of falling further
  behind with each stall (the stall this prevents: sim stamps 1.2-1.5 s behind the wall clock,
  commands on it). The skip shows as a jump in the stamps (a gap the predictor resets on) and
  in the diagnostics. The node asks for its steps one at a time (``run_tick``), so the skip is
  decided against the wall clock of each step: where every step takes longer than its interval
  (a starved process) the steps of one long tick would otherwise be stamped ever further behind
  the wall by the time they are published (0.9-4.3 s seen under load). Where the simulated
  time is itself the time base (``/clock``, ``stamps_follow_wall`` False), stamps are the time
  reached and diagnostics say how far it is behind. With r = 0 every tick runs ``max_steps_per_tick`` steps (as fast as possible).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

# Command states, as diagnostics report them.
WAITING = "waiting"  # no command yet: the initial tensions apply
COMMANDED = "commanded"  # the last command is at most timeout_s old: it applies
DECAYING = "decaying"  # stale: ramping from the last command to the pretension
PRETENSION = "pretension"  # stale for longer than the decay: the pretension applies


@dataclass(frozen=True)
class CommandHoldConfig:
    """Args:
        pretension_n: tension a stale command decays to (NominalMechanics.pretension_n).
        timeout_s: a command older than this is stale (s, > 0).
        decay_time_s: duration of the linear ramp from a stale command to the pretension (s, >= 0).
    """

    pretension_n: float
    timeout_s: float = 0.5
    decay_time_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.pretension_n) and self.pretension_n >= 0):
            raise ValueError(f"pretension_n must be finite and >= 0, got {self.pretension_n}")
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise ValueError(f"command_timeout_s must be finite and > 0, got {self.timeout_s}")
        if not (math.isfinite(self.decay_time_s) and self.decay_time_s >= 0):
            raise ValueError(f"decay_time_s must be finite and >= 0, got {self.decay_time_s}")


@dataclass(frozen=True)
class HoldOutput:
    """The tensions to apply at one instant and why."""

    tensions_n: np.ndarray  # (2,)
    state: str  # WAITING, COMMANDED, DECAYING or PRETENSION
    age_s: float  # time since the last command arrived (since the start while WAITING)

    @property
    def stale(self) -> bool:
        """True once the last command (or the initial tensions) is older than the timeout."""
        return self.state in (DECAYING, PRETENSION)


class CommandHold:
    """Hold the last command, then decay to the pretension (see the module docstring)."""

    def __init__(self, config: CommandHoldConfig, initial_tensions_n, t_s: float = 0.0) -> None:
        self.config = config
        self._last = _two_finite(initial_tensions_n, "initial tensions")
        self._last_t = float(t_s)
        self.received = 0

    def receive(self, t_s: float, tensions_n) -> None:
        """A validated command arrived at (simulated) time ``t_s``."""
        self._last = _two_finite(tensions_n, "command tensions")
        self._last_t = float(t_s)
        self.received += 1

    def at(self, t_s: float) -> HoldOutput:
        """What applies at time ``t_s`` (>= the last arrival)."""
        cfg = self.config
        age = max(float(t_s) - self._last_t, 0.0)
        if age <= cfg.timeout_s:
            return HoldOutput(self._last.copy(), COMMANDED if self.received else WAITING, age)
        into_decay = age - cfg.timeout_s
        if cfg.decay_time_s == 0 or into_decay >= cfg.decay_time_s:
            return HoldOutput(np.full(2, cfg.pretension_n), PRETENSION, age)
        fraction = into_decay / cfg.decay_time_s
        tensions = self._last + (cfg.pretension_n - self._last) * fraction
        return HoldOutput(tensions, DECAYING, age)


def _two_finite(values, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be 2 finite values, got {np.asarray(values).tolist()}")
    return arr.copy()


class StepPacer:
    """Simulator steps due per tick (see the module docstring).

    Args:
        dt_s: simulated time per step.
        real_time_factor: simulated seconds per wall second; 0 = as fast as possible.
        max_steps_per_tick: most steps one tick runs (catch-up limit, and the batch at r = 0).
        stamps_follow_wall: `stamp()` adds the skipped simulated time (False: /clock is the time base).
        created_wall_s: wall (monotonic) time at which the caller took its stamp origin; the
            wait from then to the first tick (node start-up, seconds under load) is added to
            the stamps like skipped time, else every stamp would lag the wall clock by it.
    """

    def __init__(self, dt_s: float, real_time_factor: float, max_steps_per_tick: int = 30,
                 stamps_follow_wall: bool = True, created_wall_s: float | None = None) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise ValueError(f"dt_s must be finite and > 0, got {dt_s}")
        if not (math.isfinite(real_time_factor) and real_time_factor >= 0):
            raise ValueError(f"real_time_factor must be finite and >= 0 (0 = as fast as possible), "
                             f"got {real_time_factor}")
        if int(max_steps_per_tick) != max_steps_per_tick or max_steps_per_tick < 1:
            raise ValueError(f"max_steps_per_tick must be a positive integer, got {max_steps_per_tick}")
        self.dt_s = float(dt_s)
        self.real_time_factor = float(real_time_factor)
        self.max_steps_per_tick = int(max_steps_per_tick)
        self.stamps_follow_wall = bool(stamps_follow_wall)
        self.steps = 0  # steps handed out
        self.dropped = 0  # steps skipped because ticks came too late
        self._origin_wall_s: float | None = None
        self._origin_steps = 0
        self._reported_dropped = 0
        self._created_wall_s = created_wall_s
        self.startup_s = 0.0  # simulated time between the stamp origin and the first tick

    @property
    def tick_period_s(self) -> float:
        """Timer period that asks once per step (1 ms when as fast as possible)."""
        return 1e-3 if self.real_time_factor == 0 else max(self.dt_s / self.real_time_factor, 1e-3)

    @property
    def skipped_s(self) -> float:
        """Simulated time skipped so far (dropped steps)."""
        return self.dropped * self.dt_s

    def stamp(self, start_s: float, t_s: float) -> float:
        """The stamp of simulated time t_s: start + t_s, plus the start-up wait and the skipped
        time when stamps follow the wall clock (so they never lag it)."""
        return start_s + t_s + (self.startup_s + self.skipped_s if self.stamps_follow_wall else 0.0)

    def retimed(self, real_time_factor: float) -> "StepPacer":
        """A pacer for another real-time factor that carries on from this one (counts, stamps)."""
        pacer = StepPacer(self.dt_s, real_time_factor, self.max_steps_per_tick, self.stamps_follow_wall)
        pacer.steps, pacer.dropped, pacer.startup_s = self.steps, self.dropped, self.startup_s
        return pacer

    def report(self) -> str:
        """What was skipped since the last report ('' if nothing), for diagnostics."""
        new, self._reported_dropped = self.dropped - self._reported_dropped, self.dropped
        if not new:
            return ""
        after = ("stamps jumped by it to keep following the wall clock" if self.stamps_follow_wall
                 else "/clock and stamps are the time reached, behind real time")
        return f"behind real time: {new * self.dt_s:.3f} s of simulation skipped since the last report ({after})"

    def run_tick(self, clock: Callable[[], float], step: Callable[[], None]) -> int:
        """One tick: ``step()`` while a step is due at ``clock()`` (each asked for alone, so a
        slow step makes the next one skip rather than lag), at most ``max_steps_per_tick``;
        returns the steps run."""
        for ran in range(self.max_steps_per_tick):
            if not self.due(clock(), limit=1):
                return ran
            step()
        return self.max_steps_per_tick

    def due(self, wall_s: float, limit: int | None = None) -> int:
        """Steps to run now, at most ``limit`` (default the catch-up limit), counted as run; a
        backlog beyond the catch-up limit is skipped first. The first call starts the clock and
        runs none."""
        limit = self.max_steps_per_tick if limit is None else min(int(limit), self.max_steps_per_tick)
        if self.real_time_factor == 0:
            self.steps += limit
            return limit
        if self._origin_wall_s is None:  # (also a pacer that took over another's counts)
            self._origin_wall_s, self._origin_steps, self._reported_dropped = float(wall_s), self.steps, self.dropped
            if self._created_wall_s is not None:
                self.startup_s = max(float(wall_s) - self._created_wall_s, 0.0) * self.real_time_factor
            return 0
        elapsed = (wall_s - self._origin_wall_s) * self.real_time_factor / self.dt_s + 1e-9  # in steps
        target = self._origin_steps + math.floor(elapsed)
        n = max(target - self.steps, 0)
        if n > self.max_steps_per_tick:
            self.dropped += n - self.max_steps_per_tick
            n = self.max_steps_per_tick
            # Re-anchor: from now on simulated time follows the wall clock from the last whole step
            # (keeping the fraction: re-anchored at every step, dropping it would lose time).
            self._origin_wall_s = float(wall_s) - (elapsed - math.floor(elapsed)) * self.dt_s / self.real_time_factor
            self._origin_steps = self.steps + n
        n = min(n, limit)
        self.steps += n
        return n


CURL_SETTLE_S = 3.0  # as the actuation_disturbance scenario's curled start


def _describe(default, description: str):
    """A config field whose description becomes the ROS parameter's description."""
    return field(default=default, metadata={"description": description})


@dataclass(frozen=True)
class SimNodeConfig:
    """The sim node's parameters (config/sim_node.yaml); each field is one ROS parameter.

    Args: see each field's description (``fields(SimNodeConfig)[i].metadata``).
    """

    scenario: str = _describe("nominal", "scenario name (nominal, friction_variation, actuation_disturbance) "
                                         "or a scenario YAML path")
    seed: int = _describe(0, "draws the scenario's hidden parameters and disturbances")
    initial_q: tuple = _describe((), "start configuration before settling (23 rad); [] = the scenario's q0")
    initial_tensions: tuple = _describe((), "tensions (2 N) to settle under before t = 0 and to hold until the "
                                            "first command; [] = the pretension")
    settle_s: float = _describe(-1.0, "settle time before t = 0 (s); < 0 = the scenario's, or at least "
                                      "3 s when initial_tensions are given (time to settle into the curl)")
    real_time_factor: float = _describe(1.0, "simulated seconds per wall second; 0 = as fast as possible")
    publish_clock: bool = _describe(False, "publish the simulated time on /clock (for use_sim_time nodes)")
    publish_camera: bool = _describe(False, "render and publish camera/image_raw (rgb8, top-down)")
    camera_rate_hz: float = _describe(20.0, "camera rate (Hz): one frame every round(60 / rate) steps")
    max_catch_up_s: float = _describe(0.5, "a late tick runs the steps due up to this much simulated time (s); "
                                           "a longer backlog is skipped, and without publish_clock the stamps "
                                           "jump by the skipped time so they keep following the wall clock")
    command_timeout_s: float = _describe(0.5, "a command older than this (simulated s) is stale")
    decay_time_s: float = _describe(1.0, "a stale command ramps linearly to the pretension over this time (s)")
    start_time_s: float = _describe(-1.0, "stamp of simulated t = 0 (s since the epoch); < 0 = system time at "
                                          "start. Every stamp (and /clock) is start_time_s + simulated t")
    frame_id: str = _describe("spirob_base", "frame of the published markers and images")
    diagnostics_period_s: float = _describe(1.0, "diagnostics period (wall s)")

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial_q", tuple(float(v) for v in (self.initial_q or ())))
        object.__setattr__(self, "initial_tensions", tuple(float(v) for v in (self.initial_tensions or ())))
        if len(self.initial_tensions) not in (0, 2):
            raise ValueError(f"initial_tensions must be [] or 2 values (N), got {list(self.initial_tensions)}")
        positive = {"camera_rate_hz": self.camera_rate_hz, "diagnostics_period_s": self.diagnostics_period_s,
                    "max_catch_up_s": self.max_catch_up_s}
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.real_time_factor) and self.real_time_factor >= 0):
            raise ValueError(f"real_time_factor must be finite and >= 0 (0 = as fast as possible), "
                             f"got {self.real_time_factor}")
        if not (math.isfinite(self.settle_s) and math.isfinite(self.start_time_s)):
            raise ValueError(f"settle_s ({self.settle_s}) and start_time_s ({self.start_time_s}) must be finite")

    def settle_time_s(self, scenario_settle_s: float) -> float:
        """The settle time to use: settle_s if >= 0, else the scenario's (at least CURL_SETTLE_S
        under initial_tensions, which would otherwise start the robot half-way into its curl)."""
        if self.settle_s >= 0:
            return float(self.settle_s)
        return max(scenario_settle_s, CURL_SETTLE_S) if self.initial_tensions else float(scenario_settle_s)

    def pacer(self, dt_s: float, created_wall_s: float | None = None) -> StepPacer:
        """The node's pacer: catch-up limit max_catch_up_s; stamps follow the wall clock when
        they start at the system time (start_time_s < 0) and no /clock is published (with
        /clock, the simulated time is the time base)."""
        follow = not self.publish_clock and self.start_time_s < 0
        return StepPacer(dt_s, self.real_time_factor, max(1, int(round(self.max_catch_up_s / dt_s))),
                         stamps_follow_wall=follow, created_wall_s=created_wall_s if follow else None)

    def camera_every(self, sample_rate_hz: float) -> int:
        """Render every n-th step so that frames come at about camera_rate_hz."""
        if self.camera_rate_hz > sample_rate_hz:
            raise ValueError(f"camera_rate_hz ({self.camera_rate_hz}) cannot exceed the simulator's rate "
                             f"({sample_rate_hz} Hz)")
        return max(1, round(sample_rate_hz / self.camera_rate_hz))


__all__ = ["SimNodeConfig", "CommandHoldConfig", "CommandHold", "HoldOutput", "StepPacer",
           "WAITING", "COMMANDED", "DECAYING", "PRETENSION"]
