"""Typed configuration of the J60 tendon driver, and the tension -> torque limits."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from spirob_description import TENDON_NAMES, NominalMechanics

from .protocol import MAX_MOTOR_ID, TORQUE_RANGE, StatusLayout, float_to_uint, uint_to_float


@dataclass(frozen=True)
class J60DriverConfig:
    """Args:
        interface, channel, bitrate: python-can bus (`virtual` here, `socketcan`/`can0` on the lab PC).
        motor_ids: CAN id (0-15) of the motor pulling tendon_1, tendon_2.
        directions: +1 if positive motor torque pulls that tendon, -1 if the motor is mirrored.
        winch_radius_m: drum radius; torque = direction * tension * radius.
        pretension_n: tension never goes below this (a slack tendon jumps off its pulleys).
        tension_max_n, torque_max_nm: limits; the tighter of tension_max_n and
            torque_max_nm / winch_radius_m applies.
        loop_rate_hz: request/reply cycles per second (both motors each cycle), 500-1000.
        reply_timeout_s: how long a cycle waits for the replies (the SDK waits 3 ms; a reply
            takes about 0.25 ms of bus time, so a miss costs a few cycles, not a fault).
        missed_reply_limit: consecutive missed replies of one motor that mean "lost": fault.
        command_timeout_s: a command received longer ago than this is stale -> ramp to pretension.
        ramp_rate_n_per_s: tension slope of ramps to pretension (stale command, deactivate).
        can_timeout_ms: the motor's own watchdog (SET_CAN_TIMEOUT), 1-255; 0 disables it.
        status_poll_hz: GET_STATUS_WORD rate per motor (the control reply carries no error flags).
        status_layout: where the status bits sit in the reply (protocol.StatusLayout).
        publish_rate_hz: rate of tendon_state / tendon_command_applied (plus one message as soon
            as a new command first goes on the bus).
    """

    interface: str = "virtual"
    channel: str = "spirob_j60"
    bitrate: int = 1_000_000
    motor_ids: tuple[int, int] = (1, 2)
    directions: tuple[int, int] = (1, 1)
    winch_radius_m: float = 0.015
    pretension_n: float = 0.5
    tension_max_n: float = 40.0
    torque_max_nm: float = 0.6
    loop_rate_hz: float = 1000.0
    reply_timeout_s: float = 0.003
    missed_reply_limit: int = 20
    command_timeout_s: float = 0.5
    ramp_rate_n_per_s: float = 40.0
    can_timeout_ms: int = 50
    status_poll_hz: float = 10.0
    status_layout: StatusLayout = StatusLayout.SDK_BE16
    publish_rate_hz: float = 100.0
    tendon_names: tuple[str, str] = TENDON_NAMES

    def __post_init__(self) -> None:
        object.__setattr__(self, "motor_ids", tuple(int(m) for m in self.motor_ids))
        object.__setattr__(self, "directions", tuple(int(d) for d in self.directions))
        object.__setattr__(self, "tendon_names", tuple(self.tendon_names))
        try:
            object.__setattr__(self, "status_layout", StatusLayout(self.status_layout))
        except ValueError:
            raise ValueError(f"status_layout must be one of {[s.value for s in StatusLayout]}, "
                             f"got {self.status_layout!r}") from None
        for name in ("winch_radius_m", "pretension_n", "tension_max_n", "torque_max_nm", "loop_rate_hz",
                     "reply_timeout_s", "command_timeout_s", "ramp_rate_n_per_s", "status_poll_hz",
                     "publish_rate_hz"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not self.interface or not self.channel:
            raise ValueError(f"interface and channel must be non-empty, got {self.interface!r}, {self.channel!r}")
        if len(self.motor_ids) != 2 or len(set(self.motor_ids)) != 2 or not all(
                0 <= m <= MAX_MOTOR_ID for m in self.motor_ids):
            raise ValueError(f"motor_ids must be two distinct ids in 0..{MAX_MOTOR_ID}, got {self.motor_ids}")
        if len(self.directions) != 2 or any(d not in (1, -1) for d in self.directions):
            raise ValueError(f"directions must be two values of +1 or -1, got {self.directions}")
        if len(self.tendon_names) != 2:
            raise ValueError(f"tendon_names must have two names, got {self.tendon_names}")
        if self.pretension_n >= self.tension_limit_n:
            raise ValueError(f"pretension_n ({self.pretension_n}) must be below the tension limit "
                             f"({self.tension_limit_n} N from tension_max_n and torque_max_nm)")
        if self.torque_max_nm > 40.0:
            raise ValueError(f"torque_max_nm must be <= 40 (the J60 torque field), got {self.torque_max_nm}")
        if not 500.0 <= self.loop_rate_hz <= 1000.0:
            raise ValueError(f"loop_rate_hz must be in 500..1000, got {self.loop_rate_hz}")
        if self.reply_timeout_s > 0.05:
            raise ValueError(f"reply_timeout_s must be <= 0.05 s (a J60 answers in well under 1 ms), "
                             f"got {self.reply_timeout_s}")
        if not isinstance(self.missed_reply_limit, int) or self.missed_reply_limit < 1:
            raise ValueError(f"missed_reply_limit must be an int >= 1, got {self.missed_reply_limit!r}")
        if not isinstance(self.can_timeout_ms, int) or not 0 <= self.can_timeout_ms <= 255:
            raise ValueError(f"can_timeout_ms must be an int in 0..255, got {self.can_timeout_ms!r}")
        if self.status_poll_hz > self.loop_rate_hz or self.publish_rate_hz > self.loop_rate_hz:
            raise ValueError(f"status_poll_hz ({self.status_poll_hz}) and publish_rate_hz "
                             f"({self.publish_rate_hz}) must not exceed loop_rate_hz ({self.loop_rate_hz})")

    @property
    def tension_limit_n(self) -> float:
        return min(self.tension_max_n, self.torque_max_nm / self.winch_radius_m)

    @classmethod
    def from_mechanics(cls, mechanics: NominalMechanics | None = None, **overrides) -> "J60DriverConfig":
        """Defaults from the description's nominal mechanics (pretension, max tension, winch
        radius; torque_max = tension_max * radius), then `overrides`."""
        mech = mechanics or NominalMechanics.load()
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"unknown J60DriverConfig keys {unknown}; known: {sorted(known)}")
        base = dict(pretension_n=mech.pretension_n, tension_max_n=mech.tension_max_n,
                    winch_radius_m=mech.winch_radius_m,
                    torque_max_nm=min(40.0, mech.tension_max_n * mech.winch_radius_m))
        return cls(**{**base, **overrides})


@dataclass(frozen=True)
class TensionLimits:
    """One-sided tendon limits: [pretension, limit] in tension, and the torque it takes."""

    pretension_n: float
    limit_n: float
    winch_radius_m: float

    @classmethod
    def from_config(cls, config: J60DriverConfig) -> "TensionLimits":
        return cls(config.pretension_n, config.tension_limit_n, config.winch_radius_m)

    def clamp(self, tension_n: float) -> tuple[float, bool]:
        """(tension within limits, whether it had to be limited). NaN is the caller's error."""
        if math.isnan(tension_n):
            raise ValueError("tension is NaN")
        limited = min(max(tension_n, self.pretension_n), self.limit_n)
        return limited, limited != tension_n

    def torque(self, tension_n: float, direction: int) -> float:
        return direction * tension_n * self.winch_radius_m

    def on_wire(self, tension_n: float, direction: int) -> tuple[float, float]:
        """(torque, tension) exactly as the 16-bit torque code will carry them.

        One code is 80 / 65535 N m (0.08 N at a 15 mm winch); a code that would fall below
        pretension is moved one step up, so the one-sided limit holds on the wire too.
        """
        lo, hi = TORQUE_RANGE
        code = float_to_uint(self.torque(tension_n, direction), lo, hi, 16)
        sent = uint_to_float(code, lo, hi, 16)
        if self.tension(sent, direction) < self.pretension_n:
            code += direction
            sent = uint_to_float(code, lo, hi, 16)
        return sent, self.tension(sent, direction)

    def tension(self, torque_nm: float, direction: int) -> float:
        return direction * torque_nm / self.winch_radius_m
