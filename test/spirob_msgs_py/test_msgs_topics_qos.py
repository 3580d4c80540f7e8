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
