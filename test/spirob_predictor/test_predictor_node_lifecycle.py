"""predictor_node as a lifecycle node and its live parameters, driven through the services the
ros2 CLI calls (`ros2 lifecycle set` = ChangeState, `ros2 param set/describe`), with the shipped
checkpoint (K and the horizon kept small so sampling is fast here).

- a bad checkpoint: configure FAILS with the reason (log and diagnostics), the node stays
  unconfigured, and the checkpoint can then be set and configure succeeds;
- inactive: subscribed (the history fills) but nothing is sampled; activate: ensembles;
  deactivate: they stop, the history stays (a reactivated node predicts after 2 new states,
  not after L = 30); cleanup: the model and subscriptions are gone;
- K changes live (the next ensembles have the new K), a wrong type and a configure-time
  parameter while active are refused with their reasons.
"""
from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_helpers import NodeProcess, TestNode, status_values
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray

from spirob_description import joint_names
from spirob_msgs_py.codecs import decode_ensemble, encode_joint_state, encode_tendon_command
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos

NODE = "/spirob/predictor_node"
DT = 1.0 / 60.0
NAMES = joint_names(23)
PARAMS = {"K": 4, "horizon_s": 0.5, "period": 0.2, "diagnostics_period_s": 0.2, "threads": 1}


class Feed:
    """Joint states and commands at 60 Hz (stamps from 500 s), the outputs collected."""

    def __init__(self, test: TestNode) -> None:
        self.test, self.k = test, 0
        self.joints = test.node.create_publisher(JointState, "joint_states", sensor_qos())
        self.commands = test.node.create_publisher(JointState, "tendon_command", command_qos())
        self.ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        self.diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)

    def steps(self, n: int) -> None:
        for _ in range(n):
            stamp = 500.0 + self.k * DT
            self.commands.publish(encode_tendon_command(stamp, [2.0, 1.0]))
            self.joints.publish(encode_joint_state(stamp, NAMES, np.full(23, 0.01 * np.sin(self.k / 20))))
            self.k += 1
            self.test.spin_for(0.01)

    def status(self) -> DiagnosticStatus | None:
        for msg in reversed(self.diagnostics):
            for s in msg.status:
                if s.name.startswith("predictor_node"):
                    return s
        return None

    def values(self) -> dict:
        s = self.status()
        return {} if s is None else status_values(s)


def test_lifecycle_transitions_through_change_state(tmp_path):
    bad = tmp_path / "missing.pt"
    with TestNode("lifecycle_test") as test, \
            NodeProcess("predictor_node", {**PARAMS, "autostart": False, "checkpoint": str(bad)}) as node:
        feed = Feed(test)
        assert test.lifecycle_state(NODE, node) == "unconfigured"
        assert not test.lifecycle(NODE, "configure", node)  # FAILURE: the checkpoint does not exist
        assert test.lifecycle_state(NODE, node) == "unconfigured"
        test.spin_until(lambda: feed.status() is not None and "configure failed" in feed.status().message, 10.0,
                        "the configure failure in diagnostics", node)
        assert str(bad) in feed.status().message and feed.status().level == DiagnosticStatus.ERROR
        assert str(bad) in node.output()  # and in the log

        [ok] = test.set_parameters(NODE, {"checkpoint": ""}, node)  # unconfigured: configure-time values may change
        assert ok.successful, ok.reason
        assert test.lifecycle(NODE, "configure", node)
        assert test.lifecycle_state(NODE, node) == "inactive"
        feed.steps(45)  # more than L = 30: the history fills while inactive
        test.spin_until(lambda: feed.values().get("history") == "ready", 10.0, "a full history while inactive", node)
        test.spin_for(0.6)
        assert not feed.ensembles, "an inactive predictor sampled"

        assert test.lifecycle(NODE, "activate", node)
        test.spin_until(lambda: len(feed.ensembles) >= 1, 30.0, "an ensemble once active", node)
        assert decode_ensemble(feed.ensembles[-1]).angles.shape == (4, 30, 23)

        assert test.lifecycle(NODE, "deactivate", node)  # joins the sampling thread before it answers
        test.spin_until_quiet(feed.ensembles, 0.5, 10.0, "ensembles published before deactivating", node)
        count = len(feed.ensembles)
        feed.steps(5)
        test.spin_for(0.8)
        assert len(feed.ensembles) == count, "a deactivated predictor still published"
        assert feed.values().get("history") == "ready"  # the history was kept

        assert test.lifecycle(NODE, "activate", node)
        feed.steps(2)  # far fewer than L: only a kept history predicts now
        test.spin_until(lambda: len(feed.ensembles) > count, 30.0, "an ensemble right after reactivating", node)

        assert test.lifecycle(NODE, "deactivate", node) and test.lifecycle(NODE, "cleanup", node)
        assert test.lifecycle_state(NODE, node) == "unconfigured"
        test.spin_until(lambda: test.node.count_subscribers("/spirob/joint_states") == 0, 10.0,
                        "the subscriptions gone after cleanup", node)
        test.spin_until(lambda: "no model loaded" in feed.status().message, 10.0, "cleanup in diagnostics", node)
        assert node.stop() == 0, node.output()


def test_parameters_change_live_or_are_refused_with_a_reason():
    with TestNode("param_test") as test, NodeProcess("predictor_node", PARAMS) as node:
        feed = Feed(test)
        test.spin_until(lambda: test.node.count_publishers("/spirob/prediction/ensemble") > 0, 60.0,
                        "the autostarted predictor's publisher", node)
        assert test.lifecycle_state(NODE, node) == "active"  # autostart: the one-line ros2 run predicts
        [k, period, horizon] = test.describe_parameters(NODE, ["K", "period", "horizon_s"], node)
        assert k.integer_range[0].from_value == 2 and not k.read_only and "applies live" in k.additional_constraints
        assert period.floating_point_range[0].from_value == 0.01 and period.description
        assert "read at configure" in horizon.additional_constraints
        feed.steps(40)
        test.spin_until(lambda: len(feed.ensembles) >= 1, 30.0, "a first ensemble", node)
        assert decode_ensemble(feed.ensembles[-1]).angles.shape[0] == 4

        [accepted] = test.set_parameters(NODE, {"K": 6}, node)
        assert accepted.successful, accepted.reason
        count = len(feed.ensembles)
        feed.steps(20)
        test.spin_until(lambda: any(decode_ensemble(m).angles.shape[0] == 6 for m in feed.ensembles[count:]), 30.0,
                        "an ensemble of K = 6 after the change", node)
        test.spin_until(lambda: feed.values().get("K") == "6", 10.0, "K = 6 in diagnostics", node)

        refused = test.set_parameters(NODE, {"period": "fast"}, node)
        refused += test.set_parameters(NODE, {"horizon_s": 1.0}, node)
        refused += test.set_parameters(NODE, {"K": 1}, node)
        refused += test.set_parameters(NODE, {"solver": "rk4"}, node)
        assert not any(r.successful for r in refused)
        reasons = [r.reason for r in refused]
        assert reasons[0] == "period: expected a number, got 'fast'"
        assert reasons[1].startswith("horizon_s is read at configure: deactivate and cleanup first")
        assert "K out of range" in reasons[2] and "'rk4' is not one of" in reasons[3], reasons
        assert test.get_parameter(NODE, "period", node) == 0.2 and test.get_parameter(NODE, "K", node) == 6
        assert node.stop() == 0, node.output()


def test_namespace_comes_from_the_command_line():
    """`--ros-args -r __ns:=/x`: every topic under /x, diagnostics still on /diagnostics."""
    with TestNode("ns_test", namespace="/lab_b") as test, \
            NodeProcess("predictor_node", PARAMS, namespace="/lab_b") as node:
        test.spin_until(lambda: test.node.count_publishers("/lab_b/prediction/ensemble") > 0
                        and test.node.count_subscribers("/lab_b/joint_states") > 0
                        and ("predictor_node", "/lab_b") in test.node.get_node_names_and_namespaces(),
                        60.0, "endpoints and the node in /lab_b", node)
        assert test.lifecycle_state("/lab_b/predictor_node", node) == "active"
        published = {n for n, _ in test.node.get_publisher_names_and_types_by_node("predictor_node", "/lab_b")}
        subscribed = {n for n, _ in test.node.get_subscriber_names_and_types_by_node("predictor_node", "/lab_b")}
        assert "/diagnostics" in published and {"/lab_b/joint_states", "/lab_b/tendon_command"} <= subscribed
        topics = {n for n in published | subscribed if n not in ("/diagnostics", "/rosout", "/parameter_events")}
        assert all(n.startswith("/lab_b/") for n in topics), topics  # nothing fixed to /spirob
        assert node.stop() == 0, node.output()
