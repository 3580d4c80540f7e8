"""Log-spiral geometry of the two-cable SpiRob (Wang, Freris, Wei, Device 2025; design tool defaults).

The robot is cut from the outer spiral rho(theta) = a exp(b theta) by rays every delta_theta.
Unit ``k`` (k = 0 at the tip) spans theta in [k dtheta, (k+1) dtheta]; its width at a ray is
the gap between the spiral and its next turn, and its axis is the central spiral
rho_c = a1 exp(b theta). Because consecutive units are similar (ratio beta = exp(b dtheta)),
every quantity here is derived from (a, b, dtheta, n_units) rather than typed in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SpiralDesign:
    """Design parameters of a planar SpiRob.

    Args:
        a_m: outer-spiral scale a (m); design-tool default 4.95 mm.
        b: spiral rate b = cot(psi); design-tool default 0.1764.
        delta_theta_rad: angle between cutting rays (30 deg); also the joint range.
        n_units: units including the fixed base unit (24 for theta_max = 6 pi).
        hole_fraction: cable hole offset as a fraction of the local half-width. One value
            for every unit keeps the design self-similar, so the moment arms shrink by 1/beta
            per joint; 0.81 reproduces the published arms (about 34 mm at the base joint,
            4.5 mm at the tip joint).
        hole_setback: how far behind a unit face a cable hole sits, in units of
            h tan(dtheta / 2) (the half-gap at that offset); > 1 keeps the two holes of a
            closed joint apart so tendon lengths stay smooth up to the joint limits.
        thickness_m: planar (out-of-plane) thickness of every unit. Not published;
            assumed 10 mm (untuned), it sets masses and inertias only.
        density_kg_m3: TPU 95A, about 1200 kg/m^3.
    """

    a_m: float = 4.95e-3
    b: float = 0.1764
    delta_theta_rad: float = math.pi / 6.0
    n_units: int = 24
    hole_fraction: float = 0.81
    hole_setback: float = 1.5
    thickness_m: float = 0.010
    density_kg_m3: float = 1200.0

    def __post_init__(self) -> None:
        if not (self.a_m > 0 and self.b > 0 and 0 < self.delta_theta_rad < math.pi):
            raise ValueError(f"invalid spiral: a={self.a_m}, b={self.b}, dtheta={self.delta_theta_rad}")
        if self.n_units < 2:
            raise ValueError(f"n_units must be >= 2, got {self.n_units}")
        if not 0.0 < self.hole_fraction < 1.0:
            raise ValueError(f"hole_fraction must be in (0, 1), got {self.hole_fraction}")

    @property
    def beta(self) -> float:
        """Scale ratio between consecutive units, exp(b dtheta)."""
        return math.exp(self.b * self.delta_theta_rad)

    @property
    def a1_m(self) -> float:
        """Central-spiral scale a1 = (a / 2)(exp(2 pi b) + 1)."""
        return 0.5 * self.a_m * (math.exp(2.0 * math.pi * self.b) + 1.0)

    def width(self, theta: np.ndarray | float) -> np.ndarray:
        """Unit width delta(theta) = a (exp(b (theta + 2 pi)) - exp(b theta)), m."""
        theta = np.asarray(theta, dtype=float)
        return self.a_m * (np.exp(self.b * (theta + 2.0 * math.pi)) - np.exp(self.b * theta))

    def central_radius(self, theta: np.ndarray | float) -> np.ndarray:
        return self.a1_m * np.exp(self.b * np.asarray(theta, dtype=float))

    def chord(self, theta0: np.ndarray | float, theta1: np.ndarray | float) -> np.ndarray:
        """Straight distance between the central-spiral points on two rays (a rigid unit's axis)."""
        r0, r1 = self.central_radius(theta0), self.central_radius(theta1)
        return np.sqrt(r0**2 + r1**2 - 2.0 * r0 * r1 * np.cos(np.asarray(theta1) - np.asarray(theta0)))

    def ray_angles(self) -> np.ndarray:
        """Ray angles from the base (largest theta) to the tip (theta = 0), n_units + 1 values."""
        return self.delta_theta_rad * np.arange(self.n_units, -1, -1, dtype=float)


@dataclass(frozen=True)
class UnitShape:
    """One rigid unit in its straight local frame: x from the proximal (base-side) face along
    the axis, y across. The outline is the trapezoid between the two face widths."""

    length_m: float
    proximal_width_m: float
    distal_width_m: float

    def outline(self) -> np.ndarray:
        """Counter-clockwise trapezoid corners, (4, 2)."""
        w0, w1, L = self.proximal_width_m / 2, self.distal_width_m / 2, self.length_m
        return np.array([[0.0, -w0], [L, -w1], [L, w1], [0.0, w0]])

    def area_m2(self) -> float:
        return 0.5 * (self.proximal_width_m + self.distal_width_m) * self.length_m

    def centroid_x_m(self) -> float:
        """Centroid distance from the proximal face (on the axis by symmetry)."""
        w0, w1 = self.proximal_width_m, self.distal_width_m
        return self.length_m * (w0 + 2.0 * w1) / (3.0 * (w0 + w1))

    def polar_moment_m4(self) -> float:
        """Second moment of area about the out-of-plane axis through the centroid."""
        return polygon_polar_moment(self.outline(), (self.centroid_x_m(), 0.0))


def polygon_polar_moment(poly: np.ndarray, about: tuple[float, float]) -> float:
    """Area polar moment (Ixx + Iyy) of a simple polygon about a point (shoelace formulas)."""
    p = np.asarray(poly, dtype=float) - np.asarray(about, dtype=float)
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    ixx = np.sum(cross * (y**2 + y * yn + yn**2)) / 12.0
    iyy = np.sum(cross * (x**2 + x * xn + xn**2)) / 12.0
    return float(abs(ixx + iyy))


def unit_shapes(design: SpiralDesign) -> list[UnitShape]:
    """All units from the base (index 0, fixed) to the tip (index n_units - 1)."""
    rays = design.ray_angles()
    widths = design.width(rays)
    lengths = design.chord(rays[1:], rays[:-1])
    return [UnitShape(float(lengths[u]), float(widths[u]), float(widths[u + 1])) for u in range(design.n_units)]
