"""The paper's two simulation scenarios as typed configs (spirob_sim/data/scenarios/<name>.yaml).

- ``friction_variation``: tendon friction loss, joint Coulomb friction and viscous damping
  vary across executions and across links (log-uniform factors on the nominal values), fixed
  within an execution; commands ``curl`` and ``curl_chirp``.
- ``actuation_disturbance``: nominal mechanics, curled initial configuration; both applied
  tensions carry a small Ornstein-Uhlenbeck disturbance (temporally correlated, Gaussian)
  that is never recorded; command ``uncurl_recurl``.
- ``nominal``: neither (the default of an interactive simulator).

What varies in one execution is a ``HiddenParameters``: it lives inside the Simulator and
goes to the sidecar ``execution.yaml`` for analysis only.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import yaml

from spirob_description import NominalMechanics, RobotDescription, get_profile


def _range(name: str, value) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise ValueError(f"{name} must be a factor range 0 < lo <= hi, got {value}")
    return lo, hi


@dataclass(frozen=True)
class FrictionVariation:
    """Log-uniform multiplicative factors on the nominal values, drawn per link (joints) or
    per cable (tendons) for each execution.

    Args:
        joint_frictionloss_factor: range of joint Coulomb friction factors.
        joint_damping_factor: range of joint viscous damping factors.
        tendon_frictionloss_factor: range of tendon friction loss factors.
    """

    joint_frictionloss_factor: tuple[float, float] = (1.0, 1.0)
    joint_damping_factor: tuple[float, float] = (1.0, 1.0)
    tendon_frictionloss_factor: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _range(f.name, getattr(self, f.name)))


@dataclass(frozen=True)
class Disturbance:
    """Additive tension disturbance per cable: a stationary Ornstein-Uhlenbeck process.

    Args:
        sigma_n: stationary standard deviation (N).
        correlation_time_s: time constant of its autocorrelation exp(-|dt| / tau).
    """

    sigma_n: float = 0.0
    correlation_time_s: float = 0.5

    def __post_init__(self) -> None:
        if not (self.sigma_n >= 0 and math.isfinite(self.sigma_n)):
            raise ValueError(f"disturbance sigma_n must be finite and >= 0, got {self.sigma_n}")
        if not self.correlation_time_s > 0:
            raise ValueError(f"disturbance correlation_time_s must be > 0, got {self.correlation_time_s}")


@dataclass(frozen=True)
class ScenarioConfig:
    """One scenario.

    Args:
        name: the scenario's name (the YAML's stem).
        profiles: command profiles (spirob_description.profiles) of its executions.
        duration_s: length of one recorded execution.
        sample_rate_hz: recording and command rate (the simulator's step).
        substeps: MuJoCo steps per sample.
        q0_rad: initial joint angle of every joint before settling.
        settle_s: time the robot settles under the execution's first command before recording
            starts (it lands on the floor; a long settle gives the curled start).
        friction: per-execution mechanics variation (None: nominal mechanics).
        disturbance: unrecorded tension disturbance (None: none).
        loop_profile: play the profile again from its start at each of its ends, as command_player's
            ``loop`` does, so an execution longer than its profile holds the restarts a lab
            session (and the online demo) puts the robot through: the tensions of a curled arm
            back to their start at once.
        description: what it is, for humans.
    """

    name: str
    profiles: tuple[str, ...] = ("curl",)
    duration_s: float = 6.0
    sample_rate_hz: float = 60.0
    substeps: int = 16
    q0_rad: float = 0.0
    settle_s: float = 0.25
    friction: FrictionVariation | None = None
    disturbance: Disturbance | None = None
    loop_profile: bool = False
    description: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "profiles", tuple(self.profiles))
        if not self.profiles:
            raise ValueError(f"scenario {self.name}: needs at least one command profile")
        for p in self.profiles:
            get_profile(p)  # raises KeyError naming the known profiles
        if not (self.duration_s > 0 and self.sample_rate_hz > 0):
            raise ValueError(f"scenario {self.name}: duration_s ({self.duration_s}) and sample_rate_hz "
                             f"({self.sample_rate_hz}) must be > 0")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"scenario {self.name}: substeps must be a positive integer, got {self.substeps}")
        if self.settle_s < 0:
            raise ValueError(f"scenario {self.name}: settle_s must be >= 0, got {self.settle_s}")
        if not isinstance(self.loop_profile, bool):
            raise ValueError(f"scenario {self.name}: loop_profile must be true or false, got {self.loop_profile!r}")
        if isinstance(self.friction, dict):
            object.__setattr__(self, "friction", FrictionVariation(**self.friction))
        if isinstance(self.disturbance, dict):
            object.__setattr__(self, "disturbance", Disturbance(**self.disturbance))

    @property
    def dt_s(self) -> float:
        return 1.0 / self.sample_rate_hz

    @property
    def n_samples(self) -> int:
        """Samples per execution (joint states at t = 0, dt, ..., duration - dt)."""
        return int(round(self.duration_s * self.sample_rate_hz))

    def sample_hidden(self, rng: np.random.Generator, robot: RobotDescription,
                      mechanics: NominalMechanics) -> "HiddenParameters":
        """Draw the hidden parameters of one execution."""
        n = robot.n_joints
        fv = self.friction or FrictionVariation()

        def factors(rng_range: tuple[float, float], size: int) -> np.ndarray:
            lo, hi = rng_range
            return np.exp(rng.uniform(math.log(lo), math.log(hi), size))

        joint_friction = mechanics.joint_frictionloss(robot) * factors(fv.joint_frictionloss_factor, n)
        joint_damping = mechanics.joint_damping(robot) * factors(fv.joint_damping_factor, n)
        tendon_friction = mechanics.tendon_frictionloss_n * factors(fv.tendon_frictionloss_factor, 2)
        dist = self.disturbance or Disturbance()
        return HiddenParameters(joint_frictionloss_nm=joint_friction, joint_damping_nms_per_rad=joint_damping,
                                tendon_frictionloss_n=tendon_friction, disturbance_sigma_n=dist.sigma_n,
                                disturbance_correlation_time_s=dist.correlation_time_s)

    def profile_time(self, t: np.ndarray, profile_duration_s: float) -> np.ndarray:
        """Execution time -> the profile's own time (wrapped at its end when ``loop_profile``)."""
        return np.mod(t, profile_duration_s) if self.loop_profile else t

    def to_dict(self) -> dict:
        return asdict(self) | {"profiles": list(self.profiles)}

    @classmethod
    def from_dict(cls, data: dict, source: str = "scenario") -> "ScenarioConfig":
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a mapping")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"{source}: unknown keys {unknown}; known: {sorted(known)}")
        return cls(**data)


@dataclass
class HiddenParameters:
    """The mechanics of one execution that the predictor never sees (arrays per link/cable)."""

    joint_frictionloss_nm: np.ndarray
    joint_damping_nms_per_rad: np.ndarray
    tendon_frictionloss_n: np.ndarray
    disturbance_sigma_n: float = 0.0
    disturbance_correlation_time_s: float = 0.5

    def to_dict(self) -> dict:
        return {k: (v.tolist() if isinstance(v, np.ndarray) else float(v)) for k, v in asdict(self).items()}


NOMINAL = ScenarioConfig(name="nominal", profiles=("curl",), description="nominal mechanics, no disturbance")


def _scenario_texts() -> dict[str, tuple[str, str]]:
    """name -> (YAML text, source) of the scenario files shipped with the package."""
    folder = Path(__file__).resolve().parent / "data" / "scenarios"  # not importlib.resources: a
    # test folder of the same name can shadow the package as a namespace package
    return {entry.stem: (entry.read_text(), f"spirob_sim/data/scenarios/{entry.name}")
            for entry in sorted(folder.glob("*.yaml"))}


def scenario_names() -> list[str]:
    return sorted(set(_scenario_texts()) | {NOMINAL.name})


def load_scenario(name_or_path: str | Path) -> ScenarioConfig:
    """A scenario by name (spirob_sim/data/scenarios/<name>.yaml, or ``nominal``) or from a YAML path."""
    text_source = None
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise FileNotFoundError(f"scenario file not found: {path}")
        text_source = (path.read_text(), str(path))
    elif str(name_or_path) == NOMINAL.name:
        return NOMINAL
    else:
        texts = _scenario_texts()
        if str(name_or_path) not in texts:
            raise KeyError(f"unknown scenario {str(name_or_path)!r}; known: {scenario_names()}")
        text_source = texts[str(name_or_path)]
    text, source = text_source
    data = yaml.safe_load(text)
    if isinstance(data, dict):
        data.setdefault("name", Path(source).stem)
    return ScenarioConfig.from_dict(data, source)


__all__ = ["FrictionVariation", "Disturbance", "ScenarioConfig", "HiddenParameters", "NOMINAL",
           "load_scenario", "scenario_names"]
