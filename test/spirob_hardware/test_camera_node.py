"""camera_node as a real node over DDS: fed sensor_msgs/Image messages (and a video file) it
publishes joint_states and markers close to the truth with the images' stamps; bad images give
diagnostics, not a crash; bad parameters exit with code 2."""
import array
import time
from pathlib import Path

import cv2
import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from ros_helpers import NodeProcess, TestNode, run_node, status_values
from sensor_msgs.msg import Image, JointState, PointCloud2

from spirob_description import default_robot, forward_kinematics
from spirob_hardware.camera.synthetic import SyntheticCamera
from spirob_msgs_py.codecs import decode_joint_state, decode_markers, seconds_to_stamp
from spirob_msgs_py.qos import sensor_qos

ROBOT = default_robot()
SHAPE = np.linspace(0.3, 1.0, ROBOT.n_joints)
T0 = 1000.0


def pose(t):
    return np.clip(0.45 * np.sin(2 * np.pi * t / 2.5) * SHAPE + 0.05, ROBOT.lower, ROBOT.upper)


def image_msg(pixels, stamp_s, encoding="mono8", width=None, height=None):
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    h, w = pixels.shape[:2]
    msg = Image(height=height or h, width=width or w, encoding=encoding, is_bigendian=0, step=(width or w) * channels,
                data=array.array("B", pixels.tobytes()))
    msg.header.stamp = seconds_to_stamp(stamp_s)
    msg.header.frame_id = "camera"
    return msg


def link_rms_mm(q, q_true):
    return 1e3 * np.sqrt(np.mean(np.sum((forward_kinematics(q) - forward_kinematics(q_true)) ** 2, -1)))


def diagnostic_values(arrays):
    return [(status_values(s), s) for a in arrays for s in a.status]


def shipped_parameters(**overrides):
    """config/camera_node.yaml's parameters (what the launch files load), with overrides."""
    text = (Path(__file__).parents[2] / "src/spirob_hardware/config/camera_node.yaml").read_text()
    (params,) = [v["ros__parameters"] for v in yaml.safe_load(text).values()]
    return {**params, **overrides}


def test_camera_node_turns_image_messages_into_joint_states_and_markers():
    camera = SyntheticCamera()
    rng = np.random.default_rng(0)
    missing = {35, 36}  # two camera periods with no image: counted as missed
    every = T0 + np.arange(40) / 20.0
    stamps = np.array([t for k, t in enumerate(every) if k not in missing])
    n_frames = len(stamps)
    truths = [pose(t - T0) for t in every]
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        markers = test.collect(PointCloud2, "markers", sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        publisher = test.node.create_publisher(Image, "camera/image_raw", sensor_qos(100))
        params = shipped_parameters(diagnostics_period_s=0.5, image_reliability="reliable")  # every frame counts
        with NodeProcess("camera_node", params) as node:
            test.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0, "camera_node's subscription", node)
            for k, (stamp, q) in enumerate(zip(every, truths)):
                if k in missing:
                    test.spin_for(0.05)
                    continue
                pixels = camera.render(q, rng=rng)
                if k == 10:  # a colour camera's frame: same picture as bgr8
                    publisher.publish(image_msg(cv2.cvtColor(pixels, cv2.COLOR_GRAY2BGR), stamp, "bgr8"))
                else:
                    publisher.publish(image_msg(pixels, stamp))
                if k == 20:  # bad images in the stream: wrong size, unknown encoding, truncated data
                    publisher.publish(image_msg(pixels[:240, :320], stamp + 0.01))
                    small = cv2.cvtColor(pixels[:240, :320], cv2.COLOR_GRAY2RGB)
                    publisher.publish(image_msg(small, stamp + 0.015, "rgb8"))  # said as rgb8, not mono8
                    publisher.publish(image_msg(pixels, stamp + 0.02, "yuv422"))
                    bad = image_msg(pixels, stamp + 0.03)
                    bad.data = array.array("B", pixels.tobytes()[:1000])
                    publisher.publish(bad)
                if k == 30:  # a frame only 20 ms after the last: faster than 20 Hz, decimated
                    publisher.publish(image_msg(pixels, stamp + 0.02))
                test.spin_for(0.05)
            test.spin_until(lambda: len(joints) >= n_frames and len(markers) >= n_frames, 15.0,
                            f"{n_frames} joint states and markers", node)
            test.spin_until(lambda: any(int(v.get("bad_images", 0)) >= 4 and int(v.get("published", 0)) == n_frames
                                        for v, _ in diagnostic_values(diagnostics)),
                            5.0, "diagnostics counting every frame and the bad images", node)
            assert node.running()
            assert node.stop() == 0, node.output()
    samples = [decode_joint_state(m, ROBOT.joint_names) for m in joints]
    got_stamps = np.array([s.stamp_s for s in samples])
    np.testing.assert_allclose(got_stamps, stamps, atol=1e-6)  # every frame, with the image's stamp
    errors = [link_rms_mm(s.position, q) for s, q in zip(samples, [q for k, q in enumerate(truths) if k not in missing])]
    assert max(errors) < 1.0, errors
    assert samples[0].velocity is None and all(s.velocity is not None for s in samples[1:])
    np.testing.assert_allclose(samples[5].velocity, (samples[5].position - samples[4].position) / 0.05, rtol=1e-6)
    decoded = [decode_markers(m) for m in markers]
    assert all(d.valid.all() and np.array_equal(d.ids, np.arange(18)) for d in decoded)
    np.testing.assert_allclose([d.stamp_s for d in decoded], stamps, atol=1e-6)
    true_xy = camera.calibration.pixel_to_base(camera.marker_pixels(truths[7]))
    assert np.abs(decoded[7].xy - true_xy).max() < 0.5e-3
    values = diagnostic_values(diagnostics)
    rejected = [s.message for _, s in values if "rejected" in s.message]
    assert any("640x480" in m for m in rejected) and any("yuv422" in m for m in rejected)
    # Said in the image's own encoding, in one diagnostics period or more while it lasts.
    colour = [m for m in rejected if "320x240 rgb8" in m]
    assert colour and all(m.endswith("image is 320x240 rgb8; the calibration expects 640x480") and "mono8" not in m
                          for m in colour)
    assert any("needs" in m for m in rejected)  # the truncated buffer
    last, status = values[-1]
    assert int(last["published"]) == n_frames and int(last["bad_images"]) == 4 and int(last["skipped"]) == 1
    assert int(last["missed"]) == len(missing)
    assert int(last["valid_markers"]) == 18
    assert float(last["residual_px"]) < 1.0 and float(last["processing_ms"]) > 0


def test_camera_node_reads_a_video_device(tmp_path):
    camera = SyntheticCamera()
    rng = np.random.default_rng(1)
    truths = [pose(k / 20.0) for k in range(12)]
    video = tmp_path / "run.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 20, (640, 480), isColor=False)
    for q in truths:
        writer.write(camera.render(q, rng=rng))
    writer.release()
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        start = time.time()
        with NodeProcess("camera_node", {"device": str(video), "rate_hz": 20.0, "start_delay_s": 3.0,
                                          "diagnostics_period_s": 0.2}) as node:
            test.wait_for_topic("/spirob/joint_states", 20.0, node)
            test.spin_until(lambda: len(joints) >= len(truths), 20.0, "joint states from every video frame", node)
            test.spin_until(lambda: any("no frame" in s.message for _, s in diagnostic_values(diagnostics)), 5.0,
                            "the end of the video reported", node)
            assert node.stop() == 0, node.output()
    samples = [decode_joint_state(m, ROBOT.joint_names) for m in joints]
    assert len(samples) == len(truths)
    assert all(start - 1 < s.stamp_s < time.time() + 1 for s in samples)  # grab time on the node's clock
    assert max(link_rms_mm(s.position, q) for s, q in zip(samples, truths)) < 1.0


def test_camera_node_refuses_bad_parameters_with_exit_code_2(tmp_path):
    code, output = run_node("camera_node", {"initial_q": [0.0, 0.1]})
    assert code == 2 and "23 finite angles" in output
    code, output = run_node("camera_node", {"device": str(tmp_path / "missing.avi")})
    assert code == 2 and "cannot open capture device" in output
    code, output = run_node("camera_node", {"tracker.gate_px": -1.0})
    assert code == 2 and "gate_px must be positive" in output


def test_camera_node_hears_a_camera_driver_publishing_with_sensor_data_qos():
    """v4l2_camera and usb_cam publish best effort: the default subscription matches them (a
    reliable one would not: "offering incompatible QoS")."""
    from rclpy.qos import qos_profile_sensor_data

    camera = SyntheticCamera()
    rng = np.random.default_rng(2)
    with TestNode() as test:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        publisher = test.node.create_publisher(Image, "camera/image_raw", qos_profile_sensor_data)
        with NodeProcess("camera_node", shipped_parameters()) as node:
            test.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0,
                            "camera_node's subscription matching a best-effort publisher", node)
            for k in range(20):
                publisher.publish(image_msg(camera.render(pose(k / 20.0), rng=rng), T0 + k / 20.0))
                test.spin_for(0.05)
            test.spin_until(lambda: len(joints) >= 5, 15.0, "joint states from best-effort images", node)
            assert node.stop() == 0, node.output()
