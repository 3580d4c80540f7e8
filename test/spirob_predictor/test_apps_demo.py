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


def test_restarts_of_a_looped_profile_are_found_and_the_chirp_is_not_one():
    import numpy as np

    from spirob_description import get_profile
    from spirob_predictor.apps.demo import InstantScore, command_restarts, restart_summary

    profile = get_profile("curl_chirp")
    t = np.arange(0.0, 20.0, 1 / 60)
    start = 1.0  # the demo's start_delay_s: the first value holds, then the profile loops
    u = profile(np.mod(np.maximum(t - start, 0.0), profile.duration_s))
    restarts = command_restarts(t + 100.0, u, profile)  # any clock
    assert np.allclose(restarts - 100.0, start + profile.duration_s * np.arange(1, 4), atol=1 / 60 + 1e-9)
    assert command_restarts(t[:300], u[:300], profile).size == 0  # one run, chirp included: none
    late = u.copy()
    late[176:181] = late[175]  # five commands lost in the chirp, then the player's next: a step, not a restart
    own = np.abs(np.diff(profile(np.arange(0.0, profile.duration_s + 1 / 60, 1 / 60)), axis=0)).max()
    assert np.abs(late[181] - late[180]).max() > 2 * own  # as large a step as a restart's
    np.testing.assert_array_equal(command_restarts(t, late, profile), command_restarts(t, u, profile))

    inside = InstantScore(1.0, 10.0, 0.9, "a.png")
    crossing = InstantScore(2.0, 30.0, 0.5, "b.png", after_restart_s=0.5)
    after = InstantScore(3.0, 20.0, 0.7, "c.png", restart_in_history=True)
    summary = restart_summary([inside, crossing, after])
    assert summary["no_restart"] == {"instants": 1, "mean_es_mm": 10.0, "mean_tip_coverage": 0.9}
    assert summary["sees_restart"]["instants"] == 2 and summary["sees_restart"]["mean_es_mm"] == 25.0


def test_the_demo_defaults_to_the_checkpoint_trained_on_looped_commands():
    """The demo loops its profile, so its default is the shipped file trained across restarts;
    '' still gives the node's own default (trained on single runs)."""
    from spirob_predictor.apps.demo import build_parser
    from spirob_predictor.checkpoint import read_checkpoint
    from spirob_predictor.runtime.nodes.predictor_node import resolve_checkpoint, shipped_checkpoint

    default = resolve_checkpoint(build_parser().parse_args([]).checkpoint)
    assert default != shipped_checkpoint()
    members = read_checkpoint(default)["train"]["members"]
    assert members and all(m["config"].endswith("_looped") for m in members)
    assert resolve_checkpoint(build_parser().parse_args(["--checkpoint", ""]).checkpoint) == shipped_checkpoint()
