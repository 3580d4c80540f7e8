"""`ros2 run spirob_hardware camera_node`: marker tracking and joint angles from a camera.

Takes images from `camera/image_raw` (sensor_msgs/Image: mono8, bgr8, rgb8, ...; what the
sim node renders and ROS camera drivers publish) or, with `device` set, grabs frames from a
cv2.VideoCapture (a device index such as "0", or a video file) at `rate_hz`. Each frame goes
through spirob_hardware.camera.CameraPipeline and, when the joint angles could be
reconstructed, the node publishes `markers` (PointCloud2, base frame, id = index in the
robot's marker list, valid flag) and `joint_states` (joint_1..joint_23, velocity by backward
difference) with the image's stamp. Bad images (size, encoding, stale stamps) and lost frames
are counted and reported on /diagnostics; the node never stops for them. `missed` counts the
camera periods with no image between two tracked ones (topic input: from the image stamps), so
images lost on the way (a publisher's or this subscription's queue overrun on a loaded host)
are reported, not silent; rejected images count there too.

The image subscription is best effort by default (`image_reliability`), the sensor-data QoS
camera drivers (v4l2_camera, usb_cam) publish with: a reliable subscription would never
match them. Best effort also hears a reliable publisher (the sim's rendered camera), but may
drop fragments of large images; `image_reliability: reliable` asks for every frame there.
Parameters: CameraNodeConfig and the pipeline's `detector.*`, `tracker.*`,
`reconstructor.*` settings, all read once (`ros2 param describe`).
"""
from __future__ import annotations

from spirob_msgs_py.node_main import stop_early

stop_early(__name__, "camera_node")  # clean SIGINT/SIGTERM also while the imports below load

import math
import sys
from dataclasses import dataclass, fields

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Image, JointState, PointCloud2

from spirob_description import default_robot
from spirob_description.camera import CameraCalibration
from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.node_support import NodeParameters, diagnostic_array, diagnostics_publisher, param
from spirob_msgs_py.codecs import BASE_FRAME, encode_joint_state, encode_markers, stamp_to_seconds
from spirob_msgs_py.qos import sensor_qos

from .camera import CameraFrame, CameraPipeline, CameraPipelineConfig, FrameError, ImageError
from .camera.image import frame_to_gray, image_to_gray


@dataclass(frozen=True)
class CameraNodeConfig:
    """The camera node's own parameters (config/camera_node.yaml), read once at start."""

    calibration_file: str = param("", "camera calibration YAML ('' = spirob_description's)")
    device: str = param("", "cv2.VideoCapture index or video file; '' = subscribe to camera/image_raw")
    rate_hz: float = param(20.0, "camera rate (Hz): device grab rate; faster images are skipped",
                           range=(0.1, 1000.0))
    initial_q: list = param([], "known start configuration (23 rad); [] = acquire from the image", item=float)
    frame_id: str = param(BASE_FRAME, "frame of the published markers")
    image_queue_depth: int = param(30, "images the subscription holds while a frame is processed",
                                   range=(1, 10_000))
    image_reliability: str = param("best_effort", "QoS reliability of the image subscription: best_effort "
                                   "(sensor data, what camera drivers publish) or reliable",
                                   choices=("best_effort", "reliable"))
    start_delay_s: float = param(0.0, "wait this long before grabbing from the device (s)", range=(0.0, 3600.0))
    diagnostics_period_s: float = param(1.0, "diagnostics publish period (s)", range=(0.01, 3600.0))

    def __post_init__(self) -> None:
        if self.initial_q and (len(self.initial_q) != 23 or not all(map(math.isfinite, self.initial_q))):
            raise ValueError(f"initial_q must be [] or 23 finite angles (rad), got {len(self.initial_q)} values")

    def image_qos(self) -> QoSProfile:
        if self.image_reliability == "reliable":
            return sensor_qos(self.image_queue_depth)
        qos = QoSProfile(depth=self.image_queue_depth)
        qos.history, qos.reliability = qos_profile_sensor_data.history, qos_profile_sensor_data.reliability
        qos.durability = qos_profile_sensor_data.durability
        return qos


def pipeline_parameters(node: Node) -> CameraPipelineConfig:
    """The pipeline's sections as parameters `detector.*`, `tracker.*`, `reconstructor.*`."""
    defaults = CameraPipelineConfig()
    sections = {}
    for section in ("detector", "tracker", "reconstructor"):
        config = getattr(defaults, section)
        described = {f.name: {"description": f"camera pipeline setting {section}.{f.name} "
                                             f"(spirob_hardware.camera.config.{type(config).__name__})"}
                     for f in fields(config)}
        sections[section] = NodeParameters(node, type(config), defaults=config, prefix=f"{section}.",
                                           overrides=described).config
    return CameraPipelineConfig(**sections)


class CameraNode(Node):
    """Image (topic or device) -> pipeline -> markers + joint_states; diagnostics every period."""

    def __init__(self, **kwargs) -> None:
        super().__init__("camera_node", **kwargs)
        cfg = self.config = NodeParameters(self, CameraNodeConfig).config
        pipeline_config = pipeline_parameters(self)
        device, self.rate_hz, self.frame_id = cfg.device, cfg.rate_hz, cfg.frame_id
        start_delay, diagnostics_period = cfg.start_delay_s, cfg.diagnostics_period_s
        initial_q = cfg.initial_q
        self.robot = default_robot()
        self.calibration = CameraCalibration.load(cfg.calibration_file or None)
        self.pipeline = CameraPipeline(self.calibration, self.robot, pipeline_config,
                                       np.asarray(initial_q, dtype=float) if initial_q else None)
        self.marker_ids = np.arange(len(self.robot.marker_links))
        self.counts = {"frames": 0, "published": 0, "lost": 0, "bad_images": 0, "skipped": 0, "missed": 0}
        self.last_frame: CameraFrame | None = None
        self.last_error = ""
        self.last_input_bad = False
        self.last_stamp: float | None = None
        self.processing_ms: list[float] = []
        self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, sensor_qos())
        self.marker_pub = self.create_publisher(PointCloud2, topics.MARKERS, sensor_qos())
        self.diag_pub = diagnostics_publisher(self)
        self.capture = None
        if device:
            self.capture = _open_capture(device)
            self.grab_timer = self.create_timer(start_delay, self.on_start_grabbing)
            source = f"device {device!r} at {self.rate_hz:g} Hz"
        else:
            self.create_subscription(Image, topics.CAMERA_IMAGE, self.on_image, cfg.image_qos())
            source = f"topic {self.resolve_topic_name(topics.CAMERA_IMAGE)} ({cfg.image_reliability})"
        self.create_timer(diagnostics_period, self.on_diagnostics)
        self.get_logger().info(f"tracking {len(self.marker_ids)} markers from {source}, "
                               f"{self.calibration.width_px}x{self.calibration.height_px} at "
                               f"{self.calibration.mm_per_px} mm/px")

    # ------------------------------------------------------------------ inputs
    def on_image(self, msg: Image) -> None:
        stamp = stamp_to_seconds(msg.header.stamp)
        cal = self.calibration
        if (msg.width, msg.height) != (cal.width_px, cal.height_px):  # said in the image's own encoding
            self.reject(f"image is {msg.width}x{msg.height} {msg.encoding}; the calibration expects "
                        f"{cal.width_px}x{cal.height_px}")
            return
        try:
            gray = image_to_gray(msg.data, msg.width, msg.height, msg.encoding, msg.step, bool(msg.is_bigendian))
        except ImageError as err:
            self.reject(str(err))
            return
        self.track(gray, stamp)

    def on_start_grabbing(self) -> None:
        self.grab_timer.cancel()
        self.grab_timer = self.create_timer(1.0 / self.rate_hz, self.on_grab)

    def on_grab(self) -> None:
        grabbed, frame = self.capture.read()
        stamp = self.get_clock().now().nanoseconds * 1e-9
        if not grabbed:
            self.reject("the capture device gave no frame (disconnected or end of file)")
            return
        try:
            gray = frame_to_gray(frame)
        except ImageError as err:
            self.reject(str(err))
            return
        self.track(gray, stamp)

    # ------------------------------------------------------------------ processing
    def track(self, gray: np.ndarray, stamp: float) -> None:
        try:
            self.pipeline.check_frame(gray, stamp)
            decimate = self.capture is None and self.last_stamp is not None  # a device is grabbed at rate_hz
            if decimate and stamp < self.last_stamp + 0.9 / self.rate_hz:
                self.counts["skipped"] += 1  # an image topic faster than the camera rate: keep rate_hz
                return
            if decimate and stamp > self.last_stamp + 1.5 / self.rate_hz:  # whole camera periods without an image
                self.counts["missed"] += round((stamp - self.last_stamp) * self.rate_hz) - 1
            frame = self.pipeline.process(gray, stamp)
        except FrameError as err:
            self.reject(str(err))
            return
        self.last_stamp = stamp
        self.last_input_bad = False
        self.counts["frames"] += 1
        self.last_frame = frame
        self.processing_ms.append(frame.processing_s * 1e3)
        if not frame.ok:
            self.counts["lost"] += 1
            self.last_error = frame.status
            return
        self.marker_pub.publish(encode_markers(stamp, frame.marker_xy, self.marker_ids, frame.valid, self.frame_id))
        self.joint_pub.publish(encode_joint_state(stamp, self.robot.joint_names, frame.q, frame.qdot))
        self.counts["published"] += 1

    def reject(self, reason: str) -> None:
        """A frame that could not be used: count, log (throttled) and report now."""
        self.counts["bad_images"] += 1
        self.last_error = reason
        self.last_input_bad = True
        self.get_logger().warn(f"frame rejected: {reason}", throttle_duration_sec=5.0)
        self.on_diagnostics()

    # ------------------------------------------------------------------ diagnostics
    def on_diagnostics(self) -> None:
        frame = self.last_frame
        if self.last_input_bad:
            level, message = DiagnosticStatus.WARN, f"frame rejected: {self.last_error}"
        elif frame is None:
            level, message = DiagnosticStatus.OK, "waiting for images"
        else:
            level = DiagnosticStatus.OK if frame.ok else DiagnosticStatus.WARN
            message = frame.status
        recent = self.processing_ms[-100:]
        values = {**{k: str(v) for k, v in self.counts.items()}, "last_error": self.last_error}
        if frame is not None:
            values.update(valid_markers=str(frame.n_valid), detections=str(frame.n_detections),
                          rejected_blobs=str(frame.n_rejected_blobs), residual_px=f"{frame.residual_px:.3f}",
                          processing_ms=f"{frame.processing_s * 1e3:.2f}",
                          processing_ms_mean=f"{float(np.mean(recent)):.2f}", last_stamp_s=f"{frame.stamp_s:.6f}")
        del self.processing_ms[:-100]
        self.diag_pub.publish(diagnostic_array(self, "marker tracking", level, message, values))

    def destroy_node(self) -> None:
        if self.capture is not None:
            self.capture.release()
        super().destroy_node()


def _open_capture(device: str):
    import cv2

    capture = cv2.VideoCapture(int(device) if device.isdigit() else device)
    if not capture.isOpened():
        raise ValueError(f"cannot open capture device {device!r}")
    return capture


def main(args=None) -> int:
    return spin_node("camera_node", CameraNode, args)


if __name__ == "__main__":
    sys.exit(main())
