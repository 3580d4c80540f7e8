"""The J60 tendon driver core, ROS-free: tensions in, CAN exchanges, feedback and health out.

Life cycle (the lifecycle node maps its transitions onto these calls):
  open()        bus up, every motor must answer GET_STATUS_WORD           -> CONFIGURED
  activate()    SET_CAN_TIMEOUT, ERROR_RESET, status clean, ENABLE        -> ACTIVE
  start_loop()  a thread runs step() at loop_rate_hz; set_command() feeds it
  deactivate()  ramp to pretension, DISABLE, loop ends                    -> CONFIGURED
  close()       bus down                                                  -> CLOSED
A motor that misses more than missed_reply_limit consecutive replies, or reports a fault bit,
puts the driver in FAULT: both motors are disabled and the loop ends (activate() again to
recover). Tensions are one-sided: every tension that goes out lies in [pretension, limit].
"""
from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Callable, Sequence

import can

from . import protocol as p
from .bus import J60Bus, Request, open_bus
from .config import J60DriverConfig, TensionLimits
from .protocol import Command, Feedback, StatusFlag, StatusWord

OK, WARN, ERROR = 0, 1, 2  # diagnostic levels (diagnostic_msgs/DiagnosticStatus)


class J60DriverError(RuntimeError):
    """A motor did not answer, refused, or reported a fault during a transition."""


class DriverState(str, Enum):
    CLOSED = "closed"
    CONFIGURED = "configured"
    ACTIVE = "active"
    FAULT = "fault"


class Source(str, Enum):
    """Where a cycle's tensions came from."""

    COMMAND = "command"  # the latest tendon_command, within limits
    HOLD = "hold"  # no command yet: pretension
    STALE = "stale"  # command older than command_timeout_s: ramping to pretension
    RAMP_DOWN = "ramp_down"  # deactivating: ramping to pretension
    DISABLED = "disabled"  # fault or deactivation finished: motors disabled, no tension


@dataclass(frozen=True)
class CycleReport:
    """One loop cycle: what went on the bus (stamped when it went) and what came back."""

    stamp_s: float
    applied_n: tuple[float, float]
    source: Source
    feedback: tuple[Feedback | None, Feedback | None]
    tension_n: tuple[float, float]  # measured (motor torque estimate / radius), NaN if missed
    new_command: bool
    publish: bool


@dataclass(frozen=True)
class DiagnosticReport:
    name: str
    level: int
    message: str
    values: dict[str, str]


@dataclass
class MotorHealth:
    motor_id: int
    tendon: str
    feedback: Feedback | None = None
    status: StatusWord | None = None
    consecutive_missed: int = 0
    missed_total: int = 0
    cleared_at_activation: str = ""


@dataclass
class _Command:
    tensions: tuple[float, float]
    stamp_s: float
    received_s: float  # monotonic
    applied: bool = False


@dataclass
class LoopStats:
    cycles: int = 0
    overruns: int = 0
    cycle_starts: collections.deque = field(default_factory=lambda: collections.deque(maxlen=500))
    exchange_s: collections.deque = field(default_factory=lambda: collections.deque(maxlen=500))

    @property
    def rate_hz(self) -> float:
        t = self.cycle_starts
        return (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 0.0


class J60Driver:
    """Drives the two tendon motors. `clock` stamps what goes on the bus (the node passes its
    ROS clock); `bus_factory(interface, channel, bitrate)` opens the python-can bus."""

    def __init__(self, config: J60DriverConfig, clock: Callable[[], float] = time.time,
                 bus_factory: Callable[[str, str, int], can.BusABC] = open_bus) -> None:
        self.config = config
        self.limits = TensionLimits.from_config(config)
        self.clock = clock
        self._bus_factory = bus_factory
        self.bus: J60Bus | None = None
        self.state = DriverState.CLOSED
        self.motors = [MotorHealth(m, name) for m, name in zip(config.motor_ids, config.tendon_names)]
        self.applied_n = (config.pretension_n, config.pretension_n)  # as on the wire
        self._setpoint_n = self.applied_n  # before torque quantization (ramps run on this)
        self.fault_reason = ""
        self.stats = LoopStats()
        self.commands_received = self.commands_rejected = self.commands_limited = 0
        self.last_reject_reason = ""
        self.callback_errors, self.last_callback_error = 0, ""
        self._command: _Command | None = None
        self._lock = threading.Lock()
        self._ramp_down = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_cycle_s: float | None = None
        self._last_publish_s = -math.inf
        self._last_source: Source | None = None
        self._next_status_s = 0.0
        self._status_turn = 0

    # ------------------------------------------------------------------ transitions
    def open(self) -> None:
        """Open the bus and check that every motor answers (its status word is recorded)."""
        if self.state is not DriverState.CLOSED:
            raise J60DriverError(f"open() needs state closed, driver is {self.state.value}")
        c = self.config
        try:
            self.bus = J60Bus(self._bus_factory(c.interface, c.channel, c.bitrate), clock=self.clock)
        except (can.CanError, OSError, ValueError, ImportError) as exc:
            raise J60DriverError(f"cannot open CAN bus {c.interface}:{c.channel}: {exc}") from exc
        try:
            for motor in self.motors:
                motor.status = self._status(motor)
        except J60DriverError:
            self.close()
            raise
        self.state = DriverState.CONFIGURED

    def activate(self) -> None:
        """Arm each motor's CAN watchdog, clear latched errors, check the status is clean and
        enable. On any refusal both motors are disabled and J60DriverError says which."""
        if self.state not in (DriverState.CONFIGURED, DriverState.FAULT):
            raise J60DriverError(f"activate() needs state configured or fault, driver is {self.state.value}")
        try:
            for motor in self.motors:
                before = self._status(motor)
                motor.cleared_at_activation = before.describe() if before.fault else ""
                self._ask(motor, Command.SET_CAN_TIMEOUT, p.encode_setting(Command.SET_CAN_TIMEOUT, self.config.can_timeout_ms))
                self._ack(motor, Command.ERROR_RESET)
                motor.status = self._status(motor)
                if motor.status.fault:
                    raise J60DriverError(f"motor {motor.motor_id} ({motor.tendon}) still reports "
                                         f"{motor.status.describe()} after ERROR_RESET")
            for motor in self.motors:
                self._ack(motor, Command.ENABLE_MOTOR)
        except J60DriverError:
            self.disable()
            raise
        for motor in self.motors:
            motor.consecutive_missed = 0
        with self._lock:
            self._command = None
        self.applied_n = self._setpoint_n = (self.config.pretension_n,) * 2
        self.fault_reason = ""
        self._ramp_down.clear()
        self._last_cycle_s = None
        self._last_source = None
        self._next_status_s = time.monotonic() + 1.0 / self.config.status_poll_hz
        self.state = DriverState.ACTIVE

    def deactivate(self) -> None:
        """Ramp both tensions to pretension, then disable; the loop (if running) ends."""
        if self.state is DriverState.ACTIVE:
            self._ramp_down.set()
            if self._thread is not None:
                ramp_s = (self.limits.limit_n - self.limits.pretension_n) / self.config.ramp_rate_n_per_s
                self._thread.join(timeout=ramp_s + 1.0)
            else:
                while self.state is DriverState.ACTIVE and not self._ramp_finished():
                    self.step()
                    time.sleep(1.0 / self.config.loop_rate_hz)
        self.stop_loop()
        if self.state in (DriverState.ACTIVE, DriverState.FAULT):
            self.disable()
            if self.state is DriverState.ACTIVE:
                self.state = DriverState.CONFIGURED

    def close(self) -> None:
        """Stop everything (disabling the motors if they were active) and release the bus."""
        if self.state is DriverState.ACTIVE:
            self.deactivate()
        self.stop_loop()
        if self.bus is not None:
            self.bus.shutdown()
            self.bus = None
        self.state = DriverState.CLOSED

    def disable(self) -> None:
        """DISABLE both motors, best effort (a motor that does not answer is counted)."""
        if self.bus is None:
            return
        replies = self.bus.exchange([Request(Command.DISABLE_MOTOR, m.motor_id) for m in self.motors],
                                    5 * self.config.reply_timeout_s)[1]
        for motor, reply in zip(self.motors, replies):
            self._count_reply(motor, reply is not None)

    # ------------------------------------------------------------------ commands
    def set_command(self, tensions: Sequence[float], stamp_s: float) -> None:
        """Take a tendon command (N, tendon_1 and tendon_2). Raises ValueError (and counts it)
        for wrong length, NaN/inf, or a stamp older than the previous command's."""
        with self._lock:
            self.commands_received += 1
            try:
                values = tuple(float(t) for t in tensions)
                if len(values) != 2:
                    raise ValueError(f"need 2 tensions, got {len(values)}")
                if not all(math.isfinite(v) for v in values + (float(stamp_s),)):
                    raise ValueError(f"non-finite tension or stamp: {values}, stamp {stamp_s}")
                if self._command is not None and stamp_s < self._command.stamp_s:
                    raise ValueError(f"out-of-order stamp {stamp_s:.6f} < previous {self._command.stamp_s:.6f}")
            except ValueError as exc:
                self.commands_rejected += 1
                self.last_reject_reason = str(exc)
                raise
            self._command = _Command(values, float(stamp_s), time.monotonic())

    def reject_command(self, reason: str) -> None:
        """Count a command that could not even be decoded (the node's codec said why)."""
        with self._lock:
            self.commands_received += 1
            self.commands_rejected += 1
            self.last_reject_reason = reason

    def _targets(self, now: float, dt: float) -> tuple[tuple[float, float], Source, bool]:
        """Tensions for this cycle before limits; ramps move at most ramp_rate * dt."""
        with self._lock:
            cmd = self._command
            new = cmd is not None and not cmd.applied
            if new:
                cmd.applied = True
        if self._ramp_down.is_set():
            source = Source.RAMP_DOWN
        elif cmd is None:
            return (self.config.pretension_n,) * 2, Source.HOLD, False
        elif now - cmd.received_s > self.config.command_timeout_s:
            source = Source.STALE
        else:
            limited = [self.limits.clamp(t) for t in cmd.tensions]
            if new and any(flag for _, flag in limited):
                self.commands_limited += 1
            return (limited[0][0], limited[1][0]), Source.COMMAND, new
        step = self.config.ramp_rate_n_per_s * dt
        pre = self.config.pretension_n
        return tuple(max(pre, a - step) for a in self._setpoint_n), source, False

    def _ramp_finished(self) -> bool:
        return all(a <= self.config.pretension_n for a in self._setpoint_n)

    # ------------------------------------------------------------------ the cycle
    def step(self) -> CycleReport:
        """One cycle: control request to both motors, replies, maybe a status poll, faults."""
        if self.state is not DriverState.ACTIVE or self.bus is None:
            raise J60DriverError(f"step() needs state active, driver is {self.state.value}")
        now = time.monotonic()
        dt = 0.0 if self._last_cycle_s is None else now - self._last_cycle_s
        self._last_cycle_s = now
        self.stats.cycle_starts.append(now)
        self.stats.cycles += 1
        targets, source, new = self._targets(now, dt)
        self._setpoint_n = tuple(self.limits.clamp(t)[0] for t in targets)
        wire = [self.limits.on_wire(t, d) for t, d in zip(self._setpoint_n, self.config.directions)]
        limited = tuple(tension for _, tension in wire)
        requests = [Request(Command.CONTROL_MOTOR, m.motor_id, p.encode_torque_control(torque))
                    for m, (torque, _) in zip(self.motors, wire)]
        stamp, replies = self.bus.exchange(requests, self.config.reply_timeout_s)
        self.stats.exchange_s.append(time.monotonic() - now)
        self.applied_n = limited
        feedback: list[Feedback | None] = []
        for motor, reply in zip(self.motors, replies):
            fb = p.decode_feedback(reply) if reply is not None else None
            if fb is not None:
                motor.feedback = fb
            feedback.append(fb)
            self._count_reply(motor, fb is not None)
        if now >= self._next_status_s:
            self._poll_status()
        self._check_faults()
        tension = tuple(self.limits.tension(fb.torque, d) if fb else math.nan
                        for fb, d in zip(feedback, self.config.directions))
        if self.state is DriverState.FAULT:
            source, limited = Source.DISABLED, (0.0, 0.0)
        publish = (new or source is not self._last_source
                   or now - self._last_publish_s >= 1.0 / self.config.publish_rate_hz)
        if publish:
            self._last_publish_s = now
        self._last_source = source
        return CycleReport(stamp, limited, source, tuple(feedback), tension, new, publish)

    def _poll_status(self) -> None:
        motor = self.motors[self._status_turn % len(self.motors)]
        self._status_turn += 1
        self._next_status_s = time.monotonic() + 1.0 / (self.config.status_poll_hz * len(self.motors))
        reply = self.bus.ask(Request(Command.GET_STATUS_WORD, motor.motor_id), self.config.reply_timeout_s)
        self._count_reply(motor, reply is not None)
        if reply is not None:
            motor.status = p.decode_status_word(reply, self.config.status_layout)

    def _check_faults(self) -> None:
        for motor in self.motors:
            if motor.consecutive_missed > self.config.missed_reply_limit:
                self._fault(f"motor {motor.motor_id} ({motor.tendon}) missed {motor.consecutive_missed} "
                            f"consecutive replies (limit {self.config.missed_reply_limit})")
                return
            if motor.status is not None and motor.status.fault:
                self._fault(f"motor {motor.motor_id} ({motor.tendon}) reports {motor.status.describe()}")
                return

    def _fault(self, reason: str) -> None:
        self.fault_reason = reason
        self.state = DriverState.FAULT
        self.disable()
        self.applied_n = (0.0, 0.0)

    def _count_reply(self, motor: MotorHealth, answered: bool) -> None:
        if answered:
            motor.consecutive_missed = 0
        else:
            motor.consecutive_missed += 1
            motor.missed_total += 1

    # ------------------------------------------------------------------ loop thread
    def start_loop(self, on_cycle: Callable[[CycleReport], None] | None = None) -> None:
        """Run step() at loop_rate_hz in a thread until deactivate(), stop_loop() or a fault.
        `on_cycle` gets every report (the node publishes those flagged `publish`)."""
        if self.state is not DriverState.ACTIVE:
            raise J60DriverError(f"start_loop() needs state active, driver is {self.state.value}")
        if self._thread is not None:
            raise J60DriverError("loop already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, args=(on_cycle,), name="j60-loop", daemon=True)
        self._thread.start()

    def stop_loop(self) -> None:
        """End the loop thread without ramping (deactivate() ramps first)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None

    def _loop(self, on_cycle: Callable[[CycleReport], None] | None) -> None:
        period = 1.0 / self.config.loop_rate_hz
        next_s = time.monotonic()
        while not self._stop.is_set() and self.state is DriverState.ACTIVE:
            try:
                reports = [self.step()]
            except Exception as exc:  # noqa: BLE001 - a dead loop must leave the motors disabled
                self._fault(f"loop error: {type(exc).__name__}: {exc}")
                reports = [CycleReport(self.clock(), (0.0, 0.0), Source.DISABLED, (None, None),
                                       (math.nan, math.nan), False, True)]
            if self.state is DriverState.ACTIVE and self._ramp_down.is_set() and self._ramp_finished():
                last = reports[0] = replace(reports[0], publish=True)  # the ramp's end is always published
                self.disable()
                self.state = DriverState.CONFIGURED
                reports.append(CycleReport(self.clock(), (0.0, 0.0), Source.DISABLED, last.feedback,
                                           last.tension_n, False, True))
            for report in reports if on_cycle is not None else ():
                try:
                    on_cycle(report)
                except Exception as exc:  # noqa: BLE001 - a publishing error must not stop the motors' loop
                    self.callback_errors += 1
                    self.last_callback_error = f"{type(exc).__name__}: {exc}"
            next_s += period
            delay = next_s - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                self.stats.overruns += 1
                if delay < -period:
                    next_s = time.monotonic()

    # ------------------------------------------------------------------ health
    def diagnostics(self) -> list[DiagnosticReport]:
        """Driver summary plus one report per motor (what the node publishes on diagnostics)."""
        c, s = self.config, self.stats
        bus = self.bus.counters if self.bus is not None else None
        latency = sorted(s.exchange_s)
        with self._lock:
            cmd = self._command
            age = time.monotonic() - cmd.received_s if cmd is not None else math.inf
        level, message = OK, self.state.value
        if self.state is DriverState.FAULT:
            level, message = ERROR, f"fault: {self.fault_reason}"
        elif self.state is DriverState.ACTIVE and age > c.command_timeout_s:
            level, message = WARN, "no fresh tendon_command: holding pretension"
        values = {
            "state": self.state.value, "loop_rate_hz": f"{s.rate_hz:.1f}", "loop_rate_target_hz": f"{c.loop_rate_hz:g}",
            "cycles": str(s.cycles), "overruns": str(s.overruns),
            "exchange_ms_p50": f"{1e3 * latency[len(latency) // 2]:.3f}" if latency else "nan",
            "exchange_ms_max": f"{1e3 * latency[-1]:.3f}" if latency else "nan",
            "applied_n": ", ".join(f"{a:.3f}" for a in self.applied_n),
            "command_age_s": f"{age:.3f}", "commands_received": str(self.commands_received),
            "commands_rejected": str(self.commands_rejected), "commands_limited": str(self.commands_limited),
            "last_reject_reason": self.last_reject_reason, "fault_reason": self.fault_reason,
            "callback_errors": str(self.callback_errors), "last_callback_error": self.last_callback_error,
        }
        if bus is not None:
            values.update({f"bus_{k}": str(v) for k, v in vars(bus).items()})
        reports = [DiagnosticReport("j60_driver", level, message, values)]
        for motor in self.motors:
            fb, st = motor.feedback, motor.status
            m_level = ERROR if (st is not None and st.fault) or motor.consecutive_missed > c.missed_reply_limit else (
                WARN if motor.consecutive_missed else OK)
            reports.append(DiagnosticReport(
                f"j60_motor_{motor.motor_id}", m_level, st.describe() if st else "no status yet", {
                    "tendon": motor.tendon, "motor_id": str(motor.motor_id),
                    "temperature_c": f"{fb.temperature:.1f}" if fb else "nan",
                    "temperature_source": fb.temperature_source.name if fb else "",
                    "status_word": f"{st.word:#06x}" if st else "", "status_raw": st.raw.hex() if st else "",
                    "missed_replies": str(motor.missed_total), "consecutive_missed": str(motor.consecutive_missed),
                    "position_rad": f"{fb.position:.4f}" if fb else "nan",
                    "torque_nm": f"{fb.torque:.4f}" if fb else "nan",
                    "cleared_at_activation": motor.cleared_at_activation,
                }))
        return reports

    # ------------------------------------------------------------------ helpers
    def _ask(self, motor: MotorHealth, command: Command, payload: bytes = b"", attempts: int = 3) -> bytes:
        """A transition's request: idempotent, so a miss is retried (a busy host, not the motor,
        is the usual cause) with a longer wait than the loop's."""
        if self.bus is None:
            raise J60DriverError("bus not open")
        timeout_s = 5 * self.config.reply_timeout_s
        for _ in range(attempts):
            reply = self.bus.ask(Request(command, motor.motor_id, payload), timeout_s)
            self._count_reply(motor, reply is not None)
            if reply is not None:
                return reply
        raise J60DriverError(f"motor {motor.motor_id} ({motor.tendon}) did not answer {command.name} "
                             f"({attempts} tries, {1e3 * timeout_s:.0f} ms each) on "
                             f"{self.config.interface}:{self.config.channel}")

    def _ack(self, motor: MotorHealth, command: Command) -> None:
        if not p.decode_ack(self._ask(motor, command)):
            raise J60DriverError(f"motor {motor.motor_id} ({motor.tendon}) refused {command.name}")

    def _status(self, motor: MotorHealth) -> StatusWord:
        return p.decode_status_word(self._ask(motor, Command.GET_STATUS_WORD), self.config.status_layout)


__all__ = ["J60Driver", "J60DriverError", "DriverState", "Source", "CycleReport", "DiagnosticReport",
           "MotorHealth", "StatusFlag", "OK", "WARN", "ERROR"]
