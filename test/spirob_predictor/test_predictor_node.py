"""predictor_node over DDS with a tiny checkpoint trained here: ensembles and markers from a
joint-state stream, and robustness (bad joint states, a gap, commands missing, a 1 kHz flood,
a missing or corrupt checkpoint). Every published ensemble must be finite, consistent
(positions = FK(angles)) and stamped with a valid observation it was conditioned on."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from conftest import synthetic_execution
from ros_helpers import NodeProcess, TestNode, run_node, status_values
from spirob_description import forward_kinematics, joint_names
from spirob_msgs_py.codecs import decode_ensemble, encode_command_plan, encode_joint_state, encode_tendon_command
from spirob_msgs_py.qos import command_qos, ensemble_qos, sensor_qos
from spirob_predictor.training.cli import main as train_main

ROOT = Path(__file__).resolve().parents[2]
DT = 1.0 / 60.0
NAMES = joint_names(23)
T0 = 1000.0  # stamps of the test streams (s)
NODE_PARAMS = {"K": 4, "horizon_s": 0.5, "period": 0.2, "diagnostics_period_s": 0.3, "threads": 1}


@pytest.fixture(scope="module")
def tiny_checkpoint(synthetic_dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("predictor_node") / "flow_tiny.pt"
    assert train_main(["--config", str(ROOT / "config/train/flow_tiny.yaml"), "--data", str(synthetic_dataset),
                       "--out", str(out), "--debug", "--no-progress"]) == 0
    return out


class Harness:
    """The test's side: publishers of joint states, commands and plans; collected outputs."""

    def __init__(self, test: TestNode) -> None:
        self.test = test
        node = test.node
        self.joint_pub = node.create_publisher(JointState, "joint_states", sensor_qos())
        self.command_pub = node.create_publisher(JointState, "tendon_command", command_qos())
        self.plan_pub = node.create_publisher(JointTrajectory, "tendon_command_plan", command_qos())
        self.ensembles = test.collect(Float32MultiArray, "prediction/ensemble", ensemble_qos())
        self.markers = test.collect(MarkerArray, "prediction/markers", ensemble_qos())
        self.diagnostics = test.collect(DiagnosticArray, "/diagnostics", 50)
        rng = np.random.default_rng(1)
        _, self.q, self.u = synthetic_execution(rng, steps=240)

    def wait_connected(self, node: NodeProcess) -> None:
        self.test.spin_until(lambda: self.joint_pub.get_subscription_count() > 0
                             and self.command_pub.get_subscription_count() > 0
                             and self.test.node.count_publishers("/spirob/prediction/ensemble") > 0,
                             30.0, "the predictor's endpoints", node)

    def send_joint_state(self, stamp: float, position, names=NAMES) -> None:
        msg = JointState(name=list(names), position=[float(v) for v in position])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(stamp * 1e9)), 1_000_000_000)
        self.joint_pub.publish(msg)

    def send_step(self, k: int, stamp: float, command: bool = True) -> None:
        i = k % len(self.q)
        if command:
            self.command_pub.publish(encode_tendon_command(stamp, self.u[i]))
        self.joint_pub.publish(encode_joint_state(stamp, NAMES, self.q[i]))

    def stream(self, first: int, count: int, t0: float = T0, command: bool = True, wall_per_step: float = 0.01) -> list:
        stamps = []
        for k in range(first, first + count):
            stamp = t0 + k * DT
            self.send_step(k, stamp, command)
            stamps.append(stamp)
            self.test.spin_for(wall_per_step)
        return stamps

    def decoded(self):
        return [decode_ensemble(m) for m in self.ensembles]

    def status(self) -> dict:
        """The predictor's newest diagnostics (message + values)."""
        for msg in reversed(self.diagnostics):
            for status in msg.status:
                if status.name.startswith("predictor_node"):
                    return {"message": status.message, "level": status.level,
                            **status_values(status)}
        return {}


def start_predictor(checkpoint: Path, **params) -> NodeProcess:
    return NodeProcess("predictor_node", {**NODE_PARAMS, "checkpoint": str(checkpoint), **params})


def check_ensembles(ensembles, valid_stamps, k: int = 4, h: int = 30) -> None:
    """Finite, K x H x 23, positions = FK(angles), stamped with a valid observation."""
    assert ensembles
    valid = np.array(sorted(valid_stamps))
    for e in ensembles:
        assert e.positions.shape == (k, h, 23, 2) and np.isfinite(e.positions).all() and np.isfinite(e.angles).all()
        np.testing.assert_allclose(e.positions, forward_kinematics(e.angles.astype(float)), atol=2e-6)
        np.testing.assert_allclose(e.times, np.arange(1, h + 1) * DT, rtol=1e-5)
        assert np.abs(valid - e.stamp_s).min() < 1e-6, f"ensemble stamped {e.stamp_s}, not a valid joint state"


def test_stream_in_ensembles_and_markers_out(tiny_checkpoint):
    with start_predictor(tiny_checkpoint) as node, TestNode("feeder") as test:
        h = Harness(test)
        h.wait_connected(node)
        stamps = h.stream(0, 60)
        h.plan_pub.publish(encode_command_plan(stamps[-1], np.arange(31) * DT, np.tile([3.0, 0.5], (31, 1))))
        stamps += h.stream(60, 60)
        test.spin_until(lambda: len(h.ensembles) >= 3 and h.markers and "latency_ms_p50" in h.status(), 30.0,
                        "ensembles, markers and latency in diagnostics", node)
        check_ensembles(h.decoded(), stamps)
        status = h.status()
        assert status["history"] == "ready" and "no resampling" in status["resampling"]
        assert float(status["publish_rate_hz"]) > 0 and float(status["latency_ms_p50"]) > 0
        assert status["sampling_steps"] == "4" and status["K"] == "4" and status["H"] == "30"
        namespaces = {m.ns for m in h.markers[-1].markers if m.ns}
        assert namespaces == {"tip_paths", "mean_body", "tip_spread"}
        assert all(np.isfinite([p.x for m in h.markers[-1].markers for p in m.points]))
        assert node.stop() == 0


def test_bad_joint_states_are_rejected_counted_and_never_reach_an_ensemble(tiny_checkpoint):
    with start_predictor(tiny_checkpoint) as node, TestNode("feeder") as test:
        h = Harness(test)
        h.wait_connected(node)
        valid = h.stream(0, 30)
        q = h.q[0]
        for k in range(30, 90):
            stamp = T0 + k * DT
            if k % 6 == 0:
                h.send_joint_state(stamp - DT / 2, np.where(np.arange(23) == 5, np.nan, q))
            elif k % 6 == 1:
                h.send_joint_state(stamp - DT / 2, np.where(np.arange(23) == 5, np.inf, q))
            elif k % 6 == 2:
                h.send_joint_state(stamp - DT / 2, q[:22], NAMES[:22])
            elif k % 6 == 3:
                h.send_joint_state(stamp - DT / 2, q, NAMES[:22] + ["joint_99"])
            h.send_step(k, stamp)
            valid.append(stamp)
            if k % 6 == 4:
                h.send_joint_state(stamp - 3 * DT, q + 0.3)  # out of order
            elif k % 6 == 5:
                h.send_joint_state(stamp, q + 0.3)  # repeated stamp, other values
            test.spin_for(0.01)
        expected = {"non_finite": 20, "wrong_count": 10, "unknown_names": 10, "out_of_order": 10, "repeated_stamp": 10}
        test.spin_until(lambda: all(h.status().get(f"rejected_{r}") == str(n) for r, n in expected.items()), 20.0,
                        f"rejection counts {expected}", node)
        test.spin_until(lambda: len(h.ensembles) >= 3, 20.0, "ensembles", node)
        assert node.running() and h.status()["level"] == b"\x01"  # WARN: inputs rejected
        check_ensembles(h.decoded(), valid)
        assert node.stop() == 0


def test_a_gap_resets_the_history_and_ensembles_resume_on_new_data_only(tiny_checkpoint):
    with start_predictor(tiny_checkpoint) as node, TestNode("feeder") as test:
        h = Harness(test)
        h.wait_connected(node)
        before = h.stream(0, 40)
        test.spin_until(lambda: h.ensembles, 20.0, "a first ensemble", node)
        after = h.stream(100, 60)  # 60 samples (1 s) missing
        test.spin_until(lambda: h.status().get("resets_gap") == "1" and
                        any(decode_ensemble(m).stamp_s > after[0] for m in h.ensembles), 20.0,
                        "a reset and ensembles after the gap", node)
        check_ensembles(h.decoded(), before + after)
        # After the reset, the history refills with L = 6 samples of the new stream only.
        late = [e.stamp_s for e in h.decoded() if e.stamp_s > before[-1]]
        assert min(late) >= after[5] - 1e-6
        assert "gap" in h.status()["last_reset"]
        assert node.stop() == 0


def test_without_commands_nothing_is_published_until_they_arrive(tiny_checkpoint):
    with start_predictor(tiny_checkpoint) as node, TestNode("feeder") as test:
        h = Harness(test)
        h.wait_connected(node)
        h.stream(0, 60, command=False)
        test.spin_until(lambda: "no tendon_command" in h.status().get("message", ""), 10.0,
                        "'no tendon_command' in diagnostics", node)
        test.spin_for(0.5)
        assert not h.ensembles and node.running()
        with_commands = h.stream(60, 30)
        test.spin_until(lambda: h.ensembles, 20.0, "an ensemble once commands arrive", node)
        # Conditioned on a history with commands in force from its start: stamps after the
        # first command plus the history length.
        check_ensembles(h.decoded(), with_commands)
        assert min(e.stamp_s for e in h.decoded()) >= with_commands[0] + 6 * DT - 1e-6
        assert node.stop() == 0


def rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def test_a_1khz_flood_keeps_buffers_bounded_and_the_predictor_caught_up(tiny_checkpoint):
    with start_predictor(tiny_checkpoint) as node, TestNode("feeder") as test:
        h = Harness(test)
        h.wait_connected(node)
        rate, seconds = 1000.0, 4.0
        sent = []
        rss = []
        for k in range(int(rate * seconds)):
            stamp = T0 + k / rate
            i = int(k / (rate * DT)) % len(h.q)  # the 60 Hz trajectory, held between its samples
            h.command_pub.publish(encode_tendon_command(stamp, h.u[i]))
            h.joint_pub.publish(encode_joint_state(stamp, NAMES, h.q[i]))
            sent.append(stamp)
            if k % 10 == 9:
                test.spin_for(0.008)  # about 1 kHz of joint states and 1 kHz of commands
            if k % 1000 == 999:
                rss.append(rss_kb(node.proc.pid))
        # Caught up (no backlog): an ensemble conditioned on the newest grid point, which lies
        # within one checkpoint interval before the flood's last sample.
        test.spin_until(lambda: any(sent[-1] - DT < decode_ensemble(m).stamp_s <= sent[-1] for m in h.ensembles),
                        20.0, "an ensemble conditioned on the end of the flood", node)
        status = h.status()
        assert "resampling input at" in status["resampling"] and h.ensembles
        assert int(status["history_points"]) == 6  # L of the tiny checkpoint
        assert int(status["commands_kept"]) <= 1000 * (1.0 + 8 * DT) + 2  # one second beyond the history
        assert rss[-1] - rss[0] < 64 * 1024, f"RSS grew from {rss[0]} to {rss[-1]} kB"
        for e in h.decoded():
            assert np.isfinite(e.positions).all() and e.positions.shape == (4, 30, 23, 2)
        assert node.stop() == 0


@pytest.mark.parametrize("content, message", [(None, "checkpoint not found"),
                                              (b"not a checkpoint", "corrupt or not a checkpoint")])
def test_missing_or_corrupt_checkpoint_is_a_clear_error_and_exit_code_2(tmp_path, content, message):
    path = tmp_path / "model.pt"
    if content is not None:
        path.write_bytes(content)
    code, output = run_node("predictor_node", {"checkpoint": str(path)}, timeout_s=30.0)
    assert code == 2 and message in output and str(path) in output and "Traceback" not in output


@pytest.mark.parametrize("params, message", [({"period": 0.0}, "period out of range"), ({"K": 1}, "K out of range"),
                                             ({"K": 2.5}, "K: expected an integer"),
                                             ({"solver": "rk4"}, "'rk4'"),
                                             ({"marker_times_s": [1.0, -2.0]}, "marker_times_s must be finite and > 0"),
                                             ({"source_correlation": 1.0}, "source_correlation must lie in (-1, 1)"),
                                             ({"source_correlation": -1.5}, "source_correlation out of range"),
                                             ({"source_scale": -0.5}, "source_scale out of range")])
def test_bad_parameters_are_a_clear_error(tiny_checkpoint, params, message):
    code, output = run_node("predictor_node", {"checkpoint": str(tiny_checkpoint), **params}, timeout_s=30.0)
    assert code == 2 and message in output and "Traceback" not in output


def test_sampling_parameters_are_refused_for_the_physics_model_unless_left_at_the_checkpoints():
    from spirob_predictor.runtime.nodes.predictor_node import (CHECKPOINT_CORRELATION, PredictorNodeConfig,
                                                               SAMPLING_PARAMETERS, physics_refusal)
    own = PredictorNodeConfig()
    assert own.source_correlation == CHECKPOINT_CORRELATION
    physics_refusal("physics.pt", own, set(SAMPLING_PARAMETERS))  # all at 'the checkpoint's': nothing to refuse
    for name, value in (("steps", 4), ("solver", "midpoint"), ("precision", "fp32"), ("source_correlation", 0.0),
                        ("source_scale", 1.0)):
        with pytest.raises(ValueError, match=f"physics model: {name} does not apply"):
            physics_refusal("physics.pt", replace(own, **{name: value}), set(SAMPLING_PARAMETERS))
        physics_refusal("physics.pt", replace(own, **{name: value}), {"K"})  # not among the names changed
    with pytest.raises(ValueError, match="steps, source_correlation do not apply"):
        physics_refusal("physics.pt", replace(own, steps=2, source_correlation=0.5), set(SAMPLING_PARAMETERS))
    with pytest.raises(ValueError, match="source_scale must be > 0"):
        replace(own, source_scale=float("nan"))


def test_diagnostics_say_when_sampling_is_slower_than_the_period():
    from spirob_predictor.runtime.nodes.predictor_node import slower_than_period
    assert slower_than_period([0.5, 0.5], 0.25) is None  # too few ensembles to say
    assert slower_than_period([0.1, 0.2, 0.2], 0.25) is None
    message = slower_than_period([0.3, 0.4, 0.5, 0.1], 0.25)
    assert message == "sampling takes 0.35 s, longer than the period 0.25 s: one ensemble every 0.35 s"
