"""The shipped launch files' node sets, run here as `ros2 launch` would start them (launch_ros
is not on PyPI: test/launch_shim.py evaluates the real files and starts the same nodes as
console scripts, lifecycle transitions through ChangeState): the ensemble arrives, every topic
has one publisher, the lifecycle nodes end up active, and Ctrl-C stops every node with exit 0
and no traceback."""
from __future__ import annotations

from pathlib import Path

import pytest
from launch_shim import BringUp, describe
from ros_helpers import TestNode
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray

from spirob_msgs_py.codecs import decode_ensemble
from spirob_msgs_py.qos import ensemble_qos, sensor_qos

ROOT = Path(__file__).resolve().parents[1]
SIM = ROOT / "src/spirob_predictor/launch/sim_bringup.launch.py"
HARDWARE = ROOT / "src/spirob_hardware/launch/hardware_bringup.launch.py"
#: Topics many nodes publish by design (the aggregator convention, rcl's own).
SHARED = {"/diagnostics", "/rosout", "/parameter_events"}


def publishers_per_topic(test: TestNode) -> dict[str, list[str]]:
    return {topic: sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                          for i in test.node.get_publishers_info_by_topic(topic))
            for topic, _ in test.node.get_topic_names_and_types()}


def assert_one_publisher_per_topic(test: TestNode) -> None:
    shared = {t: p for t, p in publishers_per_topic(test).items() if len(p) > 1 and t not in SHARED}
    assert not shared, f"topics with more than one publisher: {shared}"


def run_bringup(description, expect_topics: list[str], lifecycle: dict[str, str], timeout_s: float = 120.0):
    with TestNode("bringup_check", namespace="/spirob") as test, BringUp(description, test) as bringup:
        ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        states = bringup.run_transitions()
        assert states == lifecycle, states
        test.spin_until(lambda: len(ensembles) >= 1 and all(test.node.count_publishers(t) for t in expect_topics),
                        timeout_s, f"an ensemble and publishers on {expect_topics}")
        bringup.check_running()
        decoded = decode_ensemble(ensembles[-1])
        assert decoded.angles.shape[0] == 64 and decoded.angles.shape[2] == 23
        test.spin_for(1.0)  # let late publishers show up in the graph
        assert_one_publisher_per_topic(test)
        graph = publishers_per_topic(test)
        codes = bringup.stop()
        errors = {name: proc.errors() for name, proc in bringup.procs.items()}
    assert all(code == 0 for code in codes.values()), (codes, errors)
    assert not any("Traceback" in text for text in errors.values()), errors
    return graph


def test_sim_bringup_predicts_with_one_publisher_per_topic():
    graph = run_bringup(describe(SIM), ["/spirob/joint_states", "/spirob/tendon_command"],
                        {"predictor_node": "active"})
    assert graph["/spirob/joint_states"] == ["/spirob/sim_node"]
    assert graph["/spirob/sim/tendon_state"] == ["/spirob/sim_node"] and "/spirob/tendon_state" not in graph
    assert graph["/spirob/prediction/ensemble"] == ["/spirob/predictor_node"]


@pytest.mark.slow
def test_hardware_bringup_emulated_runs_end_to_end():
    """`ros2 launch spirob_hardware hardware_bringup.launch.py emulate:=true`: the J60 emulator
    in the driver, sim_node rendering the camera (driven by tendon_command_applied),
    camera_node's joint states feeding the predictor."""
    graph = run_bringup(describe(HARDWARE, emulate="true"),
                        ["/spirob/tendon_state", "/spirob/tendon_command_applied", "/spirob/camera/image_raw",
                         "/spirob/markers"],
                        {"j60_driver": "active", "predictor_node": "active"}, timeout_s=180.0)
    assert graph["/spirob/joint_states"] == ["/spirob/camera_node"]  # the sim's went to sim/joint_states
    assert graph["/spirob/tendon_state"] == ["/spirob/j60_driver"] and graph["/spirob/markers"] == ["/spirob/camera_node"]
    assert graph["/spirob/sim/joint_states"] == ["/spirob/sim_node"]


def test_hardware_bringup_on_the_lab_pc_uses_can0_and_sensor_data_images():
    d = describe(HARDWARE)
    nodes = {n.executable: n for n in d.nodes}
    assert "sim_node" not in nodes  # no stand-in robot on the real one
    assert nodes["j60_driver_node"].params | {"autostart": False} == {"interface": "socketcan", "channel": "can0",
                                                                      "emulate": False, "autostart": False}
    assert nodes["camera_node"].params["image_reliability"] == "best_effort"
    assert nodes["j60_driver_node"].transitions == ["configure", "activate"]
    lab_b = describe(HARDWARE, namespace="lab_b", emulate="true", channel="bench")
    assert {n.namespace for n in lab_b.nodes} == {"/lab_b"}
    assert {n.executable: n for n in lab_b.nodes}["j60_driver_node"].params["channel"] == "bench"


def test_launch_files_keep_a_namespace_argument_and_set_no_node_namespace_elsewhere():
    for path in (SIM, HARDWARE):
        d = describe(path, namespace="x")
        assert d.declared["namespace"].default_value == "spirob"
        assert {n.namespace for n in d.nodes} == {"/x"}
        assert all(n.lifecycle == (n.executable in ("predictor_node", "j60_driver_node")) for n in d.nodes)
        assert all(n.params.get("autostart") is False for n in d.nodes if n.lifecycle)  # the file drives them


def test_sim_bringup_records_into_bags_only_when_asked():
    assert "recorder_node" not in {n.executable for n in describe(SIM).nodes}
    recorder = {n.executable: n for n in describe(SIM, record="true", bag="bags/x").nodes}["recorder_node"]
    assert recorder.params["output"] == "bags/x"


def test_a_state_topic_is_received_from_the_sim_bringup_node_set_in_another_namespace():
    """`namespace:=lab_b`: the nodes connect there (a short run: joint states arrive)."""
    with TestNode("ns_check", namespace="/lab_b") as test, BringUp(describe(SIM, namespace="lab_b"), test) as bringup:
        joints = test.collect(JointState, "joint_states", sensor_qos())
        bringup.run_transitions()
        test.spin_until(lambda: len(joints) >= 10, 60.0, "joint states in /lab_b")
        assert test.node.count_subscribers("/lab_b/tendon_command") >= 1
        codes = bringup.stop()
        assert all(code == 0 for code in codes.values()), (codes, {n: p.errors() for n, p in bringup.procs.items()})
