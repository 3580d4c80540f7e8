"""Execution bags: round trips through rosbags and rclpy, live-style recordings, and every BagError."""
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader

from spirob_description import joint_names
from spirob_msgs_py import bags, codecs as c, topics

NAMES = joint_names(23)
RNG = np.random.default_rng(3)


def execution(T=90, n=23):
    t = np.arange(T) / 60.0
    q = RNG.uniform(-0.5, 0.5, size=(T, n))
    u = RNG.uniform(0.2, 8.0, size=(T, 2))
    return t, q, u, RNG.normal(size=(T, n))


def test_execution_bag_round_trip_through_rosbags_and_rclpy(tmp_path):
    t, q, u, qdot = execution()
    bags.write_execution_bag(tmp_path / "e", t, q, u, qdot=qdot)
    arrays = bags.read_bag_arrays(tmp_path / "e")
    np.testing.assert_allclose(arrays.t, t, atol=1e-9)
    np.testing.assert_array_equal(arrays.q, q)
    np.testing.assert_array_equal(arrays.u, u)
    np.testing.assert_array_equal(arrays.qdot, qdot)
    assert arrays.names == NAMES and arrays.command_topic == "/spirob/tendon_command"
    # The same stored bytes decode with rclpy, as a node replaying the bag would see them.
    JointState = c.RCLPY.message_class(topics.JOINT_STATE_TYPE)
    states, commands = [], []
    with Reader(tmp_path / "e") as reader:
        assert {x.topic: x.msgtype for x in reader.connections} == {
            topics.BAG_JOINT_STATES: topics.JOINT_STATE_TYPE, topics.BAG_TENDON_COMMAND: topics.JOINT_STATE_TYPE}
        for connection, log_ns, data in reader.messages():
            msg = deserialize_message(data, JointState)
            assert log_ns == c.stamp_to_nanoseconds(msg.header.stamp)
            if connection.topic == topics.BAG_JOINT_STATES:
                states.append(c.decode_joint_state(msg, NAMES))
            else:
                commands.append(c.decode_tendon_command(msg)[1])
    np.testing.assert_array_equal(np.stack([s.position for s in states]), q)
    np.testing.assert_array_equal(np.stack([s.velocity for s in states]), qdot)
    np.testing.assert_array_equal(np.stack(commands), u)


def test_execution_bag_without_velocity(tmp_path):
    t, q, u, _ = execution(T=10, n=3)
    bags.write_execution_bag(tmp_path / "e", t, q, u, names=["a", "b", "c"])
    arrays = bags.read_bag_arrays(tmp_path / "e")
    assert arrays.qdot is None and arrays.names == ["a", "b", "c"]
    np.testing.assert_array_equal(arrays.q, q)


def test_type_hashes_match_a_live_rclpy_publisher():
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("hash_probe", context=context)
        for type_name, topic in [(topics.JOINT_STATE_TYPE, "/probe_js"), (topics.POINT_CLOUD2_TYPE, "/probe_pc"),
                                 (topics.JOINT_TRAJECTORY_TYPE, "/probe_plan")]:
            node.create_publisher(c.RCLPY.message_class(type_name), topic, 1)
            live = str(node.get_publishers_info_by_topic(topic)[0].topic_type_hash)
            assert bags.message_definition(type_name)[1] == live
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def write_live_style_bag(folder, joint_stamps, command_stamps, names=NAMES, command_topic=topics.BAG_TENDON_COMMAND,
                         extra_topics=True):
    """A bag as the recorder writes it: rclpy-serialized raw bytes, log time = arrival, other topics too."""
    q = RNG.uniform(-0.3, 0.3, size=(len(joint_stamps), len(names)))
    u = RNG.uniform(0.0, 5.0, size=(len(command_stamps), 2))
    events = [(s, topics.BAG_JOINT_STATES, c.encode_joint_state(s, names, q[k])) for k, s in enumerate(joint_stamps)]
    events += [(s, command_topic, c.encode_tendon_command(s, u[k])) for k, s in enumerate(command_stamps)]
    if extra_topics:
        events += [(s, topics.absolute(topics.MARKERS), c.encode_markers(s, np.zeros((18, 2)), np.arange(18),
                                                                        np.ones(18, bool)))
                   for s in joint_stamps[::10]]
    events.sort(key=lambda e: e[0])
    with bags.bag_writer(folder) as bag:
        for stamp, topic, msg in events:
            bag.add_topic(topic, topics.TOPIC_TYPES[topic.rsplit("/spirob/", 1)[1]])
            bag.write_raw(topic, c.seconds_to_nanoseconds(stamp) + 200_000, serialize_message(msg))
    return q, u


def test_live_recording_is_aligned_by_zero_order_hold(tmp_path):
    joint_stamps = 10.0 + np.arange(250) / 100.0  # 100 Hz
    command_stamps = 9.99 + np.arange(19) / 7.0  # 7 Hz, first command before the first state
    q, u = write_live_style_bag(tmp_path / "live", joint_stamps, command_stamps)
    arrays = bags.read_bag_arrays(tmp_path / "live")
    np.testing.assert_allclose(arrays.t, joint_stamps, atol=1e-9)
    np.testing.assert_array_equal(arrays.q, q)
    expected = [u[max(j for j, s in enumerate(command_stamps) if s <= t + 1e-12)] for t in joint_stamps]
    np.testing.assert_array_equal(arrays.u, np.stack(expected))


def test_command_equal_to_joint_stamp_is_in_force(tmp_path):
    q, u = write_live_style_bag(tmp_path / "b", [1.0, 2.0, 3.0], [1.0, 2.0, 2.5], extra_topics=False)
    np.testing.assert_array_equal(bags.read_bag_arrays(tmp_path / "b").u, u[[0, 1, 2]])


def test_applied_commands_are_preferred_when_present(tmp_path):
    stamps = np.arange(20) / 60.0
    q, u_applied = write_live_style_bag(tmp_path / "a", stamps, stamps, command_topic=topics.BAG_TENDON_COMMAND_APPLIED)
    arrays = bags.read_bag_arrays(tmp_path / "a")
    assert arrays.command_topic == topics.BAG_TENDON_COMMAND_APPLIED
    np.testing.assert_array_equal(arrays.u, u_applied)


def test_states_before_first_command(tmp_path):
    joint_stamps = np.arange(30) / 60.0
    write_live_style_bag(tmp_path / "late", joint_stamps, [0.2, 0.3], extra_topics=False)
    with pytest.raises(bags.BagError, match="no command on /spirob/tendon_command before the first joint state"):
        bags.read_bag_arrays(tmp_path / "late")
    arrays = bags.read_bag_arrays(tmp_path / "late", drop_before_first_command=True)
    assert arrays.t[0] >= 0.2 - 1e-9 and len(arrays.t) == int(np.sum(joint_stamps >= 0.2 - 1e-9))


def craft_bag(folder, joint_msgs, command_msgs):
    with bags.bag_writer(folder) as bag:
        bag.add_topic(topics.BAG_JOINT_STATES, topics.JOINT_STATE_TYPE)
        bag.add_topic(topics.BAG_TENDON_COMMAND, topics.JOINT_STATE_TYPE)
        for k, msg in enumerate(command_msgs):
            bag.write_message(topics.BAG_TENDON_COMMAND, k, msg)
        for k, msg in enumerate(joint_msgs):
            bag.write_message(topics.BAG_JOINT_STATES, 1000 + k, msg)
    return folder


def states(stamps, names=NAMES):
    return [c.encode_joint_state(s, names, np.zeros(len(names)), factory=c.ROSBAGS) for s in stamps]


def commands(stamps):
    return [c.encode_tendon_command(s, [1.0, 1.0], factory=c.ROSBAGS) for s in stamps]


def with_nan(msgs, k):
    msgs[k].position[5] = np.nan
    return msgs


@pytest.mark.parametrize("joint_msgs, command_msgs, kwargs, match", [
    (states([0.0, 0.2, 0.1]), commands([0.0]), {}, "joint_states header stamps out of order: message 1"),
    (states([0.0, 0.1, 0.1]), commands([0.0]), {}, "joint_states header stamps repeated"),
    (states([0.0, 0.1]), commands([0.0, 0.05, 0.02]), {}, "tendon_command header stamps out of order"),
    (states([0.0, 0.1]), commands([0.0]), {"joint_names": joint_names(22) + ["tip"]},
     r"message 0: joint state: unknown name\(s\) \['joint_23'\]"),
    (states([0.0]) + states([0.1], NAMES[:-1] + ["joint_x"]), commands([0.0]), {}, r"message 1.*\['joint_x'\]"),
    (with_nan(states([0.0, 0.1, 0.2]), 2), commands([0.0]), {}, "message 2: joint state position holds 1 non-finite"),
    (states([0.0]), commands([0.0]), {"command_topic": "/spirob/other"}, "topic /spirob/other missing"),
    (states([0.0]), [], {}, "tendon_command has no messages"),
])
def test_bad_bag_contents(tmp_path, joint_msgs, command_msgs, kwargs, match):
    folder = craft_bag(tmp_path / "bad", joint_msgs, command_msgs)
    with pytest.raises(bags.BagError, match=match) as info:
        bags.read_bag_arrays(folder, **kwargs)
    assert str(folder) in str(info.value)


def test_missing_folder_and_metadata(tmp_path):
    with pytest.raises(bags.BagError, match=f"bag folder {tmp_path / 'nope'} does not exist"):
        bags.read_bag_arrays(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(bags.BagError, match="has no metadata.yaml"):
        bags.read_bag_arrays(tmp_path / "empty")


@pytest.mark.parametrize("keep_fraction", [0.5, 0.97])
def test_truncated_mcap_is_a_bag_error(tmp_path, keep_fraction):
    t, q, u, _ = execution()
    bags.write_execution_bag(tmp_path / "e", t, q, u)
    (storage,) = (tmp_path / "e").glob("*.mcap")
    data = storage.read_bytes()
    storage.write_bytes(data[: int(len(data) * keep_fraction)])
    with pytest.raises(bags.BagError, match=rf"bag {tmp_path / 'e'} \(e.mcap\) is truncated or corrupt"):
        bags.read_bag_arrays(tmp_path / "e")


def test_corrupted_mcap_body_is_a_bag_error(tmp_path):
    t, q, u, _ = execution()
    bags.write_execution_bag(tmp_path / "e", t, q, u)
    (storage,) = (tmp_path / "e").glob("*.mcap")
    data = bytearray(storage.read_bytes())
    data[100:4000] = bytes(3900)  # zero the records after the header: schemas, channels, first chunk
    storage.write_bytes(bytes(data))
    with pytest.raises(bags.BagError, match="is truncated or corrupt"):
        bags.read_bag_arrays(tmp_path / "e")


def test_metadata_without_storage_file(tmp_path):
    t, q, u, _ = execution(T=5)
    bags.write_execution_bag(tmp_path / "e", t, q, u)
    for f in (tmp_path / "e").glob("*.mcap"):
        f.unlink()
    with pytest.raises(bags.BagError, match="no storage file"):
        bags.read_bag_arrays(tmp_path / "e")


def test_write_refuses_bad_input_and_existing_folder(tmp_path):
    t, q, u, _ = execution(T=5)
    bags.write_execution_bag(tmp_path / "e", t, q, u)
    with pytest.raises(bags.BagError, match="exists already"):
        bags.write_execution_bag(tmp_path / "e", t, q, u)
    with pytest.raises(bags.BagError, match="execution needs"):
        bags.write_execution_bag(tmp_path / "f", t, q, u[:4])
    with pytest.raises(bags.BagError, match="out of order"):
        bags.write_execution_bag(tmp_path / "g", t[::-1], q, u)
    with pytest.raises(bags.BagError, match=r"q holds non-finite values at rows \[0, 1, 2, 3, 4\]"):
        bags.write_execution_bag(tmp_path / "h", t, np.full_like(q, np.nan), u)
    assert not any((tmp_path / name).exists() for name in "fgh")


def test_unknown_message_type_is_named():
    with pytest.raises(bags.BagError, match="my_msgs/msg/Thing"):
        bags.message_definition("my_msgs/msg/Thing")
