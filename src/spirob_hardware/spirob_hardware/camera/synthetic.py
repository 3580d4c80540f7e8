"""A small OpenCV stand-in for the simulator's camera: frames with known marker centroids.

Used by the unit tests (and by bench/bench_camera.py when spirob_sim's renderer is missing).
It draws what the sim renders: links as dark grey quadrilaterals on a darker floor and the
markers as white discs at ``base_to_pixel(marker_positions(q))``, anti-aliased by drawing at
``supersample`` times the resolution and averaging down (area coverage, so centroids stay
exact), then optional Gaussian blur and noise. Hidden markers are not drawn (fully occluded);
half-covered markers get the robot's grey over one half.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from spirob_description import RobotDescription, default_robot, joint_positions, marker_positions
from spirob_description.camera import CameraCalibration


@dataclass(frozen=True)
class SyntheticStyle:
    """Grey levels (0..255), blur sigma (px), noise sigma (grey levels), supersampling factor."""

    floor: float = 25.0
    body: float = 70.0
    marker: float = 235.0
    blur_sigma_px: float = 0.6
    noise_sigma: float = 3.0
    supersample: int = 4


class SyntheticCamera:
    """Renders mono8 frames of the robot at joint angles q, seen by ``calibration``."""

    def __init__(self, calibration: CameraCalibration | None = None, robot: RobotDescription | None = None,
                 style: SyntheticStyle | None = None) -> None:
        self.calibration = calibration or CameraCalibration.load()
        self.robot = robot or default_robot()
        self.style = style or SyntheticStyle()

    def marker_pixels(self, q: np.ndarray) -> np.ndarray:
        """True marker centroids [18, 2] (px) at q."""
        return self.calibration.base_to_pixel(marker_positions(np.asarray(q, float), self.robot))

    def render(self, q: np.ndarray, hidden: tuple[int, ...] = (), half_covered: tuple[int, ...] = (),
               rng: np.random.Generator | None = None) -> np.ndarray:
        """One frame [H, W] uint8; ``hidden``/``half_covered`` are marker indices (0-based)."""
        s, cal, st = self.style.supersample, self.calibration, self.style
        big = np.full((cal.height_px * s, cal.width_px * s), st.floor, np.float32)
        joints = joint_positions(np.asarray(q, float), self.robot)
        half_widths = self.robot.link_widths_m / 2.0
        for i in range(self.robot.n_joints):
            start, end = joints[i], joints[i + 1]
            axis = (end - start) / np.linalg.norm(end - start)
            normal = np.array([-axis[1], axis[0]])
            corners = np.array([start + normal * half_widths[i, 0], end + normal * half_widths[i, 1],
                                end - normal * half_widths[i, 1], start - normal * half_widths[i, 0]])
            cv2.fillConvexPoly(big, self._to_big(corners), st.body, cv2.LINE_8, shift=4)
        image = cv2.resize(big, (cal.width_px, cal.height_px), interpolation=cv2.INTER_AREA)
        radius = cal.marker_radius_m / cal.m_per_px
        for k, (u, v) in enumerate(self.marker_pixels(q)):
            if k not in hidden:
                _paint_disc(image, u, v, radius, st.marker, cover_left=k in half_covered)
        if st.blur_sigma_px > 0:
            image = cv2.GaussianBlur(image, (0, 0), st.blur_sigma_px)
        if st.noise_sigma > 0:
            rng = rng or np.random.default_rng()
            image = image + rng.normal(0.0, st.noise_sigma, image.shape).astype(np.float32)
        return np.clip(np.rint(image), 0, 255).astype(np.uint8)

    def _to_big(self, points: np.ndarray) -> np.ndarray:
        """Base points (m) -> supersampled fixed-point (4 fractional bits) vertices.

        Pixel centre u maps to supersampled coordinate (u + 0.5) * s - 0.5, so area
        averaging by INTER_AREA puts the shape back at exactly u.
        """
        uv = self.calibration.base_to_pixel(points)
        s = self.style.supersample
        return np.rint(((uv + 0.5) * s - 0.5) * 16).astype(np.int32)


_SUB = (np.arange(16) + 0.5) / 16 - 0.5  # 16 x 16 sample points per pixel


def _paint_disc(image: np.ndarray, u: float, v: float, radius: float, level: float, cover_left: bool) -> None:
    """Blend a disc into ``image`` by its exact (16 x 16 sampled) area coverage of each pixel;
    ``cover_left`` keeps only the half right of the centre (the other half is occluded)."""
    u0, v0 = int(np.floor(u - radius - 1)), int(np.floor(v - radius - 1))
    u1, v1 = int(np.ceil(u + radius + 1)) + 1, int(np.ceil(v + radius + 1)) + 1
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, image.shape[1]), min(v1, image.shape[0])
    if u0 >= u1 or v0 >= v1:
        return
    pu = np.arange(u0, u1)[None, :, None, None] + _SUB[None, None, None, :]
    pv = np.arange(v0, v1)[:, None, None, None] + _SUB[None, None, :, None]
    inside = (pu - u) ** 2 + (pv - v) ** 2 <= radius ** 2
    if cover_left:
        inside &= pu >= u
    coverage = inside.mean(axis=(2, 3))
    patch = image[v0:v1, u0:u1]
    patch += coverage.astype(np.float32) * (level - patch)
