"""Marker detection: bright small discs -> sub-pixel centroids (OpenCV, no identities yet).

A white top-hat removes everything wider than a marker (floor, robot body, lighting
gradients), so one threshold relative to the frame's brightest marker works whatever the
exposure. Connected components above it are size- and shape-checked, then each centroid is
the top-hat-weighted mean over the blob and a small margin: the anti-aliased fringe carries
the sub-pixel information that a binary centroid throws away.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .config import DetectorConfig


@dataclass(frozen=True)
class Detections:
    """Blobs that look like markers, in no particular order.

    uv: [K, 2] sub-pixel centroids (u right, v down; pixel centres at integers).
    area_px: [K] thresholded area; contrast: [K] peak top-hat grey level.
    rejected: number of blobs dropped for implausible size or shape.
    """

    uv: np.ndarray
    area_px: np.ndarray
    contrast: np.ndarray
    rejected: int

    def __len__(self) -> int:
        return int(self.uv.shape[0])


class MarkerDetector:
    """Finds marker discs of a known radius (px) in 8-bit grey images."""

    def __init__(self, marker_radius_px: float, config: DetectorConfig | None = None) -> None:
        if not (math.isfinite(marker_radius_px) and marker_radius_px > 0):
            raise ValueError(f"marker_radius_px must be positive, got {marker_radius_px!r}")
        self.config = config or DetectorConfig()
        if self.config.tophat_kernel_px < 2 * marker_radius_px + 2:
            raise ValueError(f"tophat_kernel_px {self.config.tophat_kernel_px} is too small for markers of "
                             f"radius {marker_radius_px:.2f} px (needs >= {2 * marker_radius_px + 2:.1f})")
        self.marker_radius_px = float(marker_radius_px)
        nominal = math.pi * marker_radius_px ** 2
        self.min_area_px = self.config.min_area_fraction * nominal
        self.max_area_px = self.config.max_area_fraction * nominal
        k = self.config.tophat_kernel_px
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))

    def detect(self, gray: np.ndarray) -> Detections:
        """Markers in a 2-D uint8 image; an empty or featureless frame gives no detections."""
        if gray.ndim != 2 or gray.dtype != np.uint8:
            raise ValueError(f"detector needs a 2-D uint8 image, got shape {gray.shape} dtype {gray.dtype}")
        cfg = self.config
        tophat = cv2.morphologyEx(gray, cv2.MORPH_TOPHAT, self._kernel)
        peak = float(tophat.max()) if tophat.size else 0.0
        threshold = max(cfg.min_contrast, cfg.relative_threshold * peak)
        if peak <= threshold:
            return _empty(0)
        mask = (tophat > threshold).astype(np.uint8)
        n_labels, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = stats[1:, cv2.CC_STAT_AREA]
        keep = np.flatnonzero((areas >= self.min_area_px) & (areas <= self.max_area_px)) + 1
        rejected = (n_labels - 1) - keep.size
        height, width = gray.shape
        m = cfg.roi_margin_px
        uv, area, contrast = [], [], []
        for label in keep:
            x, y, w, h = (int(v) for v in stats[label, :4])
            x0, y0, x1, y1 = max(x - m, 0), max(y - m, 0), min(x + w + m, width), min(y + h + m, height)
            roi_labels = labels[y0:y1, x0:x1]
            weights = tophat[y0:y1, x0:x1].astype(np.float64)
            # Pixels of other blobs never count; the margin's own noise floor is removed.
            own = (roi_labels == label) | (roi_labels == 0)
            floor = float(np.median(weights[roi_labels == 0])) if (roi_labels == 0).any() else 0.0
            weights = np.where(own, np.clip(weights - floor, 0.0, None), 0.0)
            total = weights.sum()
            if total <= 0:
                rejected += 1
                continue
            vv, uu = np.mgrid[y0:y1, x0:x1]
            cu = float((weights * uu).sum() / total)
            cv = float((weights * vv).sum() / total)
            du, dv = uu - cu, vv - cv
            cov = np.array([[(weights * du * du).sum(), (weights * du * dv).sum()],
                            [(weights * du * dv).sum(), (weights * dv * dv).sum()]]) / total
            eig = np.linalg.eigvalsh(cov)
            if eig[0] <= 0 or math.sqrt(eig[1] / eig[0]) > cfg.max_elongation:
                rejected += 1
                continue
            uv.append((cu, cv))
            area.append(float(stats[label, cv2.CC_STAT_AREA]))
            contrast.append(float(weights.max() + floor))
        if not uv:
            return _empty(rejected)
        return Detections(np.array(uv), np.array(area), np.array(contrast), int(rejected))


def _empty(rejected: int) -> Detections:
    return Detections(np.zeros((0, 2)), np.zeros(0), np.zeros(0), int(rejected))
