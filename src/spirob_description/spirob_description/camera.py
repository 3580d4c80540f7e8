"""The fixed top-down camera that watches the markers: pixel <-> base-frame mapping.

The robot moves in a plane, so a fronto-parallel camera is a planar similarity: a scale
(nominal 1.1119 mm per pixel, the paper's setup), an in-plane rotation and the pixel of the
base origin. Pixel coordinates follow OpenCV: (u right, v down), (0, 0) is the centre of the
top-left pixel. The simulator renders with exactly this calibration (an orthographic camera),
and the camera pipeline inverts it; a lab calibrates these numbers for its own camera.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from importlib import resources
from pathlib import Path

import numpy as np
import yaml


@dataclass(frozen=True)
class CameraCalibration:
    """Args:
        width_px, height_px: image size.
        mm_per_px: metric scale in the robot plane.
        yaw_rad: angle of the base x axis in the image, measured from +u toward +v
            (pi/2: the straight robot points down the image and base +y is to the right).
        origin_u_px, origin_v_px: pixel of the base-frame origin (joint 1).
        marker_radius_m: radius of the white marker discs on the links.
        rate_hz: frame rate of the camera (the paper aligns recordings at 20 Hz).
    """

    width_px: int = 640
    height_px: int = 480
    mm_per_px: float = 1.1119
    yaw_rad: float = math.pi / 2
    origin_u_px: float = 319.5
    origin_v_px: float = 55.0
    marker_radius_m: float = 0.0022
    rate_hz: float = 20.0

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(f"image size must be positive, got {self.width_px}x{self.height_px}")
        if not (self.mm_per_px > 0 and math.isfinite(self.mm_per_px)):
            raise ValueError(f"mm_per_px must be positive, got {self.mm_per_px}")
        if not self.marker_radius_m > 0 or not self.rate_hz > 0:
            raise ValueError("marker_radius_m and rate_hz must be positive")

    @property
    def m_per_px(self) -> float:
        return self.mm_per_px * 1e-3

    def matrix(self) -> np.ndarray:
        """2x2 map from base xy (m) to pixel offsets. The diag(1, -1) turns the base plane
        (seen from above, y left of x) into image axes (v down); then rotate by yaw."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return np.array([[c, -s], [s, c]]) @ np.diag([1.0, -1.0]) / self.m_per_px

    def base_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        return xy @ self.matrix().T + np.array([self.origin_u_px, self.origin_v_px])

    def pixel_to_base(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, dtype=float) - np.array([self.origin_u_px, self.origin_v_px])
        return uv @ np.linalg.inv(self.matrix()).T

    def image_center_base(self) -> np.ndarray:
        """Base-frame point seen at the image centre (where the sim places its camera)."""
        return self.pixel_to_base(np.array([(self.width_px - 1) / 2.0, (self.height_px - 1) / 2.0]))

    def view_height_m(self) -> float:
        """Metric extent of the image's height (an orthographic camera's fovy in MuJoCo)."""
        return self.height_px * self.m_per_px

    def image_axes_in_base(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit base-frame directions of the image's +u (right) and -v (up) axes."""
        inv = np.linalg.inv(self.matrix())
        right = inv @ np.array([1.0, 0.0])
        up = inv @ np.array([0.0, -1.0])
        return right / np.linalg.norm(right), up / np.linalg.norm(up)

    @classmethod
    def load(cls, path: str | Path | None = None) -> "CameraCalibration":
        if path is None:
            text = resources.files("spirob_description").joinpath("data/camera.yaml").read_text()
        else:
            path = Path(path)
            if not path.is_file():
                raise FileNotFoundError(f"camera calibration not found: {path}")
            text = path.read_text()
        data = yaml.safe_load(text) or {}
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"camera calibration: unknown keys {unknown}; known: {sorted(known)}")
        return cls(**data)

    def to_dict(self) -> dict:
        return asdict(self)
