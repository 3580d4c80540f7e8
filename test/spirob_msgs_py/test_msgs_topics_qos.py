"""Topic names resolve as nodes and bags expect; QoS profiles are compatible where they must be."""
import subprocess
import sys

import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from spirob_msgs_py import qos, topics


@pytest.mark.parametrize("name, ns, expected", [
    ("joint_states", "/spirob", "/spirob/joint_states"),
    ("camera/image_raw", "/robot2/", "/robot2/camera/image_raw"),
    ("diagnostics", "", "/diagnostics"),
    ("/abs/topic", "/spirob", "/abs/topic"),
])
def test_absolute(name, ns, expected):
    assert topics.absolute(name, ns) == expected


@pytest.mark.parametrize("bad", ["", "joint_states/"])
def test_absolute_rejects_bad_names(bad):
    with pytest.raises(ValueError, match="topic name"):
        topics.absolute(bad)


def test_bag_topics_and_types():
    assert topics.BAG_JOINT_STATES == "/spirob/joint_states"
    assert topics.BAG_TENDON_COMMAND == "/spirob/tendon_command"
    assert topics.TOPIC_TYPES[topics.PREDICTION_ENSEMBLE] == "std_msgs/msg/Float32MultiArray"
    assert topics.TOPIC_TYPES[topics.PREDICTION_ENSEMBLE_CLOUD] == "sensor_msgs/msg/PointCloud2"
    assert topics.TOPIC_TYPES[topics.TENDON_COMMAND_PLAN] == "trajectory_msgs/msg/JointTrajectory"


def test_qos_profiles():
    for make in (qos.sensor_qos, qos.command_qos, qos.ensemble_qos):
        profile = make()
        assert profile.reliability == ReliabilityPolicy.RELIABLE
        assert profile.durability == DurabilityPolicy.VOLATILE
    assert qos.latched_qos().durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos.sensor_qos(7).depth == 7
    with pytest.raises(ValueError, match="depth must be >= 1, got 0"):
        qos.command_qos(0)


def test_bags_and_codecs_import_without_rclpy():
    code = ("import sys, spirob_msgs_py, spirob_msgs_py.bags, spirob_msgs_py.codecs, spirob_msgs_py.qos; "
            "print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("available, name, expected", [
    (["/spirob/joint_states", "/joint_states"], "/spirob/joint_states", "/spirob/joint_states"),  # exact first
    (["/joint_states", "/sim/joint_states"], "/spirob/joint_states", "/joint_states"),  # recorded in /
    (["/lab/joint_states"], "/spirob/joint_states", "/lab/joint_states"),  # another namespace
    (["/spirob/tendon_command"], "/spirob/tendon_command_applied", None),  # a prefix is not a match
])
def test_find_bag_topic_by_relative_name(available, name, expected):
    assert topics.find_bag_topic(available, name) == expected


def test_find_bag_topic_refuses_an_ambiguous_name():
    with pytest.raises(ValueError, match="ambiguous.*'/a/joint_states', '/b/joint_states'"):
        topics.find_bag_topic(["/a/joint_states", "/b/joint_states"], "/spirob/joint_states")


def test_a_bag_recorded_in_the_root_namespace_reads_like_one_in_spirob(tmp_path):
    """A recorder started in `/` (plain `ros2 run`) records /joint_states: read_bag_arrays finds it,
    and the sim's ground truth under sim/ is not mistaken for it."""
    import numpy as np

    from spirob_msgs_py import bags, codecs

    names = [f"joint_{i + 1}" for i in range(23)]
    stamps = 5.0 + np.arange(20) / 60.0
    with bags.bag_writer(tmp_path / "root") as bag:
        for topic in ("/joint_states", "/sim/joint_states", "/tendon_command"):
            bag.add_topic(topic, topics.JOINT_STATE_TYPE)
        for k, s in enumerate(stamps):
            ns = codecs.seconds_to_nanoseconds(s)
            f = codecs.ROSBAGS
            bag.write_message("/tendon_command", ns, codecs.encode_tendon_command(s, [1.0, float(k)], factory=f))
            bag.write_message("/joint_states", ns, codecs.encode_joint_state(s, names, np.full(23, 0.01 * k),
                                                                             factory=f))
            bag.write_message("/sim/joint_states", ns, codecs.encode_joint_state(s, names, np.full(23, -1.0),
                                                                                 factory=f))
    arrays = bags.read_bag_arrays(tmp_path / "root")
    assert arrays.command_topic == "/tendon_command"
    np.testing.assert_allclose(arrays.q[:, 0], 0.01 * np.arange(20))
    np.testing.assert_allclose(arrays.u[:, 1], np.arange(20))
