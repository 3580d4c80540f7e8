"""`ros2 run spirob_hardware camera_node`: marker tracking and joint angles from a camera.

Takes images from `camera/image_raw` (sensor_msgs/Image: mono8, bgr8, rgb8, ...; what the
sim node renders and ROS camera drivers publish) or, with `device` set, grabs frames from a
cv2.VideoCapture (a device index such as "0", or a video file) at `rate_hz`. Each frame goes
through spirob_hardware.camera.CameraPipeline and, when the joint angles could be
reconstructed, the node publishes `markers` (PointCloud2, base frame, id = index in the
robot's marker list, valid flag) and `joint_states` (joint_1..joint_23, velocity by backward
difference) with the image's stamp. Bad images (size, encoding, stale stamps) and lost frames
are counted and reported on `diagnostics`; the node never stops for them.
"""
from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState, PointCloud2
from std_msgs.msg import Header

from spirob_description import default_robot
from spirob_description.camera import CameraCalibration
from spirob_msgs_py import topics
from spirob_msgs_py.node_main import spin_node
from spirob_msgs_py.codecs import BASE_FRAME, encode_joint_state, encode_markers, stamp_to_seconds
from spirob_msgs_py.qos import sensor_qos

from .camera import CameraFrame, CameraPipeline, CameraPipelineConfig, FrameError, ImageError, flat_defaults
from .camera.image import frame_to_gray, image_to_gray


class CameraNode(Node):
    """Image (topic or device) -> pipeline -> markers + joint_states; diagnostics every period."""

    def __init__(self) -> None:
        super().__init__("camera_node")
        p = self._param
        calibration_file = p("calibration_file", "", "camera calibration YAML ('' = spirob_description's)")
        device = str(p("device", "", "cv2.VideoCapture index or video file; '' = subscribe to camera/image_raw"))
        self.rate_hz = float(p("rate_hz", 20.0, "camera rate (Hz): device grab rate; faster images are skipped"))
        # A parameter file's `initial_q: []` arrives as "not set" (None).
        initial_q = list(p("initial_q", [], "known start configuration (23 rad); [] = acquire from the image") or [])
        self.frame_id = str(p("frame_id", BASE_FRAME, "frame of the published markers"))
        queue_depth = int(p("image_queue_depth", 30, "images the subscription holds while a frame is processed"))
        start_delay = float(p("start_delay_s", 0.0, "wait this long before grabbing from the device (s)"))
        diagnostics_period = float(p("diagnostics_period_s", 1.0, "diagnostics publish period (s)"))
        settings = {name: p(name, default, "camera pipeline setting (spirob_hardware.camera.config)")
                    for name, default in flat_defaults().items()}
        if queue_depth < 1:
            raise ValueError(f"image_queue_depth must be >= 1, got {queue_depth}")
        if not self.rate_hz > 0 or not diagnostics_period > 0 or not start_delay >= 0:
            raise ValueError(f"rate_hz ({self.rate_hz}) and diagnostics_period_s ({diagnostics_period}) must be > 0, "
                             f"start_delay_s ({start_delay}) >= 0")
        self.robot = default_robot()
        self.calibration = CameraCalibration.load(calibration_file or None)
        self.pipeline = CameraPipeline(self.calibration, self.robot, CameraPipelineConfig.from_flat(settings),
                                       np.asarray(initial_q, dtype=float) if initial_q else None)
        self.marker_ids = np.arange(len(self.robot.marker_links))
        self.counts = {"frames": 0, "published": 0, "lost": 0, "bad_images": 0, "skipped": 0}
        self.last_frame: CameraFrame | None = None
        self.last_error = ""
        self.last_input_bad = False
        self.last_stamp: float | None = None
        self.processing_ms: list[float] = []
        self.joint_pub = self.create_publisher(JointState, topics.JOINT_STATES, sensor_qos())
        self.marker_pub = self.create_publisher(PointCloud2, topics.MARKERS, sensor_qos())
        self.diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self.capture = None
        if device:
            self.capture = _open_capture(device)
            self.grab_timer = self.create_timer(start_delay, self.on_start_grabbing)
            source = f"device {device!r} at {self.rate_hz:g} Hz"
        else:
            self.create_subscription(Image, topics.CAMERA_IMAGE, self.on_image, sensor_qos(queue_depth))
            source = f"topic {self.resolve_topic_name(topics.CAMERA_IMAGE)}"
        self.create_timer(diagnostics_period, self.on_diagnostics)
        self.get_logger().info(f"tracking {len(self.marker_ids)} markers from {source}, "
                               f"{self.calibration.width_px}x{self.calibration.height_px} at "
                               f"{self.calibration.mm_per_px} mm/px")

    def _param(self, name: str, default, description: str):
        descriptor = ParameterDescriptor(description=description, dynamic_typing=True)
        return self.declare_parameter(name, default, descriptor).value

    # ------------------------------------------------------------------ inputs
    def on_image(self, msg: Image) -> None:
        stamp = stamp_to_seconds(msg.header.stamp)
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
        status = DiagnosticStatus(name=f"{self.get_name()}: marker tracking", hardware_id="spirob_camera")
        frame = self.last_frame
        if self.last_input_bad:
            status.level, status.message = DiagnosticStatus.WARN, f"frame rejected: {self.last_error}"
        elif frame is None:
            status.level, status.message = DiagnosticStatus.OK, "waiting for images"
        else:
            status.level = DiagnosticStatus.OK if frame.ok else DiagnosticStatus.WARN
            status.message = frame.status
        recent = self.processing_ms[-100:]
        values = {**{k: str(v) for k, v in self.counts.items()}, "last_error": self.last_error}
        if frame is not None:
            values.update(valid_markers=str(frame.n_valid), detections=str(frame.n_detections),
                          rejected_blobs=str(frame.n_rejected_blobs), residual_px=f"{frame.residual_px:.3f}",
                          processing_ms=f"{frame.processing_s * 1e3:.2f}",
                          processing_ms_mean=f"{float(np.mean(recent)):.2f}", last_stamp_s=f"{frame.stamp_s:.6f}")
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        del self.processing_ms[:-100]
        self.diag_pub.publish(DiagnosticArray(header=Header(stamp=self.get_clock().now().to_msg()), status=[status]))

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
