"""The robot description: the numbers every other package uses, derived from a SpiralDesign.

Conventions: frame ``spirob_base`` has its origin at joint 1 (the fixed base
unit's distal joint) and x along the straight robot. Link i (1..23) runs from joint i to
joint i + 1 (link 23 to the tip); its centre lies on its axis ``link_center_offsets_m[i-1]``
from joint i. Positive joint angles turn counter-clockwise (toward +y, the side of tendon 1).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .spiral import SpiralDesign, UnitShape, unit_shapes

#: Links that carry one of the 18 markers (1-based). Dense on the large proximal links,
#: every other link toward the tip, where a unit (about 5.5 mm, 5 px at 1.1 mm/px) is too
#: small for markers on neighbours to stay apart in the image.
DEFAULT_MARKER_LINKS: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 17, 19, 21, 23)


def joint_names(n: int) -> list[str]:
    return [f"joint_{i}" for i in range(1, n + 1)]


TENDON_NAMES: tuple[str, str] = ("tendon_1", "tendon_2")


@dataclass
class RobotDescription:
    """Geometry, inertia, limits, markers and cable holes of the moving links.

    All arrays are per moving link, base to tip. Distances in metres, angles in radians.
    ``hole_offsets_m`` has one entry per joint plus the tip (n + 1): the cable hole's
    distance from the axis at that face; ``hole_setbacks_m`` the holes' axial distance
    behind each face (the tip knot sits on the tip face: 0).
    """

    joint_names: list[str]
    link_lengths_m: np.ndarray
    link_center_offsets_m: np.ndarray
    link_widths_m: np.ndarray  # (n, 2): proximal, distal face widths
    link_masses_kg: np.ndarray
    link_inertias_kgm2: np.ndarray  # about the link centre, out-of-plane axis
    joint_limits_rad: np.ndarray  # (n, 2)
    marker_links: list[int]
    marker_offsets_m: np.ndarray  # along link i's axis from joint i
    hole_offsets_m: np.ndarray  # (n + 1,)
    hole_setbacks_m: np.ndarray  # (n + 1,)
    base_length_m: float
    base_width_m: float
    design: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("link_lengths_m", "link_center_offsets_m", "link_widths_m", "link_masses_kg",
                     "link_inertias_kgm2", "joint_limits_rad", "marker_offsets_m", "hole_offsets_m",
                     "hole_setbacks_m"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=float))
        n = len(self.joint_names)
        self.marker_links = [int(i) for i in self.marker_links]
        checks = {
            "link_lengths_m": (n,), "link_center_offsets_m": (n,), "link_widths_m": (n, 2),
            "link_masses_kg": (n,), "link_inertias_kgm2": (n,), "joint_limits_rad": (n, 2),
            "marker_offsets_m": (len(self.marker_links),), "hole_offsets_m": (n + 1,),
            "hole_setbacks_m": (n + 1,),
        }
        for name, shape in checks.items():
            arr = getattr(self, name)
            if arr.shape != shape:
                raise ValueError(f"{name} has shape {arr.shape}, expected {shape} for {n} joints")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} contains non-finite values")
        if np.any(self.link_lengths_m <= 0) or np.any(self.link_masses_kg <= 0):
            raise ValueError("link lengths and masses must be positive")
        if np.any(self.joint_limits_rad[:, 0] >= self.joint_limits_rad[:, 1]):
            raise ValueError("every joint needs lower limit < upper limit")
        bad = [i for i in self.marker_links if not 1 <= i <= n]
        if bad or len(set(self.marker_links)) != len(self.marker_links):
            raise ValueError(f"marker_links must be distinct link numbers in 1..{n}, got {self.marker_links}")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def total_length_m(self) -> float:
        return float(self.link_lengths_m.sum())

    @property
    def lower(self) -> np.ndarray:
        return self.joint_limits_rad[:, 0]

    @property
    def upper(self) -> np.ndarray:
        return self.joint_limits_rad[:, 1]

    @classmethod
    def from_design(cls, design: SpiralDesign | None = None,
                    marker_links: tuple[int, ...] = DEFAULT_MARKER_LINKS) -> "RobotDescription":
        design = design or SpiralDesign()
        units: list[UnitShape] = unit_shapes(design)
        base, links = units[0], units[1:]
        n = len(links)
        lengths = np.array([u.length_m for u in links])
        offsets = np.array([u.centroid_x_m() for u in links])
        widths = np.array([[u.proximal_width_m, u.distal_width_m] for u in links])
        mass_per_area = design.thickness_m * design.density_kg_m3
        masses = np.array([u.area_m2() * mass_per_area for u in links])
        # Planar plate: Izz = rho t J_polar (thickness adds nothing about the normal axis).
        inertias = np.array([u.polar_moment_m4() * mass_per_area for u in links])
        lim = design.delta_theta_rad
        limits = np.tile([-lim, lim], (n, 1))
        face_widths = np.append(widths[:, 0], widths[-1, 1])  # joint 1..n faces, then the tip face
        holes = design.hole_fraction * face_widths / 2.0
        setbacks = design.hole_setback * holes * math.tan(design.delta_theta_rad / 2.0)
        setbacks[-1] = 0.0
        marker_offsets = offsets[np.asarray(marker_links, dtype=int) - 1]
        return cls(joint_names=joint_names(n), link_lengths_m=lengths, link_center_offsets_m=offsets,
                   link_widths_m=widths, link_masses_kg=masses, link_inertias_kgm2=inertias,
                   joint_limits_rad=limits, marker_links=list(marker_links), marker_offsets_m=marker_offsets,
                   hole_offsets_m=holes, hole_setbacks_m=setbacks, base_length_m=base.length_m,
                   base_width_m=base.proximal_width_m, design=asdict(design))

    # --- robot.yaml --------------------------------------------------------------------
    def to_dict(self) -> dict:
        out: dict = {}
        for key, value in asdict(self).items():
            out[key] = value.tolist() if isinstance(value, np.ndarray) else value
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "RobotDescription":
        required = set(cls.__dataclass_fields__) - {"design"}
        missing = sorted(required - set(data))
        if missing:
            raise ValueError(f"robot description lacks {missing}")
        unknown = sorted(set(data) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"robot description has unknown keys {unknown}")
        return cls(**data)

    def save_yaml(self, path: str | Path) -> None:
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False))

    @classmethod
    def load_yaml(cls, path: str | Path) -> "RobotDescription":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"robot description not found: {path}")
        data = yaml.safe_load(path.read_text())
        if not isinstance(data, dict):
            raise ValueError(f"{path}: not a robot description mapping")
        return cls.from_dict(data)

    def matches(self, other: "RobotDescription", tol: float = 1e-9) -> bool:
        """Same robot (names, geometry, limits): what a checkpoint and a dataset must share."""
        if self.joint_names != other.joint_names:
            return False
        pairs = [(self.link_lengths_m, other.link_lengths_m),
                 (self.link_center_offsets_m, other.link_center_offsets_m),
                 (self.joint_limits_rad, other.joint_limits_rad)]
        return all(a.shape == b.shape and np.allclose(a, b, atol=tol, rtol=0) for a, b in pairs)


_DEFAULT: RobotDescription | None = None


def default_robot() -> RobotDescription:
    """The paper's two-cable robot (design-tool defaults), built once per process."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = RobotDescription.from_design()
    return _DEFAULT
