"""bringup: a node that fails to start surfaces as BringupError with its log, and stop() ends the
others cleanly (SIGINT, reverse order) so no process outlives the group."""
from __future__ import annotations

import os

import pytest

from spirob_predictor.apps.bringup import BringupError, NodeGroup, Watcher, bad_exit_codes, node_env


def test_failed_node_is_reported_and_the_rest_stopped(tmp_path):
    domain = int(os.environ["ROS_DOMAIN_ID"])
    group = NodeGroup(tmp_path / "logs", node_env(domain))
    watcher = Watcher(domain, "bringup_test_watcher")
    try:
        healthy = group.start("recorder_node", {"output": str(tmp_path / "bag"), "topics": ["joint_states"]})
        group.start("command_player", {"profile": "no_such_profile"})
        with pytest.raises(BringupError, match=r"command_player exited with code 2:\n.*no_such_profile"):
            watcher.spin_until(lambda: False, group, 60.0, "the failing node")
        assert healthy.poll() is None
    finally:
        watcher.close()
        codes = group.stop()
    assert codes == {"command_player": 2, "recorder_node": 0} and bad_exit_codes(codes) == {"command_player": 2}
    assert healthy.poll() == 0 and (tmp_path / "bag" / "metadata.yaml").is_file()  # closed its bag on SIGINT


def test_unknown_node_and_domain_are_refused(tmp_path):
    with pytest.raises(ValueError, match="domain id must be in 0..232, got 233"):
        node_env(233)
    group = NodeGroup(tmp_path, node_env(0))
    with pytest.raises(ValueError, match="unknown node 'talker'"):
        group.start("talker", {})
    assert group.stop() == {}
