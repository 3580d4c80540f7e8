"""Typed settings of the marker-tracking pipeline, loaded in one place (node parameters, bench)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields


def _positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{owner}.{name} must be positive and finite, got {value!r}")


def _non_negative(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{owner}.{name} must be >= 0 and finite, got {value!r}")


@dataclass(frozen=True)
class DetectorConfig:
    """Args:
        tophat_kernel_px: side of the square structuring element of the white top-hat that
            removes the floor and the robot body (anything wider than this) and keeps the small
            bright marker discs; must exceed a blurred marker's diameter.
        min_contrast: smallest top-hat grey level (0..255) a marker pixel may have.
        relative_threshold: a pixel is a marker candidate above this fraction of the frame's
            brightest marker contrast (robust to exposure), but never below ``min_contrast``.
        min_area_fraction, max_area_fraction: accepted blob area relative to the nominal disc
            area pi r^2 (px^2); smaller is noise, larger is a reflection or two merged markers.
        max_elongation: largest accepted ratio of the blob's principal axes (a disc: 1).
        window_margin_px: the sub-pixel centroid weighs the pixels within the marker radius
            plus this margin (the anti-aliased and blurred fringe) of the blob's centre.
        centroid_floor_fraction: window pixels below this fraction of the blob's peak carry no
            weight (keeps the edge of the thin tip, which the top-hat lets through, out).
    """

    tophat_kernel_px: int = 9
    min_contrast: float = 40.0
    relative_threshold: float = 0.4
    min_area_fraction: float = 0.25
    max_area_fraction: float = 4.0
    max_elongation: float = 2.2
    window_margin_px: float = 1.5
    centroid_floor_fraction: float = 0.3

    def __post_init__(self) -> None:
        if self.tophat_kernel_px < 3 or self.tophat_kernel_px % 2 == 0:
            raise ValueError(f"DetectorConfig.tophat_kernel_px must be odd and >= 3, got {self.tophat_kernel_px}")
        if not 0 < self.min_contrast < 255:
            raise ValueError(f"DetectorConfig.min_contrast must be in (0, 255), got {self.min_contrast}")
        if not 0 < self.relative_threshold < 1:
            raise ValueError(f"DetectorConfig.relative_threshold must be in (0, 1), got {self.relative_threshold}")
        _positive("DetectorConfig", min_area_fraction=self.min_area_fraction,
                  max_area_fraction=self.max_area_fraction)
        if self.min_area_fraction >= self.max_area_fraction:
            raise ValueError(f"DetectorConfig: min_area_fraction {self.min_area_fraction} must be below "
                             f"max_area_fraction {self.max_area_fraction}")
        if not self.max_elongation >= 1:
            raise ValueError(f"DetectorConfig.max_elongation must be >= 1, got {self.max_elongation}")
        if not 0 <= self.centroid_floor_fraction < 1:
            raise ValueError(f"DetectorConfig.centroid_floor_fraction must be in [0, 1), got "
                             f"{self.centroid_floor_fraction}")
        if not (math.isfinite(self.window_margin_px) and self.window_margin_px >= 0):
            raise ValueError(f"DetectorConfig.window_margin_px must be >= 0, got {self.window_margin_px}")


@dataclass(frozen=True)
class TrackerConfig:
    """Args:
        gate_px: a detection farther than this from a marker's predicted pixel cannot be that
            marker (first assignment, against the motion-extrapolated previous pose).
        refine_gate_px: tighter gate of the second assignment, against the pose fitted to the
            first one; detections beyond it are dropped as outliers.
        min_valid_markers: fewer valid markers than this: the frame gives no joint angles.
        max_residual_px: RMS marker residual above this means tracking is lost (re-acquire).
        extrapolate: predict markers with the previous joint velocity (constant velocity).
        max_detections: more blobs than this is not a marker image (glare, garbage): lost.
    """

    gate_px: float = 12.0
    refine_gate_px: float = 3.0
    min_valid_markers: int = 8
    max_residual_px: float = 1.5
    extrapolate: bool = True
    max_detections: int = 60

    def __post_init__(self) -> None:
        if self.max_detections < 1:
            raise ValueError(f"TrackerConfig.max_detections must be >= 1, got {self.max_detections}")
        _positive("TrackerConfig", gate_px=self.gate_px, refine_gate_px=self.refine_gate_px,
                  max_residual_px=self.max_residual_px)
        if self.min_valid_markers < 2:
            raise ValueError(f"TrackerConfig.min_valid_markers must be >= 2, got {self.min_valid_markers}")


@dataclass(frozen=True)
class ReconstructorConfig:
    """Args:
        marker_sigma_px: expected centroid noise; marker residuals are divided by it.
        smoothness_weight: weight of (q_{i+1} - q_i) (per rad, in units of marker_sigma):
            fills joints between markers with the smoothest bend.
        temporal_weight: weight of (q - q_prior) to the previous frame's (extrapolated) pose:
            keeps joints without marker evidence where they were.
        max_iterations, tolerance_rad: Levenberg-Marquardt stops after this many iterations or
            when the step is below the tolerance.
        acquire_iterations: iteration budget when starting without a previous frame.
    """

    marker_sigma_px: float = 0.3
    smoothness_weight: float = 10.0
    temporal_weight: float = 0.05
    max_iterations: int = 12
    tolerance_rad: float = 1e-4
    acquire_iterations: int = 60

    def __post_init__(self) -> None:
        _positive("ReconstructorConfig", marker_sigma_px=self.marker_sigma_px, tolerance_rad=self.tolerance_rad)
        _non_negative("ReconstructorConfig", smoothness_weight=self.smoothness_weight,
                      temporal_weight=self.temporal_weight)
        if self.max_iterations < 1 or self.acquire_iterations < 1:
            raise ValueError(f"ReconstructorConfig: iteration counts must be >= 1, got "
                             f"{self.max_iterations}, {self.acquire_iterations}")


@dataclass(frozen=True)
class CameraPipelineConfig:
    """Everything the pipeline needs beyond the robot and the calibration."""

    detector: DetectorConfig = field(default_factory=DetectorConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    reconstructor: ReconstructorConfig = field(default_factory=ReconstructorConfig)

    @classmethod
    def from_flat(cls, values: dict) -> "CameraPipelineConfig":
        """From flat ``section.key`` names (ROS parameters such as ``tracker.gate_px``)."""
        sections = {"detector": DetectorConfig, "tracker": TrackerConfig, "reconstructor": ReconstructorConfig}
        parts: dict[str, dict] = {name: {} for name in sections}
        for key, value in values.items():
            section, _, name = key.partition(".")
            if section not in sections or name not in {f.name for f in fields(sections[section])}:
                raise ValueError(f"unknown camera pipeline setting {key!r}; known: "
                                 f"{sorted(flat_defaults())}")
            parts[section][name] = value
        return cls(**{name: sections[name](**parts[name]) for name in sections})


def flat_defaults() -> dict[str, object]:
    """Default settings as flat ``section.key`` names (what the node declares as parameters)."""
    config = CameraPipelineConfig()
    return {f"{section}.{f.name}": getattr(getattr(config, section), f.name)
            for section in ("detector", "tracker", "reconstructor")
            for f in fields(getattr(config, section))}
