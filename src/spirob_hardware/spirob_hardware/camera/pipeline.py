"""The camera pipeline: one image in, marker positions and joint angles out (ROS-free).

detect (detection.py) -> identify (tracking.py) -> pixels to base frame (the calibration)
-> reconstruct q (reconstruction.py). Causal: each frame uses only itself and the previous
reconstruction. Per frame the pose is first fitted to the detections matched against the
motion-extrapolated previous pose, then the matching is redone against that fit with a tight
gate (dropping outliers and picking up markers that the wide gate missed) and refitted. If
too few markers match or the fit stays poor, the chain is re-acquired from the base.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from spirob_description import RobotDescription, default_robot, marker_positions
from spirob_description.camera import CameraCalibration

from .config import CameraPipelineConfig
from .detection import Detections, MarkerDetector
from .reconstruction import JointReconstructor, Reconstruction
from .tracking import NONE, acquire_chain, angles_from_chain, assign_markers


class FrameError(ValueError):
    """A frame the pipeline cannot take (wrong size, stale or non-finite stamp); says why."""


@dataclass(frozen=True)
class CameraFrame:
    """The pipeline's result for one image.

    ok: joint angles were reconstructed from this frame (else q is the last good estimate
        and nothing should be published as a measurement).
    q [n] rad; qdot [n] rad/s by backward difference to the previous good frame (None for the
    first one); marker_xy [M, 2] measured base-frame positions (m, NaN where not valid);
    marker_uv [M, 2] pixels (NaN where not valid); valid [M]; residual_px: RMS fit residual;
    status: "tracking", "acquired" or "lost: <why>".
    """

    stamp_s: float
    ok: bool
    q: np.ndarray
    qdot: np.ndarray | None
    marker_xy: np.ndarray
    marker_uv: np.ndarray
    valid: np.ndarray
    residual_px: float
    n_detections: int
    n_rejected_blobs: int
    status: str
    processing_s: float

    @property
    def n_valid(self) -> int:
        return int(self.valid.sum())


@dataclass(frozen=True)
class _Fit:
    index: np.ndarray
    reconstruction: Reconstruction

    @property
    def n_valid(self) -> int:
        return int((self.index != NONE).sum())


class CameraPipeline:
    """Stateful tracker of one camera; ``reset`` forgets the pose (e.g. after a restart)."""

    def __init__(self, calibration: CameraCalibration | None = None, robot: RobotDescription | None = None,
                 config: CameraPipelineConfig | None = None, initial_q: np.ndarray | None = None) -> None:
        self.calibration = calibration or CameraCalibration.load()
        self.robot = robot or default_robot()
        self.config = config or CameraPipelineConfig()
        self.n_markers = len(self.robot.marker_links)
        self.detector = MarkerDetector(self.calibration.marker_radius_m / self.calibration.m_per_px,
                                       self.config.detector)
        self.reconstructor = JointReconstructor(self.robot, self.calibration.m_per_px, self.config.reconstructor)
        self.reset(initial_q)

    def reset(self, initial_q: np.ndarray | None = None) -> None:
        """Start over from ``initial_q`` (a known start configuration) or, if None, straight."""
        n = self.robot.n_joints
        q0 = np.zeros(n) if initial_q is None else np.asarray(initial_q, dtype=float)
        if q0.shape != (n,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"initial_q must be {n} finite angles, got shape {q0.shape}")
        if np.any(q0 < self.robot.lower) or np.any(q0 > self.robot.upper):
            raise ValueError(f"initial_q lies outside the joint limits: {np.round(q0, 3).tolist()}")
        self._q = q0
        self._qdot: np.ndarray | None = None
        self._good_stamp: float | None = None
        self._last_stamp: float | None = None
        self._trusted = initial_q is not None  # a straight guess is only a guess: acquire first

    def process(self, gray: np.ndarray, stamp_s: float) -> CameraFrame:
        """Track one mono8 frame taken at ``stamp_s``; FrameError for frames it cannot take."""
        start = time.perf_counter()
        self.check_frame(gray, stamp_s)
        self._last_stamp = stamp_s
        detections = self.detector.detect(gray)
        fit, status = self._fit(detections, stamp_s)
        frame = self._result(detections, fit, status, stamp_s)
        return replace(frame, processing_s=time.perf_counter() - start)

    def check_frame(self, gray: np.ndarray, stamp_s: float) -> None:
        """FrameError unless ``process`` can take this frame (size, dtype, a stamp after the last)."""
        cal = self.calibration
        if gray.shape != (cal.height_px, cal.width_px) or gray.dtype != np.uint8:
            raise FrameError(f"image must be {cal.width_px}x{cal.height_px} mono8 (the calibration's size), "
                             f"got shape {gray.shape} dtype {gray.dtype}")
        if not math.isfinite(stamp_s):
            raise FrameError(f"image stamp must be finite, got {stamp_s!r}")
        if self._last_stamp is not None and stamp_s <= self._last_stamp:
            raise FrameError(f"image stamp {stamp_s:.6f} s is not after the previous {self._last_stamp:.6f} s")

    # ------------------------------------------------------------------ internals
    def _fit(self, detections: Detections, stamp_s: float) -> tuple[_Fit | None, str]:
        tracker = self.config.tracker
        if len(detections) > tracker.max_detections:
            return None, f"lost: {len(detections)} blobs (> {tracker.max_detections}), not a marker image"
        if len(detections) < tracker.min_valid_markers:
            return None, f"lost: {len(detections)} marker-like blobs (< {tracker.min_valid_markers})"
        xy = self.calibration.pixel_to_base(detections.uv)
        if self._trusted:
            q_pred = self._predict(stamp_s)
            tracked = self._track(detections.uv, xy, q_pred)
            if self._acceptable(tracked) and tracked.n_valid == min(self.n_markers, len(detections)):
                return tracked, "tracking"
            # Blobs left over: markers whose joints moved farther than the gates allow (fast
            # motion next to a hidden marker). The chain walk names them; fit with its identities.
            chain = self._acquire(detections.uv, xy, tracked.reconstruction.q, q_pred)
            best = max((f for f in (tracked, chain) if self._acceptable(f)),
                       key=lambda f: (f.n_valid, -f.reconstruction.residual_px), default=None)
            if best is not None:
                return best, "tracking"
        fit = self._acquire(detections.uv, xy)
        if self._acceptable(fit):
            return fit, "acquired"
        why = "too few markers identified" if fit.n_valid < tracker.min_valid_markers else \
            f"fit residual {fit.reconstruction.residual_px:.2f} px > {tracker.max_residual_px}"
        return None, f"lost: {why}"

    def _predict(self, stamp_s: float) -> np.ndarray:
        q = self._q
        if self.config.tracker.extrapolate and self._qdot is not None and self._good_stamp is not None:
            q = q + self._qdot * (stamp_s - self._good_stamp)
        return np.clip(q, self.robot.lower, self.robot.upper)

    def _track(self, uv: np.ndarray, xy: np.ndarray, q_pred: np.ndarray) -> _Fit:
        tracker = self.config.tracker
        predicted = self.calibration.base_to_pixel(marker_positions(q_pred, self.robot))
        index, _ = assign_markers(predicted, uv, tracker.gate_px)
        first = self._solve(xy, index, q_pred, q_pred)
        return self._refine(uv, xy, first, q_pred)

    def _acquire(self, uv: np.ndarray, xy: np.ndarray, q_init: np.ndarray | None = None,
                 q_prior: np.ndarray | None = None) -> _Fit:
        """Identify markers by walking the chain from the base, then fit. Without ``q_init``
        (no trustworthy pose) the fit starts from a link-by-link guess and has no temporal term."""
        tolerance = 3.0 * self.calibration.m_per_px
        index = acquire_chain(xy, self.robot, tolerance)
        if q_init is None:
            valid = index != NONE
            measured = np.where(valid[:, None], xy[np.where(valid, index, 0)], 0.0)
            q_init = angles_from_chain(measured, valid, self.robot)
        iterations = self.config.reconstructor.acquire_iterations if q_prior is None else None
        temporal = 0.0 if q_prior is None else None
        first = self._solve(xy, index, q_init, q_prior, iterations, temporal_weight=temporal)
        return self._refine(uv, xy, first, q_prior, iterations, temporal_weight=temporal)

    def _refine(self, uv: np.ndarray, xy: np.ndarray, fit: _Fit, q_prior: np.ndarray | None,
                iterations: int | None = None, temporal_weight: float | None = None) -> _Fit:
        """Re-match against the fitted pose and fit again: once with the wide gate (markers the
        first match missed because their joints moved most), then with the tight one (outliers)."""
        for gate in (self.config.tracker.gate_px, self.config.tracker.refine_gate_px):
            fitted = self.calibration.base_to_pixel(marker_positions(fit.reconstruction.q, self.robot))
            index, _ = assign_markers(fitted, uv, gate)
            fit = self._solve(xy, index, fit.reconstruction.q, q_prior, iterations, temporal_weight)
        return fit

    def _solve(self, xy: np.ndarray, index: np.ndarray, q_init: np.ndarray, q_prior: np.ndarray | None,
               iterations: int | None = None, temporal_weight: float | None = None) -> _Fit:
        valid = index != NONE
        measured = np.where(valid[:, None], xy[np.where(valid, index, 0)], 0.0)
        if valid.sum() < 2:
            return _Fit(index, Reconstruction(q_init, float("nan"), np.full(valid.shape, np.nan), 0))
        rec = self.reconstructor.solve(measured, valid, q_init, q_prior, iterations, temporal_weight)
        return _Fit(index, rec)

    def _acceptable(self, fit: _Fit) -> bool:
        tracker = self.config.tracker
        residual = fit.reconstruction.residual_px
        return fit.n_valid >= tracker.min_valid_markers and math.isfinite(residual) \
            and residual <= tracker.max_residual_px

    def _result(self, detections: Detections, fit: _Fit | None, status: str, stamp_s: float) -> CameraFrame:
        m = self.n_markers
        nan = np.full((m, 2), np.nan)
        if fit is None:
            self._qdot = None  # no motion estimate across a lost frame
            return CameraFrame(stamp_s, False, self._q.copy(), None, nan, nan.copy(), np.zeros(m, bool),
                               float("nan") if fit is None else fit.reconstruction.residual_px,
                               len(detections), detections.rejected, status, 0.0)
        valid = fit.index != NONE
        uv = nan.copy()
        uv[valid] = detections.uv[fit.index[valid]]
        xy = nan.copy()
        xy[valid] = self.calibration.pixel_to_base(uv[valid])
        q = fit.reconstruction.q
        qdot = None
        if self._good_stamp is not None and self._trusted:
            qdot = (q - self._q) / (stamp_s - self._good_stamp)
        self._q, self._qdot, self._good_stamp, self._trusted = q.copy(), qdot, stamp_s, True
        return CameraFrame(stamp_s, True, q.copy(), None if qdot is None else qdot.copy(), xy, uv, valid,
                           fit.reconstruction.residual_px, len(detections), detections.rejected, status, 0.0)
