"""Where the command player's tensions come from: a named profile or a CSV table, on a clock.

ROS-free core of `command_player`: the node only turns clock readings into messages. Profile
time tau runs from 0 at ``start + start_delay_s``; before that the first value holds (the
profiles start at their pretension), after the end the last value holds or the source loops.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from spirob_description import get_profile

CSV_COLUMNS = ("t", "tension_1", "tension_2")


@dataclass(frozen=True)
class TensionTable:
    """Piecewise-linear two-channel tensions from keyframes (a CSV file).

    Args:
        times_s: keyframe times, strictly increasing, the first one >= 0.
        tensions_n: [T, 2] tensions (N) at the keyframes, finite and >= 0 (cables only pull).
        name: where the table came from, for diagnostics.
    """

    times_s: np.ndarray
    tensions_n: np.ndarray
    name: str = "table"

    def __post_init__(self) -> None:
        t, u = np.asarray(self.times_s, float), np.asarray(self.tensions_n, float)
        if t.ndim != 1 or len(t) < 2:
            raise ValueError(f"{self.name}: need at least 2 keyframes, got {t.shape}")
        if u.shape != (len(t), 2):
            raise ValueError(f"{self.name}: tensions must be [{len(t)}, 2], got {u.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(u))):
            raise ValueError(f"{self.name}: non-finite value in row {_first_bad_row(t, u)}")
        if t[0] < 0:
            raise ValueError(f"{self.name}: first time must be >= 0, got {t[0]}")
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0)) + 1
            raise ValueError(f"{self.name}: times must increase strictly; row {k + 1} has t={t[k]} after t={t[k - 1]}")
        if np.any(u < 0):
            k = int(np.argmax(np.any(u < 0, axis=1)))
            raise ValueError(f"{self.name}: tensions must be >= 0 N (cables only pull); row {k + 1} has {u[k].tolist()}")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "tensions_n", u)

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    def __call__(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([np.interp(t, self.times_s, self.tensions_n[:, c]) for c in range(2)], -1)


def _first_bad_row(t: np.ndarray, u: np.ndarray) -> int:
    bad = ~np.isfinite(t) | ~np.all(np.isfinite(u), axis=1)
    return int(np.argmax(bad)) + 1


def load_tension_csv(path: str | Path) -> TensionTable:
    """Read a ``t, tension_1, tension_2`` CSV (header line required) into a TensionTable.

    Raises ValueError naming the file, line and value for a wrong header, a short or
    non-numeric row, and everything TensionTable rejects; FileNotFoundError if missing.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"command CSV {str(path)!r} does not exist")
    with path.open(newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: empty file; expected header {','.join(CSV_COLUMNS)}")
    header = tuple(c.strip() for c in rows[0])
    if header != CSV_COLUMNS:
        raise ValueError(f"{path}: header must be {','.join(CSV_COLUMNS)}, got {','.join(header)}")
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise ValueError(f"{path}: data row {line} has {len(row)} columns, expected 3: {row}")
        try:
            values.append([float(c) for c in row])
        except ValueError:
            raise ValueError(f"{path}: data row {line} is not numeric: {row}") from None
    arr = np.asarray(values, dtype=float).reshape(-1, 3)
    return TensionTable(arr[:, 0], arr[:, 1:], name=str(path))


@dataclass(frozen=True)
class CommandScheduleConfig:
    """Timing of a command source.

    Args:
        rate_hz: how often a command is published.
        horizon_s: how far ahead the plan reaches.
        loop: restart the source at its end instead of holding the last value.
        start_delay_s: time between the start and profile time 0 (the first value holds).
    """

    rate_hz: float = 60.0
    horizon_s: float = 5.0
    loop: bool = False
    start_delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz}")
        if not (np.isfinite(self.horizon_s) and self.horizon_s >= 0):
            raise ValueError(f"horizon_s must be >= 0, got {self.horizon_s}")
        if not (np.isfinite(self.start_delay_s) and self.start_delay_s >= 0):
            raise ValueError(f"start_delay_s must be >= 0, got {self.start_delay_s}")


class CommandSchedule:
    """Tensions and plans as functions of elapsed time since the start.

    Args:
        source: tensions(tau [T]) -> [T, 2], e.g. a TensionProfile or a TensionTable.
        duration_s: length of the source (loop period).
        config: timing.
        name: what is played, for diagnostics.
    """

    def __init__(self, source: Callable[[np.ndarray], np.ndarray], duration_s: float,
                 config: CommandScheduleConfig, name: str) -> None:
        if not (np.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"{name}: duration must be > 0 s, got {duration_s}")
        self.source, self.duration_s, self.config, self.name = source, float(duration_s), config, name

    @classmethod
    def from_params(cls, profile: str, csv_path: str, config: CommandScheduleConfig) -> "CommandSchedule":
        """Exactly one of `profile` (a name of spirob_description.PROFILES) or `csv_path`."""
        if bool(profile) == bool(csv_path):
            raise ValueError(f"give exactly one of profile ({profile!r}) or csv ({csv_path!r})")
        if csv_path:
            table = load_tension_csv(csv_path)
            return cls(table, table.duration_s, config, f"csv:{csv_path}")
        p = get_profile(profile)
        return cls(p, p.duration_s, config, f"profile:{profile}")

    def profile_time(self, elapsed_s) -> np.ndarray:
        """Elapsed seconds since the start -> source time tau (clamped or wrapped)."""
        tau = np.atleast_1d(np.asarray(elapsed_s, dtype=float)) - self.config.start_delay_s
        tau = np.maximum(tau, 0.0)
        if self.config.loop:
            return np.mod(tau, self.duration_s)
        return np.minimum(tau, self.duration_s)

    def finished(self, elapsed_s: float) -> bool:
        """True once a non-looping source has reached its end (it then holds the last value)."""
        return (not self.config.loop) and elapsed_s - self.config.start_delay_s >= self.duration_s

    def tensions(self, elapsed_s) -> np.ndarray:
        """[T] elapsed seconds -> [T, 2] tensions (N)."""
        return np.asarray(self.source(self.profile_time(elapsed_s)), dtype=float).reshape(-1, 2)

    def plan(self, elapsed_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The coming horizon at the publish rate: times [H] (s after now, from 0), tensions [H, 2]."""
        n = int(round(self.config.horizon_s * self.config.rate_hz)) + 1
        offsets = np.arange(n, dtype=float) / self.config.rate_hz
        return offsets, self.tensions(elapsed_s + offsets)
