"""Nominal mechanics (spirob_description/data/mechanics.yaml) as a typed dataclass, expanded per joint.

Per-joint values taper from base to tip by powers of beta, as in the SpiRob design tool
(stiffness ~ beta^-2, damping and friction ~ beta^-1 per unit): ``value_i = base * beta^(-p (i-1))``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np
import yaml

from .robot import RobotDescription


@dataclass(frozen=True)
class NominalMechanics:
    """Args: see spirob_description/data/mechanics.yaml, which documents each value's source."""

    joint_stiffness_base_nm_per_rad: float = 0.40
    stiffness_taper_power: float = 2.0
    adjacent_coupling_fraction: float = 0.10
    joint_damping_base_nms_per_rad: float = 0.012
    damping_taper_power: float = 1.0
    joint_frictionloss_base_nm: float = 0.002
    frictionloss_taper_power: float = 1.0
    tendon_frictionloss_n: float = 0.2
    q_ref_rad: float = 0.0
    pretension_n: float = 0.5
    tension_max_n: float = 40.0
    winch_radius_m: float = 0.015
    surface_friction: float = 0.2
    limit_margin_rad: float = 0.005
    limit_stiffness_gain: float = 30.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not np.isfinite(v):
                raise ValueError(f"mechanics.{f.name} must be finite, got {v}")
            if f.name != "q_ref_rad" and v < 0:
                raise ValueError(f"mechanics.{f.name} must be >= 0, got {v}")
        if not 0 < self.pretension_n < self.tension_max_n:
            raise ValueError(f"need 0 < pretension_n ({self.pretension_n}) < tension_max_n ({self.tension_max_n})")
        if self.winch_radius_m <= 0:
            raise ValueError(f"winch_radius_m must be > 0, got {self.winch_radius_m}")

    @staticmethod
    def _taper(base: float, power: float, robot: RobotDescription) -> np.ndarray:
        beta = float(np.exp(robot.design.get("b", 0.1764) * robot.design.get("delta_theta_rad", np.pi / 6)))
        return base * beta ** (-power * np.arange(robot.n_joints))

    def joint_stiffness(self, robot: RobotDescription) -> np.ndarray:
        return self._taper(self.joint_stiffness_base_nm_per_rad, self.stiffness_taper_power, robot)

    def coupling_stiffness(self, robot: RobotDescription) -> np.ndarray:
        """Stiffness of the elastic layer between neighbouring joints i, i+1 ((n - 1,), N m/rad)."""
        k = self.joint_stiffness(robot)
        return self.adjacent_coupling_fraction * np.minimum(k[:-1], k[1:])

    def joint_damping(self, robot: RobotDescription) -> np.ndarray:
        return self._taper(self.joint_damping_base_nms_per_rad, self.damping_taper_power, robot)

    def joint_frictionloss(self, robot: RobotDescription) -> np.ndarray:
        return self._taper(self.joint_frictionloss_base_nm, self.frictionloss_taper_power, robot)

    def q_ref(self, robot: RobotDescription) -> np.ndarray:
        return np.full(robot.n_joints, self.q_ref_rad)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "NominalMechanics":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"mechanics: unknown keys {unknown}; known: {sorted(known)}")
        return cls(**{k: float(v) for k, v in data.items()})

    @classmethod
    def load(cls, path: str | Path | None = None) -> "NominalMechanics":
        """Load a mechanics YAML; with no path, the nominal file shipped with the package."""
        if path is None:
            text = resources.files("spirob_description").joinpath("data/mechanics.yaml").read_text()
            source = "spirob_description/data/mechanics.yaml"
        else:
            path = Path(path)
            if not path.is_file():
                raise FileNotFoundError(f"mechanics file not found: {path}")
            text, source = path.read_text(), str(path)
        data = yaml.safe_load(text)
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a mapping of mechanics values")
        return cls.from_dict(data)
