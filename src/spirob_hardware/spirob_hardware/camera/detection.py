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
        n_labels, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        areas = stats[1:, cv2.CC_STAT_AREA]
        keep = np.flatnonzero((areas >= self.min_area_px) & (areas <= self.max_area_px)) + 1
        rejected = (n_labels - 1) - keep.size
        if keep.size == 0:
            return _empty(rejected)
        radius = self.marker_radius_px + cfg.window_margin_px
        centres = centroids[keep]
        for _ in range(2):  # re-centre once: the window must not lean towards the binary centroid
            centres, cov, peak, ok = _weighted_centroids(tophat, labels, keep, centres, radius,
                                                         cfg.centroid_floor_fraction)
        eig = np.linalg.eigvalsh(cov)
        with np.errstate(divide="ignore", invalid="ignore"):
            round_enough = (eig[:, 0] > 0) & (np.sqrt(eig[:, 1] / eig[:, 0]) <= cfg.max_elongation)
        good = ok & round_enough
        rejected += int((~good).sum())
        uv = centres[good]
        area = stats[keep[good], cv2.CC_STAT_AREA].astype(float)
        contrast = peak[good]
        return Detections(uv, area, contrast, int(rejected))


def _weighted_centroids(tophat: np.ndarray, labels: np.ndarray, blob_labels: np.ndarray, centres: np.ndarray,
                        radius: float, floor_fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Top-hat-weighted centroids [K, 2], covariances [K, 2, 2], peaks [K] and ok flags [K] over
    a disc window of ``radius`` around each of the K ``centres`` (all blobs at once).

    Pixels of other blobs never count, and the window keeps the faint fringes of close
    neighbours (tip markers are about 8 px apart) out; each window's background level (median
    outside the disc) is removed so noise does not pull towards the window centre.
    """
    height, width = tophat.shape
    half = int(math.ceil(radius)) + 1
    offsets = np.arange(-half, half + 1)
    corner = np.rint(centres).astype(np.intp)
    us = corner[:, 0, None] + offsets  # [K, S]
    vs = corner[:, 1, None] + offsets
    inside_image = ((vs >= 0) & (vs < height))[:, :, None] & ((us >= 0) & (us < width))[:, None, :]
    rows, cols = np.clip(vs, 0, height - 1)[:, :, None], np.clip(us, 0, width - 1)[:, None, :]
    values = tophat[rows, cols].astype(np.float64)  # [K, S, S]
    window_labels = labels[rows, cols]
    du = us[:, None, :] - centres[:, 0, None, None]
    dv = vs[:, :, None] - centres[:, 1, None, None]
    in_disc = (du ** 2 + dv ** 2 <= radius ** 2) & inside_image
    background = ~in_disc & (window_labels == 0) & inside_image
    # Median of each window's background pixels (lower median; none -> 0), without nanmedian's cost.
    k = len(centres)
    ordered = np.sort(np.where(background, values, np.inf).reshape(k, -1), axis=1)
    count = background.reshape(k, -1).sum(axis=1)
    floor = np.where(count > 0, ordered[np.arange(k), np.maximum(count - 1, 0) // 2], 0.0)
    peaks = values.reshape(k, -1).max(axis=1)
    floor = np.maximum(floor, floor_fraction * peaks)[:, None, None]
    own = in_disc & ((window_labels == blob_labels[:, None, None]) | (window_labels == 0))
    weights = np.where(own, np.clip(values - floor, 0.0, None), 0.0)
    total = weights.sum(axis=(1, 2))
    ok = total > 0
    safe = np.where(ok, total, 1.0)
    mu_u = (weights * us[:, None, :]).sum(axis=(1, 2)) / safe
    mu_v = (weights * vs[:, :, None]).sum(axis=(1, 2)) / safe
    eu = us[:, None, :] - mu_u[:, None, None]
    ev = vs[:, :, None] - mu_v[:, None, None]
    cuu = (weights * eu * eu).sum(axis=(1, 2)) / safe
    cuv = (weights * eu * ev).sum(axis=(1, 2)) / safe
    cvv = (weights * ev * ev).sum(axis=(1, 2)) / safe
    cov = np.stack([np.stack([cuu, cuv], -1), np.stack([cuv, cvv], -1)], -2)
    mu = np.where(ok[:, None], np.stack([mu_u, mu_v], -1), centres)
    return mu, cov, peaks, ok


def _empty(rejected: int) -> Detections:
    return Detections(np.zeros((0, 2)), np.zeros(0), np.zeros(0), int(rejected))
