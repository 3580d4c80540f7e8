"""predictor_node over DDS with the issue-11 stall as input: joint states stamped 1.3 s behind
the wall clock (a sim that fell behind), commands on the wall clock (command_player). Before
the fix it never predicted ("no tendon_command in force at the start of the history") and
logged nothing; now it measures the offset, applies it, logs the change once and predicts.
Out-of-range commands are rejected by reason on the way."""
from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray

from conftest import synthetic_execution
from ros_helpers import NodeProcess, TestNode, status_values
from spirob_description import joint_names
from spirob_msgs_py.codecs import encode_joint_state, encode_tendon_command, ensemble_stamp_s
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos

LAG_S = 1.3
DT = 1.0 / 60.0


def test_a_publisher_clock_offset_is_measured_applied_and_logged_and_bad_tensions_are_rejected():
    _, q, u = synthetic_execution(np.random.default_rng(3), steps=240)
    names = joint_names(23)
    params = {"K": 4, "horizon_s": 0.5, "period": 0.2, "diagnostics_period_s": 0.3}
    with NodeProcess("predictor_node", params) as node, TestNode("clock_feeder") as test:
        joint_pub = test.node.create_publisher(JointState, "joint_states", sensor_qos())
        command_pub = test.node.create_publisher(JointState, "tendon_command", command_qos())
        ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)

        def status() -> dict:
            for msg in reversed(diagnostics):
                for s in msg.status:
                    if s.name.startswith("predictor_node"):
                        return {"message": s.message, **status_values(s)}
            return {}

        test.spin_until(lambda: joint_pub.get_subscription_count() and command_pub.get_subscription_count(),
                        60.0, "the predictor's subscriptions", node)
        sent, until = [], time.monotonic() + 20.0
        while time.monotonic() < until:
            now, k = time.time(), len(sent)
            if k == 30:  # once the stream flows (both ends matched): two out-of-range commands
                command_pub.publish(encode_tendon_command(now, [-5.0, 1.0]))  # cables only pull
                command_pub.publish(encode_tendon_command(now, [1.0, 100.0]))  # above 40 N
            command_pub.publish(encode_tendon_command(now, u[k % len(u)]))
            joint_pub.publish(encode_joint_state(now - LAG_S, names, q[k % len(q)]))
            sent.append(now - LAG_S)
            test.spin_for(DT)
            if ensembles and float(status().get("clock_offset_s", 0)) > 0:
                until = min(until, time.monotonic() + 2.5)  # the state log is throttled to a line per 2 s
        assert ensembles, f"no ensemble; predictor says {status().get('message')!r}"
        stamps = [ensemble_stamp_s(m) for m in ensembles]
        assert all(min(sent) - 1e-6 <= s <= max(sent) + 1e-6 for s in stamps)  # stamped in the joint states' time
        diag = status()
        assert abs(float(diag["clock_offset_s"]) - LAG_S) < 0.15, diag["clock"]
        assert "applied to align them" in diag["clock"] and "clock offset between publishers" in diag["message"]
        assert diag["rejected_command_out_of_range"] == "2" and diag["tension_max_n"] == "40"
        assert node.stop() == 0
        out = node.output()
    lines = [line for line in out.splitlines() if "state:" in line]
    assert any("offset +1." in line and "applied" in line for line in lines), lines
    assert len(lines) == len(set(line.split("]: ", 1)[-1] for line in lines))  # each change once
