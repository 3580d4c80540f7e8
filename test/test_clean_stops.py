"""Clean stops: SIGINT and SIGTERM at random moments stop every node with exit code
0 and no traceback on stderr, with a CPU hog beside it and data flowing, so stops land in
callbacks, in the predictor's sampling thread and in the J60 driver's loop.

The default run stops each node twice (SIGINT, then SIGTERM); SPIROB_STOP_REPEATS=20 gives the
issue's 20 stops per node, alternating (about 25 min for the 8 nodes on this 2-core machine,
too long for every `make test`). A stop is sent at a random
moment 0-1.5 s after the node is up (in the graph, past its imports: a signal before
node_main installs its handler is Python's default, see node_main)."""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ros_helpers import NodeProcess, TestNode

ROOT = Path(__file__).resolve().parents[1]
STOPS = int(os.environ.get("SPIROB_STOP_REPEATS", "2"))
BAG = ROOT / "bags/samples/friction_variation/test/000_curl"
FAST_PREDICTOR = {"K": 8, "horizon_s": 1.0, "period": 0.1, "threads": 1}

#: executable -> (parameters, namespace, what shows the node is up and working)
NODES = {
    "sim_node": ({"real_time_factor": 1.0}, "/stop_test", "/stop_test/joint_states"),
    "command_player": ({"profile": "curl"}, "/stop_test", "/stop_test/tendon_command"),
    "predictor_node": (FAST_PREDICTOR, "/spirob", "/spirob/prediction/ensemble"),  # fed by the feeders below
    "ensemble_monitor": ({}, "/spirob", None),
    "recorder_node": ({}, "/spirob", None),  # records everything the feeders publish
    "player_node": ({"bag": str(BAG), "loop": True, "start_delay_s": 0.0}, "/stop_test", "/stop_test/joint_states"),
    "camera_node": ({}, "/stop_test", "/stop_test/markers"),
    "j60_driver_node": ({"emulate": True, "autostart": True}, "/stop_test", "/stop_test/tendon_state"),
}


@pytest.fixture(scope="module")
def feeders():
    """A CPU hog, and sim_node + command_player + a predictor (feed_predictor) in /spirob: joint
    states and commands for the predictor under test, ensembles for the monitor, a busy graph
    for the recorder."""
    # Niced: it takes every idle cycle of the node under test, but does not starve the timing-
    # sensitive tests (the J60 driver's 1 kHz loop) that run beside this one under `pytest -n 2`.
    hog = subprocess.Popen([sys.executable, "-c", "import os\nos.nice(10)\nwhile True: pass"])
    with NodeProcess("sim_node", {"real_time_factor": 1.0}) as sim, \
            NodeProcess("command_player", {"profile": "curl_chirp", "loop": True}) as player, \
            NodeProcess("predictor_node", FAST_PREDICTOR, extra_args=["-r", "__node:=feed_predictor"]) as _:
        yield sim, player
    hog.kill()
    hog.wait()


def stop_at_random_moments(executable: str, repeats: int, tmp_path: Path) -> None:
    params, namespace, working_topic = NODES[executable]
    rng = random.Random(hash(executable) & 0xFFFF)
    failures = []
    with TestNode(f"stop_{executable}", namespace=namespace) as test:
        for k in range(repeats):
            signum = (signal.SIGINT, signal.SIGTERM)[k % 2]
            if executable == "recorder_node":
                params = {"output": str(tmp_path / f"bag_{k}")}
            with NodeProcess(executable, params, namespace=namespace, cwd=tmp_path, stderr_apart=True) as node:
                name = "j60_driver" if executable == "j60_driver_node" else executable
                test.spin_until(lambda: (name, namespace) in test.node.get_node_names_and_namespaces(), 60.0,
                                f"{executable} in the graph", node)
                if working_topic:
                    test.spin_until(lambda: test.node.count_publishers(working_topic) > 0, 60.0,
                                    f"{executable} publishing {working_topic}", node)
                test.spin_for(rng.uniform(0.0, 1.5))
                code = node.stop(30.0, signum)
                errors = node.errors()
            if code != 0 or "Traceback" in errors:
                failures.append(f"stop {k} ({signal.Signals(signum).name}): exit {code}\n{errors[-3000:]}")
    assert not failures, "\n".join(failures)


@pytest.mark.timeout(1500)  # with SPIROB_STOP_REPEATS=20: 20 starts of a torch node under a hog take minutes
@pytest.mark.parametrize("executable", sorted(NODES))
def test_signals_stop_every_node_cleanly(executable, feeders, tmp_path):
    stop_at_random_moments(executable, STOPS, tmp_path)


@pytest.mark.parametrize("executable", ["predictor_node", "sim_node"])
def test_a_stop_while_the_node_is_still_starting_is_clean(executable, tmp_path):
    """node_main.stop_early: a signal during the heavy imports (torch, MuJoCo) or the constructor
    ends the node right after it is built, exit 0, no traceback."""
    params, namespace, _ = NODES[executable]
    rng = random.Random(7)
    for k, signum in enumerate((signal.SIGINT, signal.SIGTERM)):
        with NodeProcess(executable, params, namespace="/early_stop", cwd=tmp_path, stderr_apart=True) as node:
            end = time.monotonic() + 60.0
            while not catches_sigterm(node.proc.pid):  # stop_early ran: our handlers are in
                assert time.monotonic() < end and node.running(), node.output()
                time.sleep(0.005)
            time.sleep(rng.uniform(0.0, 0.3))  # still inside the imports (torch, MuJoCo take seconds)
            code = node.stop(60.0, signum)
            errors = node.errors()
        assert code == 0 and "Traceback" not in errors, (k, code, errors[-3000:])


def catches_sigterm(pid: int) -> bool:
    """Whether the process has a handler for SIGTERM (Python installs none by default)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signal.SIGTERM - 1) & 1)
    return False
