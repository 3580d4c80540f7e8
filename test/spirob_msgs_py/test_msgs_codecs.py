"""Codec round trips through rclpy and rosbags serialization, their errors, and the ensemble layout."""
import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from spirob_description import TENDON_NAMES, default_robot, forward_kinematics, joint_names
from spirob_msgs_py import codecs as c

NAMES = joint_names(23)
RNG = np.random.default_rng(7)
FACTORIES = [c.RCLPY, c.ROSBAGS]


def serialize_any(msg):
    """CDR bytes of an rclpy or a rosbags message, each serialized by its own library."""
    return c.ROSBAGS.serialize(msg) if hasattr(msg, "__msgtype__") else serialize_message(msg)


def through_rclpy(msg, type_name):
    """Deserialize with rclpy: the live-topic path."""
    return deserialize_message(serialize_any(msg), c.RCLPY.message_class(type_name))


def through_rosbags(msg, type_name):
    """Deserialize with rosbags: the bag path."""
    return c.ROSBAGS.deserialize(serialize_any(msg), type_name)


TRANSPORTS = [through_rclpy, through_rosbags]


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
@pytest.mark.parametrize("transport", TRANSPORTS, ids=lambda t: t.__name__)
def test_joint_state_round_trip_reorders_by_name(factory, transport):
    q, qdot = RNG.normal(size=23), RNG.normal(size=23)
    perm = RNG.permutation(23)
    msg = c.encode_joint_state(12.345678901, [NAMES[i] for i in perm], q[perm], qdot[perm], factory=factory)
    sample = c.decode_joint_state(transport(msg, "sensor_msgs/msg/JointState"), NAMES)
    assert sample.stamp_s == pytest.approx(12.345678901, abs=1e-9)
    np.testing.assert_array_equal(sample.position, q)
    np.testing.assert_array_equal(sample.velocity, qdot)


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
def test_joint_state_without_velocity_decodes_none(factory):
    msg = c.encode_joint_state(1.0, NAMES, np.zeros(23), factory=factory)
    assert c.decode_joint_state(msg, NAMES).velocity is None


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
@pytest.mark.parametrize("transport", TRANSPORTS, ids=lambda t: t.__name__)
def test_tendon_command_round_trip(factory, transport):
    msg = c.encode_tendon_command(3.5, [1.25, 7.5], factory=factory)
    assert list(msg.name) == list(TENDON_NAMES)
    stamp, tensions = c.decode_tendon_command(transport(msg, "sensor_msgs/msg/JointState"))
    assert stamp == 3.5
    np.testing.assert_array_equal(tensions, [1.25, 7.5])


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
@pytest.mark.parametrize("transport", TRANSPORTS, ids=lambda t: t.__name__)
def test_command_plan_round_trip(factory, transport):
    times = np.arange(1, 301) / 60.0
    tensions = RNG.uniform(0, 10, size=(300, 2))
    msg = c.encode_command_plan(100.0, times, tensions, factory=factory)
    plan = c.decode_command_plan(transport(msg, "trajectory_msgs/msg/JointTrajectory"))
    assert plan.stamp_s == 100.0
    np.testing.assert_allclose(plan.times, times, atol=1e-9)
    np.testing.assert_array_equal(plan.tensions, tensions)


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
@pytest.mark.parametrize("transport", TRANSPORTS, ids=lambda t: t.__name__)
def test_markers_round_trip_keeps_invalid_markers(factory, transport):
    xy = RNG.normal(scale=0.1, size=(18, 2))
    valid = np.ones(18, bool)
    valid[[3, 11]] = False
    xy[3] = np.nan
    ids = np.arange(18) + 100
    msg = c.encode_markers(2.0, xy, ids, valid, factory=factory)
    assert msg.is_dense is False and msg.point_step == 20
    markers = c.decode_markers(transport(msg, "sensor_msgs/msg/PointCloud2"))
    np.testing.assert_array_equal(markers.valid, valid)
    np.testing.assert_array_equal(markers.ids, ids)
    np.testing.assert_array_equal(markers.xy[valid], xy[valid].astype(np.float32))
    assert markers.frame_id == "spirob_base"


def ensemble_case(k=4, h=5, n=23):
    positions = RNG.normal(scale=0.1, size=(k, h, n, 2))
    angles = RNG.uniform(-0.5, 0.5, size=(k, h, n))
    times = np.arange(1, h + 1) / 60.0
    return positions, angles, times


@pytest.mark.parametrize("factory", FACTORIES, ids=lambda f: f.name)
@pytest.mark.parametrize("transport", TRANSPORTS, ids=lambda t: t.__name__)
def test_ensemble_round_trip(factory, transport):
    """Angles as float32, stamp to the ns, the dt grid exact; positions = FK of the float32 angles."""
    _, angles, times = ensemble_case()
    msg = c.encode_ensemble(1765830000.123456789, angles, times, factory=factory)
    ens = c.decode_ensemble(transport(msg, "std_msgs/msg/Float32MultiArray"))
    assert ens.stamp_s == pytest.approx(1765830000.123456789, abs=1e-9) and ens.frame_id == "spirob_base"
    assert c.ensemble_stamp_s(msg) == ens.stamp_s
    np.testing.assert_array_equal(ens.angles, angles.astype(np.float32))
    np.testing.assert_allclose(ens.times, times, rtol=1e-15)
    np.testing.assert_allclose(ens.positions, forward_kinematics(angles.astype(np.float32).astype(float)), atol=1e-15)


def test_ensemble_layout_labels_and_size_of_the_full_ensemble():
    """K 64, H 300, n 23 within 2 MB, dims labelled and strided (ROS MultiArrayLayout convention),
    every angle of the joint range to 1e-6 rad and positions to a micrometre."""
    robot = default_robot()
    angles = RNG.uniform(robot.lower, robot.upper, size=(64, 300, 23))
    times = np.arange(1, 301) / 60.0
    msg = c.encode_ensemble(12.5, angles, times)
    size = len(serialize_message(msg))
    assert size <= 2_000_000, size
    dims = msg.layout.dim
    assert [d.label.split(";")[0] for d in dims] == ["sample", "step", "joint"]
    assert [(d.size, d.stride) for d in dims] == [(64, 64 * 300 * 23), (300, 300 * 23), (23, 23)]
    assert dims[1].label == "step; stamp=12.500000000; dt=0.016666666666666666" and msg.layout.data_offset == 0
    assert np.frombuffer(msg.data, np.float32)[(5 * 300 + 7) * 23 + 11] == np.float32(angles[5, 7, 11])
    ens = c.decode_ensemble(through_rclpy(msg, "std_msgs/msg/Float32MultiArray"))
    assert np.abs(ens.angles - angles).max() < 1e-6
    assert np.abs(ens.positions - forward_kinematics(angles)).max() < 1e-6


def test_ensemble_cloud_view_round_trip():
    positions, angles, times = ensemble_case()
    msg = c.encode_ensemble_cloud(42.5, positions, angles, times, factory=c.ROSBAGS)
    ens = c.decode_ensemble(through_rclpy(msg, "sensor_msgs/msg/PointCloud2"))
    assert ens.stamp_s == 42.5 == c.ensemble_stamp_s(msg)
    np.testing.assert_array_equal(ens.positions, positions.astype(np.float32))
    np.testing.assert_array_equal(ens.angles, angles.astype(np.float32))


def _array(edit):
    _, angles, times = ensemble_case(k=2, h=3, n=23)
    msg = c.encode_ensemble(1.0, angles, times, factory=c.ROSBAGS)
    edit(msg)
    return msg


def _label(index, label):
    def edit(msg):
        msg.layout.dim[index].label = label
    return edit


def _nan(msg):
    msg.data = msg.data.copy()
    msg.data[4] = np.nan


@pytest.mark.parametrize("edit, match", [
    (_nan, "non-finite"),
    (_label(0, "samples"), r"dims \(sample, step, joint\)"),
    (_label(1, "step; dt=0.1"), "lacks a stamp"),
    (_label(1, "step; stamp=1.5; dt=0.1"), "9 nanosecond digits"),
    (_label(1, "step; stamp=1.000000000; dt=-1"), "dt > 0"),
    (lambda msg: setattr(msg.layout.dim[2], "stride", 5), "need strides"),
    (lambda msg: setattr(msg, "data", msg.data[:-1]), "its layout needs"),
    (lambda msg: [setattr(msg.layout.dim[2], "size", 5), setattr(msg.layout.dim[2], "stride", 5),
                  setattr(msg.layout.dim[1], "stride", 15), setattr(msg.layout.dim[0], "stride", 30),
                  setattr(msg, "data", msg.data[:30])], "5 joints"),
])
def test_ensemble_array_decode_errors(edit, match):
    with pytest.raises(c.CodecError, match=match):
        c.decode_ensemble(_array(edit))


def test_ensemble_field_layout_and_point_content():
    positions, angles, times = ensemble_case(k=4, h=5, n=23)
    msg = c.encode_ensemble_cloud(1.0, positions, angles, times)
    layout = {f.name: (f.offset, f.datatype, f.count) for f in msg.fields}
    assert layout == {"x": (0, 7, 1), "y": (4, 7, 1), "z": (8, 7, 1), "q": (12, 7, 1), "t": (16, 7, 1),
                      "sample": (20, 6, 1), "step": (24, 6, 1), "link": (28, 6, 1)}
    assert (msg.point_step, msg.height, msg.width) == (32, 1, 4 * 5 * 23)
    assert msg.row_step == 32 * msg.width and len(msg.data) == msg.row_step and not msg.is_bigendian
    raw = bytes(msg.data)
    for k, h, i in [(0, 0, 0), (3, 4, 22), (2, 1, 7)]:
        p = (k * 5 + h) * 23 + i  # C order: sample, step, link
        x, y, z, q, t = np.frombuffer(raw, "<f4", count=5, offset=p * 32)
        sample, step, link = np.frombuffer(raw, "<u4", count=3, offset=p * 32 + 20)
        assert (sample, step, link) == (k, h, i)
        assert t == np.float32(times[h])
        assert (x, y, z, q) == (np.float32(positions[k, h, i, 0]), np.float32(positions[k, h, i, 1]), 0.0,
                                np.float32(angles[k, h, i]))


def test_ensemble_decodes_points_in_any_order():
    positions, angles, times = ensemble_case(k=3, h=4, n=5)
    msg = c.encode_ensemble_cloud(1.0, positions, angles, times, factory=c.ROSBAGS)
    points = np.frombuffer(msg.data, dtype=c.ENSEMBLE_DTYPE)
    msg.data = points[RNG.permutation(points.size)].view(np.uint8).copy()
    ens = c.decode_ensemble(msg)
    np.testing.assert_array_equal(ens.positions, positions.astype(np.float32))
    np.testing.assert_array_equal(ens.angles, angles.astype(np.float32))


def corrupt_ensemble(edit):
    positions, angles, times = ensemble_case(k=2, h=3, n=4)
    msg = c.encode_ensemble_cloud(1.0, positions, angles, times, factory=c.ROSBAGS)
    points = np.frombuffer(msg.data, dtype=c.ENSEMBLE_DTYPE).copy()
    edit(msg, points)
    msg.data = points.view(np.uint8)
    return msg


def _set(field, index, value):
    def edit(msg, points):
        points[field][index] = value
    return edit


def _truncate(msg, points):
    msg.width -= 1
    msg.row_step -= 32


@pytest.mark.parametrize("edit, match", [
    (_set("x", 5, np.nan), "non-finite"),
    (_set("t", 5, 99.0), "disagree on t"),
    (_set("link", 1, 0), "repeats"),
    (_set("sample", 0, 7), "indices span"),
    (_truncate, "data bytes do not match"),
])
def test_ensemble_decode_errors(edit, match):
    with pytest.raises(c.CodecError, match=match):
        c.decode_ensemble(corrupt_ensemble(edit))


def test_cloud_missing_field_is_named():
    msg = c.encode_markers(1.0, np.zeros((2, 2)), [0, 1], [True, True])
    with pytest.raises(c.CodecError, match="field 'q' missing"):
        c.decode_ensemble(msg)


@pytest.mark.parametrize("names, position, match", [
    (NAMES[:-1] + ["joint_99"], np.zeros(23), r"unknown name\(s\) \['joint_99'\]"),
    (NAMES[:-1], np.zeros(22), r"missing name\(s\) \['joint_23'\]"),
    (NAMES[:-1] + ["joint_1"], np.zeros(23), r"duplicate name\(s\) \['joint_1'\]"),
    (NAMES, np.zeros(22), "22 value"),
    (NAMES, np.r_[np.zeros(22), np.nan], "non-finite value.*index \\(22,\\)"),
    (NAMES, np.r_[np.inf, np.zeros(22)], "non-finite"),
])
def test_joint_state_decode_errors(names, position, match):
    msg = c.RCLPY.new("sensor_msgs/msg/JointState", name=names, position=position.tolist())
    with pytest.raises(c.CodecError, match=match):
        c.decode_joint_state(msg, NAMES)


def test_joint_state_wrong_velocity_length():
    msg = c.encode_joint_state(0.0, NAMES, np.zeros(23))
    msg.velocity = [0.0] * 5
    with pytest.raises(c.CodecError, match="velocity has 5 value"):
        c.decode_joint_state(msg, NAMES)


def test_tendon_command_decode_errors():
    msg = c.encode_tendon_command(0.0, [1.0, 2.0])
    msg.effort = [1.0]
    with pytest.raises(c.CodecError, match="effort has 1 value"):
        c.decode_tendon_command(msg)
    msg = c.encode_tendon_command(0.0, [1.0, 2.0])
    msg.name = ["tendon_1", "tendon_3"]
    with pytest.raises(c.CodecError, match="tendon_3"):
        c.decode_tendon_command(msg)
    msg = c.encode_tendon_command(0.0, [1.0, 2.0])
    msg.effort = [1.0, math.nan]
    with pytest.raises(c.CodecError, match="non-finite"):
        c.decode_tendon_command(msg)


def test_command_plan_decode_rejects_non_increasing_times():
    msg = c.encode_command_plan(0.0, [0.1, 0.2, 0.3], np.ones((3, 2)))
    msg.points[2].time_from_start = c.seconds_to_stamp(0.2, type_name="builtin_interfaces/msg/Duration")
    with pytest.raises(c.CodecError, match="increase strictly"):
        c.decode_command_plan(msg)


@pytest.mark.parametrize("call, match", [
    (lambda: c.encode_joint_state(0.0, NAMES, np.zeros(22)), r"shape \(23,\)"),
    (lambda: c.encode_joint_state(0.0, ["a", "a"], np.zeros(2)), "unique"),
    (lambda: c.encode_tendon_command(0.0, [1.0, np.nan]), "non-finite"),
    (lambda: c.encode_ensemble_cloud(0.0, np.zeros((2, 3, 4, 2)), np.zeros((2, 3, 5)), np.zeros(3)), "ensemble needs"),
    (lambda: c.encode_ensemble(0.0, np.zeros((2, 3)), np.zeros(3)), "ensemble needs"),
    (lambda: c.encode_ensemble(0.0, np.zeros((2, 3, 23)), np.array([0.1, 0.2, 0.4])), "dt, 2 dt"),
    (lambda: c.encode_markers(0.0, [[np.nan, 0.0]], [0], [True]), "non-finite"),
    (lambda: c.seconds_to_stamp(math.inf), "finite"),
])
def test_encoders_refuse_bad_input(call, match):
    with pytest.raises(c.CodecError, match=match):
        call()


@pytest.mark.parametrize("seconds, sec, nanosec", [(0.0, 0, 0), (1.5, 1, 500_000_000), (-0.25, -1, 750_000_000),
                                                   (59.999999999999, 60, 0)])
def test_stamp_conversion(seconds, sec, nanosec):
    stamp = c.seconds_to_stamp(seconds)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec)
    assert c.stamp_to_seconds(stamp) == pytest.approx(seconds, abs=1e-9)


@pytest.mark.parametrize("edit, match", [
    (lambda p: setattr(p, "effort", [1.0]), "point 1 effort has 1 value"),
    (lambda p: setattr(p, "effort", [1.0, math.nan]), "point 1 effort.*non-finite"),
    (lambda p: setattr(p, "effort", []), "point 1 effort has 0 value"),
])
def test_command_plan_decode_names_the_bad_point(edit, match):
    msg = c.encode_command_plan(0.0, [0.1, 0.2, 0.3], np.ones((3, 2)))
    edit(msg.points[1])
    with pytest.raises(c.CodecError, match=match):
        c.decode_command_plan(msg)


def test_command_plan_decode_reorders_names():
    msg = c.encode_command_plan(0.0, [0.1, 0.2], [[1.0, 2.0], [3.0, 4.0]])
    msg.joint_names = list(reversed(msg.joint_names))
    np.testing.assert_array_equal(c.decode_command_plan(msg).tensions, [[2.0, 1.0], [4.0, 3.0]])
