"""bringup: a node that fails to start surfaces as BringupError with its log, and stop() ends the
others cleanly (SIGINT, reverse order) so no process outlives the group."""
from __future__ import annotations

import os
import time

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


SIGTERM_SCRIPT = """
import sys, time
from pathlib import Path
from spirob_predictor.apps.bringup import NodeGroup, interrupt_on_sigterm, node_env
interrupt_on_sigterm()
group = NodeGroup(Path(sys.argv[1]), node_env(int(sys.argv[2])))
try:
    node = group.start("command_player", {"profile": "curl"})
    print(node.pid, flush=True)
    time.sleep(120)
except KeyboardInterrupt as err:
    print(f"stopping: {err}", flush=True)
finally:
    print(f"codes {group.stop()}", flush=True)
"""


def test_sigterm_stops_the_group_instead_of_orphaning_its_nodes(tmp_path):
    """`kill <lab_session>` used to leave its sim_node publishing into the next session's domain."""
    import signal
    import subprocess
    import sys

    script = subprocess.Popen([sys.executable, "-c", SIGTERM_SCRIPT, str(tmp_path), os.environ["ROS_DOMAIN_ID"]],
                              stdout=subprocess.PIPE, text=True)
    try:
        child = int(script.stdout.readline())
        time.sleep(1.0)
        os.kill(child, 0)  # the node is running
        script.send_signal(signal.SIGTERM)
        out, _ = script.communicate(timeout=30)
    finally:
        if script.poll() is None:
            script.kill()
    assert script.returncode == 0
    assert "stopping: signal SIGTERM" in out and "codes {'command_player': 0}" in out, out
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)  # gone, not orphaned
