"""recorder_node over DDS: a 10,000-message burst is recorded completely and in order; SIGINT
closes a bag that reads like a simulated execution; a bad output folder exits with code 2."""
import numpy as np
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import NodeProcess, TestNode, run_node, status_values
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState

from spirob_description import joint_names
from spirob_msgs_py.bags import read_bag_arrays
from spirob_msgs_py.codecs import ROSBAGS, encode_joint_state, encode_tendon_command, stamp_to_nanoseconds
from spirob_msgs_py.qos import command_qos

NAMES = joint_names(23)
BURST = 10_000


def deep_reliable(depth):
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def bag_stamps(folder, topic):
    with Reader(folder) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [stamp_to_nanoseconds(ROSBAGS.deserialize(data, c.msgtype).header.stamp)
                for c, _, data in reader.messages(connections=conns)]


def test_recorder_keeps_every_message_of_a_10k_burst_in_order(tmp_path):
    bag = tmp_path / "burst"
    with TestNode() as test:
        pub = test.node.create_publisher(JointState, "joint_states", deep_reliable(BURST))
        with NodeProcess("recorder_node", {"output": str(bag), "topics": ["joint_states"]}) as rec:
            test.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the recorder's subscription", rec)
            msg = encode_joint_state(0.0, NAMES, np.linspace(0, 1, 23), np.zeros(23))
            for k in range(BURST):  # 1 ms apart in stamp, published back to back (>> 1 kHz)
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
                pub.publish(msg)
            # Completeness, not speed, is asserted here (bench/ has the rate): on a 2-core host shared
            # with other work the recorder took more than 20 s to take and write the 10,000.
            assert pub.wait_for_all_acked(Duration(seconds=60)), rec.output()
            assert rec.stop(30.0) == 0, rec.output()
    stamps = bag_stamps(bag, "/spirob/joint_states")
    assert len(stamps) == BURST
    assert stamps == [k * 1_000_000 for k in range(BURST)]


def test_recorder_sigint_closes_a_bag_that_reads_like_an_execution(tmp_path):
    bag = tmp_path / "session"
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.3, 0.3, (140, 23))
    u = rng.uniform(0.5, 6.0, (140, 2))
    t = 1000.0 + np.arange(140) / 100.0
    with TestNode() as test:
        joints = test.node.create_publisher(JointState, "joint_states", deep_reliable(1000))
        commands = test.node.create_publisher(JointState, "tendon_command", command_qos(1000))
        # Recording everything: the test's topics and whatever else the graph holds.
        with NodeProcess("recorder_node", {"output": str(bag)}) as rec:
            test.spin_until(lambda: joints.get_subscription_count() >= 1 and commands.get_subscription_count() >= 1,
                            10.0, "the recorder's subscriptions", rec)
            for k in range(100):
                commands.publish(encode_tendon_command(t[k], u[k]))
                joints.publish(encode_joint_state(t[k], NAMES, q[k], np.zeros(23)))
                test.spin_for(0.005)
            assert joints.wait_for_all_acked(Duration(seconds=10))
            rec.proc.send_signal(2)  # SIGINT while the robot keeps streaming
            for k in range(100, 140):
                commands.publish(encode_tendon_command(t[k], u[k]))
                joints.publish(encode_joint_state(t[k], NAMES, q[k], np.zeros(23)))
                test.spin_for(0.005)
            assert rec.wait(30.0) == 0, rec.output()
    arrays = read_bag_arrays(bag)
    n = len(arrays.t)
    assert 100 <= n <= 140
    np.testing.assert_allclose(arrays.t, t[:n], atol=1e-9)
    np.testing.assert_allclose(arrays.q, q[:n])
    np.testing.assert_allclose(arrays.u, u[:n])
    assert arrays.names == NAMES
    with Reader(bag) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/spirob/joint_states", "/spirob/tendon_command"} <= topics and "/rosout" not in topics


def test_recorder_refuses_an_existing_output_folder(tmp_path):
    (tmp_path / "taken").mkdir()
    code, output = run_node("recorder_node", {"output": str(tmp_path / "taken")})
    assert code == 2
    assert "exists already" in output


def test_recorder_diagnostics_count_messages_and_flag_unmatched_publishers(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import qos_profile_sensor_data

    with TestNode() as test:
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        reliable = test.node.create_publisher(JointState, "tendon_state", deep_reliable(100))

        def values():
            for array in reversed(diagnostics):
                for status in array.status:
                    if status.name.startswith("recorder_node"):
                        return status.level, status_values(status)
            return None, {}

        params = {"output": str(tmp_path / "bag"), "topics": ["tendon_state"], "diagnostics_period_s": 0.2}
        with NodeProcess("recorder_node", params) as rec:
            test.spin_until(lambda: reliable.get_subscription_count() >= 1, 10.0, "the recorder's subscription", rec)
            for k in range(25):
                reliable.publish(encode_joint_state(float(k), ["m1", "m2"], [0.0, 0.0]))
            test.spin_until(lambda: values()[1].get("messages /spirob/tendon_state") == "25", 10.0,
                            "25 messages in diagnostics", rec)
            # A best-effort publisher cannot match the reliable subscription: diagnostics must say so.
            test.node.create_publisher(JointState, "tendon_state", qos_profile_sensor_data)
            test.spin_until(lambda: "unmatched /spirob/tendon_state" in values()[1], 10.0,
                            "an 'unmatched' diagnostic", rec)
            assert values()[0] == b"\x01"  # WARN
            assert rec.stop() == 0, rec.output()
