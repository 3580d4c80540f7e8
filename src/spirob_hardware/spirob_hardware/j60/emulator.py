"""A stand-in for J60 motors on a python-can bus, answering exactly as the protocol says.

No hardware is reachable here, so the driver is tested against this: one thread owns a bus on
the same channel (python-can's `virtual` interface connects Bus objects inside one process)
and serves any number of motor ids. Each motor has a small physical model (first-order torque
response, rotor inertia and damping, a winch pulling a compliant tendon, winding heating), its
own CAN-timeout watchdog, and switches for the faults a driver must survive.

Emulator choices where the reference is silent (documented, not vendor facts): CONTROL_MOTOR
is answered while disabled (torque 0); ENABLE is refused (ack 1) while a fault bit is latched;
any request addressed to the motor feeds its watchdog; SET_* echo nothing but an ack, except
SET_GEAR/SET_ID/SET_CAN_TIMEOUT which echo their value.
"""
from __future__ import annotations

import heapq
import math
import threading
import time
from dataclasses import dataclass, field

import can

from . import protocol as p
from .protocol import Command, StatusFlag, StatusLayout


@dataclass
class MotorModelConfig:
    """Args:
        winch_radius_m: winch drum radius (tension = torque / radius on a taut tendon).
        tendon_stiffness_n_per_m: compliance of tendon + body seen at the winch.
        pulling_direction: +1 if positive motor torque reels the tendon in, -1 if mounted mirrored.
        torque_time_constant_s: first-order lag of the current loop.
        inertia_kgm2, damping_nms_per_rad: rotor (output side) inertia and viscous damping.
        ambient_c, thermal_time_constant_s, heating_c_per_nm2: temperature
            dT/dt = (heating * tau^2 - (T - ambient)) / time_constant.
        over_temperature_c: motor over-temperature threshold (SET_MOTOR_TEMPERATURE sets it).
        torque_limit_nm: the motor saturates its own output here.
    """

    winch_radius_m: float = 0.015
    tendon_stiffness_n_per_m: float = 2000.0
    pulling_direction: int = 1
    torque_time_constant_s: float = 0.002
    inertia_kgm2: float = 2.0e-4
    damping_nms_per_rad: float = 0.02
    ambient_c: float = 25.0
    thermal_time_constant_s: float = 120.0
    heating_c_per_nm2: float = 60.0
    over_temperature_c: float = 100.0
    torque_limit_nm: float = 40.0

    def __post_init__(self) -> None:
        for name in ("winch_radius_m", "tendon_stiffness_n_per_m", "torque_time_constant_s",
                     "inertia_kgm2", "thermal_time_constant_s", "torque_limit_nm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MotorModelConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.pulling_direction not in (1, -1):
            raise ValueError(f"pulling_direction must be +1 or -1, got {self.pulling_direction}")


@dataclass
class FaultInjection:
    """Faults switched on at run time (the emulator thread reads them on every request).

    no_reply: answer nothing. reply_delay_s: answer this late. malformed_reply: answer with a
    truncated payload on the right id. wrong_id: answer with the id of `wrong_motor_id`.
    over_temperature: latch the motor over-temperature bit (the motor stops its torque) and
    report a temperature above the threshold.
    """

    no_reply: bool = False
    reply_delay_s: float = 0.0
    malformed_reply: bool = False
    wrong_id: bool = False
    wrong_motor_id: int = 15
    over_temperature: bool = False


@dataclass
class EmulatedMotor:
    """Protocol state and physics of one J60 (used by J60Emulator's thread)."""

    motor_id: int
    model: MotorModelConfig = field(default_factory=MotorModelConfig)
    status_layout: StatusLayout = StatusLayout.SDK_BE16
    faults: FaultInjection = field(default_factory=FaultInjection)
    enabled: bool = False
    position: float = 0.0
    velocity: float = 0.0
    torque: float = 0.0
    temperature: float = 25.0
    status: int = 0
    can_timeout_ms: int = 0
    gear: int = 1
    home_offset: float = 0.0
    command: p.ControlRequest = field(default_factory=lambda: p.ControlRequest(0, 0, 0, 0, 0))
    last_request_s: float = 0.0
    requests: int = 0
    control_requests: int = 0
    ignored_requests: int = 0

    def __post_init__(self) -> None:
        self.temperature = self.model.ambient_c

    # --------------------------------------------------------------- physics
    @property
    def tension(self) -> float:
        """Tendon tension (N): the tendon is a one-sided spring on the reeled length."""
        m = self.model
        reeled = m.pulling_direction * m.winch_radius_m * self.position
        return m.tendon_stiffness_n_per_m * max(0.0, reeled)

    def advance(self, dt: float) -> None:
        """Integrate the model over `dt` seconds (semi-implicit Euler, 0.25 ms substeps)."""
        m = self.model
        steps = max(1, math.ceil(dt / 2.5e-4))
        h = dt / steps
        for _ in range(steps):
            if self.enabled:
                c = self.command
                target = (c.kp * (c.position - self.position) + c.kd * (c.velocity - self.velocity)
                          + c.torque)
                target = min(max(target, -m.torque_limit_nm), m.torque_limit_nm)
            else:
                target = 0.0
            self.torque += (target - self.torque) * min(1.0, h / m.torque_time_constant_s)
            load = m.pulling_direction * m.winch_radius_m * self.tension
            accel = (self.torque - m.damping_nms_per_rad * self.velocity - load) / m.inertia_kgm2
            self.velocity += accel * h
            self.position += self.velocity * h
            self.temperature += ((m.heating_c_per_nm2 * self.torque ** 2
                                  - (self.temperature - m.ambient_c)) * h / m.thermal_time_constant_s)
        if self.temperature > m.over_temperature_c:
            self._latch(StatusFlag.MOTOR_OVER_TEMPERATURE)

    def _latch(self, flag: StatusFlag) -> None:
        self.status |= 1 << int(flag)
        self.enabled = False

    def check_watchdog(self, now_s: float) -> None:
        """Motor-side CAN timeout: enabled and no request for can_timeout_ms -> bit 5, off."""
        if self.enabled and self.can_timeout_ms > 0 and now_s - self.last_request_s > self.can_timeout_ms / 1000:
            self._latch(StatusFlag.CAN_TIMEOUT)

    # --------------------------------------------------------------- protocol
    def handle(self, command: Command, data: bytes, now_s: float) -> bytes | None:
        """Reply payload for a request addressed to this motor, or None to ignore it."""
        try:
            data = p.check_length(command, data, reply=False)
        except p.ProtocolError:
            self.ignored_requests += 1
            return None
        self.requests += 1
        self.last_request_s = now_s
        if self.faults.over_temperature:
            self._latch(StatusFlag.MOTOR_OVER_TEMPERATURE)
        if command is Command.CONTROL_MOTOR:
            self.control_requests += 1
            self.command = p.decode_control_request(data)
            temperature = self.temperature
            if self.faults.over_temperature:
                temperature = max(temperature, self.model.over_temperature_c + 5.0)
            return p.encode_feedback(self.position - self.home_offset, self.velocity, self.torque,
                                     temperature, p.TemperatureSource.MOTOR)
        if command is Command.ENABLE_MOTOR:
            self.enabled = self.status == 0
            return p.encode_ack(self.enabled)
        if command is Command.DISABLE_MOTOR:
            self.enabled = False
            return p.encode_ack(True)
        if command is Command.ERROR_RESET:
            self.status = 0
            self.enabled = False
            return p.encode_ack(True)
        if command is Command.RESET_MOTOR:
            self.enabled, self.status, self.can_timeout_ms = False, 0, 0
            return p.encode_ack(True)
        if command is Command.SET_HOME:
            self.home_offset = self.position
            return p.encode_ack(True)
        if command is Command.GET_STATUS_WORD:
            return p.encode_status_word(self.status, self.status_layout)
        if command is Command.GET_FW_VERSION:
            return bytes([1, 0])
        if command is Command.GET_CONFIG:
            return bytes([self.motor_id, self.can_timeout_ms, self.gear & 0xFF, 0, 0, 0, 0, 0])
        if command in p.SETTING_RANGE:
            try:
                value = p.decode_setting(command, data)
            except p.ProtocolError:
                return p.encode_ack(False)
            if command is Command.SET_CAN_TIMEOUT:
                self.can_timeout_ms = value
                return bytes([value])
            if command is Command.SET_GEAR:
                self.gear = value
                return data
            if command is Command.SET_ID:
                self.motor_id = value
                return bytes([value])
            if command is Command.SET_MOTOR_TEMPERATURE:
                self.model.over_temperature_c = float(value)
            return p.encode_ack(True)
        return p.encode_ack(True)  # CALIBRATE_START, SAVE_CONFIG


class J60Emulator:
    """J60 motors answering on a python-can bus from a background thread.

    Use as a context manager, or start()/stop(). `motor(id)` gives the EmulatedMotor to read
    its state or set its `faults` while running; `send_raw` puts any frame on the bus (foreign
    traffic).
    """

    def __init__(self, channel: str, motor_ids: tuple[int, ...] = (1, 2), interface: str = "virtual",
                 models: dict[int, MotorModelConfig] | None = None,
                 status_layout: StatusLayout = StatusLayout.SDK_BE16) -> None:
        if interface != "virtual":
            raise ValueError(f"the emulator runs on the 'virtual' interface only, got {interface!r}")
        if len(set(motor_ids)) != len(motor_ids) or not motor_ids:
            raise ValueError(f"motor_ids must be distinct and non-empty, got {motor_ids}")
        for mid in motor_ids:
            p._check_motor_id(mid)
        models = models or {}
        self.channel = channel
        self.motors = [EmulatedMotor(mid, model=models.get(mid, MotorModelConfig()),
                                     status_layout=StatusLayout(status_layout)) for mid in motor_ids]
        self.lock = threading.Lock()
        self._bus: can.BusABC | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._scheduled: list[tuple[float, int, can.Message]] = []
        self._seq = 0
        self._last_advance = 0.0
        self.error: BaseException | None = None

    def motor(self, motor_id: int) -> EmulatedMotor:
        for m in self.motors:
            if m.motor_id == motor_id:
                return m
        raise KeyError(f"no emulated motor with id {motor_id}; have {[m.motor_id for m in self.motors]}")

    def start(self) -> "J60Emulator":
        if self._thread is not None:
            raise RuntimeError("emulator already running")
        self._bus = can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)
        self._stop.clear()
        self._last_advance = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=f"j60-emulator-{self.channel}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close its bus (idempotent)."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def __enter__(self) -> "J60Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def pending_replies(self) -> int:
        """Delayed replies not sent yet."""
        return len(self._scheduled)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def send_raw(self, arbitration_id: int, data: bytes, is_extended_id: bool = False) -> None:
        """Put an arbitrary frame on the bus (foreign devices, garbage)."""
        if self._bus is None:
            raise RuntimeError("emulator not running")
        self._bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=is_extended_id))

    # --------------------------------------------------------------- thread
    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                timeout = 1e-3
                if self._scheduled:
                    timeout = max(0.0, min(timeout, self._scheduled[0][0] - time.monotonic()))
                msg = self._bus.recv(timeout=timeout)
                now = time.monotonic()
                with self.lock:
                    for m in self.motors:
                        m.advance(now - self._last_advance)
                    self._last_advance = now
                    # Everything already queued counts as received now: if this thread was
                    # starved, the host was not silent, and the watchdog must not trip.
                    while msg is not None:
                        self._dispatch(msg, now)
                        msg = self._bus.recv(timeout=0.0)
                    for m in self.motors:
                        m.check_watchdog(now)
                while self._scheduled and self._scheduled[0][0] <= time.monotonic():
                    self._bus.send(heapq.heappop(self._scheduled)[2])
        except BaseException as exc:  # noqa: BLE001 - surfaced to tests via .error
            self.error = exc

    def _dispatch(self, msg: can.Message, now: float) -> None:
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            return
        try:
            fid = p.parse_id(msg.arbitration_id)
        except p.ProtocolError:
            return
        if fid.from_motor:
            return
        motor = next((m for m in self.motors if m.motor_id == fid.motor_id), None)
        if motor is None:
            return
        payload = motor.handle(fid.command, bytes(msg.data), now)
        faults = motor.faults
        if payload is None or faults.no_reply:
            return
        if faults.malformed_reply:
            payload = payload[:-1] if len(payload) > 1 else payload + b"\x00"
        rid = p.reply_id(fid.command, faults.wrong_motor_id if faults.wrong_id else motor.motor_id)
        reply = can.Message(arbitration_id=rid, data=payload, is_extended_id=False)
        if faults.reply_delay_s > 0:
            self._seq += 1
            heapq.heappush(self._scheduled, (now + faults.reply_delay_s, self._seq, reply))
        else:
            self._bus.send(reply)
