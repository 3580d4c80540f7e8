"""Nominal tendon-command profiles: pure functions of time t (s) -> tensions [T, 2] (N).

One profile type covers all of them: piecewise-linear keyframes on both channels plus an
optional chirp added to one channel. Times are seconds from the start of an execution;
before the first keyframe the first value holds, after the last the last value holds.
Tensions never go below ``floor_n`` (the cables are pull-only).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Chirp:
    """A linear chirp, amplitude ``amplitude_n``, frequency f0 -> f1 over [t0, t1], on one channel."""

    channel: int
    amplitude_n: float
    f0_hz: float
    f1_hz: float
    t0_s: float
    t1_s: float

    def __call__(self, t: np.ndarray) -> np.ndarray:
        tau = np.clip(t - self.t0_s, 0.0, self.t1_s - self.t0_s)
        k = (self.f1_hz - self.f0_hz) / (self.t1_s - self.t0_s)
        phase = 2.0 * math.pi * (self.f0_hz * tau + 0.5 * k * tau**2)
        # Smooth 0.25 s fade-in so the command stays continuous at t0.
        fade = np.clip((t - self.t0_s) / 0.25, 0.0, 1.0)
        active = (t >= self.t0_s) & (t <= self.t1_s)
        return np.where(active, self.amplitude_n * fade * np.sin(phase), 0.0)


@dataclass(frozen=True)
class TensionProfile:
    """Two-channel nominal tension command.

    Args:
        name: registry key.
        times_s: keyframe times, strictly increasing.
        tensions_n: keyframe tensions, one (T1, T2) pair per time.
        chirp: optional chirp added on top.
        floor_n: lowest tension the profile ever asks for.
        description: what the profile does, for humans.
    """

    name: str
    times_s: tuple[float, ...]
    tensions_n: tuple[tuple[float, float], ...]
    chirp: Chirp | None = None
    floor_n: float = 0.5
    description: str = ""
    duration_s: float = field(default=6.0)

    def __post_init__(self) -> None:
        t = np.asarray(self.times_s, dtype=float)
        if len(t) < 1 or len(t) != len(self.tensions_n) or np.any(np.diff(t) <= 0):
            raise ValueError(f"profile {self.name}: need increasing times with one tension pair each")

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(t)):
            raise ValueError("profile time must be finite")
        keys = np.asarray(self.tensions_n, dtype=float)
        out = np.stack([np.interp(t, self.times_s, keys[:, c]) for c in range(2)], -1)
        if self.chirp is not None:
            out[:, self.chirp.channel] += self.chirp(t)
        return np.maximum(out, self.floor_n)


def _p(name, times, tensions, description, chirp=None, duration=6.0) -> TensionProfile:
    return TensionProfile(name, tuple(times), tuple(tuple(x) for x in tensions), chirp,
                          description=description, duration_s=duration)


_CURL_TIMES = (0.0, 0.1, 3.0, 4.2, 6.0)
_CURL_T1 = ((0.5, 0.5), (0.5, 0.5), (4.0, 0.5), (4.0, 0.5), (2.0, 1.5))

PROFILES: dict[str, TensionProfile] = {p.name: p for p in [
    # Simulation, friction_variation: a common curling procedure, once plain, once with a chirp.
    _p("curl", _CURL_TIMES, _CURL_T1,
       "curling procedure: tendon 1 ramps 0.5 -> 4 N from 0.1 s to 3 s, holds, partly releases"),
    _p("curl_chirp", _CURL_TIMES, _CURL_T1,
       "the curling procedure with a 1.2 N chirp (0.3 -> 2 Hz) on tendon 1 from 0.3 s",
       chirp=Chirp(0, 1.2, 0.3, 2.0, 0.3, 6.0)),
    # Simulation, actuation_disturbance: starts curled (tendon 1 held at 5 N), then uncurls and
    # curls the other way.
    _p("uncurl_recurl", (0.0, 0.6, 2.4, 3.6, 6.0), ((5.0, 0.5), (5.0, 0.5), (1.0, 1.0), (0.5, 4.0), (2.5, 2.5)),
       "from a tendon-1 curl: release, pull tendon 2, then balance both"),
    # Hardware-style two-channel profiles (three for training, two held out for testing).
    _p("hw_train_1", (0, 1, 3, 4, 6, 7, 9, 10), ((1, 1), (1, 1), (8, 1), (8, 1), (1, 1), (1, 1), (1, 6), (1, 6)),
       "slow curl on tendon 1, release, then tendon 2", duration=10.0),
    _p("hw_train_2", (0, 0.5, 1.5, 2.5, 3.5, 5, 6.5, 8, 10), ((1, 1), (1, 1), (5, 1), (2, 1), (6, 1), (1, 4), (1, 7), (3, 3), (3, 3)),
       "two-step curl on tendon 1 then a reversal to tendon 2", duration=10.0),
    _p("hw_train_3", (0, 0.5, 10), ((1, 1), (1, 1), (4, 1)),
       "slow ramp with an alternating chirp", chirp=Chirp(1, 2.5, 0.2, 1.0, 0.5, 10.0), duration=10.0),
    _p("hw_test_1", (0, 0.5, 2.5, 5, 7, 10), ((1, 1), (1, 1), (7, 1), (3, 2), (1, 6), (1, 6)),
       "held-out: curl, partial release, opposite curl", duration=10.0),
    _p("hw_test_2", (0, 0.5, 4, 6, 10), ((1, 1), (1, 1), (6, 1), (6, 1), (2, 2)),
       "held-out: ramp with a chirp on tendon 1", chirp=Chirp(0, 1.5, 0.3, 1.5, 4.0, 10.0), duration=10.0),
]}

HARDWARE_TRAIN = ("hw_train_1", "hw_train_2", "hw_train_3")
HARDWARE_TEST = ("hw_test_1", "hw_test_2")


def get_profile(name: str) -> TensionProfile:
    try:
        return PROFILES[name]
    except KeyError:
        raise KeyError(f"unknown command profile {name!r}; known: {sorted(PROFILES)}") from None
