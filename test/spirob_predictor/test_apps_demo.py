"""make demo reruns: the demo replaces its own earlier bag (--replace) and nothing else."""
from __future__ import annotations

from spirob_predictor.apps.demo import clear_bag


def test_an_earlier_demo_bag_is_replaced_only_when_asked(tmp_path):
    bag = tmp_path / "bag"
    assert clear_bag(bag, replace=False) is None  # nothing there
    bag.mkdir()
    (bag / "bag.mcap").write_bytes(b"x")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert "pass --replace" in clear_bag(bag, replace=False) and bag.is_dir()
    assert clear_bag(bag, replace=True) is None and not bag.exists()


def test_a_folder_that_is_not_a_bag_is_never_removed(tmp_path):
    bag = tmp_path / "bag"
    (bag / "notes").mkdir(parents=True)
    (bag / "bag.mcap").write_bytes(b"x")
    assert "more than a bag" in clear_bag(bag, replace=True) and (bag / "notes").is_dir()
