"""The recorder/player core without ROS: threaded writing keeps per-topic order and counts,
errors name the problem, playback ordering and timing, damaged bags are BagErrors."""
import numpy as np
import pytest

from spirob_msgs_py.bags import BagError, read_bag_arrays, write_execution_bag
from spirob_msgs_py.codecs import ROSBAGS, encode_joint_state, encode_tendon_command
from spirob_predictor.runtime.recording import BagPlayback, BagRecorder, offered_qos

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

    def io_error(*args):  # (a full disk is not this: see the disk-full tests below)
        raise OSError(5, "Input/output error")

    recorder._bag.write_raw = io_error  # the storage fails under the writer thread
    recorder.write(topic, 0, ROSBAGS.serialize(encode_tendon_command(0.0, [1.0, 1.0], factory=ROSBAGS)))
    with pytest.raises(BagError, match="Input/output error"):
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


class FakeDisk:
    """shutil.disk_usage stand-in: `free` bytes, shrinking as the test says."""

    def __init__(self, free: float) -> None:
        self.free = free

    def __call__(self, path):
        return type("usage", (), {"free": self.free, "total": 1e12, "used": 0})()


def joint_message(k: int) -> bytes:
    names = [f"joint_{i}" for i in range(1, 24)]
    return ROSBAGS.serialize(encode_joint_state(1.0 + k / 100, names, np.full(23, k * 1e-3), factory=ROSBAGS))


def test_recorder_reports_its_data_rate_and_warns_when_the_disk_lasts_under_ten_minutes(tmp_path):
    now = [0.0]
    disk = FakeDisk(50e9)
    recorder = BagRecorder(tmp_path / "bag", clock=lambda: now[0], disk_usage=disk)
    topic = recorder.add_topic("/spirob/joint_states", JS)
    size = len(joint_message(0))
    for second in range(1, 6):  # 100 messages a second
        for k in range(100):
            recorder.write(topic, int(second * 1e9) + k, joint_message(k))
        while recorder.stats().backlog:
            pass
        now[0] = float(second)
    lines = recorder.report()
    stats = recorder.stats()
    assert stats.data_rate_mb_s == pytest.approx(100 * size / 1e6, rel=0.01)
    assert lines == [("info", lines[0][1])] and f"{100 * size / 1e6:.2f} MB/s" in lines[0][1]
    disk.free = 100e6 + stats.data_rate_mb_s * 1e6 * 60 * 9  # 9 minutes left above the 100-MB stop
    recorder._checked_at = -1.0  # (the writer looks again on its next message)
    recorder.write(topic, int(7e9), joint_message(0))
    while recorder.stats().backlog:
        pass
    warning = [line for level, line in recorder.report() if level == "warn"]
    assert len(warning) == 1 and warning[0].startswith("free disk lasts 9.0 min at")
    assert recorder.report() == []  # throttled
    recorder.close()


def test_a_disk_full_error_closes_the_bag_cleanly_and_later_messages_are_dropped_not_raised(tmp_path):
    """OSError(ENOSPC) from the writer: the bag closes with what was written (readable), the
    callback side keeps working, close() does not raise, counts add up."""
    import errno

    recorder = BagRecorder(tmp_path / "bag")
    topic = recorder.add_topic("/spirob/joint_states", JS)
    write_raw, calls = recorder._bag.write_raw, [0]

    def filling(*args):
        calls[0] += 1
        if calls[0] > 50:
            raise OSError(errno.ENOSPC, "No space left on device")
        write_raw(*args)

    recorder._bag.write_raw = filling
    for k in range(200):
        recorder.write(topic, int(1e9) + k, joint_message(k))
    recorder._thread.join(10.0)
    for k in range(200, 210):
        recorder.write(topic, int(1e9) + k, joint_message(k))  # after the disk filled: no exception
    stats = recorder.close()
    assert stats.disk_full.startswith("disk full (No space left on device): recording stopped after 50 messages")
    assert stats.topics[0].received == 210 and stats.topics[0].written == 50 and stats.dropped == 160
    assert stats.backlog == 0 and not stats.error
    assert [level for level, _ in recorder.report()] == ["error"] and recorder.report() == []
    assert BagPlayback(tmp_path / "bag").topics[0].count == 50  # a complete bag: metadata.yaml and all


def test_recording_stops_before_the_disk_is_full(tmp_path):
    disk = FakeDisk(1e9)
    recorder = BagRecorder(tmp_path / "bag", min_free_mb=100.0, disk_usage=disk)
    topic = recorder.add_topic("/spirob/joint_states", JS)
    for k in range(20):
        recorder.write(topic, k, joint_message(k))
    while recorder.stats().backlog:
        pass
    disk.free = 99e6
    recorder._checked_at = -1.0
    for k in range(20, 30):
        recorder.write(topic, k, joint_message(k))
    recorder._thread.join(10.0)
    stats = recorder.close()
    assert stats.disk_full.startswith("disk nearly full (99 MB free, limit 100 MB)")
    assert stats.topics[0].written == 20 and stats.dropped == 10
    assert BagPlayback(tmp_path / "bag").topics[0].count == 20


def test_default_bag_folder_is_under_bags_never_the_cwd():
    from spirob_predictor.runtime.recording import default_bag_folder

    folder = default_bag_folder()
    assert folder.parts[:2] == ("bags", "recordings") and folder.name.startswith("spirob_")
