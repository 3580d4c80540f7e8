"""End to end in simulation (issue 6): sim_node renders camera frames, camera_node reconstructs
joint states at 20 Hz, and predictor_node, with a checkpoint trained on 20 Hz data (a tiny one
trained here on a small synthetic 20 Hz dataset), predicts from them. The ensembles must be
conditioned on the reconstructed joint states (their stamps are camera stamps, the history is
fed at the checkpoint's rate without resampling) and finite."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState, PointCloud2

from ros_helpers import NodeProcess, TestNode
from spirob_description import default_robot
from spirob_msgs_py.bags import write_execution_bag
from spirob_msgs_py.codecs import decode_ensemble, stamp_to_seconds
from spirob_msgs_py.qos import ensemble_qos, sensor_qos
from spirob_predictor.training.cli import main as train_main

ROOT = Path(__file__).resolve().parents[1]
CAMERA_DT = 0.05


def _synthetic_execution():
    """The predictor tests' synthetic executions (physics reference with hidden variations)."""
    spec = importlib.util.spec_from_file_location("predictor_test_data", ROOT / "test/spirob_predictor/conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.synthetic_execution


@pytest.fixture(scope="module")
def checkpoint_20hz(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("e2e") / "data_20hz"
    root.mkdir(parents=True)
    default_robot().save_yaml(root / "robot.yaml")
    make = _synthetic_execution()
    rng = np.random.default_rng(0)
    for split, count in (("train", 4), ("dev", 2)):
        for i in range(count):
            t, q, u = make(rng, steps=60, dt=CAMERA_DT)
            write_execution_bag(root / split / f"exec_{i:03d}", t, q, u)
    out = root.parent / "flow_tiny_20hz.pt"
    assert train_main(["--config", str(ROOT / "config/train/flow_tiny.yaml"), "--data", str(root), "--out", str(out),
                       "--debug", "--no-progress"]) == 0
    return out


def test_reconstructed_joint_states_feed_the_predictor(checkpoint_20hz):
    sim_params = {"scenario": "friction_variation", "publish_camera": True, "camera_rate_hz": 20.0,
                  "real_time_factor": 1.0, "initial_tensions": [3.0, 0.5]}
    predictor_params = {"checkpoint": str(checkpoint_20hz), "K": 4, "horizon_s": 1.0, "period": 0.5, "threads": 1,
                        "diagnostics_period_s": 0.5}
    with TestNode("e2e_check") as test, \
            NodeProcess("predictor_node", predictor_params) as predictor, \
            NodeProcess("camera_node", {"rate_hz": 20.0}) as camera:
        reconstructed = test.collect(JointState, "joint_states", sensor_qos())
        ensembles = test.collect(PointCloud2, "prediction/ensemble", ensemble_qos())
        diagnostics = test.collect(DiagnosticArray, "diagnostics", 50)
        test.spin_until(lambda: test.node.count_subscribers("/spirob/camera/image_raw") > 0
                        and test.node.count_subscribers("/spirob/joint_states") > 1, 30.0,
                        "camera and predictor subscriptions", predictor)
        with NodeProcess("sim_node", sim_params, extra_args=["-r", "joint_states:=sim/joint_states"]) as sim, \
                NodeProcess("command_player", {"profile": "curl", "loop": True}) as player:
            test.spin_until(lambda: len(ensembles) >= 3, 60.0, "ensembles from reconstructed joint states", camera)
            assert sim.running() and player.running() and predictor.running()
    camera_stamps = np.array([stamp_to_seconds(m.header.stamp) for m in reconstructed])
    assert len(camera_stamps) >= 6
    np.testing.assert_allclose(np.median(np.diff(camera_stamps)), CAMERA_DT, rtol=0.02)  # 20 Hz reconstructions
    for e in map(decode_ensemble, ensembles):
        assert np.abs(camera_stamps - e.stamp_s).min() < 1e-6, "ensemble not stamped with a reconstructed state"
        assert e.positions.shape == (4, 20, 23, 2) and np.isfinite(e.positions).all()
    status = [{kv.key: kv.value for kv in s.values} for m in diagnostics for s in m.status
              if s.name.startswith("predictor_node")]
    last = [s for s in status if "ensembles_published" in s][-1]
    assert int(last["accepted_joint_states"]) >= 6 and "checkpoint's rate (20.0 Hz)" in last["resampling"]
