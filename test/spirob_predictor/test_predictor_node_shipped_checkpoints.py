"""predictor_node's `checkpoint` parameter takes a file or the name of a checkpoint shipped in
the package (spirob_predictor/data/<name>.pt); '' is the friction_variation default:

- a shipped name (flow_online_actuation_disturbance) configures that checkpoint, sampling
  with its own `config["sampling"]` (diagnostics: checkpoint, sampling_steps/solver); precision,
  source_correlation and source_scale change it live, and -1 / 0 / '' return to the file's;
- neither a file nor a shipped name: configure FAILS, and the reason (log and diagnostics)
  names the shipped checkpoints; with autostart it is a clear message and exit code 2;
- the resolution itself (runtime.nodes.predictor_node.resolve_checkpoint): '', names with and
  without .pt, files, unknown values.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ros_helpers import NodeProcess, TestNode, run_node, status_values

from spirob_predictor.checkpoint import CheckpointError, read_checkpoint
from spirob_predictor.models.compiled_flow import bf16_supported
from spirob_predictor.runtime.nodes.predictor_node import (CHECKPOINT_CORRELATION, SHIPPED_CHECKPOINT,
                                                           resolve_checkpoint, shipped_checkpoint, shipped_checkpoints)

NODE = "/spirob/predictor_node"
PARAMS = {"K": 4, "horizon_s": 0.5, "period": 0.2, "diagnostics_period_s": 0.2, "threads": 1, "autostart": False}
ONLINE = ("flow_online_friction_variation", "flow_online_actuation_disturbance",
          "flow_online_friction_variation_looped", "flow_online_actuation_disturbance_looped")


def predictor_status(diagnostics: list) -> DiagnosticStatus | None:
    for msg in reversed(diagnostics):
        for s in msg.status:
            if s.name.startswith("predictor_node"):
                return s
    return None


def test_the_online_checkpoints_are_shipped_and_resolve_by_name(tmp_path):
    shipped = shipped_checkpoints()
    assert set(ONLINE) <= set(shipped), shipped
    assert resolve_checkpoint("") == shipped_checkpoint() == shipped[SHIPPED_CHECKPOINT.removesuffix(".pt")]
    for name in ONLINE:
        assert resolve_checkpoint(name) == resolve_checkpoint(f"{name}.pt") == shipped[name]
        assert Path(shipped[name]).name == f"{name}.pt"
    own = tmp_path / "flow_online_actuation_disturbance"  # a file wins over a shipped name
    own.write_bytes(b"x")
    assert resolve_checkpoint(str(own)) == str(own)
    with pytest.raises(CheckpointError) as err:
        resolve_checkpoint("flow_online_nowhere")
    assert "flow_online_nowhere" in str(err.value) and all(name in str(err.value) for name in ONLINE)


def test_a_shipped_name_configures_that_checkpoint_and_an_unknown_one_fails_naming_them():
    with TestNode("shipped_checkpoint_test") as test, \
            NodeProcess("predictor_node", {**PARAMS, "checkpoint": "flow_online_nowhere"}) as node:
        diagnostics = test.collect(DiagnosticArray, "/diagnostics", 100)
        assert not test.lifecycle(NODE, "configure", node)  # FAILURE: neither a file nor a shipped name
        assert test.lifecycle_state(NODE, node) == "unconfigured"
        test.spin_until(lambda: (s := predictor_status(diagnostics)) is not None and "configure failed" in s.message,
                        10.0, "the configure failure in diagnostics", node)
        message = predictor_status(diagnostics).message
        assert "flow_online_nowhere" in message and all(name in message for name in ONLINE), message
        assert all(name in node.output() for name in ONLINE)  # and in the log

        [ok] = test.set_parameters(NODE, {"checkpoint": "flow_online_actuation_disturbance"}, node)
        assert ok.successful, ok.reason
        assert test.lifecycle(NODE, "configure", node)
        assert test.lifecycle_state(NODE, node) == "inactive"
        path = shipped_checkpoints()["flow_online_actuation_disturbance"]
        sampling = read_checkpoint(path)["config"]["sampling"]

        def loaded() -> dict:
            s = predictor_status(diagnostics)
            values = {} if s is None else status_values(s)
            return values if values.get("checkpoint") == path else {}

        test.spin_until(lambda: bool(loaded()), 10.0, "the shipped actuation_disturbance checkpoint in diagnostics",
                        node)
        values = loaded()
        assert int(values["sampling_steps"]) == sampling["steps"] and values["sampling_solver"] == sampling["solver"]
        # its source correlated in time as the file says (data/README.md, "Correlated source")
        assert float(values["sampling_source_correlation"]) == sampling.get("source_correlation", 0.0)
        # The shipped files sample with bf16 matmuls where the CPU has them; precision:=fp32 turns them off.
        assert sampling["bf16"] and values["sampling_precision"] == ("bf16" if bf16_supported() else "fp32")
        [ok] = test.set_parameters(NODE, {"precision": "fp32"}, node)
        assert ok.successful, ok.reason
        test.spin_until(lambda: loaded().get("sampling_precision") == "fp32", 10.0, "precision fp32 in diagnostics",
                        node)
        [refused] = test.set_parameters(NODE, {"precision": "fp16"}, node)
        assert not refused.successful and "precision" in refused.reason
        # source_correlation live: 0 = the paper's independent draws, -1 = the file's again; 1 refused.
        for value, expected in ((0.0, 0.0), (-0.4, -0.4), (CHECKPOINT_CORRELATION, sampling["source_correlation"])):
            [ok] = test.set_parameters(NODE, {"source_correlation": value}, node)
            assert ok.successful, ok.reason
            test.spin_until(lambda: loaded().get("sampling_source_correlation") == f"{expected:g}", 10.0,
                            f"source correlation {expected:g} in diagnostics", node)
        [refused] = test.set_parameters(NODE, {"source_correlation": 1.0}, node)
        assert not refused.successful and "(-1, 1)" in refused.reason, refused.reason
        assert loaded()["sampling_source_correlation"] == f"{sampling['source_correlation']:g}"
        # source_scale live: 1.2 scales the draws, 0 = the file's again (1 where it says none)
        own_scale = sampling.get("source_scale", 1.0)
        assert loaded()["sampling_source_scale"] == f"{own_scale:g}"
        for value, expected in ((1.2, 1.2), (0.0, own_scale)):
            [ok] = test.set_parameters(NODE, {"source_scale": value}, node)
            assert ok.successful, ok.reason
            test.spin_until(lambda: loaded().get("sampling_source_scale") == f"{expected:g}", 10.0,
                            f"source scale {expected:g} in diagnostics", node)
        assert node.stop() == 0, node.output()


def test_with_autostart_an_unknown_name_is_a_clear_error_and_exit_code_2():
    code, output = run_node("predictor_node", {"checkpoint": "flow_online_nowhere"}, timeout_s=30.0)
    assert code == 2 and "Traceback" not in output
    assert "flow_online_nowhere" in output and all(name in output for name in ONLINE), output
