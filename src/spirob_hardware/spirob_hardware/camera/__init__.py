"""Camera marker tracking and causal joint-angle reconstruction (ROS-free core)."""
from .config import CameraPipelineConfig, DetectorConfig, ReconstructorConfig, TrackerConfig, flat_defaults
from .detection import Detections, MarkerDetector
from .image import ImageError, image_to_gray
from .pipeline import CameraFrame, CameraPipeline, FrameError
from .reconstruction import JointReconstructor, Reconstruction
from .tracking import acquire_chain, angles_from_chain, assign_markers

__all__ = [
    "CameraPipelineConfig", "DetectorConfig", "ReconstructorConfig", "TrackerConfig", "flat_defaults",
    "Detections", "MarkerDetector", "ImageError", "image_to_gray", "CameraFrame", "CameraPipeline",
    "FrameError", "JointReconstructor", "Reconstruction", "acquire_chain", "angles_from_chain",
    "assign_markers",
]
