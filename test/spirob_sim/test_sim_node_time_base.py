"""sim_node's stamps stay on the wall clock through a stall: the process is stopped
for 2 s (SIGSTOP, as a starved CPU would), then continues. It catches up 0.5 s, skips the rest,
says so in diagnostics, and its joint_states stamps lag the wall clock afterwards as little as
before (the old pacer re-anchored and kept them ~2 s behind for good)."""
from __future__ import annotations

import signal
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from ros_helpers import NodeProcess, TestNode, status_values
from spirob_msgs_py.codecs import stamp_to_seconds
from spirob_msgs_py.qos import sensor_qos


def test_stamps_keep_following_the_wall_clock_after_a_stall():
    with NodeProcess("sim_node", {"diagnostics_period_s": 0.5}) as sim, TestNode("stall_observer") as test:
        lags: list[tuple[float, float]] = []  # (wall at receipt, wall - stamp)
        test.node.create_subscription(
            JointState, "joint_states",
            lambda m: lags.append((time.time(), time.time() - stamp_to_seconds(m.header.stamp))), sensor_qos())
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        test.spin_until(lambda: len(lags) > 60, 60.0, "joint states", sim)
        test.spin_for(1.0)
        before = np.median([lag for _, lag in lags[-60:]])
        sim.proc.send_signal(signal.SIGSTOP)
        time.sleep(2.0)
        sim.proc.send_signal(signal.SIGCONT)
        resumed = time.time()
        test.spin_for(3.0)
        after = np.median([lag for t, lag in lags if t > resumed + 1.5])

        def sim_status() -> dict:
            for msg in reversed(diagnostics):
                for s in msg.status:
                    if s.name.startswith("sim_node"):
                        return {"message": s.message, **status_values(s)}
            return {}

        messages = [s.message for msg in diagnostics for s in msg.status if s.name.startswith("sim_node")]
        assert sim.stop() == 0
    assert after < before + 0.25, (before, after)  # not ~2 s behind
    assert 1.2 < float(sim_status()["skipped_s"]) < 2.0
    assert any("behind real time: 1." in m and "stamps jumped" in m for m in messages), messages
