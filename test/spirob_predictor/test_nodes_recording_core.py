"""The recorder/player core without ROS: threaded writing keeps per-topic order and counts,
errors name the problem, playback ordering and timing, damaged bags are BagErrors."""
import numpy as np
import pytest

from spirob_msgs_py.bags import BagError, read_bag_arrays, write_execution_bag
from spirob_msgs_py.codecs import ROSBAGS, encode_joint_state, encode_tendon_command
from spirob_predictor.recording import BagPlayback, BagRecorder, offered_qos

JS = "sensor_msgs/msg/JointState"


def test_recorder_writes_interleaved_topics_in_order_and_counts_them(tmp_path):
    recorder = BagRecorder(tmp_path / "new" / "bag")  # parent folders are created
    joints = recorder.add_topic("/spirob/joint_states", JS, offered_qos(True, False, 100))
    commands = recorder.add_topic("/spirob/tendon_command", JS, offered_qos(True, True, 1))
    names = [f"joint_{i}" for i in range(1, 24)]
    for k in range(500):
        stamp = 1.0 + k / 100
        recorder.write(commands, int(stamp * 1e9), ROSBAGS.serialize(encode_tendon_command(stamp, [k, 1.0], factory=ROSBAGS)))
        recorder.write(joints, int(stamp * 1e9), ROSBAGS.serialize(
            encode_joint_state(stamp, names, np.full(23, k * 1e-3), factory=ROSBAGS)))
    stats = recorder.close()
    assert stats.backlog == 0 and [t.written for t in stats.topics] == [500, 500] and stats.bytes_written > 0
    arrays = read_bag_arrays(tmp_path / "new" / "bag")
    np.testing.assert_allclose(arrays.u[:, 0], np.arange(500))
    np.testing.assert_allclose(arrays.q[:, 0], np.arange(500) * 1e-3)
    playback = BagPlayback(tmp_path / "new" / "bag")
    assert {t.topic: t.transient_local for t in playback.topics} == {"/spirob/joint_states": False,
                                                                     "/spirob/tendon_command": True}
    with pytest.raises(BagError, match="closed"):
        recorder.write(joints, 0, b"")


def test_recorder_refuses_unknown_types_and_existing_folders(tmp_path):
    recorder = BagRecorder(tmp_path / "bag")
    with pytest.raises(BagError, match="my_msgs/msg/Nope"):
        recorder.add_topic("/x", "my_msgs/msg/Nope")
    recorder.close()
    with pytest.raises(BagError, match="exists already"):
        BagRecorder(tmp_path / "bag")


def test_recorder_reports_a_writer_failure_on_close(tmp_path):
    recorder = BagRecorder(tmp_path / "bag")
    topic = recorder.add_topic("/a", JS)

    def disk_full(*args):
        raise OSError(28, "No space left on device")

    recorder._bag.write_raw = disk_full  # the storage fails under the writer thread
    recorder.write(topic, 0, ROSBAGS.serialize(encode_tendon_command(0.0, [1.0, 1.0], factory=ROSBAGS)))
    with pytest.raises(BagError, match="No space left on device"):
        recorder.close()


def test_playback_orders_by_log_time_and_scales_due_times(tmp_path):
    t = 3.0 + np.arange(30) / 60
    bag = write_execution_bag(tmp_path / "exec", t, np.zeros((30, 23)), np.ones((30, 2)))
    playback = BagPlayback(bag, ["/spirob/joint_states"], rate=2.0)
    stamps = [stamp for _, stamp, _ in playback.messages()]
    assert len(stamps) == 30 and stamps == sorted(stamps)
    assert playback.due_s(stamps[0]) == 0.0
    np.testing.assert_allclose(playback.due_s(stamps[-1]), (t[-1] - t[0]) / 2.0, atol=1e-9)
    with pytest.raises(BagError, match="no topic"):
        BagPlayback(bag, ["/spirob/markers"])
    with pytest.raises(BagError, match="rate must be > 0"):
        BagPlayback(bag, rate=0.0)


def test_playback_of_a_corrupted_bag_is_a_bag_error(tmp_path):
    bag = write_execution_bag(tmp_path / "exec", np.arange(200) / 60, np.zeros((200, 23)), np.ones((200, 2)))
    mcap = next(bag.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[200:len(data) // 2] = bytes(len(data) // 2 - 200)  # zero the first chunks, keep the summary
    mcap.write_bytes(bytes(data))
    playback = BagPlayback(bag)  # the summary is intact: the damage only shows while reading
    with pytest.raises(BagError, match="damaged: metadata counts 400 messages.* only 0 could be read"):
        list(playback.messages())
