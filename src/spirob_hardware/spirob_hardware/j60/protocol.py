"""DEEP Robotics J60 CAN wire format (shared/reference/j60-can-protocol.md), pure Python.

Imports nothing of ROS or python-can: frames are (11-bit id, bytes) pairs, so the driver, the
emulator and the tests share one definition of every bit.

Why clamp and round: the vendor code truncates without clamping, so +41 N m wraps to about
-39 N m (a tendon actuator would reverse) and 0 N m decodes as -0.6 mN m. Here every value is
clamped into its field's range, then rounded half up to the nearest code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

MAX_MOTOR_ID = 15
FROM_MOTOR_BIT = 0x10
STANDARD_ID_MAX = 0x7FF

# Field ranges (physical min, max) of the CONTROL_MOTOR request and reply.
POSITION_RANGE = (-40.0, 40.0)  # rad
VELOCITY_RANGE = (-40.0, 40.0)  # rad/s
TORQUE_RANGE = (-40.0, 40.0)  # N m
KP_RANGE = (0.0, 1023.0)
KD_RANGE = (0.0, 51.0)
TEMPERATURE_RANGE = (-20.0, 200.0)  # degC


class ProtocolError(ValueError):
    """A frame or value that does not fit the J60 protocol (wrong length, id, range, NaN)."""


class Command(IntEnum):
    """J60 command codes (bits 5-10 of the CAN id)."""

    DISABLE_MOTOR = 1
    ENABLE_MOTOR = 2
    CALIBRATE_START = 3
    CONTROL_MOTOR = 4
    RESET_MOTOR = 5
    SET_HOME = 6
    SET_GEAR = 7
    SET_ID = 8
    SET_CAN_TIMEOUT = 9
    SET_BANDWIDTH = 10
    SET_LIMIT_CURRENT = 11
    SET_UNDER_VOLTAGE = 12
    SET_OVER_VOLTAGE = 13
    SET_MOTOR_TEMPERATURE = 14
    SET_DRIVE_TEMPERATURE = 15
    SAVE_CONFIG = 16
    ERROR_RESET = 17
    GET_FW_VERSION = 22
    GET_STATUS_WORD = 23
    GET_CONFIG = 24


# Payload lengths (bytes) of each command's request and reply.
REQUEST_LENGTH: dict[Command, int] = {
    Command.DISABLE_MOTOR: 0, Command.ENABLE_MOTOR: 0, Command.CALIBRATE_START: 0,
    Command.CONTROL_MOTOR: 8, Command.RESET_MOTOR: 0, Command.SET_HOME: 0, Command.SET_GEAR: 2,
    Command.SET_ID: 1, Command.SET_CAN_TIMEOUT: 1, Command.SET_BANDWIDTH: 2,
    Command.SET_LIMIT_CURRENT: 2, Command.SET_UNDER_VOLTAGE: 2, Command.SET_OVER_VOLTAGE: 2,
    Command.SET_MOTOR_TEMPERATURE: 2, Command.SET_DRIVE_TEMPERATURE: 2, Command.SAVE_CONFIG: 0,
    Command.ERROR_RESET: 0, Command.GET_FW_VERSION: 0, Command.GET_STATUS_WORD: 0,
    Command.GET_CONFIG: 0,
}
REPLY_LENGTH: dict[Command, int] = {
    Command.DISABLE_MOTOR: 1, Command.ENABLE_MOTOR: 1, Command.CALIBRATE_START: 1,
    Command.CONTROL_MOTOR: 8, Command.RESET_MOTOR: 1, Command.SET_HOME: 1, Command.SET_GEAR: 2,
    Command.SET_ID: 1, Command.SET_CAN_TIMEOUT: 1, Command.SET_BANDWIDTH: 1,
    Command.SET_LIMIT_CURRENT: 1, Command.SET_UNDER_VOLTAGE: 1, Command.SET_OVER_VOLTAGE: 1,
    Command.SET_MOTOR_TEMPERATURE: 1, Command.SET_DRIVE_TEMPERATURE: 1, Command.SAVE_CONFIG: 1,
    Command.ERROR_RESET: 1, Command.GET_FW_VERSION: 2, Command.GET_STATUS_WORD: 5,
    Command.GET_CONFIG: 8,
}

# Integer settings carried by a request payload: (bytes, min, max). Little-endian.
SETTING_RANGE: dict[Command, tuple[int, int, int]] = {
    Command.SET_GEAR: (2, 0, 50),
    Command.SET_ID: (1, 0, MAX_MOTOR_ID),
    Command.SET_CAN_TIMEOUT: (1, 0, 255),
    Command.SET_BANDWIDTH: (2, 0, 0xFFFF),
    Command.SET_LIMIT_CURRENT: (2, 0, 40),
    Command.SET_UNDER_VOLTAGE: (2, 0, 0xFFFF),
    Command.SET_OVER_VOLTAGE: (2, 0, 0xFFFF),
    Command.SET_MOTOR_TEMPERATURE: (2, 0, 0xFFFF),
    Command.SET_DRIVE_TEMPERATURE: (2, 0, 0xFFFF),
}


def _command(cmd: int) -> Command:
    try:
        return Command(cmd)
    except ValueError:
        raise ProtocolError(f"unknown J60 command code {cmd!r}") from None


def _check_motor_id(motor_id: int) -> int:
    if not isinstance(motor_id, int) or not 0 <= motor_id <= MAX_MOTOR_ID:
        raise ProtocolError(f"motor id must be an int in 0..{MAX_MOTOR_ID}, got {motor_id!r}")
    return motor_id


def request_id(cmd: int, motor_id: int) -> int:
    """CAN id of a request to a motor: ``(cmd << 5) | motor_id`` (motor 1 control: 0x81)."""
    return (_command(cmd) << 5) | _check_motor_id(motor_id)


def reply_id(cmd: int, motor_id: int) -> int:
    """CAN id of a motor's reply: bit 4 set marks "from the motor" (motor 1 control: 0x91)."""
    return request_id(cmd, motor_id) | FROM_MOTOR_BIT


@dataclass(frozen=True)
class FrameId:
    """A parsed 11-bit J60 id."""

    command: Command
    motor_id: int
    from_motor: bool


def parse_id(arbitration_id: int) -> FrameId:
    """Split an id into command, motor and direction; ProtocolError for ids no J60 uses."""
    if not isinstance(arbitration_id, int) or not 0 <= arbitration_id <= STANDARD_ID_MAX:
        raise ProtocolError(f"not an 11-bit CAN id: {arbitration_id!r}")
    return FrameId(_command(arbitration_id >> 5), arbitration_id & 0x0F,
                   bool(arbitration_id & FROM_MOTOR_BIT))


def check_length(cmd: Command, data: bytes, reply: bool) -> bytes:
    """Return `data` as bytes if its length is the one the table gives, else ProtocolError."""
    expected = (REPLY_LENGTH if reply else REQUEST_LENGTH)[cmd]
    data = bytes(data)
    if len(data) != expected:
        kind = "reply" if reply else "request"
        raise ProtocolError(f"{cmd.name} {kind} must have {expected} bytes, got {len(data)}: {data.hex()}")
    return data


# ---------------------------------------------------------------------------- scaling
def float_to_uint(x: float, lo: float, hi: float, bits: int) -> int:
    """Clamp `x` into [lo, hi] and round half up to a `bits`-wide code; NaN -> ProtocolError."""
    if not math.isfinite(x):
        if math.isnan(x):
            raise ProtocolError(f"cannot encode NaN (range {lo}..{hi})")
        x = hi if x > 0 else lo
    x = min(max(float(x), lo), hi)
    span = (1 << bits) - 1
    return min(span, int(math.floor((x - lo) * span / (hi - lo) + 0.5)))


def uint_to_float(u: int, lo: float, hi: float, bits: int) -> float:
    """Physical value of a code: ``u * (hi - lo) / (2**bits - 1) + lo``."""
    return u * (hi - lo) / ((1 << bits) - 1) + lo


def resolution(lo: float, hi: float, bits: int) -> float:
    """Size of one code step (the largest round-trip error is half of it)."""
    return (hi - lo) / ((1 << bits) - 1)


# ---------------------------------------------------------------------------- CONTROL_MOTOR
# (name, first bit, width, range) of the 64-bit little-endian fields.
_CONTROL_REQUEST_FIELDS = (
    ("position", 0, 16, POSITION_RANGE),
    ("velocity", 16, 14, VELOCITY_RANGE),
    ("kp", 30, 10, KP_RANGE),
    ("kd", 40, 8, KD_RANGE),
    ("torque", 48, 16, TORQUE_RANGE),
)
_FEEDBACK_FIELDS = (
    ("position", 0, 20, POSITION_RANGE),
    ("velocity", 20, 20, VELOCITY_RANGE),
    ("torque", 40, 16, TORQUE_RANGE),
    ("temperature", 57, 7, TEMPERATURE_RANGE),
)
_TEMPERATURE_SOURCE_BIT = 56


def _pack(fields, values: dict[str, float]) -> int:
    word = 0
    for name, shift, bits, (lo, hi) in fields:
        word |= float_to_uint(values[name], lo, hi, bits) << shift
    return word


def _unpack(fields, word: int) -> dict[str, float]:
    return {name: uint_to_float((word >> shift) & ((1 << bits) - 1), lo, hi, bits)
            for name, shift, bits, (lo, hi) in fields}


@dataclass(frozen=True)
class ControlRequest:
    """CONTROL_MOTOR targets; the motor applies ``kp (p - p_meas) + kd (v - v_meas) + torque``."""

    position: float
    velocity: float
    kp: float
    kd: float
    torque: float


def encode_control(position: float, velocity: float, kp: float, kd: float, torque: float) -> bytes:
    """8-byte CONTROL_MOTOR request; each value clamped to its range first (never wraps)."""
    values = dict(position=position, velocity=velocity, kp=kp, kd=kd, torque=torque)
    return _pack(_CONTROL_REQUEST_FIELDS, values).to_bytes(8, "little")


def encode_torque_control(torque: float) -> bytes:
    """Pure torque control (kp = kd = 0, p = v = 0): what a tendon actuator sends."""
    return encode_control(0.0, 0.0, 0.0, 0.0, torque)


def decode_control_request(data: bytes) -> ControlRequest:
    """Inverse of encode_control (the emulator's side)."""
    data = check_length(Command.CONTROL_MOTOR, data, reply=False)
    return ControlRequest(**_unpack(_CONTROL_REQUEST_FIELDS, int.from_bytes(data, "little")))


class TemperatureSource(IntEnum):
    DRIVER = 0  # MOSFET
    MOTOR = 1


@dataclass(frozen=True)
class Feedback:
    """CONTROL_MOTOR reply: measured position (rad), velocity (rad/s), torque estimate (N m),
    temperature (degC) and which sensor it came from."""

    position: float
    velocity: float
    torque: float
    temperature: float
    temperature_source: TemperatureSource


def encode_feedback(position: float, velocity: float, torque: float, temperature: float,
                    temperature_source: int = TemperatureSource.MOTOR) -> bytes:
    """8-byte CONTROL_MOTOR reply (the emulator's side), clamped like the request."""
    values = dict(position=position, velocity=velocity, torque=torque, temperature=temperature)
    word = _pack(_FEEDBACK_FIELDS, values)
    word |= (int(TemperatureSource(temperature_source)) & 1) << _TEMPERATURE_SOURCE_BIT
    return word.to_bytes(8, "little")


def decode_feedback(data: bytes) -> Feedback:
    """Decode a CONTROL_MOTOR reply; ProtocolError unless it is exactly 8 bytes."""
    data = check_length(Command.CONTROL_MOTOR, data, reply=True)
    word = int.from_bytes(data, "little")
    source = TemperatureSource((word >> _TEMPERATURE_SOURCE_BIT) & 1)
    return Feedback(temperature_source=source, **_unpack(_FEEDBACK_FIELDS, word))


# ---------------------------------------------------------------------------- status word
class StatusFlag(IntEnum):
    """Bit numbers of the status word (GET_STATUS_WORD)."""

    OVER_VOLTAGE = 0
    UNDER_VOLTAGE = 1
    OVER_CURRENT = 2
    MOTOR_OVER_TEMPERATURE = 3
    DRIVER_OVER_TEMPERATURE = 4
    CAN_TIMEOUT = 5
    TEMPERATURE_SENSOR_DISCONNECTED = 6


class StatusLayout(str, Enum):
    """Where the status bits sit in the 5-byte reply: the sources disagree (reference), so the
    driver takes it as a parameter and always logs the raw bytes.

    SDK_BE16: the vendor SDK, ``word = (data[0] << 8) | data[1]``.
    FIRST_BYTE: the other driver, ``word = data[0]``.
    """

    SDK_BE16 = "sdk_be16"
    FIRST_BYTE = "first_byte"


@dataclass(frozen=True)
class StatusWord:
    raw: bytes
    word: int

    def has(self, flag: StatusFlag) -> bool:
        return bool(self.word >> int(flag) & 1)

    @property
    def flags(self) -> tuple[StatusFlag, ...]:
        return tuple(f for f in StatusFlag if self.has(f))

    @property
    def fault(self) -> bool:
        """Any known fault bit set (all of them stop a tendon actuator)."""
        return bool(self.flags)

    def describe(self) -> str:
        names = ",".join(f.name for f in self.flags) or "OK"
        return f"{names} (raw {self.raw.hex()})"


def encode_status_word(flags: int | tuple[StatusFlag, ...], layout: StatusLayout = StatusLayout.SDK_BE16) -> bytes:
    """5-byte GET_STATUS_WORD reply from a bit mask or a tuple of flags (the emulator's side)."""
    word = flags if isinstance(flags, int) else sum(1 << int(f) for f in flags)
    layout = StatusLayout(layout)
    if layout is StatusLayout.SDK_BE16:
        if not 0 <= word <= 0xFFFF:
            raise ProtocolError(f"status word must fit 16 bits, got {word:#x}")
        return bytes([word >> 8, word & 0xFF, 0, 0, 0])
    if not 0 <= word <= 0xFF:
        raise ProtocolError(f"status word must fit 8 bits in layout {layout.value}, got {word:#x}")
    return bytes([word, 0, 0, 0, 0])


def decode_status_word(data: bytes, layout: StatusLayout = StatusLayout.SDK_BE16) -> StatusWord:
    """Decode a GET_STATUS_WORD reply (keeps the raw bytes, since the layout is uncertain)."""
    data = check_length(Command.GET_STATUS_WORD, data, reply=True)
    layout = StatusLayout(layout)
    word = (data[0] << 8) | data[1] if layout is StatusLayout.SDK_BE16 else data[0]
    return StatusWord(raw=data, word=word)


# ---------------------------------------------------------------------------- acks, settings
def encode_ack(success: bool) -> bytes:
    """One-byte acknowledgement: 0 = success, 1 = refused."""
    return b"\x00" if success else b"\x01"


def decode_ack(data: bytes) -> bool:
    """True when a one-byte acknowledgement says success (data[0] == 0)."""
    data = bytes(data)
    if len(data) != 1:
        raise ProtocolError(f"acknowledgement must have 1 byte, got {len(data)}: {data.hex()}")
    return data[0] == 0


def encode_setting(cmd: int, value: int) -> bytes:
    """Request payload of a SET_* command with an integer value (range-checked, not clamped:
    a configuration value out of range is a mistake, not a command to saturate)."""
    cmd = _command(cmd)
    if cmd not in SETTING_RANGE:
        raise ProtocolError(f"{cmd.name} takes no value")
    width, lo, hi = SETTING_RANGE[cmd]
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ProtocolError(f"{cmd.name} value must be an int in {lo}..{hi}, got {value!r}")
    return value.to_bytes(width, "little")


def decode_setting(cmd: int, data: bytes) -> int:
    """Value of a SET_* request payload (the emulator's side)."""
    cmd = _command(cmd)
    if cmd not in SETTING_RANGE:
        raise ProtocolError(f"{cmd.name} takes no value")
    value = int.from_bytes(check_length(cmd, data, reply=False), "little")
    width, lo, hi = SETTING_RANGE[cmd]
    if not lo <= value <= hi:
        raise ProtocolError(f"{cmd.name} value out of range {lo}..{hi}: {value}")
    return value


def encode_request(cmd: int, value: int | None = None) -> bytes:
    """Payload of any non-control request: empty, or the setting's value."""
    cmd = _command(cmd)
    if cmd is Command.CONTROL_MOTOR:
        raise ProtocolError("use encode_control for CONTROL_MOTOR")
    if cmd in SETTING_RANGE:
        if value is None:
            raise ProtocolError(f"{cmd.name} needs a value")
        return encode_setting(cmd, value)
    if value is not None:
        raise ProtocolError(f"{cmd.name} takes no value, got {value!r}")
    return b""
