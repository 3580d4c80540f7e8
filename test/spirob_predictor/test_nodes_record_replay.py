"""A bag replayed by player_node and recorded by recorder_node over DDS comes out equal to the
original and loads with the training data loader exactly like a simulated execution."""
import shutil

import numpy as np
from ros_helpers import NodeProcess, TestNode
from sensor_msgs.msg import JointState

from spirob_msgs_py.bags import read_bag_arrays
from spirob_msgs_py.qos import sensor_qos
from spirob_predictor.data.dataset import TransitionSet, load_dataset

TOPICS = ["/spirob/joint_states", "/spirob/tendon_command"]


def record_replay(test, source, target):
    """Recorder subscribed first (to placeholder publishers); the player waits for it, then plays at 3x."""
    placeholders = [test.node.create_publisher(JointState, topic, sensor_qos()) for topic in TOPICS]
    with NodeProcess("recorder_node", {"output": str(target), "topics": TOPICS}) as recorder:
        test.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in placeholders), 10.0,
                        "the recorder's subscriptions", recorder)
        with NodeProcess("player_node", {"bag": str(source), "rate": 3.0, "wait_for_subscribers": 1,
                                         "start_delay_s": 0.2}) as player:
            test.spin_until(lambda: not player.running(), 15.0, "the player to finish")
            assert player.wait() == 0, player.output()
        assert recorder.stop() == 0, recorder.output()
    for p in placeholders:
        test.node.destroy_publisher(p)


def test_replayed_and_recorded_bags_equal_the_originals_and_load_for_training(synthetic_dataset, tmp_path):
    recorded = tmp_path / "recorded"
    recorded.mkdir()
    shutil.copy(synthetic_dataset / "robot.yaml", recorded / "robot.yaml")
    originals = [synthetic_dataset / "train" / "exec_000", synthetic_dataset / "dev" / "exec_000"]
    with TestNode() as test:
        for source in originals:
            record_replay(test, source, recorded / source.parent.name / f"session_{source.name}")
    for source in originals:
        original = read_bag_arrays(source)
        copy = read_bag_arrays(recorded / source.parent.name / f"session_{source.name}")
        np.testing.assert_array_equal(copy.t, original.t)
        np.testing.assert_array_equal(copy.q, original.q)
        np.testing.assert_array_equal(copy.u, original.u)
    # The loader spirob-train uses sees the recorded dataset as it sees the simulated one.
    dataset = load_dataset(recorded)
    reference = load_dataset(synthetic_dataset)
    assert dataset.dt == reference.dt and dataset.robot.matches(reference.robot)
    for split in ("train", "dev"):
        assert len(dataset.splits[split]) == 1
        np.testing.assert_array_equal(dataset.splits[split][0].q, reference.splits[split][0].q)
        np.testing.assert_array_equal(dataset.splits[split][0].u, reference.splits[split][0].u)
        assert TransitionSet(dataset.splits[split], history_length=6).samples.numel() > 0
