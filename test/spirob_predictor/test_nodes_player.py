"""player_node over DDS: a bag comes back on its topics with the original stamps, in order, at
the requested speed factor, with /clock on request; a missing or truncated bag is refused."""
import numpy as np
from rosgraph_msgs.msg import Clock
from ros_helpers import NodeProcess, TestNode, run_node
from sensor_msgs.msg import JointState

from spirob_description import joint_names
from spirob_msgs_py.bags import write_execution_bag
from spirob_msgs_py.codecs import decode_joint_state, decode_tendon_command, stamp_to_nanoseconds
from spirob_msgs_py.qos import command_qos, sensor_qos

NAMES = joint_names(23)


def execution(tmp_path, steps=90):
    rng = np.random.default_rng(1)
    t = 7.0 + np.arange(steps) / 60.0
    q = np.cumsum(rng.normal(0, 0.01, (steps, 23)), axis=0)
    u = rng.uniform(0.5, 5.0, (steps, 2))
    return write_execution_bag(tmp_path / "exec", t, q, u, qdot=np.gradient(q, axis=0) * 60), t, q, u


def test_player_replays_an_execution_with_its_stamps_in_order(tmp_path):
    bag, t, q, u = execution(tmp_path)
    with TestNode() as test:
        joints = test.collect(JointState, "/spirob/joint_states", sensor_qos(1000))
        commands = test.collect(JointState, "/spirob/tendon_command", command_qos(1000))
        clock = test.collect(Clock, "/clock", 1000)
        params = {"bag": str(bag), "rate": 3.0, "publish_clock": True, "wait_for_subscribers": 1,
                  "start_delay_s": 0.2}
        with NodeProcess("player_node", params) as player:
            test.spin_until(lambda: not player.running(), 15.0, "the player to finish")
            assert player.wait() == 0, player.output()
            test.spin_for(0.2)
    samples = [decode_joint_state(m, NAMES) for m in joints]
    assert len(samples) == len(t)
    np.testing.assert_allclose([s.stamp_s for s in samples], t, atol=1e-9)
    np.testing.assert_allclose(np.stack([s.position for s in samples]), q)
    got_u = [decode_tendon_command(m) for m in commands]
    np.testing.assert_allclose([s for s, _ in got_u], t, atol=1e-9)
    np.testing.assert_allclose(np.stack([x for _, x in got_u]), u)
    clock_ns = [stamp_to_nanoseconds(c.clock) for c in clock]
    assert clock_ns == sorted(clock_ns) and clock_ns[-1] == stamp_to_nanoseconds(joints[-1].header.stamp)


def test_player_loops_until_interrupted(tmp_path):
    bag, t, _, _ = execution(tmp_path, steps=30)
    with TestNode() as test:
        joints = test.collect(JointState, "/spirob/joint_states", sensor_qos(1000))
        test.collect(JointState, "/spirob/tendon_command", command_qos(1000))  # the player waits for both
        with NodeProcess("player_node", {"bag": str(bag), "rate": 5.0, "loop": True, "wait_for_subscribers": 1,
                                         "start_delay_s": 0.2}) as player:
            test.spin_until(lambda: len(joints) >= 3 * len(t), 15.0, "three passes", player)
            assert player.stop() == 0, player.output()
    stamps = np.array([stamp_to_nanoseconds(m.header.stamp) for m in joints[:3 * len(t)]]) * 1e-9
    # Every pass in order; between passes the stamps start over.
    assert np.sum(np.diff(stamps) < 0) >= 2
    first = np.flatnonzero(np.isclose(stamps, t[0], atol=1e-9))
    assert len(first) >= 2
    np.testing.assert_allclose(stamps[first[0]:first[0] + len(t)], t, atol=1e-9)


def test_player_names_the_topics_it_waits_for(tmp_path):
    bag, t, _, _ = execution(tmp_path, steps=30)
    with TestNode() as test:
        joints = test.collect(JointState, "/spirob/joint_states", sensor_qos(1000))
        with NodeProcess("player_node", {"bag": str(bag), "wait_for_subscribers": 1, "start_delay_s": 0.0,
                                         "rate": 5.0}) as player:
            def waiting_for() -> str:
                lines = [line for line in player.output().splitlines() if "subscriber(s) on " in line]
                return lines[-1].rsplit("subscriber(s) on ", 1)[1] if lines else ""

            test.spin_until(lambda: waiting_for() == "/spirob/tendon_command", 15.0,
                            "the player to name the one topic without a subscriber", player)
            test.spin_for(0.5)
            assert not joints and player.running()  # nothing replayed while one topic has no subscriber
            test.collect(JointState, "/spirob/tendon_command", command_qos(1000))
            test.spin_until(lambda: not player.running(), 15.0, "the player to start and finish once subscribed")
            assert player.wait() == 0 and "has its subscriber(s): starting" in player.output(), player.output()
            test.spin_for(0.2)
    assert len(joints) == len(t)


def test_player_refuses_missing_and_truncated_bags(tmp_path):
    code, output = run_node("player_node", {"bag": str(tmp_path / "nope")})
    assert code == 2 and "not a rosbag2 folder" in output
    bag, _, _, _ = execution(tmp_path)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    code, output = run_node("player_node", {"bag": str(bag), "start_delay_s": 0.0})
    assert code in (1, 2), output
    assert "truncated" in output or "cannot open" in output
